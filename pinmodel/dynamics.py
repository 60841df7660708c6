"""Closed-loop dynamics from the tree's dynamics plus loop-closure forces.

Equation of motion of the tree (generalised forces, SI):

    M(q) qddot + c(q, qdot) + g(q) = S^T F + J_c^T lambda + tau_f + J_ref^T w

- ``F`` actuator forces (actuated joints), ``S`` selects them;
- ``lambda`` closure forces: lambda_k is the force that link2 exerts on link1 at the
  closure point (world frame); link1 feels +lambda_k, link2 -lambda_k;
- ``tau_f`` joint friction (Eqs. 28-30), depends on the reactions, so the system is
  solved by fixed-point iteration;
- ``w`` = (F_w, M_w) external wrench at the reference point, world frame.

Inverse dynamics solves the square system [S^T J_c^T] [F; lambda] = rnea - tau_f - J_ref^T w.
Joint reaction wrenches are the tree's internal wrenches (``data.f`` of RNEA without
external forces) minus, for each joint, the closure forces, spherical-friction
couples and external wrench applied anywhere in the subtree it carries (the
reactions are linear in the applied forces, so no second RNEA is needed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from pinmodel.kinematics import NUMERIC_COND, ClosedLoopState, cond1
from pinmodel.model import LWA, ClosedLoopModel
from urdf.errors import InputShapeError, PkmXvalError, SingularPoseError

FRICTION_TOL = 1e-12  # relative change of the actuator forces between fixed-point iterations
FRICTION_MAX_ITER = 200
ZERO_RATE = 1e-12  # m/s or rad/s; see FrictionOptions.zero_rate


class FrictionDivergedError(PkmXvalError, RuntimeError):
    """The friction fixed point did not converge (friction too large for the reactions)."""


@dataclass(frozen=True)
class FrictionOptions:
    """Friction evaluation options.

    ``smooth``: 0 gives the paper's sgn(0) = 0 and w/|w| (exact Coulomb); a positive
    value (rad/s or m/s) replaces w/|w| by w/sqrt(|w|^2 + smooth^2).
    ``zero_rate``: rates (or rate-vector norms) at or below it count as zero in the
    Coulomb direction, so that sgn(0) = 0 survives rounding: a rate that is zero by
    symmetry comes out of the closed-loop solve as +-1e-31, whose sign is noise.
    1e-12 m/s or rad/s is far below any physical stick-slip threshold.
    """

    smooth: float = 0.0
    zero_rate: float = ZERO_RATE
    tol: float = FRICTION_TOL
    max_iter: int = FRICTION_MAX_ITER


@dataclass(frozen=True)
class InverseDynamicsResult:
    """Actuator and reaction forces of one closed-loop state, SI, world frame.

    Attributes
    ----------
    F : (na,) actuator forces (N for prismatic, N*m for revolute actuators).
    lam : (nc,) closure forces, rows per closure (force on link1, world frame).
    tau_f : (nv,) joint friction as generalised forces (zero when friction is off).
    joint_force : dict joint -> (3,) force transmitted from parent to child through the
        joint, world frame, N.
    joint_moment : dict joint -> (3,) moment transmitted through the joint about the
        joint origin, world frame, N*m.
    friction_iterations : int, fixed-point iterations used (0 without friction).
    friction_change : float, last relative change of F in the fixed point.
    """

    F: np.ndarray
    lam: np.ndarray
    tau_f: np.ndarray
    joint_force: dict
    joint_moment: dict
    friction_iterations: int = 0
    friction_change: float = 0.0
    element_power: dict = field(default_factory=dict)

    def friction_power(self, qdot: np.ndarray) -> float:
        """Power of joint friction tau_f . qdot, W (<= 0 for dissipative friction)."""
        return float(self.tau_f @ qdot)


def _vec(name: str, v, n: int) -> np.ndarray:
    arr = np.zeros(n) if v is None else np.asarray(v, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputShapeError(f"{name}: expected {n} finite numbers, got {np.asarray(v).tolist()}")
    return arr


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross spends ~15 us on axis handling)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _unit(w: np.ndarray, smooth: float, zero_rate: float = 0.0) -> np.ndarray:
    n = float(np.linalg.norm(w))
    if smooth > 0:
        return w / math.sqrt(n * n + smooth * smooth)
    return w / n if n > zero_rate else np.zeros_like(w)


@dataclass(frozen=True)
class JointPassive:
    """Joint springs and dampers, forces of the state: tau_p = -k (q - q_ref) - d qdot.

    ``k`` (N*m/rad or N/m), ``ref`` (rad or m), ``d`` (N*m*s/rad or N*s/m): (nv,) arrays in
    the tree's velocity order (zeros where a joint has none).
    """

    k: np.ndarray
    ref: np.ndarray
    d: np.ndarray

    @classmethod
    def from_joints(cls, m: ClosedLoopModel, springs: dict, dampers: dict) -> JointPassive:
        """From joint -> (stiffness, reference) and joint -> damping (the readers' dicts)."""
        k, ref, d = (np.zeros(m.model.nv) for _ in range(3))
        for j, (kj, rj) in springs.items():
            iv = m.v_index(j, "spring")
            k[iv], ref[iv] = kj, rj
        for j, dj in dampers.items():
            d[m.v_index(j, "damper")] = dj
        return cls(k, ref, d)

    def forces(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """tau_p (nv,), generalised forces on the tree."""
        return -self.k * (q - self.ref) - self.d * qdot


class Dynamics:
    """Inverse, forward and reduced dynamics of a :class:`ClosedLoopModel`.

    ``passive``: joint springs and dampers (:class:`JointPassive`) that act in inverse and
    forward dynamics as forces of the state (not in M_red, h, g of :meth:`reduced`).
    """

    def __init__(self, m: ClosedLoopModel, passive: JointPassive | None = None):
        self.m = m
        self.passive = passive
        model = m.model
        self.nv = model.nv
        self.na = len(m.act_v)
        self._cid = {c.name: k for k, (c, *_) in enumerate(m.closure_frames)}
        self._rows = []
        start = 0
        for _, _, _, axes in m.closure_frames:
            self._rows.append(np.arange(start, start + len(axes)))
            start += len(axes)
        self._constraint_models = None
        full = all(len(ax) == (3 if c.type == "point" else 6) for c, _, _, ax in m.closure_frames)
        # Pinocchio would enforce the rows a closure file drops, which need not be redundant
        self.forward_route = "pinocchio" if full else "kkt"
        # Joint reactions are linear in the applied forces: the wrench a joint transmits is
        # the tree's (no external forces) minus every applied force in the subtree below it.
        # Applications: closure k on link1 (+), on link2 (-), then the reference wrench.
        app_joints = [j for _, f1, f2, _ in m.closure_frames for j in (f1.joint_id, f2.joint_id)]
        app_joints.append(m.ref.joint_id)
        self._joint_ids = list(range(1, model.njoints))
        subtree = [set(model.subtrees[j]) for j in self._joint_ids]
        self._incidence = np.array([[1.0 if a in sub else 0.0 for a in app_joints] for sub in subtree])
        self._joint_names = [model.names[j] for j in self._joint_ids]
        # lam -> stacked (force, couple) of every application, signs included
        n_app = len(app_joints)
        self._scatter = np.zeros((n_app * 6, m.nc))
        self._app_frames = []
        for k, (_, f1, f2, axes) in enumerate(m.closure_frames):
            for side, sign in ((0, 1.0), (1, -1.0)):
                for r, ax in zip(self._rows[k], axes, strict=True):
                    self._scatter[(2 * k + side) * 6 + ax, r] = sign
            self._app_frames += [f1.frame_id, f2.frame_id]
        self._app_frames.append(m.ref.frame_id)

    # ------------------------------------------------------------ helpers
    def _kinematics(self, st: ClosedLoopState) -> None:
        model, data = self.m.model, self.m.data
        pin.forwardKinematics(model, data, st.q, st.qdot, st.qddot)
        pin.computeJointJacobians(model, data, st.q)
        pin.updateFramePlacements(model, data)

    def constraint_jacobian(self) -> np.ndarray:
        """J_c (nc x nv), world frame, at the configuration of the last kinematics call."""
        model, data = self.m.model, self.m.data
        rows = []
        for c, f1, f2, axes in self.m.closure_frames:
            J = (pin.getFrameJacobian(model, data, f1.frame_id, LWA)
                 - pin.getFrameJacobian(model, data, f2.frame_id, LWA))
            rows.append((J[:3] if c.type == "point" else J)[axes])
        return np.vstack(rows)

    def _closure_wrench(self, k: int, lam_k: np.ndarray) -> np.ndarray:
        c, f1, _, axes = self.m.closure_frames[k]
        full = np.zeros(3 if c.type == "point" else 6)
        full[axes] = lam_k
        return full

    def _tree_wrenches(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint wrenches of the last RNEA without external forces: forces and moments
        about each joint origin in world axes (njoints-1, 3), and the joint origins."""
        data = self.m.data
        H = np.array([data.oMi[j].homogeneous for j in self._joint_ids])
        f = np.array([data.f[j].vector for j in self._joint_ids])  # local frame, about the origin
        R = H[:, :3, :3]
        return np.einsum("jab,jb->ja", R, f[:, :3]), np.einsum("jab,jb->ja", R, f[:, 3:]), H[:, :3, 3]

    def _internal_wrenches(self, tree, lam, wrench, sph_moments) -> tuple[dict, dict]:
        """Force (world) and moment (world axes, about the joint origin) each joint
        transmits from parent to child, with closure forces, spherical-friction couples
        and the external wrench applied."""
        data = self.m.data
        F0, M0, O = tree
        n_app = self._incidence.shape[1]
        P = np.array([data.oMf[f].translation for f in self._app_frames])
        W = (self._scatter @ lam).reshape(n_app, 6)
        if wrench is not None:
            W[-1] = wrench
        for k, mom in sph_moments.items():
            W[2 * k, 3:] += mom
            W[2 * k + 1, 3:] -= mom
        Fa, Ca = W[:, :3], W[:, 3:]
        inc = self._incidence
        F_sub = inc @ Fa
        F = F0 - F_sub
        M = M0 - (inc @ (_cross_rows(P, Fa) + Ca) - _cross_rows(O, F_sub))
        names = self._joint_names
        return dict(zip(names, F, strict=True)), dict(zip(names, M, strict=True))

    def _friction(self, st, lam, forces, opts: FrictionOptions):
        """Generalised friction forces (Eqs. 28-30) and spherical-joint couples (world)."""
        model, data, m = self.m.model, self.m.data, self.m
        tau = np.zeros(self.nv)
        sph = {}
        power = {}
        for el in m.spec.friction:
            if el.type == "revolute_pair":
                iv = [m.v_index(j, el.name) for j in el.joints]
                w = st.qdot[iv]
                reaction = float(np.linalg.norm(forces[el.joints[0]]))
                R = np.asarray(el.radii)
                mom = R * (el.mu_v * R * w + el.mu_c * reaction * _unit(w, opts.smooth, opts.zero_rate))  # Eq. (28)
                tau[iv] -= mom
                power[el.name] = -float(mom @ w)
            elif el.type == "spherical":
                k = self._cid[el.closure]
                c, f1, f2, _ = m.closure_frames[k]
                b1 = m.body_frames[c.link1].frame_id
                b2 = m.body_frames[c.link2].frame_id
                J1 = pin.getFrameJacobian(model, data, b1, LWA)[3:]
                J2 = pin.getFrameJacobian(model, data, b2, LWA)[3:]
                w_world = (J1 - J2) @ st.qdot if el.mode == "relative" else J1 @ st.qdot
                R1 = data.oMf[b1].rotation
                wl = R1.T @ w_world  # components on the link1 axes (u_i, v_i, w_i)
                reaction = float(np.linalg.norm(self._closure_wrench(k, lam[self._rows[k]])[:3]))
                rad = np.asarray(el.radii)
                direction = _unit(wl, opts.smooth, opts.zero_rate)
                mom_l = -rad * (el.mu_v * rad * wl + el.mu_c * reaction * direction)  # Eq. (29)
                mom = R1 @ mom_l  # couple on link1 (world); link2 gets -mom
                tau += (J1 - J2).T @ mom
                sph[k] = mom
                power[el.name] = float(mom @ ((J1 - J2) @ st.qdot))
            else:  # prismatic: ball screw, Eq. (30)
                jn = el.joints[0]
                iv = m.v_index(jn, el.name)
                e = data.J[:3, iv]
                f = forces[jn]
                normal = float(np.linalg.norm(f - (f @ e) * e))
                rate = float(st.qdot[iv])
                if opts.smooth > 0:
                    sgn = rate / math.sqrt(rate * rate + opts.smooth**2)
                else:
                    sgn = float(np.sign(rate)) if abs(rate) > opts.zero_rate else 0.0
                ff = el.mu_v * rate + el.mu_c * normal * sgn
                tau[iv] -= ff
                power[el.name] = -ff * rate
        return tau, sph, power

    # ------------------------------------------------------------ public
    def inverse(
        self,
        st: ClosedLoopState,
        *,
        friction: bool = False,
        wrench=None,
        gravity: bool = True,
        options: FrictionOptions | None = None,
        tau_extra=None,
    ) -> InverseDynamicsResult:
        """Actuator forces, closure forces and joint reactions that produce ``st``.

        Parameters
        ----------
        st : the closed-loop state (from :func:`pinmodel.kinematics.solve_state`).
        friction : include joint friction (fixed point to ``options.tol``).
        wrench : (6,) external wrench (F_w [N], M_w [N*m]) at the reference point, world.
        gravity : include gravity (False gives the velocity/inertia parts alone).
        tau_extra : (nv,) generalised forces applied to the tree (e.g. a joint torque of
            the state), as in :meth:`forward`; joint springs and dampers of ``passive``
            are added to it.
        """
        model, data, m = self.m.model, self.m.data, self.m
        opts = options or FrictionOptions()
        w = None if wrench is None else _vec("wrench", wrench, 6)
        extra = None if tau_extra is None else _vec("tau_extra", tau_extra, self.nv)
        g_saved = model.gravity.linear.copy()
        if not gravity:
            model.gravity.linear = np.zeros(3)
        try:
            self._kinematics(st)
            Jc = self.constraint_jacobian()
            A = np.zeros((self.nv, self.nv))
            A[m.act_v, np.arange(self.na)] = 1.0
            A[:, self.na:] = Jc.T
            try:
                lu = np.linalg.inv(A)
                cond = cond1(A, lu)
            except np.linalg.LinAlgError:
                cond = math.inf
            if not cond < NUMERIC_COND:  # a guard: solve_state applied the singularity rule on J
                raise SingularPoseError(
                    f"[S^T J_c^T] has condition number {cond:.3g} at x = {st.x.tolist()} (not invertible "
                    f"above {NUMERIC_COND:g}): actuator and closure forces are not unique"
                )
            b0 = pin.rnea(model, data, st.q, st.qdot, st.qddot).copy()
            if w is not None:
                b0 -= pin.getFrameJacobian(model, data, m.ref.frame_id, LWA).T @ w
            if extra is not None:
                b0 -= extra
            if self.passive is not None:
                b0 -= self.passive.forces(st.q, st.qdot)
            tree = self._tree_wrenches()  # data.f of the RNEA above (no external forces)
            sol = lu @ b0
            tau_f = np.zeros(self.nv)
            forces, moments = self._internal_wrenches(tree, sol[self.na:], w, {})
            it, change, power = 0, 0.0, {}
            if friction and m.spec.friction:
                for it in range(1, opts.max_iter + 1):  # noqa: B007 - `it` is reported after the loop
                    tau_f, sph, power = self._friction(st, sol[self.na:], forces, opts)
                    new = lu @ (b0 - tau_f)
                    change = float(np.abs(new[: self.na] - sol[: self.na]).max()
                                   / max(1.0, np.abs(new[: self.na]).max()))
                    sol = new
                    forces, moments = self._internal_wrenches(tree, sol[self.na:], w, sph)
                    if change <= opts.tol:
                        tau_f, sph, power = self._friction(st, sol[self.na:], forces, opts)
                        break
                else:
                    raise FrictionDivergedError(
                        f"friction fixed point did not converge in {opts.max_iter} iterations "
                        f"(last relative change {change:.3g} > tol {opts.tol:g}) at x = {st.x.tolist()}"
                    )
        finally:
            model.gravity.linear = g_saved
        return InverseDynamicsResult(F=sol[: self.na].copy(), lam=sol[self.na:].copy(), tau_f=tau_f,
                                     joint_force=forces, joint_moment=moments,
                                     friction_iterations=it, friction_change=change, element_power=power)

    def _constraints(self):
        if self._constraint_models is None:
            model, m = self.m.model, self.m
            cms = pin.StdVec_RigidConstraintModel()
            for c, f1, f2, _ in m.closure_frames:
                ct = pin.ContactType.CONTACT_3D if c.type == "point" else pin.ContactType.CONTACT_6D
                P1 = model.frames[f1.frame_id].placement
                P2 = model.frames[f2.frame_id].placement
                cms.append(pin.RigidConstraintModel(ct, model, f1.joint_id, P1, f2.joint_id, P2, LWA))
            cds = pin.StdVec_RigidConstraintData()
            for cm in cms:
                cds.append(cm.createData())
            self._constraint_models = (cms, cds)
        return self._constraint_models

    def forward(self, st: ClosedLoopState, F, *, tau_extra=None, wrench=None,
                gravity: bool = True) -> np.ndarray:
        """Tree accelerations qddot under actuator forces ``F``, by Pinocchio's
        constrained dynamics (``pinocchio.constraintDynamics``, proximal KKT solve).

        Pinocchio's constraints have no row selection: a closure that keeps only some
        of its axes (e.g. a planar 6D weld) is solved instead by the KKT system
        [M J_c^T; J_c 0] [qddot; -lambda] = [tau - c - g; -Jdot_c qdot] with the
        selected rows (and said so by ``self.forward_route``).

        ``tau_extra`` (nv,) adds generalised forces (e.g. friction from an inverse
        solve); ``wrench`` (6,) the external wrench at the reference point.
        """
        model, data, m = self.m.model, self.m.data, self.m
        F = _vec("F", F, self.na)
        tau = np.zeros(self.nv)
        tau[m.act_v] = F
        if tau_extra is not None:
            tau += _vec("tau_extra", tau_extra, self.nv)
        if self.passive is not None:
            tau += self.passive.forces(st.q, st.qdot)
        if wrench is not None:
            pin.computeJointJacobians(model, data, st.q)
            pin.updateFramePlacements(model, data)
            tau += pin.getFrameJacobian(model, data, m.ref.frame_id, LWA).T @ _vec("wrench", wrench, 6)
        g_saved = model.gravity.linear.copy()
        if not gravity:
            model.gravity.linear = np.zeros(3)
        try:
            if self.forward_route == "kkt":
                return self._forward_kkt(st, tau)
            cms, cds = self._constraints()
            pin.initConstraintDynamics(model, data, cms, cds)
            prox = pin.ProximalSettings(1e-14, 1e-10, 50)
            return pin.constraintDynamics(model, data, st.q, st.qdot, tau, cms, cds, prox).copy()
        finally:
            model.gravity.linear = g_saved

    def _forward_kkt(self, st: ClosedLoopState, tau: np.ndarray) -> np.ndarray:
        model, data, m = self.m.model, self.m.data, self.m
        from pinmodel.kinematics import _drift

        M = self.mass_matrix(st.q)
        nle = pin.rnea(model, data, st.q, st.qdot, np.zeros(self.nv))
        pin.computeJointJacobians(model, data, st.q)
        pin.updateFramePlacements(model, data)
        Jc = self.constraint_jacobian()
        drift = _drift(m, st.q, st.qdot)[: m.nc]
        K = np.block([[M, Jc.T], [Jc, np.zeros((m.nc, m.nc))]])
        sol = np.linalg.solve(K, np.concatenate([tau - nle, -drift]))
        return sol[: self.nv]

    def task_acceleration(self, st: ClosedLoopState, qddot: np.ndarray) -> np.ndarray:
        """Task accelerations xddot = J_t qddot + Jdot_t qdot for tree accelerations qddot."""
        model, data, m = self.m.model, self.m.data, self.m
        if len(m.coord_v):
            return qddot[m.coord_v].copy()
        pin.forwardKinematics(model, data, st.q, st.qdot, qddot)
        pin.updateFramePlacements(model, data)
        return pin.getFrameClassicalAcceleration(model, data, m.ref.frame_id, LWA).linear[m.ref_axes].copy()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia of the tree with armature, symmetric (nv x nv)."""
        M = pin.crba(self.m.model, self.m.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def reduced(self, st: ClosedLoopState) -> ReducedTerms:
        """Task-space terms: J^T F = M_red xddot + h + g - G^T tau_f - G^T J_ref^T w."""
        model, data = self.m.model, self.m.data
        M = self.mass_matrix(st.q)
        gq = pin.computeGeneralizedGravity(model, data, st.q).copy()
        c = pin.rnea(model, data, st.q, st.qdot, np.zeros(self.nv)) - gq
        G = st.G
        M_red = G.T @ M @ G
        M_red = 0.5 * (M_red + M_red.T)
        h = G.T @ (M @ st.gamma + c)
        return ReducedTerms.build(J=st.J, G=G, M_red=M_red, h=h, g=G.T @ gq)


@dataclass(frozen=True)
class ReducedTerms:
    """Exact task-space and joint-space terms at one state, SI.

    J^T F = M_red xddot + h + g (+ friction and wrench terms).

    Attributes
    ----------
    J : (nt, nt) Ldot = J xdot.   G : (nv, nt) qdot = G xdot.
    M_red : (nt, nt) G^T M G, kg, symmetric positive definite.
    h : (nt,) velocity-product terms G^T (M gamma + c), N.   g : (nt,) G^T g(q), N.
    M_CI : (nt, nt) J^-T M_red J^-1 (Eq. 32 with the exact inertia), kg.
    lam : (nt,) coupling ratios lambda_i of Eq. (33).   MCI : (nt,) ln(1 + lambda_i).
    """

    J: np.ndarray
    G: np.ndarray
    M_red: np.ndarray
    h: np.ndarray
    g: np.ndarray
    M_CI: np.ndarray
    lam: np.ndarray
    MCI: np.ndarray

    @classmethod
    def build(cls, *, J, G, M_red, h, g) -> ReducedTerms:
        Jinv = np.linalg.inv(J)
        M_CI = Jinv.T @ M_red @ Jinv
        M_CI = 0.5 * (M_CI + M_CI.T)
        lam, MCI = coupling_index(M_CI)
        return cls(J=J, G=G, M_red=M_red, h=h, g=g, M_CI=M_CI, lam=lam, MCI=MCI)


def coupling_index(M_CI: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """lambda_i = sum_{k != i} |M_CI(i,k)| / (2 |M_CI(i,i)|), MCI_i = ln(lambda_i + 1) (Eq. 33).

    Works on (..., n, n) arrays.
    """
    A = np.abs(np.asarray(M_CI))
    diag = np.diagonal(A, axis1=-2, axis2=-1)
    lam = (A.sum(axis=-1) - diag) / (2.0 * diag)
    return lam, np.log1p(lam)
