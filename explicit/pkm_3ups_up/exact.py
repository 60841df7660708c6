"""The "exact" explicit Newton-Euler model of the 3UPS/UP manipulator (numpy only).

Same structure as the published model of [Guo2022] (docs/mechanism.md section 5): per-leg terms
M_i, C_i v_A, G_i, tau_fi with tau_i = F_i e_i - F_ai; platform + UP-leg terms; an
assembly M vdot_A + C v_A + G + tau_f + E = S F; M_CI and MCI (Eqs. 32-33). It is
derived without the paper's zero-spin assumption and with every printed error
corrected (``docs/exact_corrections.md`` lists each departure and its measured
effect), so it agrees with the multibody reference (:mod:`pinmodel`) to round-off.

Derivation in brief. Generalised coordinates of the platform + UP body are the UP
joint coordinates q_m = (alpha, beta, l4); of UPS leg i, q_i = (theta1_i,
theta2_i, l_i). With u, v, w = e4 the platform frame and X the base x axis,

    v_A  = G_m qdot_m,   G_m  = [-l4 cos(beta) v, l4 u, e4],
    v_Ai = G_i qdot_i,   G_i  = [-l_i cos(theta2_i) v_i, l_i u_i, e_i]

(v_Ai: velocity of the sphere centre A_i), inverted in closed form because the
columns are orthogonal: G^-1 = [-v^T/(l4 cos beta); u^T/l4; e4^T] (likewise per
leg). Angular velocities are the exact universal-joint ones,
omega_m = alphadot X + betadot v and omega_i = theta1dot x_i + theta2dot v_i.

Leg i (cylinder + rod, moment about B_i along the two U-joint axes x_i and v_i,
axial force on the rod; reaction free):

    Q_i = [x_i . (N_in - N_g + M_sph) + M_b1 ; v_i . (N_in - N_g + M_sph) + M_b2 ;
           e_i . (m_l a_Cr - m_l g) + M_s lddot_i + f_s]
    tau_i = G_i^-T Q_i = M_i vdot_A + C_i v_A + G_i + tau_fi

N_in: rate of angular momentum about B_i, N_g: gravity moment about B_i, M_sph: the
spherical-joint friction couple on the platform (minus the one on the rod), M_b1/2:
U-joint friction moments, f_s: ball-screw friction. Platform + UP body (moments about
B along X and v, force along e4; the UP joints transmit no work there):

    sum_i P_i F_ai = Q_m,  P_i = [ (X x A_i)^T ; (v x A_i)^T ; e4^T ] = (dA_i/dq_m)^T

and with F_ai = F_i e_i - tau_i: S F = Q_m + sum_i P_i tau_i, S = [P_i e_i] = G_m^T J^T.
Hence the task-space form J^T F = G_m^-T (M vdot_A + ...) with M_red = G_m^-T M
(checked against the kinetic-energy Hessian, which is what the result reports).

All arrays are batched over N states (axis 0); per-leg arrays carry the leg in axis 1.
Frames: every vector and matrix is in the base frame {B}, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from explicit.coupling import coupling
from explicit.pkm_3ups_up import geometry
from urdf.errors import InputShapeError, PkmXvalError, SingularPoseError
from urdf.pkm_3ups_up.params import MechanismParams
from urdf.workspace import NUMERIC_COND, SINGULAR_COND, cond1, is_singular, outside

__all__ = [
    "CORRECTIONS",
    "FAST_CHUNK",
    "FRICTION_MAX_ITER",
    "FRICTION_TOL",
    "JOINT_NAMES",
    "SINGULAR_COND",
    "SINGULAR_COS",
    "ExactForces",
    "ExactResult",
    "FrictionConvergenceError",
    "evaluate_exact",
    "exact_forces",
    "kinetic_energy",
    "paper_form",
    "potential_energy",
]

FRICTION_TOL = 1e-12  # relative change of F between fixed-point iterations (per state)
FRICTION_MAX_ITER = 100
SINGULAR_COS = 1e-8  # cos(beta) or cos(theta2_i) below this: U joint in gimbal lock
# SINGULAR_COND: the singularity rule on J (1-norm condition number), shared with the reference
# through urdf.workspace; S is only guarded against non-invertibility (NUMERIC_COND)
FAST_CHUNK = 2048  # states per block of the fast path (keeps temporaries in cache)

#: tree joint names in the order of the ``q``/``qdot``/``qddot`` columns (URDF order)
JOINT_NAMES = (
    "UP_u1", "UP_u2", "UP_prismatic",
    "L1_u1", "L1_u2", "L1_prismatic",
    "L2_u1", "L2_u2", "L2_prismatic",
    "L3_u1", "L3_u2", "L3_prismatic",
)


class FrictionConvergenceError(PkmXvalError, RuntimeError):
    """The friction fixed point (reactions <-> friction) did not converge."""


# --------------------------------------------------------------------- helpers
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, with broadcasting."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _cross_cols(a: np.ndarray, B: np.ndarray) -> np.ndarray:
    """a_cross B: a (..., 3) crossed with every column of B (..., 3, k)."""
    a0, a1, a2 = a[..., 0, None], a[..., 1, None], a[..., 2, None]
    b0, b1, b2 = B[..., 0, :], B[..., 1, :], B[..., 2, :]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-2)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...k,...k->...", a, b)


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", A, x)


def _vm(x: np.ndarray, A: np.ndarray) -> np.ndarray:
    """x^T A (row vector times matrix)."""
    return np.einsum("...j,...jk->...k", x, A)


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., :, None] * b[..., None, :]


def _rows(r0, r1, r2) -> np.ndarray:
    return np.stack((r0, r1, r2), axis=-2)


def _inv3(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of 3x3 matrices (..., 3, 3) by cofactors, and the 1-norm condition number."""
    r0, r1, r2 = A[..., 0, :], A[..., 1, :], A[..., 2, :]
    c0, c1, c2 = _cross(r1, r2), _cross(r2, r0), _cross(r0, r1)
    det = _dot(r0, c0)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.stack((c0, c1, c2), axis=-1) / det[..., None, None]
    return inv, cond1(A, inv)


def _unit_or_zero(w: np.ndarray, smooth: float = 0.0, zero: float = 0.0) -> np.ndarray:
    """w / ||w|| over the last axis, := 0 where ||w|| <= ``zero`` (the paper's sgn(0) = 0);
    with ``smooth`` > 0: w / sqrt(||w||^2 + smooth^2) (the reference's smooth option)."""
    n = np.sqrt(_dot(w, w))
    if smooth > 0:
        return w / np.sqrt(n * n + smooth * smooth)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        out = w / n[..., None]
    return np.where((n > zero)[..., None], out, 0.0)


def _sgn(x: np.ndarray, smooth: float = 0.0, zero: float = 0.0) -> np.ndarray:
    """sgn(x) with sgn = 0 for |x| <= ``zero``, or x / sqrt(x^2 + smooth^2)."""
    if smooth > 0:
        return x / np.sqrt(x * x + smooth * smooth)
    return np.where(np.abs(x) > zero, np.sign(x), 0.0)


def _check_smooth(smooth, name: str = "friction_smooth") -> float:
    ok = isinstance(smooth, (int, float)) and not isinstance(smooth, bool)
    if not (ok and np.isfinite(smooth) and smooth >= 0):
        raise InputShapeError(f"{name} = {smooth!r}: must be a finite number >= 0 (m/s, rad/s)")
    return float(smooth)


def _inputs(r_A, v_A, vdot_A, wrench, friction_smooth, friction_zero_rate):
    """Validated inputs of both entry points: states (N, 3), wrench parts, friction options."""
    r_A = _states("r_A", r_A)
    n = r_A.shape[0]
    F_w, M_w = _wrench(wrench, n)
    return (r_A, _states("v_A", v_A, n), _states("vdot_A", vdot_A, n), F_w, M_w,
            _check_smooth(friction_smooth), _check_smooth(friction_zero_rate, "friction_zero_rate"))


def _states(name: str, x, n: int | None = None) -> np.ndarray:
    return geometry.as_states(name, x, n)


