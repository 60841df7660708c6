"""The 6-UPS Gough-Stewart reference: the generic closed-loop solver on its description.

This module only names things (which tree joint is which leg joint, which closure is
which spherical joint) and assembles the named terms; all mechanics is in
:mod:`pinmodel.kinematics` and :mod:`pinmodel.dynamics`, unchanged.

Task coordinates x = (x, y, z, roll, pitch, yaw): position of the platform centre P
in {B} (m) and ZYX angles of R = Rz(yaw) Ry(pitch) Rx(roll) (rad); xdot, xddot are
their time derivatives (the angle rates, not the angular velocity). Every vector is
in the base frame {B}, SI units. Leg j = 0..5 is L1..L6, in axis 1 of per-leg arrays.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinmodel.dynamics import Dynamics, InverseDynamicsResult, ReducedTerms
from pinmodel.kinematics import ClosedLoopState, solve_state
from pinmodel.model import ClosedLoopModel
from pinmodel.terms import StateTerms
from urdf.states import as_state_batches
from urdf.stewart import LEG_NAMES, StewartParams, default_stewart_params, make_stewart_closure_spec, make_stewart_urdf

N_TASK = 6
#: keys of :meth:`StewartReference.evaluate` (the explicit variants return the same)
KINEMATIC_KEYS = ("L", "Ldot", "Lddot", "J", "Jdot_v", "J_tw", "J_w", "Jdot_w_v", "J_wi", "Jdot_wi_v",
                  "J_Cri", "Jdot_Cri_v", "J_Cui", "Jdot_Cui_v", "J_Cp", "Jdot_Cp_v")
DYNAMIC_KEYS = ("tau_i", "F_a", "F_b", "F_n", "F", "M_red", "h", "g", "M_CI", "lam", "MCI")
DECOMPOSITION_KEYS = ("M_i", "C_i", "G_i")


@dataclass(frozen=True)
class StewartInverseResult:
    """Inverse dynamics of the Stewart platform at one state, base frame {B}, SI.

    Attributes
    ----------
    F : (6,) actuator forces along e_j on the leg coordinate l_j, N (> 0 extends the
        leg); includes the reflected drive inertia M_s lddot_j.
    F_nut : (6,) F - M_s lddot_j: axial force of the cylinder (nut) on the rod, N.
    F_a : (6, 3) row j: force of leg j on the platform at A_j, N.
    F_b : (6, 3) row j: force of the base on leg j through its universal joint at B_j, N.
    F_n : (6, 3) row j: force of the cylinder on the rod through the prismatic pair,
        part normal to e_j, N.
    tau_leg : (6, 3) row j: tau_j = F_nut_j e_j - F_a_j, N (zero for a massless leg).
    e : (6, 3) row j: unit leg axis e_j (from B_j to A_j).
    raw : the generic :class:`InverseDynamicsResult`.
    """

    F: np.ndarray
    F_nut: np.ndarray
    F_a: np.ndarray
    F_b: np.ndarray
    F_n: np.ndarray
    tau_leg: np.ndarray
    e: np.ndarray
    raw: InverseDynamicsResult


@dataclass(frozen=True)
class StewartKinematics:
    """Velocity Jacobians w.r.t. xdot (6 columns) and their Jdot xdot terms, frame {B}.

    ``J`` (6, 6): Ldot = J xdot; ``J_tw`` (6, 6): Ldot = J_tw [v_P; omega] (twist of
    the platform at P); ``J_w`` (3, 6): platform angular velocity; ``J_wi`` (6, 3, 6):
    leg j (cylinder and rod share it); ``J_Cri``, ``J_Cui`` (6, 3, 6): rod and cylinder
    centroid velocities; ``J_Cp`` (3, 6): platform centroid. Drift terms ``*_v`` are
    accelerations at xddot = 0 (m/s^2, rad/s^2).
    """

    J: np.ndarray
    Jdot_v: np.ndarray
    J_tw: np.ndarray
    J_w: np.ndarray
    Jdot_w_v: np.ndarray
    J_wi: np.ndarray
    Jdot_wi_v: np.ndarray
    J_Cri: np.ndarray
    Jdot_Cri_v: np.ndarray
    J_Cui: np.ndarray
    Jdot_Cui_v: np.ndarray
    J_Cp: np.ndarray
    Jdot_Cp_v: np.ndarray


def _task_states(x, xdot, xddot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return as_state_batches(x, xdot, xddot, N_TASK, coords="(x, y, z, roll, pitch, yaw)")


class StewartReference:
    """Exact closed-loop reference of the 6-UPS Gough-Stewart platform (Pinocchio).

    Examples
    --------
    >>> ref = StewartReference.default()
    >>> st = ref.state([0.0, 0.0, 0.8, 0.0, 0.0, 0.0])
    >>> ref.inverse_dynamics(st).F.shape
    (6,)
    """

    def __init__(self, model: ClosedLoopModel, params: StewartParams | None = None):
        self.model = model
        self.params = params
        self.dyn = Dynamics(model)
        self.M_s = float(model.spec.armature.get(f"{LEG_NAMES[0]}_prismatic", 0.0))

    @classmethod
    def from_params(cls, params: StewartParams) -> StewartReference:
        """Build from parameters (URDF and closure file generated in memory)."""
        return cls(ClosedLoopModel(make_stewart_urdf(params), make_stewart_closure_spec(params)), params)

    @classmethod
    def default(cls) -> StewartReference:
        """The shipped default platform."""
        return cls.from_params(default_stewart_params())

    # ------------------------------------------------------------ one state
    def state(self, x, xdot=None, xddot=None, *, q_guess=None, check: bool = True,
              previous: ClosedLoopState | None = None) -> ClosedLoopState:
        """Closed-loop state at task coordinates x (6,), rates xdot, accelerations xddot.

        Raises WorkspaceError (stroke, joint cones, naming the leg), AssemblyError,
        SingularPoseError, InputShapeError.
        """
        return solve_state(self.model, x, xdot, xddot, q_guess=q_guess, check=check, previous=previous)

    def inverse_dynamics(self, st: ClosedLoopState, *, wrench=None, gravity: bool = True) -> StewartInverseResult:
        """Actuator forces and joint reactions (see :class:`StewartInverseResult`).

        ``wrench`` (6,): external force (N) and moment (N*m) on the platform at P, {B}.
        """
        raw = self.dyn.inverse(st, wrench=wrench, gravity=gravity)
        data = self.model.data
        # leg axis e_j = z axis of the rod frame (placements are current after inverse())
        e = np.array([data.oMf[self.model.body_frames[f"{n}_rod"].frame_id].rotation[:, 2] for n in LEG_NAMES])
        F_a = -raw.lam.reshape(len(LEG_NAMES), 3)  # lam: force of the platform on the rod
        F_b = np.array([raw.joint_force[f"{n}_u1"] for n in LEG_NAMES])
        f_p = np.array([raw.joint_force[f"{n}_prismatic"] for n in LEG_NAMES])
        F_n = f_p - np.einsum("ij,ij->i", f_p, e)[:, None] * e
        F_nut = raw.F - self.M_s * st.qddot[self.model.act_v]  # (replace() drops st._act_v)
        return StewartInverseResult(F=raw.F, F_nut=F_nut, F_a=F_a, F_b=F_b, F_n=F_n,
                                    tau_leg=F_nut[:, None] * e - F_a, e=e, raw=raw)

    def forward_dynamics(self, st: ClosedLoopState, F, *, wrench=None, gravity: bool = True) -> np.ndarray:
        """Task accelerations xddot (6,) under actuator forces F (N), by Pinocchio's
        constrained dynamics (``pinocchio.constraintDynamics``)."""
        qdd = self.dyn.forward(st, F, wrench=wrench, gravity=gravity)
        return self.dyn.task_acceleration(st, qdd)

    def reduced(self, st: ClosedLoopState) -> ReducedTerms:
        """J^T F = M_red xddot + h + g; M_CI = J^-T M_red J^-1, lambda, MCI."""
        return self.dyn.reduced(st)

    def energies(self, st: ClosedLoopState) -> tuple[float, float]:
        """Kinetic energy 0.5 qdot^T M qdot (with the drive armature) and potential energy
        -sum m_b g . c_b (zero at the base plane), J."""
        model, data = self.model.model, self.model.data
        T = 0.5 * float(st.qdot @ self.dyn.mass_matrix(st.q) @ st.qdot)
        V = float(pin.computePotentialEnergy(model, data, st.q))
        return T, V

    def kinematics(self, st: ClosedLoopState) -> StewartKinematics:
        """Angular-velocity and centroid Jacobians w.r.t. xdot, and their Jdot xdot terms."""
        s = StateTerms.at(self.dyn, st)  # one velocity-level pass at xddot = 0
        ang, com = s.angular_jacobian, s.centroid_jacobian

        J_w, Jw_v = ang("platform")
        J_P, _ = s.origin_jacobian("platform")
        wi = [ang(f"{n}_rod") for n in LEG_NAMES]
        cr = [com(f"{n}_rod") for n in LEG_NAMES]
        cu = [com(f"{n}_cylinder") for n in LEG_NAMES]
        cp = com("platform")
        J_tw = st.J @ np.linalg.inv(np.vstack([J_P, J_w]))  # twist = [J_P; J_w] xdot
        return StewartKinematics(
            J=st.J, Jdot_v=s.actuator_drift().copy(), J_tw=J_tw, J_w=J_w, Jdot_w_v=Jw_v,
            J_wi=np.array([w[0] for w in wi]), Jdot_wi_v=np.array([w[1] for w in wi]),
            J_Cri=np.array([c[0] for c in cr]), Jdot_Cri_v=np.array([c[1] for c in cr]),
            J_Cui=np.array([c[0] for c in cu]), Jdot_Cui_v=np.array([c[1] for c in cu]),
            J_Cp=cp[0], Jdot_Cp_v=cp[1],
        )

    def decompose(self, st: ClosedLoopState) -> dict[str, np.ndarray]:
        """Per-leg split tau_j = M_j xddot + C_j + G_j by linearity of the inverse dynamics:
        M_j (6, 3, 6) from unit task accelerations at rest without gravity, C_j (6, 3) at
        xddot = 0 without gravity, G_j (6, 3) at rest with gravity."""
        zero = np.zeros(st.qdot.shape)
        rest = dataclasses.replace(st, xdot=np.zeros(N_TASK), qdot=zero, gamma=zero)
        cols = []
        for k in range(N_TASK):
            unit = np.eye(N_TASK)[k]
            s_k = dataclasses.replace(rest, xddot=unit, qddot=st.G @ unit)
            cols.append(self.inverse_dynamics(s_k, gravity=False).tau_leg)
        s_v = dataclasses.replace(st, xddot=np.zeros(N_TASK), qddot=st.gamma)
        C = self.inverse_dynamics(s_v, gravity=False).tau_leg
        G = self.inverse_dynamics(dataclasses.replace(rest, xddot=np.zeros(N_TASK), qddot=zero)).tau_leg
        return {"M_i": np.stack(cols, axis=-1), "C_i": C, "G_i": G}

    # ------------------------------------------------------------ N states
    def compiled(self):
        """The compiled core of this model (:class:`pinmodel.compiled.CompiledModel`),
        built on first use (BackendUnavailableError if it cannot be used)."""
        from pinmodel.compiled import compiled_of

        return compiled_of(self, self.model, self.dyn)

    def evaluate_compiled(self, x, xdot=None, xddot=None, *, decompose: bool = True,
                          check: bool = True) -> dict[str, np.ndarray]:
        """The keys of :meth:`evaluate` at N states by the compiled core (one C++ loop).

        The same quantities as the Python path, mapped from the core's generic outputs:
        angular Jacobians of the platform and the rods, centroid Jacobians of the rods,
        cylinders and platform, the platform origin (for J_tw), the rods' z axes (e_j),
        the closure forces (F_a), the universal-joint and prismatic reactions, the reduced
        terms, and the linear term split (M_i, C_i, G_i, by the core's unit-acceleration,
        velocity-product and gravity solves instead of 8 inverse solves per state).
        """
        x, xd, xdd = _task_states(x, xdot, xddot)
        m = self.model
        rods = [m.body_frames[f"{n}_rod"].frame_id for n in LEG_NAMES]
        ang = [m.body_frames["platform"].frame_id] + rods
        pts = ([m.com_points[f"{n}_rod"].frame_id for n in LEG_NAMES]
               + [m.com_points[f"{n}_cylinder"].frame_id for n in LEG_NAMES]
               + [m.com_points["platform"].frame_id, m.body_frames["platform"].frame_id])
        b = self.compiled().evaluate(x, xd, xdd, check=check, decompose=decompose, angular_frames=ang,
                                     point_frames=pts, rotation_frames=rods)
        V, n, av, nl = b.values, b.n, m.act_v, len(LEG_NAMES)
        jrow = {name: k - 1 for k, name in enumerate(m.joint_names)}
        e = V["rotation"][:, :, :, 2]  # leg axis e_j = z axis of the rod frame
        aJ, aa, pJ, pa = V["angular_J"], V["angular_acc"], V["point_J"], V["point_acc"]
        J, Jdot_v, Lddot = V["J"], V["gamma"][:, av], V["qddot"][:, av]

        def tau_leg(F, lam):  # F_nut e_j - F_a, F_a = -lam per leg
            return F[..., None] * e + lam.reshape(lam.shape[:-1] + (nl, 3))

        F = V["F"]
        f_p = V["joint_force"][:, [jrow[f"{k}_prismatic"] for k in LEG_NAMES]]
        out = {
            "L": V["q"][:, av], "Ldot": V["qdot"][:, av], "Lddot": Lddot, "J": J, "Jdot_v": Jdot_v,
            "J_tw": J @ np.linalg.inv(np.concatenate([pJ[:, 13], aJ[:, 0]], axis=1)),
            "J_w": aJ[:, 0], "Jdot_w_v": aa[:, 0], "J_wi": aJ[:, 1:], "Jdot_wi_v": aa[:, 1:],
            "J_Cri": pJ[:, 0:6], "Jdot_Cri_v": pa[:, 0:6], "J_Cui": pJ[:, 6:12], "Jdot_Cui_v": pa[:, 6:12],
            "J_Cp": pJ[:, 12], "Jdot_Cp_v": pa[:, 12],
            "tau_i": tau_leg(F - self.M_s * Lddot, V["lam"]),
            "F_a": -V["lam"].reshape(n, nl, 3),
            "F_b": V["joint_force"][:, [jrow[f"{k}_u1"] for k in LEG_NAMES]],
            "F_n": f_p - np.einsum("nij,nij->ni", f_p, e)[..., None] * e, "F": F,
            "M_red": V["M_red"], "h": V["h"], "g": V["g"], "M_CI": V["M_CI"], "lam": V["lam_ci"],
            "MCI": V["MCI"],
        }
        if decompose:
            na = len(av)
            sM, sC, sG = V["sol_M"], V["sol_C"], V["sol_G"]
            # row k of sol_M: unit task acceleration e_k at rest without gravity (lddot = J e_k)
            FM = sM[..., :na] - self.M_s * np.swapaxes(J, 1, 2)
            cols = FM[..., None] * e[:, None] + sM[..., na:].reshape(n, N_TASK, nl, 3)  # (N, k, leg, 3)
            out["M_i"] = cols.transpose(0, 2, 3, 1)
            out["C_i"] = tau_leg(sC[..., :na] - self.M_s * Jdot_v, sC[..., na:])
            out["G_i"] = tau_leg(sG[..., :na], sG[..., na:])
        return out

    def evaluate(self, x, xdot=None, xddot=None, *, decompose: bool = True, check: bool = True,
                 progress: Callable[[int], None] | None = None) -> dict[str, np.ndarray]:
        """Every named term at N states (arrays with the state in axis 0).

        Parameters
        ----------
        x, xdot, xddot : (N, 6) task coordinates, rates and accelerations (SI, {B}).
        decompose : add the per-leg split M_i, C_i, G_i (8 more inverse solves per state).
        check : raise :class:`~urdf.errors.WorkspaceError` outside the workspace.
        progress : called with 1 after each state.

        Returns
        -------
        dict with the keys :data:`KINEMATIC_KEYS` + :data:`DYNAMIC_KEYS` (+
        :data:`DECOMPOSITION_KEYS`); shapes and units in ``docs/stewart.md``.
        """
        x, xd, xdd = _task_states(x, xdot, xddot)
        keys = KINEMATIC_KEYS + DYNAMIC_KEYS + (DECOMPOSITION_KEYS if decompose else ())
        out: dict[str, list] = {k: [] for k in keys}
        st = None
        for k in range(x.shape[0]):
            # the previous sample predicts the next pose only along a path; random batches jump
            near = st is not None and np.abs(x[k] - st.x).max() < 0.05
            st = self.state(x[k], xd[k], xdd[k], check=check, previous=st if near else None,
                            q_guess=None if near or st is None else st.q)
            kin = self.kinematics(st)
            inv = self.inverse_dynamics(st)
            red = self.reduced(st)
            out["L"].append(st.L)
            out["Ldot"].append(st.Ldot)
            out["Lddot"].append(st.Lddot)
            for key in KINEMATIC_KEYS[3:]:
                out[key].append(getattr(kin, key))
            out["tau_i"].append(inv.tau_leg)
            for key in ("F_a", "F_b", "F_n", "F"):
                out[key].append(getattr(inv, key))
            for key in ("M_red", "h", "g", "M_CI", "lam", "MCI"):
                out[key].append(getattr(red, key))
            if decompose:
                for key, val in self.decompose(st).items():
                    out[key].append(val)
            if progress is not None:
                progress(1)
        return {k: np.array(v) for k, v in out.items()}
