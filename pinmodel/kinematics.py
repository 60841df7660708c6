"""Closed-loop kinematics: task coordinates (x, xdot, xddot) -> tree state (q, qdot, qddot).

With closure residual c(q) = 0 (rows: point-1 minus point-2, world frame) and task map
x = t(q) (the reference point's world position, or chosen joint coordinates), the
stacked Jacobian K = [J_c; J_t] (square, nv x nv) gives

    qdot  = G xdot,                      G = K^-1 [0; I]
    qddot = G xddot + gamma,             gamma = K^-1 [-Jdot_c qdot; -Jdot_t qdot]

where the drift terms Jdot qdot are the classical accelerations of the closure and
task points at qddot = 0. Positions come from Newton's method on [c(q); t(q) - x].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinmodel.model import LWA, POSITION_TOL, ClosedLoopModel  # noqa: F401 - POSITION_TOL re-exported
from urdf.errors import AssemblyError, InputShapeError, SingularPoseError, WorkspaceError
from urdf.workspace import LIMIT_TOL, NUMERIC_COND, SINGULAR_COND, is_singular, outside, within
from urdf.workspace import cond1 as _cond1

# POSITION_TOL (pinmodel.model): Newton stops when every residual row is below the model's
# position_tol, POSITION_TOL scaled down for mechanisms smaller than a metre
MAX_NEWTON = 60
# SINGULAR_COND (the singularity rule on J) and NUMERIC_COND (guard of K) come from
# urdf.workspace: the explicit models apply the same rule to the same J


@dataclass(frozen=True)
class ClosedLoopState:
    """A kinematically consistent state of the closed-loop mechanism.

    All vectors SI; task coordinates in the world frame ({B} for the 3UPS/UP).

    Attributes
    ----------
    x, xdot, xddot : (nt,) task coordinates and their rates.
    q, qdot, qddot : (nv,) tree joint positions, rates, accelerations.
    G : (nv, nt) qdot = G xdot.
    gamma : (nv,) qddot at xddot = 0 (velocity-product and drift part).
    J : (nt, nt) actuator Jacobian, Ldot = J xdot (rows of G at the actuated joints).
    L, Ldot, Lddot : (nt,) actuated joint coordinates, rates, accelerations (properties).
    closure_residual : float, max |c(q)|, m.
    cond_K : float, condition number of [J_c; J_t].
    """

    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    G: np.ndarray
    gamma: np.ndarray
    J: np.ndarray
    closure_residual: float
    cond_K: float

    @property
    def L(self) -> np.ndarray:
        """Actuated joint coordinates (leg lengths for the 3UPS/UP), m."""
        return self.q[self._act_v]

    @property
    def Ldot(self) -> np.ndarray:
        """Actuated joint rates, m/s."""
        return self.qdot[self._act_v]

    @property
    def Lddot(self) -> np.ndarray:
        """Actuated joint accelerations, m/s^2."""
        return self.qddot[self._act_v]


def _residual_and_jacobian(m: ClosedLoopModel, q: np.ndarray, x: np.ndarray):
    model, data = m.model, m.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows_r, rows_J = [], []
    for c, f1, f2, axes in m.closure_frames:
        p1, p2 = data.oMf[f1.frame_id], data.oMf[f2.frame_id]
        J1 = pin.getFrameJacobian(model, data, f1.frame_id, LWA)
        J2 = pin.getFrameJacobian(model, data, f2.frame_id, LWA)
        if c.type == "point":
            r = p1.translation - p2.translation
            Jc = J1[:3] - J2[:3]
        else:
            r = np.concatenate([p1.translation - p2.translation,
                                p2.rotation @ pin.log3(p2.rotation.T @ p1.rotation)])
            Jc = J1 - J2
        rows_r.append(r[axes])
        rows_J.append(Jc[axes])
    if len(m.coord_v):
        rows_r.append(q[m.coord_v] - x)
        Jt = np.zeros((len(m.coord_v), model.nv))
        Jt[np.arange(len(m.coord_v)), m.coord_v] = 1.0
        rows_J.append(Jt)
    else:
        rows_r.append(data.oMf[m.ref.frame_id].translation[m.ref_axes] - x)
        rows_J.append(pin.getFrameJacobian(model, data, m.ref.frame_id, LWA)[:3][m.ref_axes])
    return np.concatenate(rows_r), np.vstack(rows_J)


def _drift(m: ClosedLoopModel, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """[Jdot_c qdot; Jdot_t qdot]: constraint/task accelerations at qddot = 0."""
    model, data = m.model, m.data
    pin.forwardKinematics(model, data, q, qdot, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    out = []
    for c, f1, f2, axes in m.closure_frames:
        a1 = pin.getFrameClassicalAcceleration(model, data, f1.frame_id, LWA)
        a2 = pin.getFrameClassicalAcceleration(model, data, f2.frame_id, LWA)
        d = np.concatenate([a1.linear - a2.linear, a1.angular - a2.angular])
        out.append(d[:3][axes] if c.type == "point" else d[axes])
    if len(m.coord_v):
        out.append(np.zeros(len(m.coord_v)))
    else:
        a = pin.getFrameClassicalAcceleration(model, data, m.ref.frame_id, LWA)
        out.append(a.linear[m.ref_axes])
    return np.concatenate(out)


def cond1(A: np.ndarray, Ainv: np.ndarray) -> float:
    """1-norm condition number from a matrix and the inverse we need anyway (no SVD)."""
    return float(_cond1(A, Ainv))


def _as_vec(name: str, v, n: int, required: bool = False) -> np.ndarray:
    if v is None:
        if required:
            raise InputShapeError(f"{name}: required, got None")
        return np.zeros(n)
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputShapeError(f"{name} = {v!r}: must be {n} numbers") from exc
    if arr.shape != (n,):
        raise InputShapeError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputShapeError(f"{name} = {arr.tolist()}: entries must be finite")
    return arr


def solve_position(m: ClosedLoopModel, x: np.ndarray, q_guess: np.ndarray | None = None) -> np.ndarray:
    """Tree configuration q with c(q) = 0 and t(q) = x, by Newton's method."""
    return _newton(m, x, q_guess)[0]


