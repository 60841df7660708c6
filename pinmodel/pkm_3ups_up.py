"""The 3UPS/UP reference: the generic closed-loop solver on the generated description.

This module only names things: which tree joint is which U joint, which closure is
which spherical joint. All mechanics is in :mod:`pinmodel.kinematics` and
:mod:`pinmodel.dynamics`. Frames: every vector is in the base frame {B}, SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pinmodel.compiled import output_block
from pinmodel.dynamics import Dynamics, FrictionOptions, InverseDynamicsResult, ReducedTerms
from pinmodel.kinematics import ClosedLoopState, solve_state
from pinmodel.model import ClosedLoopModel
from pinmodel.terms import StateTerms
from urdf.pkm_3ups_up.generate import make_closure_spec, make_urdf
from urdf.pkm_3ups_up.params import MechanismParams, default_params

LEGS = ("L1", "L2", "L3")


@dataclass(frozen=True)
class PkmInverseResult:
    """Inverse dynamics of the 3UPS/UP at one state, base frame {B}, SI.

    Attributes
    ----------
    F : (3,) actuator (driving) forces F_1..F_3 along e_i, N.
    F_a : (3, 3) row i: force of leg i on the moving platform at A_i (spherical joint), N.
    F_b : (3, 3) row i: force of the base on leg i through its universal joint at B_i, N.
    F_n : (3, 3) row i: force of the cylinder on the rod through the prismatic pair,
        component normal to e_i (F^n_ci), N.
    tau_leg : (3, 3) row i: tau_i = F_i e_i - F_ai (Eq. 24's left-hand side), N.
    e : (3, 3) row i: unit leg axis e_i.
    raw : the generic :class:`InverseDynamicsResult`.
    """

    F: np.ndarray
    F_a: np.ndarray
    F_b: np.ndarray
    F_n: np.ndarray
    tau_leg: np.ndarray
    e: np.ndarray
    raw: InverseDynamicsResult


@dataclass(frozen=True)
class PkmKinematics:
    """Velocity Jacobians (3 x 3, w.r.t. v_A) and their Jdot v_A terms, base frame.

    ``J_w``/``Jdot_w_v``: platform angular velocity; ``J_wi``: leg i (cylinder and rod
    share it); ``J_Cr``, ``J_Cu``: rod and cylinder centroid velocities, leg i in axis 0;
    ``J_Cr4``: UP-leg centroid; ``J_A``: platform point A (identity by construction).
    Drift terms (``*_v``) are accelerations at vdot_A = 0, m/s^2 or rad/s^2.
    """

    J: np.ndarray
    Jdot_v: np.ndarray
    J_w: np.ndarray
    Jdot_w_v: np.ndarray
    J_wi: np.ndarray
    Jdot_wi_v: np.ndarray
    J_Cr: np.ndarray
    Jdot_Cr_v: np.ndarray
    J_Cu: np.ndarray
    Jdot_Cu_v: np.ndarray
    J_Cr4: np.ndarray
    Jdot_Cr4_v: np.ndarray


@dataclass(frozen=True)
class PkmBatch:
    """The 3UPS/UP outputs at N states by the compiled core, base frame {B}, SI.

    ``values`` holds (N, ...) arrays named like the fields of :class:`PkmKinematics`,
    :class:`PkmInverseResult` and :class:`pinmodel.ReducedTerms` (``lam`` is the
    coupling ratio of Eq. 33), plus ``q``, ``qdot``, ``qddot``, ``G``, ``gamma``, ``L``,
    ``Ldot``, ``Lddot`` and ``A`` = J^-T M_red. With ``decompose``, the linear term
    split as driving forces and platform forces of the legs: ``F_M`` (N, 3, 3) row j =
    F for the unit task acceleration e_j at rest without gravity (``F_a_M`` (N, 3, 3, 3)
    likewise), ``F_C``/``F_a_C`` at vdot_A = 0 without gravity, ``F_G``/``F_a_G`` at rest
    with gravity, ``F_nofriction``/``F_a_nofriction`` the friction-free solve.
    ``raw`` is the generic :class:`pinmodel.compiled.CompiledBatch`.
    """

    values: dict
    raw: object = field(repr=False)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.values[key]

    @property
    def ok(self) -> np.ndarray:
        """(N,) True where the state was evaluated without error."""
        return self.raw.ok


class ReferenceModel:
    """Exact closed-loop reference of the 3UPS/UP manipulator (Pinocchio).

    Examples
    --------
    >>> ref = ReferenceModel.default()
    >>> st = ref.state([0.3, 0.0, 1.3], [0, 0.377, 0], [-0.474, 0, 0])
    >>> out = ref.inverse_dynamics(st)
    >>> out.F.shape
    (3,)
    """

    def __init__(self, model: ClosedLoopModel, params: MechanismParams | None = None):
        self.model = model
        self.params = params
        self.dyn = Dynamics(model)

    @classmethod
    def from_params(cls, params: MechanismParams) -> ReferenceModel:
        """Build from parameters (URDF and closure file generated in memory)."""
        return cls(ClosedLoopModel(make_urdf(params), make_closure_spec(params)), params)

    @classmethod
    def default(cls) -> ReferenceModel:
        """The paper's default mechanism."""
        return cls.from_params(default_params())

    def state(self, r_A, v_A=None, a_A=None, *, q_guess=None, check: bool = True,
              previous: ClosedLoopState | None = None) -> ClosedLoopState:
        """Closed-loop state at platform position r_A (m), velocity v_A (m/s) and
        acceleration a_A (m/s^2), all in {B}.

        Raises WorkspaceError (stroke / joint angles of Eq. 34, naming the leg),
        AssemblyError, SingularPoseError, InputShapeError.
        """
        return solve_state(self.model, r_A, v_A, a_A, q_guess=q_guess, check=check, previous=previous)

    def inverse_dynamics(self, st: ClosedLoopState, *, friction: bool = False, wrench=None,
                         gravity: bool = True, options: FrictionOptions | None = None) -> PkmInverseResult:
        """Driving forces and joint reactions (see :class:`PkmInverseResult`)."""
        raw = self.dyn.inverse(st, friction=friction, wrench=wrench, gravity=gravity, options=options)
        data = self.model.data
        # leg axis e_i = z axis of the rod frame (placements are current after inverse())
        e = np.array([data.oMf[self.model.body_frames[f"{n}_rod"].frame_id].rotation[:, 2] for n in LEGS])
        F_a = -raw.lam.reshape(3, 3)
        F_b = np.array([raw.joint_force[f"{n}_u1"] for n in LEGS])
        f_p = np.array([raw.joint_force[f"{n}_prismatic"] for n in LEGS])
        F_n = f_p - np.einsum("ij,ij->i", f_p, e)[:, None] * e
        tau_leg = raw.F[:, None] * e - F_a
        return PkmInverseResult(F=raw.F, F_a=F_a, F_b=F_b, F_n=F_n, tau_leg=tau_leg, e=e, raw=raw)

    def forward_dynamics(self, st: ClosedLoopState, F, *, tau_extra=None, wrench=None,
                         gravity: bool = True) -> np.ndarray:
        """Platform acceleration vdot_A (m/s^2, {B}) under driving forces F (N)."""
        qdd = self.dyn.forward(st, F, tau_extra=tau_extra, wrench=wrench, gravity=gravity)
        return self.dyn.task_acceleration(st, qdd)

    def reduced(self, st: ClosedLoopState) -> ReducedTerms:
        """M_red, h, g, J, G, M_CI, lambda, MCI at ``st`` (see :class:`ReducedTerms`)."""
        return self.dyn.reduced(st)

    def kinematics(self, st: ClosedLoopState) -> PkmKinematics:
        """Angular-velocity and centroid Jacobians, and their Jdot v_A terms."""
        s = StateTerms.at(self.dyn, st)  # one velocity-level pass at vdot_A = 0
        ang, com = s.angular_jacobian, s.centroid_jacobian

        J_w, Jw_v = ang("platform")
        wi = [ang(f"{n}_rod") for n in LEGS]
        cr = [com(f"{n}_rod") for n in LEGS]
        cu = [com(f"{n}_cylinder") for n in LEGS]
        c4 = com("UP_leg")
        return PkmKinematics(
            J=st.J, Jdot_v=s.actuator_drift().copy(), J_w=J_w, Jdot_w_v=Jw_v,
            J_wi=np.array([x[0] for x in wi]), Jdot_wi_v=np.array([x[1] for x in wi]),
            J_Cr=np.array([x[0] for x in cr]), Jdot_Cr_v=np.array([x[1] for x in cr]),
            J_Cu=np.array([x[0] for x in cu]), Jdot_Cu_v=np.array([x[1] for x in cu]),
            J_Cr4=c4[0], Jdot_Cr4_v=c4[1],
        )

    # ---------------------------------------------------------------- compiled core
    def compiled(self):
        """The compiled core of this model (:class:`pinmodel.compiled.CompiledModel`),
        built on first use (BackendUnavailableError if it cannot be used)."""
        from pinmodel.compiled import compiled_of

        return compiled_of(self, self.model, self.dyn)

    def batch(self, r_A, v_A=None, a_A=None, *, friction: bool = False, wrench=None, gravity: bool = True,
              options: FrictionOptions | None = None, check: bool = True, kinematics: bool = True,
              decompose: bool = False, warm: str = "auto", on_error: str = "raise", threads: int = 1) -> PkmBatch:
        """Every output of :meth:`state`, :meth:`kinematics`, :meth:`inverse_dynamics` and
        :meth:`reduced` at N states (r_A, v_A, a_A: (N, 3), {B}) by the compiled core.

        ``warm``, ``on_error``, ``threads``: see :meth:`pinmodel.compiled.CompiledModel.evaluate`.
        """
        m = self.model
        ang = [m.body_frames["platform"].frame_id] + [m.body_frames[f"{n}_rod"].frame_id for n in LEGS]
        pts = ([m.com_points[f"{n}_rod"].frame_id for n in LEGS] + [m.com_points[f"{n}_cylinder"].frame_id
                                                                    for n in LEGS] + [m.com_points["UP_leg"].frame_id])
        rot = [m.body_frames[f"{n}_rod"].frame_id for n in LEGS]
        b = self.compiled().evaluate(r_A, v_A, a_A, friction=friction, wrench=wrench, gravity=gravity,
                                     options=options, check=check, decompose=decompose,
                                     angular_frames=ang if kinematics else (), point_frames=pts if kinematics else (),
                                     rotation_frames=rot, warm=warm, on_error=on_error, threads=threads)
        V = b.values
        n = b.n
        av = m.act_v
        jrow = {name: k - 1 for k, name in enumerate(m.joint_names)}
        # the mapped outputs in one allocation (output_block: page faults), computed in place
        blk = output_block(n, {"e": (3, 3), "F_a": (3, 3), "F_b": (3, 3), "F_n": (3, 3), "tau_leg": (3, 3),
                               "L": (3,), "Ldot": (3,), "Lddot": (3,), "Jdot_v": (3,), "s": (3,)})
        # leg axis e_i = z axis of the rod frame (contiguous: the products below run on it)
        e = blk["e"]
        np.copyto(e, V["rotation"][:, :, :, 2])
        F = V["F"]
        F_a = np.negative(V["lam"].reshape(n, 3, 3), out=blk["F_a"])

        # np.take: a list index on a middle axis costs ten times more at 1e5 states; with
        # mode="clip" (the indices are valid) it writes into ``out`` without a buffer
        def take(a, idx, key):
            return np.take(a, idx, axis=1, out=blk[key], mode="clip")

        jf = V["joint_force"]
        F_b = take(jf, [jrow[f"{name}_u1"] for name in LEGS], "F_b")
        F_n = take(jf, [jrow[f"{name}_prismatic"] for name in LEGS], "F_n")  # f_p: its normal part below
        s = np.einsum("nij,nij->ni", F_n, e, out=blk["s"])
        tau_leg = np.multiply(s[..., None], e, out=blk["tau_leg"])  # scratch here: (e . f_p) e
        np.subtract(F_n, tau_leg, out=F_n)
        np.multiply(F[..., None], e, out=tau_leg)
        tau_leg -= F_a
        out = {
            "q": V["q"], "qdot": V["qdot"], "qddot": V["qddot"], "G": V["G"], "gamma": V["gamma"],
            "L": take(V["q"], av, "L"), "Ldot": take(V["qdot"], av, "Ldot"), "Lddot": take(V["qddot"], av, "Lddot"),
            "J": V["J"], "Jdot_v": take(V["gamma"], av, "Jdot_v"), "e": e, "F": F, "F_a": F_a, "F_b": F_b,
            "F_n": F_n, "tau_leg": tau_leg,
            "M_red": V["M_red"], "h": V["h"], "g": V["g"], "M_CI": V["M_CI"], "lam": V["lam_ci"],
            "MCI": V["MCI"], "A": V["A"],
        }
        if kinematics:
            aJ, aa, pJ, pa = V["angular_J"], V["angular_acc"], V["point_J"], V["point_acc"]
            out.update(J_w=aJ[:, 0], Jdot_w_v=aa[:, 0], J_wi=aJ[:, 1:4], Jdot_wi_v=aa[:, 1:4],
                       J_Cr=pJ[:, 0:3], Jdot_Cr_v=pa[:, 0:3], J_Cu=pJ[:, 3:6], Jdot_Cu_v=pa[:, 3:6],
                       J_Cr4=pJ[:, 6], Jdot_Cr4_v=pa[:, 6])
        if decompose:
            na = len(av)
            for part, key in (("M", "sol_M"), ("C", "sol_C"), ("G", "sol_G"), ("nofriction", "sol_nofriction")):
                sol = V[key]
                out[f"F_{part}"] = sol[..., :na]
                out[f"F_a_{part}"] = -sol[..., na:].reshape(sol.shape[:-1] + (3, 3))
        return PkmBatch(out, b)