def _wrench(wrench, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(F_w, M_w), each (N, 3), from None, [F_w M_w] of shape (6,) or (N, 6), or a pair."""
    if wrench is None:
        z = np.zeros((n, 3))
        return z, z
    if isinstance(wrench, (tuple, list)) and len(wrench) == 2:
        out = []
        for name, part in zip(("F_w", "M_w"), wrench, strict=True):
            try:
                arr = np.asarray(part, dtype=float)
            except (TypeError, ValueError) as exc:
                raise InputShapeError(f"wrench {name}: not a numeric array ({exc})") from exc
            if arr.shape == (3,):
                arr = np.broadcast_to(arr, (n, 3))
            out.append(_states(f"wrench {name}", arr, n))
        return out[0], out[1]
    try:
        w = np.asarray(wrench, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputShapeError(f"wrench: not a numeric array ({exc})") from exc
    if w.shape == (6,):
        w = np.broadcast_to(w, (n, 6))
    if w.shape != (n, 6):
        raise InputShapeError(
            f"wrench: shape {w.shape} is neither (6,) nor (N, 6) = ({n}, 6) nor a pair (F_w, M_w); "
            "layout [F_w (N), M_w (N*m)] at A, frame {B}"
        )
    if not np.all(np.isfinite(w)):
        raise InputShapeError("wrench: entries must be finite")
    return w[:, :3], w[:, 3:]


# --------------------------------------------------------------------- result
@dataclass(frozen=True)
class ExactResult:
    """Every term of the exact explicit model at N states; frame {B}, SI units.

    Leg index i = 0, 1, 2 (L1..L3) in axis 1 of per-leg arrays; "row i" below means
    ``x[:, i]``. "Jdot_*_v" are accelerations at vdot_A = 0 (the Jdot v_A terms).

    State and kinematics
        r_A, v_A, vdot_A (N, 3); q, qdot, qddot (N, 12) tree joints in
        :data:`JOINT_NAMES` order (rad, m); R (N, 3, 3) platform frame {A-uvw};
        R_leg (N, 3, 3, 3) leg frames [u_i v_i e_i]; e (N, 3, 3) leg axes e_i (rows);
        e4 (N, 3); L, Ldot, Lddot (N, 3) leg lengths and rates; A_pts (N, 3, 3) A_i.
        J (N, 3, 3) Ldot = J v_A, Jdot_v (N, 3);
        J_w (N, 3, 3), Jdot_w_v (N, 3), omega_m, omegadot_m (N, 3) platform (and UP leg);
        J_wi (N, 3, 3, 3), Jdot_wi_v (N, 3, 3), omega_i, omegadot_i (N, 3, 3) leg i
        (cylinder and rod share it);
        J_Cr, J_Cu (N, 3, 3, 3), Jdot_Cr_v, Jdot_Cu_v (N, 3, 3) rod / cylinder centroids;
        J_Cr4 (N, 3, 3), Jdot_Cr4_v (N, 3) UP-leg centroid.
    Per leg (tau_i = F_i e_i - F_ai = M_i vdot_A + C_i v_A + G_i + tau_fi)
        M_i (N, 3, 3, 3) kg; Cv_i, G_i, tau_fi, tau_i (N, 3, 3) N. M_i and Cv_i
        include the reflected screw inertia M_s lddot_i along e_i.
    Platform + UP leg (rows: moment about B along X, along v, force along e4)
        M_m (N, 3, 3); Cv_m, G_m, tau_fm, E_m (N, 3); P (N, 3, 3, 3) with
        sum_i P_i F_ai = M_m vdot_A + Cv_m + G_m + tau_fm + E_m.
    Assembly  M vdot_A + C v_A + G + tau_f + E = S F
        M, S (N, 3, 3); Cv, G, tau_f, E (N, 3).
    Forces
        F (N, 3) actuator forces (N); F_a (N, 3, 3) row i force of leg i on the
        platform at A_i; F_b (N, 3, 3) row i force of the base on leg i through its
        U joint; F_n (N, 3, 3) row i force of cylinder on rod through the prismatic
        pair, part normal to e_i.
    Friction (zero when off)
        M_fb (N, 3, 2): U-joint friction moments on (theta1, theta2), each opposing
        its rate (generalised torque -M_fb); M_fa (N, 3, 3): spherical-joint couple
        on rod i (world; the platform gets -M_fa); F_fs (N, 3): ball-screw friction,
        force on rod i = -F_fs e_i; friction_power (N,) W (<= 0 in "relative" mode);
        friction_iterations (int), friction_change (float, last relative change of F).
    Reduced (task space)  J^T F = M_red vdot_A + h + g + f + w
        M_red (N, 3, 3) symmetric positive definite (kinetic-energy Hessian, kg);
        h, g, f, w (N, 3) velocity, gravity, friction and wrench parts (N);
        M_CI (N, 3, 3) = J^-T M_red J^-1 (Eq. 32); lam, MCI (N, 3) (Eq. 33).
    """

    r_A: np.ndarray
    v_A: np.ndarray
    vdot_A: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    R: np.ndarray
    R_leg: np.ndarray
    e: np.ndarray
    e4: np.ndarray
    A_pts: np.ndarray
    L: np.ndarray
    Ldot: np.ndarray
    Lddot: np.ndarray
    J: np.ndarray
    Jdot_v: np.ndarray
    J_w: np.ndarray
    Jdot_w_v: np.ndarray
    omega_m: np.ndarray
    omegadot_m: np.ndarray
    J_wi: np.ndarray
    Jdot_wi_v: np.ndarray
    omega_i: np.ndarray
    omegadot_i: np.ndarray
    J_Cr: np.ndarray
    Jdot_Cr_v: np.ndarray
    J_Cu: np.ndarray
    Jdot_Cu_v: np.ndarray
    J_Cr4: np.ndarray
    Jdot_Cr4_v: np.ndarray
    M_i: np.ndarray
    Cv_i: np.ndarray
    G_i: np.ndarray
    tau_fi: np.ndarray
    tau_i: np.ndarray
    M_m: np.ndarray
    Cv_m: np.ndarray
    G_m: np.ndarray
    tau_fm: np.ndarray
    E_m: np.ndarray
    P: np.ndarray
    M: np.ndarray
    Cv: np.ndarray
    G: np.ndarray
    tau_f: np.ndarray
    E: np.ndarray
    S: np.ndarray
    F: np.ndarray
    F_a: np.ndarray
    F_b: np.ndarray
    F_n: np.ndarray
    M_fb: np.ndarray
    M_fa: np.ndarray
    F_fs: np.ndarray
    friction_power: np.ndarray
    friction_iterations: int
    friction_change: float
    M_red: np.ndarray
    h: np.ndarray
    g: np.ndarray
    f: np.ndarray
    w: np.ndarray
    M_CI: np.ndarray
    lam: np.ndarray
    MCI: np.ndarray

    @property
    def n(self) -> int:
        """Number of states N."""
        return self.r_A.shape[0]

    def take(self, k) -> ExactResult:
        """The result restricted to states ``k`` (index, slice or index array; keeps axis 0)."""
        idx = np.atleast_1d(np.arange(self.n)[k])
        vals = {}
        for f in fields(self):
            x = getattr(self, f.name)
            vals[f.name] = x[idx] if isinstance(x, np.ndarray) else x
        return ExactResult(**vals)


# --------------------------------------------------------------------- kinematics
@dataclass
class _Kin:
    """Exact closed-loop kinematics (internal). Bias terms are at vdot_A = 0."""

    ps: geometry.Pose
    u: np.ndarray          # platform frame axes (N, 3)
    v: np.ndarray
    Gi_m: np.ndarray       # (N, 3, 3) qdot_m = Gi_m v_A
    qd_m: np.ndarray       # (N, 3) alphadot, betadot, l4dot
    qdd_m_b: np.ndarray    # (N, 3) bias
    omega: np.ndarray
    J_w: np.ndarray
    omd_b: np.ndarray
    x: np.ndarray          # (3, 3) far U-joint axes x_i (rows)
    u_i: np.ndarray        # (N, 3, 3)
    v_i: np.ndarray
    e: np.ndarray
    Gi_i: np.ndarray       # (N, 3, 3, 3) qdot_i = Gi_i v_Ai
    K: np.ndarray          # (N, 3, 3, 3) v_Ai = K_i v_A
    H: np.ndarray          # (N, 3, 3, 3) qdot_i = H_i v_A
    qd_i: np.ndarray       # (N, 3, 3) theta1dot, theta2dot, ldot
    qdd_i_b: np.ndarray
    omega_i: np.ndarray
    J_wi: np.ndarray
    omd_i_b: np.ndarray
    aA_b: np.ndarray       # (N, 3, 3) accelerations of A_i at vdot_A = 0
    J_Cr: np.ndarray
    J_Cu: np.ndarray
    J_C4: np.ndarray
    a_Cr_b: np.ndarray
    a_Cu_b: np.ndarray
    a_C4_b: np.ndarray


def _kinematics(p: MechanismParams, r_A, v_A, check_workspace: bool) -> _Kin:
    ps = geometry.pose(p, r_A, check_workspace=check_workspace)
    n = ps.n
    e4, l4, R = ps.e4, ps.l4, ps.R
    u, v = R[..., 0], R[..., 1]
    cb = np.cos(ps.beta)
    if np.any(cb < SINGULAR_COS):
        k = int(np.argmin(cb))
        raise SingularPoseError(
            f"state {k}: UP universal joint in gimbal lock, cos(beta) = {cb[k]:.3g} "
            f"(need > {SINGULAR_COS:g}); r_A = {ps.r_A[k].tolist()} m"
        )
    X = np.array([1.0, 0.0, 0.0])
    # --- platform + UP leg: q_m = (alpha, beta, l4), v_A = l4dot e4 + l4 omega x e4
    g1 = -v / (l4 * cb)[:, None]
    g2 = u / l4[:, None]
    Gi_m = _rows(g1, g2, e4)
    qd_m = _mv(Gi_m, v_A)
    ad, bd, l4d = qd_m[:, 0], qd_m[:, 1], qd_m[:, 2]
    omega = ad[:, None] * X + bd[:, None] * v
    J_w = _outer(np.broadcast_to(X, (n, 3)), g1) + _outer(v, g2)
    Xv = _cross(np.broadcast_to(X, (n, 3)), v)
    w_e4 = _cross(omega, e4)
    bias_m = (2.0 * l4d[:, None] * w_e4 + l4[:, None] * _cross(omega, w_e4)
              + (l4 * ad * bd)[:, None] * _cross(Xv, e4))
    qdd_m_b = -_mv(Gi_m, bias_m)
    omd_b = qdd_m_b[:, 0, None] * X + qdd_m_b[:, 1, None] * v + (ad * bd)[:, None] * Xv

    # --- UPS legs: q_i = (theta1, theta2, l), v_Ai = ldot e + l omega_i x e
    Rl = ps.R_leg
    u_i, v_i, e = Rl[..., 0], Rl[..., 1], Rl[..., 2]
    L = ps.L
    c2 = np.cos(ps.theta2)
    if np.any(c2 < SINGULAR_COS):
        k, i = np.unravel_index(int(np.argmin(c2)), c2.shape)
        raise SingularPoseError(
            f"state {k}: universal joint of leg {geometry.LEG_NAMES[i]} in gimbal lock, "
            f"cos(theta2) = {c2[k, i]:.3g} (need > {SINGULAR_COS:g})"
        )
    psi = p.psi
    x = np.stack((np.cos(psi), np.sin(psi), np.zeros(3)), axis=-1)  # (3, 3)
    h1 = -v_i / (L * c2)[..., None]
    h2 = u_i / L[..., None]
    Gi_i = _rows(h1, h2, e)
    a = ps.a
    # K_i = E - a_i_cross J_w  (velocity of A_i)
    K = np.eye(3) - _cross_cols(a, J_w[:, None])
    H = Gi_i @ K
    vA = v_A[:, None, :] + _cross(omega[:, None, :], a)
    qd_i = _mv(Gi_i, vA)
    t1d, t2d, ld = qd_i[..., 0], qd_i[..., 1], qd_i[..., 2]
    omega_i = t1d[..., None] * x + t2d[..., None] * v_i
    J_wi = _outer(np.broadcast_to(x, (n, 3, 3)), H[..., 0, :]) + _outer(v_i, H[..., 1, :])
    # accelerations at vdot_A = 0
    w_a = _cross(omega[:, None, :], a)
    aA_b = _cross(omd_b[:, None, :], a) + _cross(omega[:, None, :], w_a)
    xv = _cross(x, v_i)
    wi_e = _cross(omega_i, e)
    bias_i = (2.0 * ld[..., None] * wi_e + L[..., None] * _cross(omega_i, wi_e)
              + (L * t1d * t2d)[..., None] * _cross(xv, e))
    qdd_i_b = _mv(Gi_i, aA_b - bias_i)
    omd_i_b = qdd_i_b[..., 0, None] * x + qdd_i_b[..., 1, None] * v_i + (t1d * t2d)[..., None] * xv
    # centroids: cylinder b + l_u2 e, rod A_i - l_r1 e, UP leg r_A - (l_m + l_c1) e4
    eJ = _cross_cols(e, J_wi)
    J_Cu = -p.l_u2 * eJ
    J_Cr = K + p.l_r1 * eJ
    J_C4 = np.eye(3) + p.l_c2_offset * _cross_cols(e4, J_w)
    tang_b = _cross(omd_i_b, e) + _cross(omega_i, wi_e)
    a_Cu_b = p.l_u2 * tang_b
    a_Cr_b = aA_b - p.l_r1 * tang_b
    a_C4_b = -p.l_c2_offset * (_cross(omd_b, e4) + _cross(omega, w_e4))
    return _Kin(ps=ps, u=u, v=v, Gi_m=Gi_m, qd_m=qd_m, qdd_m_b=qdd_m_b, omega=omega, J_w=J_w,
                omd_b=omd_b, x=x, u_i=u_i, v_i=v_i, e=e, Gi_i=Gi_i, K=K, H=H, qd_i=qd_i,
                qdd_i_b=qdd_i_b, omega_i=omega_i, J_wi=J_wi, omd_i_b=omd_i_b, aA_b=aA_b,
                J_Cr=J_Cr, J_Cu=J_Cu, J_C4=J_C4, a_Cr_b=a_Cr_b, a_Cu_b=a_Cu_b, a_C4_b=a_C4_b)


def _world_inertia(Rm: np.ndarray, I: np.ndarray) -> np.ndarray:
    return Rm @ I @ np.swapaxes(Rm, -1, -2)


# --------------------------------------------------------------------- friction
def _friction(p: MechanismParams, k: _Kin, w_rel_loc, Fa_n, Fb_n, Fn_n, smooth: float = 0.0,
              zero: float = 0.0):
    """Friction of every leg from the reaction norms (N, 3) each.

    Returns Q_f (N, 3, 3) generalised friction terms of the leg equations, the
    platform couples (N, 3, 3) (world, on the platform), M_fb, M_fa, F_fs and power.
    """
    # universal joint, Eq. (28): rates (theta1dot, theta2dot), radii (R_bx, R_by)
    wb = k.qd_i[..., :2]
    rb = np.array([p.R_bx, p.R_by])
    M_fb = rb * (p.mu_vh * rb * wb + p.mu_ch * Fb_n[..., None] * _unit_or_zero(wb, smooth, zero))
    # spherical joint, Eq. (29): moment on the rod -R_i m_loc, on the platform +R_i m_loc
    ra = np.array([p.R_ax, p.R_ay, p.R_aw])
    unit_a = _unit_or_zero(w_rel_loc, smooth, zero)
    m_loc = ra * (p.mu_vs * ra * w_rel_loc + p.mu_cs * Fa_n[..., None] * unit_a)
    M_pl = _mv(k.ps.R_leg, m_loc)  # couple on the platform, world
    # ball screw, Eq. (30): force on the rod -(mu_vb ldot + mu_cb |F_n| sgn(ldot)) e_i
    ld = k.qd_i[..., 2]
    F_fs = p.mu_vb * ld + p.mu_cb * Fn_n * _sgn(ld, smooth, zero)
    # leg equations: the leg feels -M_pl (rod couple) and the U-joint torques -M_fb
    Q_f = np.stack((_dot(k.x, M_pl) + M_fb[..., 0], _dot(k.v_i, M_pl) + M_fb[..., 1], F_fs), axis=-1)
    power = -(M_fb * wb).sum(axis=(-2, -1)) - (m_loc * w_rel_loc).sum(axis=(-2, -1)) - (F_fs * ld).sum(-1)
    if p.spherical_friction_frame != "relative":
        # power of the couples on the actual relative motion (not m_loc . w)
        w_rel = k.omega_i - k.omega[:, None, :]
        power = (-(M_fb * wb).sum(axis=(-2, -1)) - _dot(M_pl, w_rel).sum(-1) - (F_fs * ld).sum(-1))
    return Q_f, M_pl, M_fb, -M_pl, F_fs, power


# --------------------------------------------------------------------- main entry
def evaluate_exact(
    params: MechanismParams,
    r_A,
    v_A,
    vdot_A,
    *,
    friction: bool = False,
    wrench=None,
    check_workspace: bool = True,
    friction_tol: float = FRICTION_TOL,
    friction_max_iter: int = FRICTION_MAX_ITER,
    friction_smooth: float = 0.0,
    friction_zero_rate: float = 1e-12,
) -> ExactResult:
    """Every term of the exact explicit model at N states (see :class:`ExactResult`).

    Parameters
    ----------
    params : mechanism parameters (SI).
    r_A, v_A, vdot_A : (N, 3) platform position (m), velocity (m/s), acceleration
        (m/s^2) of point A, base frame {B}.
    friction : include joint friction (Eqs. 28-30, conventions of docs/mechanism.md section 4; the UP leg's
        own joints are frictionless). Reactions and friction are solved together by
        fixed-point iteration until the relative change of F (scaled by
        max(1 N, max|F|) per state) is <= ``friction_tol``. ``friction_smooth`` > 0
        (m/s, rad/s) replaces w/||w|| and sgn(ldot) by w/sqrt(||w||^2 + s^2), as the
        reference's ``FrictionOptions.smooth``; 0 (default) is the paper's sgn(0) = 0.
        ``friction_zero_rate`` (m/s, rad/s, default 1e-12, as the reference): a joint rate (or rate vector)
        whose magnitude is <= this counts as zero in the Coulomb terms, so that
        round-off rates (e.g. 1e-32 m/s at a symmetric pose) do not switch sgn.
    wrench : None, (6,) or (N, 6) array [F_w (N), M_w (N*m)], or a pair (F_w, M_w) of
        (3,) or (N, 3) arrays: external force and moment on the platform at A, frame {B}.
    check_workspace : raise :class:`~urdf.errors.WorkspaceError` (naming the leg) if
        a pose violates Eq. (34).

    Raises
    ------
    InputShapeError
        Bad shapes or non-finite entries.
    WorkspaceError
        A limit of Eq. (34) is violated (with ``check_workspace``).
    SingularPoseError
        A universal joint in gimbal lock, or J or S (Frobenius) condition > 1e9.
    FrictionConvergenceError
        The friction fixed point did not converge in ``friction_max_iter`` iterations.
    """
    p = params
    r_A, v_A, vdot_A, F_w, M_w, smooth, zero = _inputs(r_A, v_A, vdot_A, wrench, friction_smooth,
                                                       friction_zero_rate)
    n = r_A.shape[0]
    k = _kinematics(p, r_A, v_A, check_workspace)
    ps = k.ps
    e, e4, L = k.e, ps.e4, ps.L
    Ms = p.M_s
    g = p.g
    X = np.array([1.0, 0.0, 0.0])

    # ---------------------------------------------------------- kinematics (full)
    J = k.H[..., 2, :]
    Jinv, condJ = _inv3(J)
    if np.any(is_singular(condJ)):
        s = int(np.argmax(condJ))
        raise SingularPoseError(
            f"state {s}: actuator Jacobian J has condition number {condJ[s]:.3g} "
            f"(singular at {SINGULAR_COND:g} and above); r_A = {r_A[s].tolist()} m"
        )
    qdd_m = k.qdd_m_b + _mv(k.Gi_m, vdot_A)
    omd = k.omd_b + _mv(k.J_w, vdot_A)
    qdd_i = k.qdd_i_b + _mv(k.H, vdot_A[:, None, :])
    omd_i = k.omd_i_b + _mv(k.J_wi, vdot_A[:, None, :])
    a_Cr = k.a_Cr_b + _mv(k.J_Cr, vdot_A[:, None, :])
    a_Cu = k.a_Cu_b + _mv(k.J_Cu, vdot_A[:, None, :])

    # ---------------------------------------------------------- legs
    I_leg = _world_inertia(ps.R_leg, p.inertia("I_u") + p.inertia("I_l"))  # (N, 3, 3, 3)
    lr = L - p.l_r1  # B_i to rod centroid
    # rate of angular momentum about B_i: vdot_A part (3x3) and bias (vector)
    N_M = (p.m_u * p.l_u2 * _cross_cols(e, k.J_Cu) + (p.m_l * lr)[..., None, None] * _cross_cols(e, k.J_Cr)
           + I_leg @ k.J_wi)
    N_b = (p.m_u * p.l_u2 * _cross(e, k.a_Cu_b) + (p.m_l * lr)[..., None] * _cross(e, k.a_Cr_b)
           + _mv(I_leg, k.omd_i_b) + _cross(k.omega_i, _mv(I_leg, k.omega_i)))
    N_g = (p.m_u * p.l_u2 + p.m_l * lr)[..., None] * _cross(e, g)
    xb = np.broadcast_to(k.x, (n, 3, 3))
    Q_M = _rows(_vm(xb, N_M), _vm(k.v_i, N_M), (p.m_l + Ms) * J)
    Q_C = np.stack((_dot(xb, N_b), _dot(k.v_i, N_b),
                    p.m_l * _dot(e, k.a_Cr_b) + Ms * k.qdd_i_b[..., 2]), axis=-1)
    Q_G = np.stack((-_dot(xb, N_g), -_dot(k.v_i, N_g), -p.m_l * (e @ g)), axis=-1)
    GiT = np.swapaxes(k.Gi_i, -1, -2)
    M_i = GiT @ Q_M
    Cv_i = _mv(GiT, Q_C)
    G_i = _mv(GiT, Q_G)

    # ---------------------------------------------------------- platform + UP leg
    I_p = _world_inertia(ps.R, p.inertia("I_m") + p.inertia("I_c"))
    c4 = ps.c_up
    # moment about B (rows X, v) and force along e4 of the inertial forces
    NmM = p.m * _cross_cols(r_A, np.broadcast_to(np.eye(3), (n, 3, 3))) + p.m_c * _cross_cols(c4, k.J_C4) \
        + I_p @ k.J_w
    FmM = p.m * np.eye(3) + p.m_c * k.J_C4
    Nm_b = p.m_c * _cross(c4, k.a_C4_b) + _mv(I_p, k.omd_b) + _cross(k.omega, _mv(I_p, k.omega))
    Fm_b = p.m_c * k.a_C4_b
    Nm_g = _cross(p.m * r_A + p.m_c * c4, np.broadcast_to(g, (n, 3)))
    Fm_g = (p.m + p.m_c) * g
    Xb = np.broadcast_to(X, (n, 3))
    M_m = _rows(_vm(Xb, NmM), _vm(k.v, NmM), _vm(e4, FmM))
    Cv_m = np.stack((_dot(Xb, Nm_b), _dot(k.v, Nm_b), _dot(e4, Fm_b)), axis=-1)
    G_m = -np.stack((_dot(Xb, Nm_g), _dot(k.v, Nm_g), e4 @ Fm_g), axis=-1)
    N_ext = _cross(r_A, F_w) + M_w
    E_m = -np.stack((_dot(Xb, N_ext), _dot(k.v, N_ext), _dot(e4, F_w)), axis=-1)
    A_pts = ps.A_pts
    P = _rows(_cross(Xb[:, None, :], A_pts), _cross(k.v[:, None, :], A_pts),
              np.broadcast_to(e4[:, None, :], (n, 3, 3)))  # (N, 3 legs, 3, 3)
    S = np.swapaxes(_mv(P, e), -1, -2)  # column i = P_i e_i
    Sinv, condS = _inv3(S)
    if not np.all(condS < NUMERIC_COND):  # a guard: the singularity rule is the one on J above
        s = int(np.argmax(condS))
        raise SingularPoseError(
            f"state {s}: assembly matrix S has condition number {condS[s]:.3g} "
            f"(not invertible above {NUMERIC_COND:g}); r_A = {r_A[s].tolist()} m"
        )
    M = M_m + (P @ M_i).sum(axis=1)
    Cv = Cv_m + _mv(P, Cv_i).sum(axis=1)
    G = G_m + _mv(P, G_i).sum(axis=1)
    E = E_m

    tau0_i = _mv(M_i, vdot_A[:, None, :]) + Cv_i + G_i
    rhs0 = _mv(M, vdot_A) + Cv + G + E
    F = _mv(Sinv, rhs0)
    # reaction parts independent of F: F_b = m_l a_Cr + m_u a_Cu - (m_l + m_u) g + F_a,
    # F_n = (I - e e^T)(m_l a_Cr - m_l g + F_a)
    Fb0 = p.m_l * a_Cr + p.m_u * a_Cu - (p.m_l + p.m_u) * g
    Fn0 = p.m_l * (a_Cr - g)

    def reactions(F, tau):
        Fa = F[..., None] * e - tau
        Fb = Fb0 + Fa
        fn = Fn0 + Fa
        Fn = fn - _dot(fn, e)[..., None] * e
        return Fa, Fb, Fn

    tau_i = tau0_i
    F_a, F_b, F_n = reactions(F, tau_i)
    tau_fi = np.zeros((n, 3, 3))
    tau_fm = np.zeros((n, 3))
    M_fb = np.zeros((n, 3, 2))
    M_fa = np.zeros((n, 3, 3))
    F_fs = np.zeros((n, 3))
    power = np.zeros(n)
    iters, change = 0, 0.0
    if friction:
        w_rel = k.omega_i - k.omega[:, None, :] if p.spherical_friction_frame == "relative" else k.omega_i
        w_rel_loc = np.einsum("nikj,nik->nij", ps.R_leg, w_rel)  # R_i^T w
        for it in range(1, friction_max_iter + 1):
            iters = it
            nrm = np.linalg.norm
            Q_f, M_pl, M_fb, M_fa, F_fs, power = _friction(
                p, k, w_rel_loc, nrm(F_a, axis=-1), nrm(F_b, axis=-1), nrm(F_n, axis=-1), smooth, zero)
            tau_fi = _mv(GiT, Q_f)
            Mp = M_pl.sum(axis=1)
            tau_fm = -np.stack((Mp[:, 0], _dot(k.v, Mp), np.zeros(n)), axis=-1)
            tau_f = tau_fm + _mv(P, tau_fi).sum(axis=1)
            F_new = _mv(Sinv, rhs0 + tau_f)
            rel = np.abs(F_new - F).max(axis=1) / np.maximum(1.0, np.abs(F_new).max(axis=1))
            change = float(rel.max())
            F = F_new
            tau_i = tau0_i + tau_fi
            F_a, F_b, F_n = reactions(F, tau_i)
            if change <= friction_tol:
                break
        else:
            s = int(np.argmax(rel))
            raise FrictionConvergenceError(
                f"friction fixed point did not converge in {friction_max_iter} iterations: "
                f"relative change {change:.3g} > tol {friction_tol:g} at state {s}, "
                f"r_A = {r_A[s].tolist()} m"
            )
        # friction consistent with the final reactions (those of the returned F)
        Q_f, M_pl, M_fb, M_fa, F_fs, power = _friction(p, k, w_rel_loc, np.linalg.norm(F_a, axis=-1),
                                                       np.linalg.norm(F_b, axis=-1),
                                                       np.linalg.norm(F_n, axis=-1), smooth, zero)
    tau_f = tau_fm + _mv(P, tau_fi).sum(axis=1)

    # ---------------------------------------------------------- reduced terms
    # kinetic energy T = 1/2 v_A^T M_red v_A, bodies: platform, UP leg, cylinders, rods, screws
    JwT = np.swapaxes(k.J_w, -1, -2)
    JwiT = np.swapaxes(k.J_wi, -1, -2)
    M_red = (p.m * np.eye(3) + p.m_c * np.swapaxes(k.J_C4, -1, -2) @ k.J_C4 + JwT @ I_p @ k.J_w
             + (p.m_u * np.swapaxes(k.J_Cu, -1, -2) @ k.J_Cu + p.m_l * np.swapaxes(k.J_Cr, -1, -2) @ k.J_Cr
                + JwiT @ I_leg @ k.J_wi).sum(axis=1)
             + Ms * np.swapaxes(J, -1, -2) @ J)
    M_red = 0.5 * (M_red + np.swapaxes(M_red, -1, -2))
    GmT = np.swapaxes(k.Gi_m, -1, -2)  # J^T F = G_m^-T (S F) = Gi_m^T (S F)
    h = _mv(GmT, Cv)
    g_red = _mv(GmT, G)
    f_red = _mv(GmT, tau_f)
    w_red = _mv(GmT, E)
    JinvT = np.swapaxes(Jinv, -1, -2)
    M_CI = JinvT @ M_red @ Jinv
    M_CI = 0.5 * (M_CI + np.swapaxes(M_CI, -1, -2))
    lam, MCI = coupling(M_CI)  # Eq. 33

    # ---------------------------------------------------------- tree state
    q = np.concatenate((np.stack((ps.alpha, ps.beta, ps.l4), axis=-1),
                        np.stack((ps.theta1, ps.theta2, L), axis=-1).reshape(n, 9)), axis=1)
    qdot = np.concatenate((k.qd_m, k.qd_i.reshape(n, 9)), axis=1)
    qddot = np.concatenate((qdd_m, qdd_i.reshape(n, 9)), axis=1)

    return ExactResult(
        r_A=r_A, v_A=v_A, vdot_A=vdot_A, q=q, qdot=qdot, qddot=qddot, R=ps.R, R_leg=ps.R_leg, e=e, e4=e4,
        A_pts=A_pts, L=L, Ldot=k.qd_i[..., 2], Lddot=qdd_i[..., 2], J=J, Jdot_v=k.qdd_i_b[..., 2],
        J_w=k.J_w, Jdot_w_v=k.omd_b, omega_m=k.omega, omegadot_m=omd,
        J_wi=k.J_wi, Jdot_wi_v=k.omd_i_b, omega_i=k.omega_i, omegadot_i=omd_i,
        J_Cr=k.J_Cr, Jdot_Cr_v=k.a_Cr_b, J_Cu=k.J_Cu, Jdot_Cu_v=k.a_Cu_b, J_Cr4=k.J_C4, Jdot_Cr4_v=k.a_C4_b,
        M_i=M_i, Cv_i=Cv_i, G_i=G_i, tau_fi=tau_fi, tau_i=tau_i,
        M_m=M_m, Cv_m=Cv_m, G_m=G_m, tau_fm=tau_fm, E_m=E_m, P=P,
        M=M, Cv=Cv, G=G, tau_f=tau_f, E=E, S=S, F=F, F_a=F_a, F_b=F_b, F_n=F_n,
        M_fb=M_fb, M_fa=M_fa, F_fs=F_fs, friction_power=power, friction_iterations=iters,
        friction_change=change, M_red=M_red, h=h, g=g_red, f=f_red, w=w_red, M_CI=M_CI, lam=lam, MCI=MCI,
    )


# --------------------------------------------------------------------- energies
def kinetic_energy(params: MechanismParams, r_A, v_A, *, check_workspace: bool = False) -> np.ndarray:
    """Total kinetic energy T (N,) in J, built body by body from the exact velocities.

    Platform, UP leg, cylinder blocks and rods (translation + rotation about each
    centroid), plus the screw drives 1/2 M_s ldot_i^2. Independent of the Jacobians
    of :func:`evaluate_exact` (a check of M_red = d^2T/dv_A^2).
    """
    p = params
    r_A = _states("r_A", r_A)
    v_A = _states("v_A", v_A, r_A.shape[0])
    k = _kinematics(p, r_A, v_A, check_workspace)
    ps = k.ps
    om, omi = k.omega, k.omega_i
    v_C4 = v_A - p.l_c2_offset * _cross(om, ps.e4)
    vA = v_A[:, None, :] + _cross(om[:, None, :], ps.a)
    v_Cr = vA - p.l_r1 * _cross(omi, k.e)
    v_Cu = p.l_u2 * _cross(omi, k.e)
    I_p = _world_inertia(ps.R, p.inertia("I_m") + p.inertia("I_c"))
    I_leg = _world_inertia(ps.R_leg, p.inertia("I_u") + p.inertia("I_l"))
    ld = _dot(k.e, vA)
    T = 0.5 * (p.m * _dot(v_A, v_A) + p.m_c * _dot(v_C4, v_C4) + _dot(om, _mv(I_p, om)))
    T = T + 0.5 * (p.m_l * _dot(v_Cr, v_Cr) + p.m_u * _dot(v_Cu, v_Cu) + _dot(omi, _mv(I_leg, omi))
                   + p.M_s * ld * ld).sum(axis=1)
    return T


def potential_energy(params: MechanismParams, r_A, *, check_workspace: bool = False) -> np.ndarray:
    """Gravitational potential energy V (N,) in J, V = -sum_b m_b g . c_b (zero at B)."""
    p = params
    ps = geometry.pose(p, r_A, check_workspace=check_workspace)
    g = p.g
    V = -(p.m * (ps.r_A @ g) + p.m_c * (ps.c_up @ g))
    V = V - (p.m_l * (ps.c_rod @ g) + p.m_u * (ps.c_cyl @ g)).sum(axis=1)
    return V


# --------------------------------------------------------------------- fast path
# Component form ("structure of arrays"): a vector is a tuple of 3 arrays, (N,) for the
# platform and (3, N) for the legs (leg in axis 0), so every operation is a contiguous
# elementwise numpy loop. Same equations as evaluate_exact, written in the joint
# coordinates: J^T F = G_m^-T Q_m + sum_i K_i^T tau_i, tau_i = G_i^-T Q_i.
def _c(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _d(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _sc(k, a):
    return (k * a[0], k * a[1], k * a[2])


def _ad(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sb(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _lc(*terms):
    """Linear combination sum_k c_k a_k of (coefficient, vector) pairs."""
    (c0, a0), rest = terms[0], terms[1:]
    out = []
    for k in range(3):
        acc = c0 * a0[k]
        for c, a in rest:
            t = c * a[k]
            if isinstance(acc, np.ndarray) and isinstance(t, np.ndarray) and t.shape == acc.shape:
                acc += t
            else:
                acc = acc + t
        out.append(acc)
    return tuple(out)


def _matvec_const(I: np.ndarray, w):
    return tuple(I[r, 0] * w[0] + I[r, 1] * w[1] + I[r, 2] * w[2] for r in range(3))


def _euler(I: np.ndarray, wd, w):
    """I wd + w x (I w), body components, I constant (3, 3)."""
    return _ad(_matvec_const(I, wd), _c(w, _matvec_const(I, w)))


def _norm(a):
    return np.sqrt(_d(a, a))


def _safe_unit_factor(nrm, zero: float = 0.0):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(nrm > zero, 1.0 / nrm, 0.0)


@dataclass(frozen=True)
class ExactForces:
    """Fast-path output of :func:`exact_forces`; frame {B}, SI units.

    F (N, 3) actuator forces; F_a, F_b, F_n, tau_i (N, 3, 3) (row i = leg i, meanings
    as in :class:`ExactResult`); L, Ldot, Lddot (N, 3); J, M_red, M_CI (N, 3, 3);
    lam, MCI (N, 3); friction_iterations (int); friction_change (float).
    """

    F: np.ndarray
    F_a: np.ndarray
    F_b: np.ndarray
    F_n: np.ndarray
    tau_i: np.ndarray
    L: np.ndarray
    Ldot: np.ndarray
    Lddot: np.ndarray
    J: np.ndarray
    M_red: np.ndarray
    M_CI: np.ndarray
    lam: np.ndarray
    MCI: np.ndarray
    friction_iterations: int
    friction_change: float


def exact_forces(
    params: MechanismParams,
    r_A,
    v_A,
    vdot_A,
    *,
    friction: bool = False,
    wrench=None,
    check_workspace: bool = True,
    friction_tol: float = FRICTION_TOL,
    friction_max_iter: int = FRICTION_MAX_ITER,
    friction_smooth: float = 0.0,
    friction_zero_rate: float = 1e-12,
    chunk: int = FAST_CHUNK,
) -> ExactForces:
    """Driving forces, reactions, J, M_red, M_CI and MCI of the exact model, fast path.

    Same inputs, conventions and errors as :func:`evaluate_exact` (identical to it to
    round-off); computes only what the outputs of :class:`ExactForces` need, in
    component form, in blocks of ``chunk`` states (cache friendly), for large batches.
    """
    r_A, v_A, vdot_A, F_w, M_w, smooth, zero = _inputs(r_A, v_A, vdot_A, wrench, friction_smooth,
                                                       friction_zero_rate)
    n = r_A.shape[0]
    if not (isinstance(chunk, int) and chunk >= 1):
        raise InputShapeError(f"chunk = {chunk!r}: must be a positive integer")
    shapes = {"F": (n, 3), "F_a": (n, 3, 3), "F_b": (n, 3, 3), "F_n": (n, 3, 3), "tau_i": (n, 3, 3),
              "L": (n, 3), "Ldot": (n, 3), "Lddot": (n, 3), "J": (n, 3, 3), "M_red": (n, 3, 3),
              "M_CI": (n, 3, 3), "lam": (n, 3), "MCI": (n, 3)}
    out = {k: np.empty(shp) for k, shp in shapes.items()}
    iters, change = 0, 0.0
    for s0 in range(0, n, chunk):
        it, ch = _forces_block(params, r_A, slice(s0, min(s0 + chunk, n)), v_A, vdot_A, F_w, M_w,
                               wrench is not None, friction, check_workspace, friction_tol,
                               friction_max_iter, smooth, zero, out)
        iters, change = max(iters, it), max(change, ch)
    return ExactForces(**out, friction_iterations=iters, friction_change=change)


def _forces_block(p, r_A_all, sl, v_A, vdot_A, F_w, M_w, has_w, friction, check_workspace,
                  friction_tol, friction_max_iter, smooth, zero_rate, out) -> tuple[int, float]:
    """One block of :func:`exact_forces`: writes rows ``sl`` of ``out``."""
    off = sl.start
    r_A = r_A_all[sl]
    v_A, vdot_A, F_w, M_w = v_A[sl], vdot_A[sl], F_w[sl], M_w[sl]
    n = r_A.shape[0]
    r = tuple(np.ascontiguousarray(r_A.T))
    vA = tuple(np.ascontiguousarray(v_A.T))
    aA = tuple(np.ascontiguousarray(vdot_A.T))
    g = tuple(float(x) for x in p.g)
    Ms = p.M_s

    # ------------------------------------------------------------ platform + UP leg
    l4 = _norm(r)
    if np.any(l4 < geometry._TINY_LENGTH):
        geometry.pose(p, r_A_all, check_workspace=False)  # raises SingularPoseError
    e4 = _sc(1.0 / l4, r)
    sb = e4[0]
    cb = np.sqrt(e4[1] * e4[1] + e4[2] * e4[2])
    if np.any(cb < SINGULAR_COS):
        s = int(np.argmin(cb))
        raise SingularPoseError(
            f"state {s + off}: UP universal joint in gimbal lock, cos(beta) = {cb[s]:.3g} "
            f"(need > {SINGULAR_COS:g}); r_A = {r_A[s].tolist()} m"
        )
    ca, sa = e4[2] / cb, -e4[1] / cb
    zero = np.zeros(n)
    u = (cb, sa * sb, -ca * sb)
    v = (zero, ca, sa)
    inv = 1.0 / (l4 * cb)
    g1 = (zero, -ca * inv, -sa * inv)  # -v / (l4 cos beta)
    g2 = _sc(1.0 / l4, u)
    ad = _d(g1, vA)
    bd = _d(g2, vA)
    l4d = _d(e4, vA)
    om = (ad, bd * ca, bd * sa)
    Xv = (zero, -sa, ca)
    w_e4 = _c(om, e4)
    adbd = ad * bd
    bias = _lc((2.0 * l4d, w_e4), (l4, _c(om, w_e4)), (l4 * adbd, _c(Xv, e4)))
    acc = _sb(aA, bias)
    add = _d(g1, acc)
    bdd = _d(g2, acc)
    omd = (add, bdd * ca - adbd * sa, bdd * sa + adbd * ca)

    # ------------------------------------------------------------ legs, (3, N) components
    tri = p.a0_points / p.a  # unit triad (cx, cy, 0)
    cx, cy = tri[:, 0, None], tri[:, 1, None]
    a_i = (p.a * (cx * u[0]), p.a * (cx * u[1] + cy * v[1]), p.a * (cx * u[2] + cy * v[2]))
    bp = p.b_points
    d = (r[0] + a_i[0] - bp[:, 0, None], r[1] + a_i[1] - bp[:, 1, None], r[2] + a_i[2] - bp[:, 2, None])
    L = _norm(d)
    if np.any(L < geometry._TINY_LENGTH):
        geometry.pose(p, r_A_all, check_workspace=False)  # raises SingularPoseError
    e = _sc(1.0 / L, d)
    cpsi, spsi = np.cos(p.psi)[:, None], np.sin(p.psi)[:, None]
    s2 = cpsi * e[0] + spsi * e[1]
    ely = -spsi * e[0] + cpsi * e[1]
    c2 = np.sqrt(ely * ely + e[2] * e[2])
    if check_workspace:
        cos_b = np.clip(e[2], -1.0, 1.0)
        cos_a = np.clip(_d(e, e4), -1.0, 1.0)
        bad = (outside(L, p.l_min, p.l_max) | outside(np.arccos(cos_a), 0.0, p.alpha_A_max)
               | outside(np.arccos(cos_b), 0.0, p.beta_B_max))
        if np.any(bad):
            # the canonical error (leg, limit, state index) comes from the shared maps
            geometry.pose(p, r_A_all, check_workspace=True)
    if np.any(c2 < SINGULAR_COS):
        i, s = np.unravel_index(int(np.argmin(c2)), c2.shape)
        raise SingularPoseError(
            f"state {s + off}: universal joint of leg {geometry.LEG_NAMES[i]} in gimbal lock, "
            f"cos(theta2) = {c2[i, s]:.3g} (need > {SINGULAR_COS:g})"
        )
    c1, s1 = e[2] / c2, -ely / c2
    x = (cpsi, spsi, 0.0)
    v_i = (-spsi * c1, cpsi * c1, s1)
    u_i = (c2 * cpsi - s1 * s2 * spsi, c2 * spsi + s1 * s2 * cpsi, -c1 * s2)
    xv = (s1 * spsi, -s1 * cpsi, c1)
    iLc2 = 1.0 / (L * c2)
    h1 = _sc(-iLc2, v_i)
    h2 = _sc(1.0 / L, u_i)
    vAi = _ad(vA, _c(om, a_i))
    t1d, t2d, ld = _d(h1, vAi), _d(h2, vAi), _d(e, vAi)
    om_i = _lc((t1d, x), (t2d, v_i))
    aAi = _lc((1.0, aA), (1.0, _c(omd, a_i)), (1.0, _c(om, _c(om, a_i))))
    wi_e = _c(om_i, e)
    t12 = t1d * t2d
    bias_i = _lc((2.0 * ld, wi_e), (L, _c(om_i, wi_e)), (L * t12, _c(xv, e)))
    aci = _sb(aAi, bias_i)
    t1dd, t2dd, ldd = _d(h1, aci), _d(h2, aci), _d(e, aci)
    omd_i = _lc((t1dd, x), (t2dd, v_i), (t12, xv))
    tang = _ad(_c(omd_i, e), _c(om_i, wi_e))
    a_cu = _sc(p.l_u2, tang)
    a_cr = _sb(aAi, _sc(p.l_r1, tang))

    # ------------------------------------------------------------ leg equations Q_i, tau_i
    lr = L - p.l_r1
    mg = p.m_u * p.l_u2 + p.m_l * lr
    W = _lc((p.m_u * p.l_u2, a_cu), (p.m_l * lr, a_cr), (-mg, g))
    I_s = p.inertia("I_u") + p.inertia("I_l")
    wl = (t1d * c2, t2d, t1d * s2)  # omega_i in the leg frame
    wdl = (t1dd * c2 - t12 * s2, t2dd, t1dd * s2 + t12 * c2)
    Gam = _euler(I_s, wdl, wl)
    Q1 = -c2 * _d(v_i, W) + c2 * Gam[0] + s2 * Gam[2]
    Q2 = _d(u_i, W) + Gam[1]
    Q3 = p.m_l * (_d(e, a_cr) - _d(e, g)) + Ms * ldd
    tau0 = _lc((Q1, h1), (Q2, h2), (Q3, e))

    # ------------------------------------------------------------ platform equations Q_m
    l_off = p.l_c2_offset
    a_c4 = _sb(aA, _sc(l_off, _ad(_c(omd, e4), _c(om, w_e4))))
    Fw = tuple(np.ascontiguousarray(F_w.T))
    Mw = tuple(np.ascontiguousarray(M_w.T))
    W_m = _lc((l4 * p.m, aA), (-l4 * p.m, g), ((l4 - l_off) * p.m_c, a_c4), (-(l4 - l_off) * p.m_c, g))
    if has_w:
        W_m = _sb(W_m, _sc(l4, Fw))
    I_p = p.inertia("I_m") + p.inertia("I_c")
    wpl = (ad * cb, bd, ad * sb)
    wdpl = (add * cb - adbd * sb, bdd, add * sb + adbd * cb)
    Gp = _euler(I_p, wdpl, wpl)
    Qm1 = -cb * _d(v, W_m) + cb * Gp[0] + sb * Gp[2]
    Qm2 = _d(u, W_m) + Gp[1]
    Fm = _lc((p.m, aA), (p.m_c, a_c4), (-(p.m + p.m_c), g))
    if has_w:
        Qm1 = Qm1 - Mw[0]
        Qm2 = Qm2 - _d(v, Mw)
        Fm = _sb(Fm, Fw)
    Qm3 = _d(e4, Fm)

    def KT(t):
        """sum_i K_i^T t_i, K_i^T t = t + J_w^T (a_i x t), J_w^T z = g1 (X.z) + g2 (v.z)."""
        z = _c(a_i, t)
        zx, zv = z[0], _d(v, z)
        return tuple((t[c] + g1[c] * zx + g2[c] * zv).sum(axis=0) for c in range(3))

    y0 = _ad(_lc((Qm1, g1), (Qm2, g2), (Qm3, e4)), KT(tau0))

    # ------------------------------------------------------------ J, J^-1, M_red, M_CI
    def Jw_T(z):
        return _lc((z[0], g1), (_d(v, z), g2))

    j = _sb(e, Jw_T(_c(e, a_i)))  # rows of J, (3 legs, N) components
    hp1 = _sb(h1, Jw_T(_c(h1, a_i)))  # theta1dot Jacobian rows
    hp2 = _sb(h2, Jw_T(_c(h2, a_i)))
    j0, j1, j2 = ((j[0][k], j[1][k], j[2][k]) for k in range(3))
    cols = (_c(j1, j2), _c(j2, j0), _c(j0, j1))  # J^-1 = [cols] / det
    det = _d(j0, cols[0])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # the shared rule: 1-norm condition number of J (max column sums of |J| and |J^-1|)
        n1 = np.maximum.reduce([np.abs(j0[c]) + np.abs(j1[c]) + np.abs(j2[c]) for c in range(3)])
        n1inv = np.maximum.reduce([sum(np.abs(cc[c]) for c in range(3)) for cc in cols]) / np.abs(det)
        condJ = np.where(np.isfinite(n1 * n1inv), n1 * n1inv, np.inf)
    if np.any(is_singular(condJ)):
        s = int(np.argmax(condJ))
        raise SingularPoseError(
            f"state {s + off}: actuator Jacobian J has condition number {condJ[s]:.3g} "
            f"(singular at {SINGULAR_COND:g} and above); r_A = {r_A[s].tolist()} m"
        )
    idet = 1.0 / det

    # M_red, 6 unique entries (r <= s)
    kap = (l_off / l4) * (2.0 - l_off / l4)
    Ip11 = cb * cb * I_p[0, 0] + 2.0 * cb * sb * I_p[0, 2] + sb * sb * I_p[2, 2]
    Ip12 = cb * I_p[0, 1] + sb * I_p[2, 1]
    Ip22 = I_p[1, 1]
    Kc = p.m_u * p.l_u2**2 + p.m_l * lr * lr
    IB11 = c2 * c2 * (I_s[0, 0] + Kc) + 2.0 * c2 * s2 * I_s[0, 2] + s2 * s2 * I_s[2, 2]
    IB12 = c2 * I_s[0, 1] + s2 * I_s[2, 1]
    IB22 = I_s[1, 1] + Kc
    Mr = {}
    for a_, b_ in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
        val = (Ip11 * g1[a_] * g1[b_] + Ip12 * (g1[a_] * g2[b_] + g2[a_] * g1[b_]) + Ip22 * g2[a_] * g2[b_]
               + p.m_c * kap * e4[a_] * e4[b_])
        legs = ((p.m_l + Ms) * j[a_] * j[b_] + IB11 * hp1[a_] * hp1[b_]
                + IB12 * (hp1[a_] * hp2[b_] + hp2[a_] * hp1[b_]) + IB22 * hp2[a_] * hp2[b_])
        val = val + legs.sum(axis=0)
        if a_ == b_:
            val = val + (p.m + p.m_c * (1.0 - kap))
        Mr[a_, b_] = Mr[b_, a_] = val
    M_red = np.empty((n, 3, 3))
    for (a_, b_), val in Mr.items():
        M_red[:, a_, b_] = val
    # M_CI = J^-T M_red J^-1, J^-1 columns = cols / det
    Mc = [tuple(Mr[rr, 0] * cc[0] + Mr[rr, 1] * cc[1] + Mr[rr, 2] * cc[2] for rr in range(3)) for cc in cols]
    M_CI = np.empty((n, 3, 3))
    idet2 = idet * idet
    for k1 in range(3):
        for k2 in range(k1, 3):
            M_CI[:, k1, k2] = M_CI[:, k2, k1] = _d(cols[k1], Mc[k2]) * idet2
    lam, MCI = coupling(M_CI)  # Eq. 33

    def solve_F(y):  # F = J^-T y
        return np.stack([_d(cc, y) * idet for cc in cols], axis=0)  # (3, N)

    F = solve_F(y0)

    # ------------------------------------------------------------ reactions (+ friction)
    Fb0 = _lc((p.m_l, a_cr), (p.m_u, a_cu), (-(p.m_l + p.m_u), g))
    Fn0 = _sb(_sc(p.m_l, a_cr), _sc(p.m_l, g))

    def reactions(F, tau):
        Fa = _sb(_sc(F, e), tau)
        Fb = _ad(Fb0, Fa)
        fn = _ad(Fn0, Fa)
        Fn = _sb(fn, _sc(_d(fn, e), e))
        return Fa, Fb, Fn

    tau = tau0
    Fa, Fb, Fn = reactions(F, tau)
    iters, change = 0, 0.0
    if friction:
        if p.spherical_friction_frame == "relative":
            wsl = (wl[0] - _d(u_i, om), wl[1] - _d(v_i, om), wl[2] - _d(e, om))
        else:
            wsl = wl
        if smooth > 0:
            wb_inv = 1.0 / np.sqrt(t1d * t1d + t2d * t2d + smooth * smooth)
            ws_inv = 1.0 / np.sqrt(_d(wsl, wsl) + smooth * smooth)
            sgn = ld / np.sqrt(ld * ld + smooth * smooth)
        else:
            wb_inv = _safe_unit_factor(np.sqrt(t1d * t1d + t2d * t2d), zero_rate)
            ws_inv = _safe_unit_factor(_norm(wsl), zero_rate)
            sgn = _sgn(ld, 0.0, zero_rate)
        ra = (p.R_ax, p.R_ay, p.R_aw)
        # Friction is affine in the three reaction norms of each leg: Q_f = Q_v + |F_b| Q_b
        # + |F_a| Q_a + |F_n| Q_s. Precompute each part's tau_i and its image in F, then
        # iterate on the norms only.
        mlv = tuple(p.mu_vs * ra[c] ** 2 * wsl[c] for c in range(3))  # viscous spherical
        mla = tuple(p.mu_cs * ra[c] * wsl[c] * ws_inv for c in range(3))  # Coulomb per |F_a|
        # x_i = c2 u_i + s2 e_i, so x_i . (R_i m) = c2 m_u + s2 m_w
        parts = {
            "v": ((c2 * mlv[0] + s2 * mlv[2] + p.mu_vh * p.R_bx**2 * t1d, mlv[1] + p.mu_vh * p.R_by**2 * t2d,
                   p.mu_vb * ld), mlv),
            "a": ((c2 * mla[0] + s2 * mla[2], mla[1], 0.0), mla),
            "b": ((p.mu_ch * p.R_bx * t1d * wb_inv, p.mu_ch * p.R_by * t2d * wb_inv, 0.0), None),
            "s": ((0.0, 0.0, p.mu_cb * sgn), None),
        }
        T, Phi = {}, {}
        for key, (Q, ml) in parts.items():
            nonzero = [(q, vec) for q, vec in zip(Q, (h1, h2, e), strict=True) if not isinstance(q, float)]
            T[key] = _lc(*nonzero)
            z = _c(a_i, T[key])
            zx, zv = z[0], _d(v, z)
            yl = [T[key][c] + g1[c] * zx + g2[c] * zv for c in range(3)]  # K_i^T tau, per leg
            if ml is not None:  # platform couple R_i m (world) enters Q_m with a minus sign
                Mp = _lc((ml[0], u_i), (ml[1], v_i), (ml[2], e))
                mx, mv = Mp[0], _d(v, Mp)
                yl = [yl[c] - g1[c] * mx - g2[c] * mv for c in range(3)]
            Phi[key] = np.stack([_d(cc, yl) * idet for cc in cols], axis=0)  # (3 act, 3 legs, N)
        F0 = F + Phi["v"].sum(axis=1)
        tau0v = _ad(tau0, T["v"])
        for it in range(1, friction_max_iter + 1):
            iters = it
            na, nb, ns = _norm(Fa), _norm(Fb), _norm(Fn)
            F_new = F0 + (na * Phi["a"] + nb * Phi["b"] + ns * Phi["s"]).sum(axis=1)
            rel = np.abs(F_new - F).max(axis=0) / np.maximum(1.0, np.abs(F_new).max(axis=0))
            change = float(rel.max())
            F = F_new
            tau = _lc((1.0, tau0v), (na, T["a"]), (nb, T["b"]), (ns, T["s"]))
            Fa, Fb, Fn = reactions(F, tau)
            if change <= friction_tol:
                break
        else:
            s = int(np.argmax(rel))
            raise FrictionConvergenceError(
                f"friction fixed point did not converge in {friction_max_iter} iterations: "
                f"relative change {change:.3g} > tol {friction_tol:g} at state {s + off}, "
                f"r_A = {r_A[s].tolist()} m"
            )
    out["F"][sl] = F.T
    for c in range(3):
        out["F_a"][sl, :, c] = Fa[c].T
        out["F_b"][sl, :, c] = Fb[c].T
        out["F_n"][sl, :, c] = Fn[c].T
        out["tau_i"][sl, :, c] = tau[c].T
        out["J"][sl, :, c] = j[c].T
    out["L"][sl] = L.T
    out["Ldot"][sl] = ld.T
    out["Lddot"][sl] = ldd.T
    out["M_red"][sl] = M_red
    out["M_CI"][sl] = M_CI
    out["lam"][sl] = lam
    out["MCI"][sl] = MCI
    return iters, change


# --------------------------------------------------------------------- attribution
#: departures of the exact model from the printed one (docs/exact_corrections.md);
#: :func:`paper_form` can put each one back, alone or together
CORRECTIONS = (
    "spin",          # Eqs. 4-6: zero-spin J_w, J_wi (and J through K_i) -> exact U-joint kinematics
    "tan",           # Eqs. 22-24: leg U-joint reaction moment is along x_i x v_i, not e_i
    "order",         # Eq. 23: I_i e_i_cross J_wi -> e_i_cross I_i J_wi (Eq. 21's order)
    "c_sign",        # Eq. 24: sign of the (1/l_i){...} group in C_i -> same as in M_i
    "cyl_sign",      # Eq. 24 G_i / J_Cui: cylinder centroid at +l_u2 e_i
    "c4_sign",       # J_Cr4: +(1 - (l_m + l_c1)/l4)(E3 - e4 e4^T)
    "arm",           # Eq. 25: lever arm of m, F_ai, F_w along e4 is l4, not l4 - l_m
    "projection",    # Eq. 25: moments along X and v (not e4_cross) + axial force along e4
    "screw_in_leg",  # Eq. 26: M_s lddot_i counted in tau_i (reference definition of F_i)
    "mci_form",      # Eq. 32: M_CI = S^-1 M J^-1 (= J^-T M_red J^-1), not J^-T M J^-1
)


def paper_form(params: MechanismParams, r_A, v_A, vdot_A, *, revert=(), check_workspace: bool = True) -> dict:
    """The model written term by term in the printed form of Eqs. 21-27 and 32, with the
    corrections of :data:`CORRECTIONS` applied except those named in ``revert``.

    Friction off, no wrench. ``revert=()`` reproduces :func:`evaluate_exact` (to
    round-off); ``revert=CORRECTIONS`` reproduces the printed model of
    :mod:`explicit.pkm_3ups_up.published`. Used to measure the effect of each correction alone.

    Returns a dict of arrays (frame {B}, SI): ``M_i`` (N, 3, 3, 3), ``Cv_i``, ``G_i``
    (N, 3, 3), ``M``, ``S`` (N, 3, 3), ``Cv``, ``G`` (N, 3), ``F`` (N, 3; NaN where S
    is singular), ``S_rank`` (N,), ``J`` (N, 3, 3), ``M_CI`` (N, 3, 3), ``MCI`` (N, 3).
    """
    p = params
    rv = set(revert)
    unknown = rv - set(CORRECTIONS)
    if unknown:
        raise ValueError(f"revert: unknown corrections {sorted(unknown)}; known: {CORRECTIONS}")
    x = evaluate_exact(p, r_A, v_A, vdot_A, check_workspace=check_workspace)
    n = x.n
    v, a = x.v_A, x.vdot_A
    vl = v[:, None, :]
    if "spin" in rv:
        from explicit.pkm_3ups_up.published import evaluate_published  # zero-spin kinematics as printed

        pub = evaluate_published(p, x.r_A, v, a, check_workspace=check_workspace)
        J_w, J_wi, J = pub.J_w, pub.J_wi, pub.J
        Jw_v, Jwi_v, Jd_v = pub.Jdot_w_v, pub.Jdot_wi_v, pub.Jdot_v
    else:
        J_w, J_wi, J = x.J_w, x.J_wi, x.J
        Jw_v, Jwi_v, Jd_v = x.Jdot_w_v, x.Jdot_wi_v, x.Jdot_v
    e, L, e4 = x.e, x.L, x.e4
    l4 = x.q[:, 2]
    g = p.g
    Ms = p.M_s
    # ---------------------------------------------------------- legs (Eqs. 21-24)
    I_i = _world_inertia(x.R_leg, p.inertia("I_u") + p.inertia("I_l"))
    lr = L - p.l_r1
    Kc = (p.m_u * p.l_u2**2 + p.m_l * lr**2)[..., None, None]
    tan2 = np.tan(x.q[:, [4, 7, 10]]) if "tan" not in rv else np.zeros((n, 3))
    v_i = x.R_leg[..., 1]
    exJwi = _cross_cols(e, J_wi)
    m_ax = p.m_l if "screw_in_leg" in rv else p.m_l + Ms
    order = (I_i @ exJwi) if "order" in rv else _cross_cols(e, I_i @ J_wi)
    M_i = (m_ax * _outer(e, J) - (order + Kc * exJwi + _outer(tan2[..., None] * v_i, _vm(e, I_i @ J_wi)))
           / L[..., None, None])
    om = _mv(J_wi, vl)
    ld = _mv(J, v)
    Iw = _mv(I_i, om)
    gyro = _cross(om, Iw)
    exo = _cross(e, om)
    om_perp = om - _dot(om, e)[..., None] * e
    grp_order = _mv(I_i, _cross(e, Jwi_v)) if "order" in rv else _cross(e, _mv(I_i, Jwi_v))
    group = (grp_order + _cross(e, gyro) + Kc[..., 0] * _cross(e, Jwi_v)
             - (Kc[..., 0, 0] * _dot(om, e))[..., None] * om_perp
             + (2.0 * p.m_l * lr * ld)[..., None] * exo
             + (tan2 * _dot(e, _mv(I_i, Jwi_v) + gyro))[..., None] * v_i)
    s = -1.0 if "c_sign" in rv else 1.0
    axial = m_ax * Jd_v - p.m_l * lr * _dot(exo, exo)
    Cv_i = axial[..., None] * e - s * group / L[..., None]
    cyl = -p.m_u * p.l_u2 if "cyl_sign" in rv else p.m_u * p.l_u2
    exg = _cross(e, np.broadcast_to(g, e.shape))
    G_i = ((cyl + p.m_l * lr) / L)[..., None] * _cross(e, exg) - p.m_l * _dot(e, g)[..., None] * e
    # ---------------------------------------------------------- platform + UP leg (Eq. 25)
    I_p = _world_inertia(x.R, p.inertia("I_m") + p.inertia("I_c"))
    l_off = p.l_c2_offset
    lc2 = l4 - l_off
    P4 = np.eye(3) - _outer(e4, e4)
    J_C4 = np.eye(3) - (l_off / l4)[:, None, None] * P4
    JC4_v = x.Jdot_Cr4_v
    if "c4_sign" in rv:  # printed: e4 e4^T - (1 - l_off/l4) P4 = 2 e4 e4^T - J_C4
        e4d = _mv(P4, v) / l4[:, None]
        J_C4 = 2.0 * _outer(e4, e4) - J_C4
        JC4_v = 2.0 * (e4d * _dot(e4, v)[:, None] + e4 * _dot(e4d, v)[:, None]) - JC4_v
    arm = l4 - p.l_m if "arm" in rv else l4
    e4x = _cross_cols(e4, np.broadcast_to(np.eye(3), (n, 3, 3)))
    om_m = _mv(J_w, v)
    N_M = I_p @ J_w + (arm * p.m)[:, None, None] * e4x + (lc2 * p.m_c)[:, None, None] * (e4x @ J_C4)
    N_b = _mv(I_p, Jw_v) + _cross(om_m, _mv(I_p, om_m)) + (lc2 * p.m_c)[:, None] * _cross(e4, JC4_v)
    N_g = -(arm * p.m + lc2 * p.m_c)[:, None] * _cross(e4, np.broadcast_to(g, (n, 3)))
    A_arm = arm[:, None, None] * e4[:, None, :] + x.A_pts - x.r_A[:, None, :]  # lever of F_ai
    A_x = _cross_cols(A_arm, np.broadcast_to(np.eye(3), (n, 3, 3, 3)))
    if "projection" in rv:  # e4_cross of the moment equation, no axial force row
        M_m, Cv_m, G_m = e4x @ N_M, _mv(e4x, N_b), _mv(e4x, N_g)
        P = e4x[:, None] @ A_x
    else:
        X = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (n, 3))
        vm = x.R[..., 1]
        M_m = _rows(_vm(X, N_M), _vm(vm, N_M), _vm(e4, p.m * np.eye(3) + p.m_c * J_C4))
        Cv_m = np.stack((N_b[:, 0], _dot(vm, N_b), p.m_c * _dot(e4, JC4_v)), axis=-1)
        G_m = np.stack((N_g[:, 0], _dot(vm, N_g), -(p.m + p.m_c) * (e4 @ g)), axis=-1)
        P = _rows(_vm(X[:, None], A_x), _vm(vm[:, None], A_x), np.broadcast_to(e4[:, None, :], (n, 3, 3)))
    # ---------------------------------------------------------- assembly (Eqs. 26-27)
    S = np.swapaxes(_mv(P, e), -1, -2)
    M = M_m + (P @ M_i).sum(axis=1)
    Cv = Cv_m + _mv(P, Cv_i).sum(axis=1)
    G = G_m + _mv(P, G_i).sum(axis=1)
    if "screw_in_leg" in rv:
        M = M + Ms * S @ J
        Cv = Cv + Ms * _mv(S, Jd_v)
    sv = np.linalg.svd(S, compute_uv=False)
    S_rank = (sv > 1e-10 * sv[:, :1]).sum(axis=1)
    F = np.full((n, 3), np.nan)
    ok = S_rank == 3
    F[ok] = np.linalg.solve(S[ok], (_mv(M, a) + Cv + G)[ok][..., None])[..., 0]
    Jinv = np.linalg.inv(J)
    if "mci_form" in rv:
        M_CI = np.swapaxes(Jinv, -1, -2) @ M @ Jinv
    else:
        M_CI = np.full((n, 3, 3), np.nan)
        M_CI[ok] = np.linalg.solve(S[ok], M[ok] @ Jinv[ok])
    with np.errstate(invalid="ignore", divide="ignore"):
        MCI = coupling(M_CI)[1]  # Eq. 33
    return {"M_i": M_i, "Cv_i": Cv_i, "G_i": G_i, "M": M, "S": S, "Cv": Cv, "G": G, "F": F,
            "S_rank": S_rank, "J": J, "M_CI": M_CI, "MCI": MCI}