def _newton(m: ClosedLoopModel, x: np.ndarray, q_guess: np.ndarray | None):
    """Newton's method; returns (q, residual, K) at the solution, placements current.

    Raises
    ------
    AssemblyError
        If Newton does not converge (the closures cannot be met at ``x``).
    SingularPoseError
        If [J_c; J_t] is singular at the solution.
    """
    q = (m.q_home if q_guess is None else q_guess).copy()
    for _ in range(MAX_NEWTON):
        r, K = _residual_and_jacobian(m, q, x)
        err = np.abs(r).max()
        if err < m.position_tol:
            return q, r, K
        try:
            dq = np.linalg.solve(K, r)
        except np.linalg.LinAlgError:
            # a singular *iterate* says nothing about the target pose: take the
            # least-squares step and let convergence (or not) decide
            dq = np.linalg.lstsq(K, r, rcond=None)[0]
        # Damped step: the tree can flip branches on a full Newton step far from the solution.
        step = np.abs(dq).max()
        q = pin.integrate(m.model, q, -dq * min(1.0, 0.5 / step) if step > 0.5 else -dq)
    raise AssemblyError(
        f"loop closures cannot be assembled at x = {x.tolist()}: Newton left residual "
        f"{err:.3g} after {MAX_NEWTON} iterations (tolerance {m.position_tol:g})"
    )


def coordinate_unit(model: pin.Model, index: int, velocity: bool = True) -> str:
    """The SI unit of coordinate ``index`` of ``model`` (a velocity index, or a configuration
    index with ``velocity=False``): "m" for a prismatic joint's, "rad" for a revolute one's,
    "" for other joints (whose coordinates mix units or are quaternion entries)."""
    for j in model.joints[1:]:
        first, n = (j.idx_v, j.nv) if velocity else (j.idx_q, j.nq)
        if first <= index < first + n:
            short = j.shortname()
            return "m" if short.startswith("JointModelP") else "rad" if short.startswith("JointModelR") else ""
    return ""


def check_limits(m: ClosedLoopModel, q: np.ndarray, placements_current: bool = False) -> None:
    """Raise :class:`WorkspaceError` for the first violated limit of the closure file
    (joint intervals, cone angles) or URDF joint limit; inclusive, with the tolerance
    of :func:`urdf.workspace.within` (the explicit models' rule)."""
    model, data = m.model, m.data
    if not placements_current:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
    if m.cone_frames.size:
        # each frame's rotation once (frames are shared between limits); compare cosines
        R = np.array([data.oMf[f].rotation for f in m.cone_unique])
        a1 = np.einsum("kij,kj->ki", R[m.cone_index[:, 0]], m.cone_axes[:, 0])
        a2 = np.einsum("kij,kj->ki", R[m.cone_index[:, 1]], m.cone_axes[:, 1])
        cos = np.einsum("ki,ki->k", a1, a2)
        cos_min = np.cos(np.minimum(np.pi, m.cone_max + LIMIT_TOL))
        bad = np.flatnonzero(cos < cos_min)
        if len(bad):
            k = int(bad[0])
            ang = math.acos(max(-1.0, min(1.0, float(cos[k]))))
            raise WorkspaceError(m.cone_limits[k].name, "angle (rad)", ang, (0.0, m.cone_max[k]))
    for lim, iv in m.joint_limits:
        if not within(q[iv], lim.min, lim.max):
            raise WorkspaceError(lim.name, "joint coordinate", q[iv], (lim.min, lim.max),
                                 unit=coordinate_unit(m.model, iv))
    lo, hi = m.q_lower, m.q_upper
    bad = np.flatnonzero(outside(q, lo, hi))
    if len(bad):
        k = int(bad[0])
        jname = next(n for j, n in zip(model.joints, model.names, strict=True) if j.idx_q == k)
        raise WorkspaceError(f"joint {jname} (URDF limits)", "position", q[k], (lo[k], hi[k]),
                             unit=coordinate_unit(model, k, velocity=False))


def check_limits_batch(m: ClosedLoopModel, qs) -> None:
    """:func:`check_limits` at each configuration of ``qs`` (N, nq); the first violation
    raises its WorkspaceError. The joint intervals are tested on the whole batch at once (a
    configuration goes through :func:`check_limits` only to word its error); the cone
    limits, which need the placements, configuration by configuration."""
    Q = np.asarray(qs, dtype=float).reshape(-1, m.model.nq)
    if m.cone_frames.size:
        for q in Q:
            check_limits(m, q)
        return
    ok = within(Q, m.q_lower, m.q_upper).all(axis=1)
    for lim, iv in m.joint_limits:
        ok &= within(Q[:, iv], lim.min, lim.max)
    bad = np.flatnonzero(~ok)
    if len(bad):
        check_limits(m, Q[bad[0]])


def solve_state(
    m: ClosedLoopModel,
    x,
    xdot=None,
    xddot=None,
    q_guess: np.ndarray | None = None,
    check: bool = True,
    previous: ClosedLoopState | None = None,
) -> ClosedLoopState:
    """Closed-loop state from task coordinates, rates and accelerations (SI, world frame).

    ``previous``: a nearby state (e.g. the last sample of a path); its first-order
    prediction q + G (x - x_prev) is the Newton start, which saves an iteration.

    Raises
    ------
    InputShapeError, AssemblyError, WorkspaceError, SingularPoseError
    """
    nt = m.nt
    x, xdot, xddot = _as_vec("x", x, nt, required=True), _as_vec("xdot", xdot, nt), _as_vec("xddot", xddot, nt)
    if previous is not None and q_guess is None:
        q_guess = pin.integrate(m.model, previous.q, previous.G @ (x - previous.x))
    q, r, K = _newton(m, x, q_guess)
    if check:
        check_limits(m, q, placements_current=True)
    try:
        Kinv = np.linalg.inv(K)
        cond = cond1(K, Kinv)
    except np.linalg.LinAlgError:
        cond = math.inf
    if not cond < NUMERIC_COND:  # a guard only: the singularity rule is the one on J below
        raise SingularPoseError(
            f"closed-loop Jacobian [J_c; J_t] has condition number {cond:.3g} at x = {x.tolist()} "
            f"(not invertible above {NUMERIC_COND:g})"
        )
    G = Kinv[:, m.nc:]
    J = G[m.act_v]
    try:
        cj = cond1(J, np.linalg.inv(J))
    except np.linalg.LinAlgError:
        cj = math.inf
    if is_singular(cj):
        raise SingularPoseError(
            f"actuator Jacobian J has condition number {cj:.3g} at x = {x.tolist()} "
            f"(singular at {SINGULAR_COND:g} and above): the actuators do not control the platform"
        )
    qdot = G @ xdot
    gamma = -Kinv @ _drift(m, q, qdot)
    st = ClosedLoopState(x=x, xdot=xdot, xddot=xddot, q=q, qdot=qdot, qddot=G @ xddot + gamma,
                         G=G, gamma=gamma, J=J, closure_residual=float(np.abs(r[: m.nc]).max()),
                         cond_K=float(cond))
    object.__setattr__(st, "_act_v", m.act_v)
    return st
