"""The explicit Newton-Euler model of [Guo2022] *as printed* (variant "published").

Guo, Cheng, Pang, "Explicit dynamic modeling with joint friction and coupling
analysis of a 5-DOF hybrid polishing robot", Mech. Mach. Theory 167 (2022) 104509.
Equations are those restated in ``docs/mechanism.md`` section 5, with only
the reading notes listed there applied:

- Eq. 26/27: C uses ``S M_s Jdot`` (the print shows ``S M_s J``);
- Eq. 22: ``J_oi^2`` is read as ``J_wi^T J_wi``; Eq. 23's first brace multiplies vdot_A;
- Eq. 10: l_c1, l_c2, F_B, M_B, M_fB, ^B I_c (OCR reading).

Nothing else is corrected: the printed signs of J_Cui and J_Cr4, the sign of the
(1/l_i){...} group in M_i versus C_i, the zero-spin angular velocities of Eq. 4 are
all kept. A disagreement with the exact reference is a finding, not a bug.

Frames and units: every vector and matrix is expressed in the base frame {B}
(docs/mechanism.md section 2), SI units (m, kg, s, N, N m). Batched: N states; leg index
i = 0, 1, 2 (L1..L3) in axis 1 of per-leg arrays.

Structural fact, reported rather than patched: every column of P_i and hence of
S = [P_1 e_1, P_2 e_2, P_3 e_3] is normal to e4 (P_i = e4_cross(...)), and so is
every column of M^T (e4^T M = 0). S and M have rank <= 2, and Eq. 27,
S tau = M vdot + C v + G + tau_f + E, cannot be solved for the driving forces.
The result then carries NaN for F and everything that depends on it (axial part
of F_ai, reaction forces, Coulomb friction, canonical form), a per-state mask
(``F_defined`` etc.) and human-readable ``diagnostics``. Every term that does not
depend on F (Jacobians, M_i, C_i, G_i, M, C, G, S, M_CI, MCI, the normal part of
F_ai with friction off, viscous friction) is returned.

Time derivatives of the Jacobians (``Jdot_*``) are the exact time derivatives of
the printed Jacobian expressions along the motion r_A(t) with velocity v_A: the
chain rule applied to the printed formulas, with the pose derivatives (edot_i,
adot_i, ldot_i, e4dot, l4dot) of the exact position maps of
:mod:`explicit.pkm_3ups_up.geometry` (the platform rotates with the exact universal-joint
angular velocity alphadot X + betadot v, which is what a finite difference of the
printed J along a trajectory sees). ``Jdot_x v_A`` terms are the same matrices
applied to v_A.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from explicit.pkm_3ups_up.geometry import Pose, as_states, pose, rot_x, skew
from urdf.errors import InputShapeError
from urdf.pkm_3ups_up.params import MechanismParams
from urdf.workspace import check_actuator_jacobian

__all__ = [
    "FRICTION_ATOL",
    "FRICTION_MAX_ITER",
    "FRICTION_RTOL",
    "RANK_RTOL",
    "CanonicalForm",
    "FrictionTerms",
    "PublishedResult",
    "evaluate_published",
    "fixed_point",
    "friction_terms",
    "numerical_rank",
    "to_canonical",
]

RANK_RTOL = 1e-10
"""A singular value counts towards the numerical rank if > RANK_RTOL * sigma_max."""
FRICTION_RTOL = 1e-10
"""Fixed-point friction iteration stops when max|dF| <= FRICTION_ATOL + FRICTION_RTOL max|F|."""
FRICTION_ATOL = 1e-9
"""Absolute part of the friction iteration tolerance, N."""
FRICTION_MAX_ITER = 100
"""Iteration cap of the fixed-point friction solve."""

_E3 = np.eye(3)
_EX = np.array([1.0, 0.0, 0.0])


# ---------------------------------------------------------------- small helpers
def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product (..., 3, 3) x (..., 3) -> (..., 3)."""
    return np.einsum("...ij,...j->...i", A, x)


def _outer(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Batched outer product x y^T, (..., 3), (..., 3) -> (..., 3, 3)."""
    return x[..., :, None] * y[..., None, :]


def _row(x: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Batched row-vector times matrix x^T A, (..., 3), (..., 3, 3) -> (..., 3)."""
    return np.einsum("...i,...ij->...j", x, A)


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", x, y)


def _T(A: np.ndarray) -> np.ndarray:
    return np.swapaxes(A, -1, -2)


def numerical_rank(A: np.ndarray, rtol: float = RANK_RTOL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numerical rank, condition number and singular values of matrices A (..., n, n).

    Rank = number of singular values > ``rtol`` * sigma_max; condition number
    sigma_max / sigma_min (inf if sigma_min = 0). Non-finite matrices give rank -1,
    condition NaN.
    """
    A = np.asarray(A, dtype=float)
    finite = np.all(np.isfinite(A), axis=(-1, -2))
    sv = np.full(A.shape[:-1], np.nan)
    if np.any(finite):
        sv[finite] = np.linalg.svd(A[finite], compute_uv=False)
    smax = sv[..., 0]
    rank = np.where(finite, np.sum(sv > rtol * smax[..., None], axis=-1), -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(finite, smax / sv[..., -1], np.nan)
    return rank, cond, sv


# ------------------------------------------------------------------- friction
@dataclass(frozen=True)
class FrictionTerms:
    """Joint friction as printed (Eqs. 28-30) and its generalised terms, {B}, SI.

    - ``M_fbi`` (N, 3, 3): universal-joint friction moment of leg i, N m (Eq. 28).
    - ``M_fai`` (N, 3, 3): spherical-joint friction moment of leg i, N m (Eq. 29).
    - ``F_fsi`` (N, 3, 3): ball-screw friction force of leg i, N (Eq. 30).
    - ``F_fi`` (N, 3, 3): the second rod friction force named in Eq. 24 but never
      defined in the paper: zero.
    - ``M_fB`` (N, 3): friction moment of the UP leg's universal joint at B, N m (Eq. 28).
    - ``tau_fi`` (N, 3, 3): (1/l_i) e_i_cross (M_fbi - M_fai) - F_fi - F_fsi, N (Eq. 24).
    - ``tau_fm`` (N, 3): -e4_cross sum_i M_fai - e4_cross M_fB, N m (Eq. 25).
    - ``tau_f`` (N, 3): tau_fm + sum_i P_i tau_fi, N m (Eq. 27).
    - ``*_viscous``: the same with the Coulomb parts removed (always evaluable).
    """

    M_fbi: np.ndarray
    M_fai: np.ndarray
    F_fsi: np.ndarray
    F_fi: np.ndarray
    M_fB: np.ndarray
    tau_fi: np.ndarray
    tau_fm: np.ndarray
    tau_f: np.ndarray
    tau_fi_viscous: np.ndarray
    tau_fm_viscous: np.ndarray
    tau_f_viscous: np.ndarray


def _coulomb_viscous(radii, mu_v, mu_c, F_norm, comps):
    """Moment components R_k [mu_v R_k w_k + mu_c ||F|| w_k / ||w||] (Eqs. 28-29).

    ``comps`` (..., k) are the angular-velocity components w_k on the joint's axes,
    ``F_norm`` (...) the reaction-force norm. w/||w|| = 0 at ||w|| = 0, and there the
    Coulomb part is exactly zero even if ||F|| is undefined (NaN).
    Returns (viscous, coulomb), each (..., k).
    """
    radii = np.asarray(radii, dtype=float)
    norm = np.linalg.norm(comps, axis=-1, keepdims=True)
    unit = np.divide(comps, norm, out=np.zeros_like(comps), where=norm > 0)
    viscous = radii * mu_v * radii * comps
    coulomb = np.where(unit == 0.0, 0.0, radii * mu_c * F_norm[..., None] * unit)
    return viscous, coulomb


def friction_terms(params: MechanismParams, res, *, F_ai, F_bi, F_nci, F_B,
                   spherical_frame: str = "omega_i") -> FrictionTerms:
    """Friction as printed, Eqs. 28-30, for given reaction forces.

    Angular-velocity components (the printed, zero-spin ones of Eqs. 4-5):

    - universal joint of UPS leg i (Eq. 28): components of omega_i = J_wi v_A on
      the joint's two axes, the far axis x_i and the near axis v_i (orthonormal),
      radii (R_bx, R_by), coefficients mu_vh, mu_ch, reaction ||F_bi||; the moment
      vector is sum_k M_k axis_k.
    - spherical joint of leg i (Eq. 29): components on the leg frame axes
      (u_i, v_i, w_i), radii (R_ax, R_ay, R_aw), mu_vs, mu_cs, ||F_ai||; of omega_i
      (``spherical_frame="omega_i"``, the paper's choice) or of omega_i - omega_m
      (``"relative"``, omega_m = J_w v_A).
    - ball screw (Eq. 30): F_fsi = [mu_vb ldot_i + mu_cb ||F^n_ci|| sgn(ldot_i)] e_i
      with ldot_i = J_i v_A, sgn(0) = 0.
    - UP universal joint at B (Eq. 28 applied to the UP leg, M_fB of Eq. 25):
      components of omega_m = J_w v_A on the axes X and v = Rx(alpha) e_y, radii
      (R_bx, R_by), mu_vh, mu_ch, ||F_B||.
    - F_fi = 0: named in Eq. 24 but never defined by the paper.

    Reaction arguments: ``F_ai``, ``F_bi``, ``F_nci`` (N, 3, 3), ``F_B`` (N, 3), N;
    NaN entries make the Coulomb terms NaN except where the direction factor is 0.
    ``res`` is a :class:`PublishedResult` (or the internal kinematics record): its
    ``pose``, ``omega_i``, ``omega_m``, ``Ldot`` and ``P`` are used.
    """
    p = params
    if spherical_frame not in ("omega_i", "relative"):
        raise InputShapeError(f"spherical_frame = {spherical_frame!r}: must be 'omega_i' or 'relative'")
    k = res
    n_ai = np.linalg.norm(F_ai, axis=-1)
    n_bi = np.linalg.norm(F_bi, axis=-1)
    n_ci = np.linalg.norm(F_nci, axis=-1)
    n_B = np.linalg.norm(F_B, axis=-1)
    R_leg = k.pose.R_leg
    omega_i = k.omega_i
    # universal joints of the UPS legs: far axis x_i = Rz(psi_i) e_x, near axis v_i
    x_axes = np.broadcast_to(np.stack([np.cos(p.psi), np.sin(p.psi), np.zeros(3)], axis=1), omega_i.shape)
    v_axes = R_leg[..., :, 1]
    axes_b = np.stack([x_axes, v_axes], axis=-2)  # (N, 3, 2, 3)
    comps_b = np.einsum("nikj,nij->nik", axes_b, omega_i)
    vb, cb = _coulomb_viscous((p.R_bx, p.R_by), p.mu_vh, p.mu_ch, n_bi, comps_b)
    # spherical joints: leg frame axes u_i, v_i, w_i (columns of R_leg)
    om_s = omega_i if spherical_frame == "omega_i" else omega_i - k.omega_m[:, None, :]
    comps_a = np.einsum("nijk,nij->nik", R_leg, om_s)
    va, ca = _coulomb_viscous((p.R_ax, p.R_ay, p.R_aw), p.mu_vs, p.mu_cs, n_ai, comps_a)
    # ball screw, Eq. 30
    ldot = k.Ldot
    sgn = np.sign(ldot)
    Fs_v = p.mu_vb * ldot
    Fs_c = np.where(sgn == 0.0, 0.0, p.mu_cb * n_ci * sgn)
    # UP universal joint at B
    axes_B = np.stack([np.broadcast_to(_EX, k.omega_m.shape), rot_x(k.pose.alpha)[:, :, 1]], axis=-2)
    comps_B = np.einsum("nkj,nj->nk", axes_B, k.omega_m)
    vB, cB = _coulomb_viscous((p.R_bx, p.R_by), p.mu_vh, p.mu_ch, n_B, comps_B)

    ex, e4x = skew(k.pose.e), skew(k.pose.e4)

    def assemble(Mb, Ma, Fs, MB):
        F_fi = np.zeros_like(Fs)
        tau_fi = _mv(ex, Mb - Ma) / k.pose.L[..., None] - F_fi - Fs  # Eq. 24
        tau_fm = -_mv(e4x, Ma.sum(axis=1)) - _mv(e4x, MB)  # Eq. 25
        tau_f = tau_fm + np.einsum("nijk,nik->nj", k.P, tau_fi)  # Eq. 27
        return F_fi, tau_fi, tau_fm, tau_f

    e = k.pose.e
    Mb_v = np.einsum("nik,nikj->nij", vb, axes_b)
    Ma_v = np.einsum("nik,nijk->nij", va, R_leg)
    MB_v = np.einsum("nk,nkj->nj", vB, axes_B)
    Fs_vv = Fs_v[..., None] * e
    M_fbi = Mb_v + np.einsum("nik,nikj->nij", cb, axes_b)
    M_fai = Ma_v + np.einsum("nik,nijk->nij", ca, R_leg)
    M_fB = MB_v + np.einsum("nk,nkj->nj", cB, axes_B)
    F_fsi = (Fs_v + Fs_c)[..., None] * e
    F_fi, tau_fi, tau_fm, tau_f = assemble(M_fbi, M_fai, F_fsi, M_fB)
    _, tau_fi_v, tau_fm_v, tau_f_v = assemble(Mb_v, Ma_v, Fs_vv, MB_v)
    return FrictionTerms(M_fbi=M_fbi, M_fai=M_fai, F_fsi=F_fsi, F_fi=F_fi, M_fB=M_fB,
                         tau_fi=tau_fi, tau_fm=tau_fm, tau_f=tau_f, tau_fi_viscous=tau_fi_v,
                         tau_fm_viscous=tau_fm_v, tau_f_viscous=tau_f_v)


# ----------------------------------------------------------------- kinematics
@dataclass(frozen=True)
class _Kin:
    """Printed kinematics (Eqs. 3-6) and their exact time derivatives (internal)."""

    pose: Pose
    v_A: np.ndarray
    e_cross: np.ndarray
    e4_cross: np.ndarray
    J_w: np.ndarray
    J_wi: np.ndarray
    J: np.ndarray
    J_4: np.ndarray
    J_Cri: np.ndarray
    J_Cui: np.ndarray
    J_Cr4: np.ndarray
    omega_m_exact: np.ndarray
    Ldot_exact: np.ndarray
    edot: np.ndarray
    adot: np.ndarray
    e4dot: np.ndarray
    l4dot: np.ndarray
    Jdot_w: np.ndarray
    Jdot_wi: np.ndarray
    Jdot: np.ndarray
    Jdot_4: np.ndarray
    Jdot_Cri: np.ndarray
    Jdot_Cui: np.ndarray
    Jdot_Cr4: np.ndarray
    omega_m: np.ndarray
    omega_i: np.ndarray
    Ldot: np.ndarray
    P: np.ndarray


def _kinematics(p: MechanismParams, ps: Pose, v: np.ndarray) -> _Kin:
    e4, l4, e, a, L = ps.e4, ps.l4, ps.e, ps.a, ps.L
    l4_ = l4[:, None, None]
    L_ = L[..., None, None]
    e4x = skew(e4)
    ex = skew(e)
    ax = skew(a)
    P4 = _E3 - _outer(e4, e4)  # E3 - e4 e4^T
    c = p.l_c2_offset  # l_m + l_c1

    # Eq. 4: omega_m = J_w v_A (zero spin about e4)
    J_w = e4x / l4_
    Jw = J_w[:, None]  # broadcast over legs
    ea = _dot(e, a)
    B = ea[..., None, None] * _E3 - _outer(a, e)  # e_i^T a_i E3 - a_i e_i^T
    # Eq. 5: J_wi = [e_i_cross + (e_i^T a_i E3 - a_i e_i^T) J_w] / l_i
    J_wi = (ex + B @ Jw) / L_
    # J_i = e_i^T (E3 - a_i_cross J_w), implied by Eq. 2 (Eq. 3)
    J = e - _row(e, ax @ Jw)
    # Eq. 6: ldot4 = J4 v_A, J4 = e4^T
    J_4 = e4.copy()
    # centroid Jacobians J_Cri, J_Cui, J_Cr4 (Eq. 5 and docs/mechanism.md section 5), signs as printed
    J_Cri = _outer(e, J) + (p.l_r1 - L)[..., None, None] * (ex @ J_wi)
    J_Cui = p.l_u2 * (ex @ J_wi)
    J_Cr4 = _outer(e4, J_4) - (1.0 - c / l4)[:, None, None] * P4

    # exact motion along r_A(t) (exact position maps): derivatives of the pose
    e4dot = _mv(P4, v) / l4[:, None]
    l4dot = _dot(e4, v)
    cb2 = e4[:, 1] ** 2 + e4[:, 2] ** 2  # cos^2(beta)
    betadot = e4dot[:, 0] / np.sqrt(cb2)
    alphadot = (e4[:, 1] * e4dot[:, 2] - e4[:, 2] * e4dot[:, 1]) / cb2
    omega_m_exact = alphadot[:, None] * _EX + betadot[:, None] * rot_x(ps.alpha)[:, :, 1]
    adot = np.cross(omega_m_exact[:, None, :], a)
    Ldot_exact = _dot(e, v[:, None, :] + adot)
    edot = (v[:, None, :] + adot - Ldot_exact[..., None] * e) / L[..., None]

    # Jdot terms (Eq. 6): chain rule on the printed expressions of Eqs. 3-5
    Jdot_w = skew(e4dot) / l4_ - e4x * (l4dot / l4**2)[:, None, None]
    Jdw = Jdot_w[:, None]
    Jdot = edot - _row(edot, ax @ Jw) - _row(e, skew(adot) @ Jw) - _row(e, ax @ Jdw)
    Bdot = (_dot(edot, a) + _dot(e, adot))[..., None, None] * _E3 - _outer(adot, e) - _outer(a, edot)
    Jdot_wi = (skew(edot) + Bdot @ Jw + B @ Jdw) / L_ - J_wi * (Ldot_exact / L)[..., None, None]
    Jdot_4 = e4dot.copy()
    edx = skew(edot)
    Jdot_Cri = (_outer(edot, J) + _outer(e, Jdot) - Ldot_exact[..., None, None] * (ex @ J_wi)
                + (p.l_r1 - L)[..., None, None] * (edx @ J_wi + ex @ Jdot_wi))
    Jdot_Cui = p.l_u2 * (edx @ J_wi + ex @ Jdot_wi)
    Q = _outer(e4dot, e4) + _outer(e4, e4dot)  # d/dt (e4 e4^T)
    Jdot_Cr4 = Q - (c * l4dot / l4**2)[:, None, None] * P4 + (1.0 - c / l4)[:, None, None] * Q

    # Eq. 25: P_i = e4_cross a_i_cross + (l4 - l_m) e4_cross^2
    e4x2 = e4x @ e4x
    P = e4x[:, None] @ ax + ((l4 - p.l_m)[:, None, None] * e4x2)[:, None]
    return _Kin(pose=ps, v_A=v, e_cross=ex, e4_cross=e4x, J_w=J_w, J_wi=J_wi, J=J, J_4=J_4,
                J_Cri=J_Cri, J_Cui=J_Cui, J_Cr4=J_Cr4, omega_m_exact=omega_m_exact,
                Ldot_exact=Ldot_exact, edot=edot, adot=adot, e4dot=e4dot, l4dot=l4dot,
                Jdot_w=Jdot_w, Jdot_wi=Jdot_wi, Jdot=Jdot, Jdot_4=Jdot_4, Jdot_Cri=Jdot_Cri,
                Jdot_Cui=Jdot_Cui, Jdot_Cr4=Jdot_Cr4, omega_m=_mv(J_w, v),
                omega_i=_mv(J_wi, v[:, None, :]), Ldot=_mv(J, v), P=P)


# --------------------------------------------------------------------- result
@dataclass(frozen=True)
class PublishedResult:
    """Every term of the printed model at N states; {B}, SI units. NaN = undefined.

    Inputs and pose: ``r_A``, ``v_A``, ``vdot_A``, ``F_w``, ``M_w`` (N, 3);
    ``pose`` (:class:`explicit.pkm_3ups_up.geometry.Pose`).

    Kinematics (Eqs. 3-6), leg i in axis 1:
    ``J`` (N, 3, 3) rows J_i = e_i^T (E3 - a_i_cross J_w), so Ldot = J v_A;
    ``J_w`` (N, 3, 3) = e4_cross / l4; ``J_wi`` (N, 3, 3, 3); ``J_4`` (N, 3) = e4^T;
    ``J_Cri``, ``J_Cui`` (N, 3, 3, 3), ``J_Cr4`` (N, 3, 3) centroid Jacobians,
    signs as printed. ``Ldot`` (N, 3) = J v_A, ``omega_m`` (N, 3) = J_w v_A,
    ``omega_i`` (N, 3, 3) = J_wi v_A, ``ldot4`` (N,) = J_4 v_A.
    ``Jdot``, ``Jdot_w``, ``Jdot_wi``, ``Jdot_4``, ``Jdot_Cri``, ``Jdot_Cui``,
    ``Jdot_Cr4``: exact time derivatives of those expressions (shapes as the
    Jacobians); ``Jdot_v`` (N, 3), ``Jdot_w_v`` (N, 3), ``Jdot_wi_v`` (N, 3, 3),
    ``Jdot_4_v`` (N,), ``Jdot_Cri_v``, ``Jdot_Cui_v`` (N, 3, 3), ``Jdot_Cr4_v`` (N, 3):
    the same applied to v_A. ``Lddot`` (N, 3) = J vdot_A + Jdot v_A.
    Exact-motion helpers: ``omega_m_exact`` (N, 3) = alphadot X + betadot v (the
    universal joint's true platform angular velocity), ``Ldot_exact`` (N, 3) = dl_i/dt.

    Per UPS leg (Eqs. 22-24), all (N, 3, 3, 3) matrices or (N, 3, 3) vectors:
    ``K`` (N, 3) K_i, ``I_i`` (N, 3, 3, 3) ^B I_li + ^B I_ui, ``M_i``, ``C_i``,
    ``C_i_v`` = C_i v_A, ``G_i``, ``tau_fi``, ``tau_i`` = M_i vdot + C_i v + G_i + tau_fi
    (Eq. 24), ``F_ai`` = F_nut,i e_i - tau_i (force of leg i on the platform),
    ``F_ai_axial`` = e_i e_i^T F_ai (needs F), ``F_ai_normal`` = (E3 - e_i e_i^T) F_ai
    = -(E3 - e_i e_i^T) tau_i (defined without F).

    Platform + UP leg (Eq. 25): ``I_p`` (N, 3, 3), ``M_m``, ``C_m`` (N, 3, 3),
    ``C_m_v``, ``G_m``, ``tau_fm``, ``E_m`` (N, 3); ``P`` (N, 3, 3, 3) P_i.

    Assembly (Eqs. 26-27): ``S`` (N, 3, 3) column i = P_i e_i, ``M``, ``C`` (N, 3, 3),
    ``C_v``, ``G``, ``tau_f``, ``E`` (N, 3), ``M_s`` (3, 3) = diag(M_si).
    ``rhs`` (N, 3) = M vdot + C v + G + tau_f + E; ``rhs_e4`` (N,) = e4^T rhs (zero up to
    rounding: Eq. 27 is consistent); ``S_null`` (N, 3) unit right singular vector of
    the smallest singular value of S (its null direction when rank S = 2: the leg-force
    combination Eq. 27 cannot see). ``F`` (N, 3) driving forces
    solving S F = rhs (NaN where S is singular); ``F_nut`` (N, 3) = F - M_s Lddot,
    the axial force the screw nut applies to the rod (the reading of F_i in Eq. 24
    under which Eqs. 24-25 assemble into Eq. 27 with its S M_s J term).

    Joint space (Eqs. 32-33): ``M_CI`` (N, 3, 3) = J^-T M J^-1 (units kg m, since the
    printed M maps vdot_A to the moment-like left side of Eq. 25); ``lambda_`` (N, 3);
    ``MCI`` (N, 3) = ln(lambda + 1).

    Reactions (reconstructed, see :func:`evaluate_published`): ``F_bi``, ``F_nci``
    (N, 3, 3), ``F_B`` (N, 3). ``friction`` (:class:`FrictionTerms` or None).

    Definedness: ``S_rank``, ``M_rank``, ``J_rank`` (N,) numerical ranks
    (tolerance RANK_RTOL); ``S_cond``, ``M_cond``, ``J_cond`` (N,); ``F_defined``,
    ``tau_defined``, ``friction_defined``, ``M_CI_defined`` (N,) bool;
    ``friction_iterations`` (N,) int; ``diagnostics`` list of strings.
    """

    r_A: np.ndarray
    v_A: np.ndarray
    vdot_A: np.ndarray
    F_w: np.ndarray
    M_w: np.ndarray
    pose: Pose
    # kinematics
    J: np.ndarray
    J_w: np.ndarray
    J_wi: np.ndarray
    J_4: np.ndarray
    J_Cri: np.ndarray
    J_Cui: np.ndarray
    J_Cr4: np.ndarray
    Ldot: np.ndarray
    ldot4: np.ndarray
    omega_m: np.ndarray
    omega_i: np.ndarray
    Jdot: np.ndarray
    Jdot_w: np.ndarray
    Jdot_wi: np.ndarray
    Jdot_4: np.ndarray
    Jdot_Cri: np.ndarray
    Jdot_Cui: np.ndarray
    Jdot_Cr4: np.ndarray
    Jdot_v: np.ndarray
    Jdot_w_v: np.ndarray
    Jdot_wi_v: np.ndarray
    Jdot_4_v: np.ndarray
    Jdot_Cri_v: np.ndarray
    Jdot_Cui_v: np.ndarray
    Jdot_Cr4_v: np.ndarray
    Lddot: np.ndarray
    omega_m_exact: np.ndarray
    Ldot_exact: np.ndarray
    # legs
    K: np.ndarray
    I_i: np.ndarray
    M_i: np.ndarray
    C_i: np.ndarray
    C_i_v: np.ndarray
    G_i: np.ndarray
    tau_fi: np.ndarray
    tau_i: np.ndarray
    F_ai: np.ndarray
    F_ai_axial: np.ndarray
    F_ai_normal: np.ndarray
    # platform + UP leg
    I_p: np.ndarray
    M_m: np.ndarray
    C_m: np.ndarray
    C_m_v: np.ndarray
    G_m: np.ndarray
    tau_fm: np.ndarray
    E_m: np.ndarray
    P: np.ndarray
    # assembly
    S: np.ndarray
    M: np.ndarray
    C: np.ndarray
    C_v: np.ndarray
    G: np.ndarray
    tau_f: np.ndarray
    E: np.ndarray
    M_s: np.ndarray
    rhs: np.ndarray
    rhs_e4: np.ndarray
    S_null: np.ndarray
    F: np.ndarray
    F_nut: np.ndarray
    # joint space
    M_CI: np.ndarray
    lambda_: np.ndarray
    MCI: np.ndarray
    # reactions and friction
    F_bi: np.ndarray
    F_nci: np.ndarray
    F_B: np.ndarray
    friction: FrictionTerms | None
    # definedness
    S_rank: np.ndarray
    S_cond: np.ndarray
    M_rank: np.ndarray
    M_cond: np.ndarray
    J_rank: np.ndarray
    J_cond: np.ndarray
    F_defined: np.ndarray
    tau_defined: np.ndarray
    friction_defined: np.ndarray
    M_CI_defined: np.ndarray
    friction_iterations: np.ndarray
    diagnostics: list = field(default_factory=list)

    @property
    def n(self) -> int:
        """Number of states N."""
        return self.r_A.shape[0]

    @property
    def J_i(self) -> np.ndarray:
        """Rows J_i of J, (N, 3, 3) with leg in axis 1 (same array as ``J``)."""
        return self.J

    @property
    def lam(self) -> np.ndarray:
        """Alias of ``lambda_`` (Eq. 33)."""
        return self.lambda_


@dataclass(frozen=True)
class CanonicalForm:
    """Actuator-space form tau = A vdot_A + b (docs/mechanism.md section 7), published variant.

    ``A`` (N, 3, 3) = S^-1 M, ``b`` (N, 3) = S^-1 (C v + G + tau_f + E), N; NaN where
    S is singular (``defined`` False); ``diagnostics`` says why.
    """

    A: np.ndarray
    b: np.ndarray
    defined: np.ndarray
    diagnostics: list


def fixed_point(step, x0: np.ndarray, active: np.ndarray, *, atol: float = FRICTION_ATOL,
                rtol: float = FRICTION_RTOL, max_iter: int = FRICTION_MAX_ITER):
    """Row-wise fixed-point iteration x <- step(x, active) for rows where ``active``.

    ``x0`` (N, k); ``step(x, active)`` returns the next iterate (N, k) (rows outside
    ``active`` are ignored). A row converges when max|x_new - x| <= atol + rtol
    max|x_new|; a row whose iterate is not finite stops, unconverged.
    Returns (x (N, k), iterations (N,) int, converged (N,) bool).
    """
    x = np.array(x0, dtype=float)
    act = np.array(active, dtype=bool)
    iters = np.zeros(x.shape[0], dtype=int)
    conv = np.zeros(x.shape[0], dtype=bool)
    for it in range(1, max_iter + 1):
        if not np.any(act):
            break
        xn = step(x, act.copy())
        with np.errstate(invalid="ignore"):
            d = np.max(np.abs(xn - x), axis=1)
            tol = atol + rtol * np.max(np.abs(xn), axis=1)
        x[act] = xn[act]
        iters[act] = it
        done = act & (d <= tol)
        conv |= done
        act &= ~done & np.isfinite(d)
    return x, iters, conv


def _solve_masked(S: np.ndarray, rhs: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """x = S^-1 rhs where ``mask``, NaN elsewhere; rhs (N, 3)."""
    out = np.full(rhs.shape, np.nan)
    if np.any(mask):
        r = rhs[mask]
        out[mask] = np.linalg.solve(S[mask], r[..., None])[..., 0]
    return out


def _ranks(ranks) -> str:
    """The distinct numerical ranks of a batch as text: "2", or "1 to 2" (a diagnostic's wording)."""
    r = sorted(set(int(x) for x in ranks))
    return str(r[0]) if len(r) == 1 else f"{r[0]} to {r[-1]}"


def _range(x: np.ndarray) -> str:
    x = np.asarray(x, dtype=float)
    return f"{np.nanmin(x):.3g}..{np.nanmax(x):.3g}" if np.any(np.isfinite(x)) else "nan"


def evaluate_published(params: MechanismParams, r_A, v_A, vdot_A, *, friction: bool = False,
                       wrench=None, check_workspace: bool = True,
                       spherical_frame: str = "omega_i") -> PublishedResult:
    """Evaluate the printed model [Guo2022, docs/mechanism.md section 5] at N states.

    Parameters
    ----------
    params : MechanismParams
    r_A, v_A, vdot_A : array (N, 3)
        Position (m), velocity (m/s), acceleration (m/s^2) of A in {B}.
    friction : bool
        Include joint friction (Eqs. 28-30). Off: every friction term is zero.
        On: viscous parts are always evaluated; Coulomb parts need the reaction
        forces, which come from the driving forces of Eq. 27 and are undefined
        (NaN) wherever S is singular, which for this mechanism is every state. Where
        S is regular the reactions and friction are found by fixed-point iteration,
        stopping when max|dF| <= FRICTION_ATOL + FRICTION_RTOL max|F| (at most
        FRICTION_MAX_ITER iterations; not converged -> undefined and reported).
    wrench : None or (F_w, M_w)
        External force (N) and moment (N m) on the platform at A, each (N, 3), in
        {B} (Eq. 25 E_m); default zero.
    check_workspace : bool
        Raise :class:`urdf.errors.WorkspaceError` outside Eq. (34).
    spherical_frame : "omega_i" (as printed) or "relative"
        Angular velocity used for spherical-joint friction (see :func:`friction_terms`).

    Reaction forces (the printed model's own equations, reconstructed):
    F_ai = F_nut,i e_i - tau_i (Eq. 24); rod: F_ci = m_l a_Cri - m_l g + F_ai is the
    force of the cylinder/nut on the rod, F^n_ci = (E3 - e_i e_i^T) F_ci its part
    normal to e_i; whole leg: F_bi = m_l a_Cri + m_u a_Cui - (m_l + m_u) g + F_ai the
    universal-joint force on the cylinder; platform + UP leg: F_B = m vdot_A +
    m_c a_Cr4 - (m + m_c) g - F_w - sum_i F_ai. Centroid accelerations use the printed
    Jacobians: a_Cx = J_Cx vdot_A + Jdot_Cx v_A.

    Raises
    ------
    InputShapeError
        An input is not (N, 3) or not finite.
    WorkspaceError
        (with ``check_workspace``) a pose violates Eq. (34); names the leg.
    SingularPoseError
        |r_A| = 0, a leg of zero length, or J singular by the shared rule
        (:func:`urdf.workspace.check_actuator_jacobian`).
    """
    p = params
    r_A = as_states("r_A", r_A)
    N = r_A.shape[0]
    v = as_states("v_A", v_A, N)
    vd = as_states("vdot_A", vdot_A, N)
    if wrench is None:
        F_w, M_w = np.zeros((N, 3)), np.zeros((N, 3))
    else:
        try:
            F_w, M_w = wrench
        except (TypeError, ValueError) as exc:
            raise InputShapeError("wrench: must be None or a pair (F_w, M_w) of (N, 3) arrays") from exc
        F_w, M_w = as_states("wrench F_w", F_w, N), as_states("wrench M_w", M_w, N)
    if spherical_frame not in ("omega_i", "relative"):
        raise InputShapeError(f"spherical_frame = {spherical_frame!r}: must be 'omega_i' or 'relative'")
    ps = pose(p, r_A, check_workspace=check_workspace)
    k = _kinematics(p, ps, v)
    check_actuator_jacobian(k.J, r_A)  # the singularity rule every model applies (input check, not Eq.)
    g = p.g
    e, L, R_leg = ps.e, ps.L, ps.R_leg
    ex, e4x = k.e_cross, k.e4_cross
    e4x2 = e4x @ e4x
    ex2 = ex @ ex
    L_ = L[..., None, None]
    vl = v[:, None, :]

    # ---- per UPS leg, Eqs. 22-24
    I_i = R_leg @ (p.inertia("I_l") + p.inertia("I_u")) @ _T(R_leg)  # ^B I_li + ^B I_ui (Eqs. 21-23)
    K = (L - p.l_r1) ** 2 * p.m_l + p.l_u2**2 * p.m_u  # K_i (Eq. 23)
    K_ = K[..., None, None]
    exJwi = ex @ k.J_wi
    exJdwi = ex @ k.Jdot_wi
    # M_i = m_l e_i J_i - (1/l_i){I_i e_i_cross J_wi + K_i e_i_cross J_wi}    (Eq. 24, from 22-23)
    M_i = p.m_l * _outer(e, k.J) - (I_i @ exJwi + K_ * exJwi) / L_
    Jwiv = k.omega_i  # J_wi v_A
    Jiv = k.Ldot  # J_i v_A
    # C_i (Eq. 24, from 22-23) = -[m_l (l_i-l_r1) e_i v^T J_wi^T J_wi - m_l e_i Jdot_i - (1/l_i){I_i e_i_cross Jdot_wi
    #        + K_i e_i_cross Jdot_wi + (J_wi v) e_i^T I_i J_wi + 2 (l_i-l_r1) m_l (J_i v) e_i_cross J_wi}]
    brace = (I_i @ exJdwi + K_ * exJdwi + _outer(Jwiv, e) @ I_i @ k.J_wi
             + (2.0 * (L - p.l_r1) * p.m_l * Jiv)[..., None, None] * exJwi)
    C_i = -(p.m_l * (L - p.l_r1)[..., None, None] * _outer(e, _mv(_T(k.J_wi), Jwiv))
            - p.m_l * _outer(e, k.Jdot) - brace / L_)
    C_i_v = _mv(C_i, vl)
    # G_i (Eq. 24, from 22-23) = -(1/l_i)[l_u2 m_u - (l_i - l_r1) m_l] e_i_cross^2 g - m_l e_i e_i^T g
    G_i = (-((p.l_u2 * p.m_u - (L - p.l_r1) * p.m_l) / L)[..., None] * _mv(ex2, g)
           - p.m_l * e * _dot(e, g)[..., None])

    # ---- platform + UP leg, Eq. 25
    R = ps.R
    I_p = R @ (p.inertia("I_m") + p.inertia("I_c")) @ _T(R)  # ^B I_m + ^B I_c (Eq. 25)
    l4 = ps.l4
    lc2 = l4 - p.l_m - p.l_c1  # l_c2: UP-leg centroid to B (Eqs. 10, 25)
    # Eq. 25: M_m = e4_cross I_p J_w + (l4 - l_m) m e4_cross^2 + l_c2 m_c e4_cross^2 J_Cr4
    M_m = (e4x @ I_p @ k.J_w + ((l4 - p.l_m) * p.m)[:, None, None] * e4x2
           + (lc2 * p.m_c)[:, None, None] * (e4x2 @ k.J_Cr4))
    # Eq. 25: C_m = e4_cross I_p Jdot_w + e4_cross (J_w v)_cross I_p J_w + l_c2 m_c e4_cross^2 Jdot_Cr4
    C_m = (e4x @ I_p @ k.Jdot_w + e4x @ skew(k.omega_m) @ I_p @ k.J_w
           + (lc2 * p.m_c)[:, None, None] * (e4x2 @ k.Jdot_Cr4))
    C_m_v = _mv(C_m, v)
    # Eq. 25: G_m = -(l4 - l_m) m e4_cross^2 g - l_c2 m_c e4_cross^2 g;
    # E_m = -(l4 - l_m) e4_cross^2 F_w - e4_cross M_w
    G_m = -((l4 - p.l_m) * p.m)[:, None] * _mv(e4x2, g) - (lc2 * p.m_c)[:, None] * _mv(e4x2, g)
    E_m = -(l4 - p.l_m)[:, None] * _mv(e4x2, F_w) - _mv(e4x, M_w)
    P = k.P

    # ---- assembly, Eqs. 26-27
    S = np.einsum("nijk,nik->nji", P, e)  # Eq. 27: S = [P_1 e_1, P_2 e_2, P_3 e_3]
    M_s = p.M_s * np.eye(3)
    # Eq. 26: M = M_m + sum P_i M_i + S M_s J;  C = C_m + sum P_i C_i + S M_s Jdot (reading note)
    M = M_m + np.einsum("nijk,nikl->njl", P, M_i) + S @ M_s @ k.J
    C = C_m + np.einsum("nijk,nikl->njl", P, C_i) + S @ M_s @ k.Jdot
    C_v = _mv(C, v)
    G = G_m + np.einsum("nijk,nik->nj", P, G_i)  # Eq. 26
    E = E_m  # Eq. 26
    Lddot = _mv(k.J, vd) + _mv(k.Jdot, v)

    S_rank, S_cond, _ = numerical_rank(S)
    S_null = np.linalg.svd(S)[2][:, -1, :]  # right singular vector of the smallest singular value
    M_rank, M_cond, _ = numerical_rank(M)
    J_rank, J_cond, _ = numerical_rank(k.J)
    F_def = S_rank == 3
    J_def = J_rank == 3

    # ---- joint space, Eqs. 32-33
    M_CI = np.full((N, 3, 3), np.nan)
    if np.any(J_def):
        Jinv = np.linalg.inv(k.J[J_def])
        M_CI[J_def] = _T(Jinv) @ M[J_def] @ Jinv  # Eq. 32: M_CI = J^-T M J^-1
    diag = np.abs(np.diagonal(M_CI, axis1=1, axis2=2))
    off = np.abs(M_CI).sum(axis=2) - diag
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(diag > 0, off / (2.0 * diag), np.nan)  # Eq. 33
    MCI = np.log(lam + 1.0)  # Eq. 33: MCI_i = ln(lambda_i + 1)
    M_CI_def = J_def & np.all(diag > 0, axis=1)

    # ---- driving forces, reactions, friction
    a_Cri = _mv(k.J_Cri, vd[:, None, :]) + _mv(k.Jdot_Cri, vl)
    a_Cui = _mv(k.J_Cui, vd[:, None, :]) + _mv(k.Jdot_Cui, vl)
    a_Cr4 = _mv(k.J_Cr4, vd) + _mv(k.Jdot_Cr4, v)
    base_i = _mv(M_i, vd[:, None, :]) + C_i_v + G_i  # tau_i without friction
    rhs0 = _mv(M, vd) + C_v + G + E  # Eq. 27 right side without tau_f

    def reactions(F, tau_fi):
        tau_i = base_i + tau_fi
        F_nut = F - _mv(M_s, Lddot)
        F_ai = F_nut[..., None] * e - tau_i
        F_ci = p.m_l * a_Cri - p.m_l * g + F_ai
        F_nci = F_ci - e * _dot(e, F_ci)[..., None]
        F_bi = p.m_l * a_Cri + p.m_u * a_Cui - (p.m_l + p.m_u) * g + F_ai
        F_B = p.m * vd + p.m_c * a_Cr4 - (p.m + p.m_c) * g - F_w - F_ai.sum(axis=1)
        return tau_i, F_nut, F_ai, F_nci, F_bi, F_B

    diagnostics: list[str] = []
    iters = np.zeros(N, dtype=int)
    if not friction:
        fr = None
        tau_fi = np.zeros((N, 3, 3))
        tau_fm = np.zeros((N, 3))
        tau_f = np.zeros((N, 3))
        F = _solve_masked(S, rhs0, F_def)
        tau_i, F_nut, F_ai, F_nci, F_bi, F_B = reactions(F, tau_fi)
        fr_def = np.ones(N, dtype=bool)
    else:
        def friction_at(F_k, tau_fi_k):
            _, _, F_ai_k, F_nci_k, F_bi_k, F_B_k = reactions(F_k, tau_fi_k)
            return friction_terms(p, k, F_ai=F_ai_k, F_bi=F_bi_k, F_nci=F_nci_k, F_B=F_B_k,
                                  spherical_frame=spherical_frame)

        # reactions unknown: viscous parts exact, Coulomb parts NaN unless their direction factor is 0
        fr = friction_at(np.full((N, 3), np.nan), np.full((N, 3, 3), np.nan))
        F = np.full((N, 3), np.nan)
        if np.any(F_def):
            # state x = (F, tau_fi) (N, 12), both in N; start from the viscous-only solution
            x0 = np.concatenate([_solve_masked(S, rhs0 + fr.tau_f_viscous, F_def),
                                 fr.tau_fi_viscous.reshape(N, 9)], axis=1)

            def step(x, act):
                fr_k = friction_at(x[:, :3], x[:, 3:].reshape(N, 3, 3))
                F_k = _solve_masked(S, rhs0 + fr_k.tau_f, act & np.all(np.isfinite(fr_k.tau_f), axis=1))
                return np.concatenate([F_k, fr_k.tau_fi.reshape(N, 9)], axis=1)

            x, iters, conv = fixed_point(step, x0, F_def)
            F = np.where(conv[:, None], x[:, :3], np.nan)
            fr_conv = friction_at(F, x[:, 3:].reshape(N, 3, 3))
            fr = FrictionTerms(**{f: np.where(conv.reshape((N,) + (1,) * (getattr(fr, f).ndim - 1)),
                                              getattr(fr_conv, f), getattr(fr, f))
                                  for f in FrictionTerms.__dataclass_fields__})
            if np.any(F_def & ~conv):
                diagnostics.append(
                    f"friction fixed-point iteration did not converge in {FRICTION_MAX_ITER} iterations "
                    f"at {int((F_def & ~conv).sum())}/{N} states: friction and driving forces "
                    "undefined (NaN)")
            if np.any(conv):
                diagnostics.append(
                    f"friction fixed-point iteration converged (tol {FRICTION_ATOL:g} N + "
                    f"{FRICTION_RTOL:g} max|x|) in {_range(iters[conv])} iterations")
        fr_def = np.all(np.isfinite(fr.tau_f), axis=1) & np.all(np.isfinite(fr.tau_fi), axis=(1, 2))
        tau_fi, tau_fm, tau_f = fr.tau_fi, fr.tau_fm, fr.tau_f
        tau_i, F_nut, F_ai, F_nci, F_bi, F_B = reactions(F, tau_fi)
        if np.any(~fr_def):
            diagnostics.append(
                f"friction (Eqs. 28-30): Coulomb terms need the reaction forces ||F_ai||, ||F_bi||, "
                f"||F^n_ci||, ||F_B||, which follow from the driving forces of Eq. 27; undefined at "
                f"{int((~fr_def).sum())}/{N} states (S singular there, or no convergence), so tau_fi, "
                f"tau_fm, tau_f, tau_i, F_ai and the reactions are NaN there. The viscous parts "
                f"(friction.*_viscous) are defined everywhere.")

    rhs = rhs0 + tau_f
    rhs_e4 = _dot(ps.e4, rhs)
    tau_def = np.all(np.isfinite(tau_i), axis=(1, 2))
    F_ai_axial = e * _dot(e, F_ai)[..., None]
    F_ai_normal = -(tau_i - e * _dot(e, tau_i)[..., None])  # = (E3 - e e^T) F_ai, no F needed

    # ---- diagnostics
    e4 = ps.e4
    with np.errstate(invalid="ignore", divide="ignore"):
        e4S = np.linalg.norm(_row(e4, S), axis=1) / np.linalg.norm(S, axis=(1, 2))
        e4M = np.linalg.norm(_row(e4, M), axis=1) / np.linalg.norm(M, axis=(1, 2))
    n_sing = int((~F_def).sum())
    if n_sing:
        diagnostics.append(
            f"S (Eq. 27): numerical rank {_ranks(S_rank[~F_def])} of 3 at {n_sing}/{N} states (singular values "
            f"<= {RANK_RTOL:g} sigma_max discarded), condition number {_range(S_cond[~F_def])}; "
            f"||e4^T S||/||S|| = {_range(e4S)}: every column P_i e_i is normal to e4 because "
            f"P_i = e4_cross(a_i_cross + (l4 - l_m) e4_cross). Eq. 27 cannot be solved for the driving "
            f"forces there: F, F_nut, F_ai (axial part), F_bi, F^n_ci, F_B and the canonical form are "
            f"NaN (not patched). The right side is normal to e4 too (|e4^T rhs| / |rhs| = "
            f"{_range(np.abs(_dot(e4, rhs0)) / np.linalg.norm(rhs0, axis=1))} without friction), so "
            f"Eq. 27 is consistent but underdetermined: any F + c S_null solves it; the missing "
            f"equation is the axial (e4) force balance of the platform on the passive UP slide.")
    if np.any(F_def):
        diagnostics.append(f"S regular (rank 3) at {int(F_def.sum())}/{N} states, condition number "
                           f"{_range(S_cond[F_def])}")
    diagnostics.append(
        f"M (Eq. 26): numerical rank {_ranks(M_rank)} of 3, condition number "
        f"{_range(M_cond)}; ||e4^T M||/||M|| = {_range(e4M)} (every column of M^T is normal to e4)")
    if np.any(~J_def):
        diagnostics.append(f"J singular (rank < 3) at {int((~J_def).sum())}/{N} states: M_CI, lambda, "
                           f"MCI are NaN there")
    if np.any(J_def & ~M_CI_def):
        diagnostics.append(f"M_CI has a zero diagonal entry at {int((J_def & ~M_CI_def).sum())} states: "
                           f"lambda (Eq. 33) undefined (NaN) there")

    return PublishedResult(
        r_A=r_A, v_A=v, vdot_A=vd, F_w=F_w, M_w=M_w, pose=ps,
        J=k.J, J_w=k.J_w, J_wi=k.J_wi, J_4=k.J_4, J_Cri=k.J_Cri, J_Cui=k.J_Cui, J_Cr4=k.J_Cr4,
        Ldot=k.Ldot, ldot4=_dot(k.J_4, v), omega_m=k.omega_m, omega_i=k.omega_i,
        Jdot=k.Jdot, Jdot_w=k.Jdot_w, Jdot_wi=k.Jdot_wi, Jdot_4=k.Jdot_4, Jdot_Cri=k.Jdot_Cri,
        Jdot_Cui=k.Jdot_Cui, Jdot_Cr4=k.Jdot_Cr4, Jdot_v=_mv(k.Jdot, v), Jdot_w_v=_mv(k.Jdot_w, v),
        Jdot_wi_v=_mv(k.Jdot_wi, vl), Jdot_4_v=_dot(k.Jdot_4, v), Jdot_Cri_v=_mv(k.Jdot_Cri, vl),
        Jdot_Cui_v=_mv(k.Jdot_Cui, vl), Jdot_Cr4_v=_mv(k.Jdot_Cr4, v), Lddot=Lddot,
        omega_m_exact=k.omega_m_exact, Ldot_exact=k.Ldot_exact,
        K=K, I_i=I_i, M_i=M_i, C_i=C_i, C_i_v=C_i_v, G_i=G_i, tau_fi=tau_fi, tau_i=tau_i,
        F_ai=F_ai, F_ai_axial=F_ai_axial, F_ai_normal=F_ai_normal,
        I_p=I_p, M_m=M_m, C_m=C_m, C_m_v=C_m_v, G_m=G_m, tau_fm=tau_fm, E_m=E_m, P=P,
        S=S, M=M, C=C, C_v=C_v, G=G, tau_f=tau_f, E=E, M_s=M_s, rhs=rhs, rhs_e4=rhs_e4, S_null=S_null,
        F=F, F_nut=F_nut,
        M_CI=M_CI, lambda_=lam, MCI=MCI, F_bi=F_bi, F_nci=F_nci, F_B=F_B, friction=fr,
        S_rank=S_rank, S_cond=S_cond, M_rank=M_rank, M_cond=M_cond, J_rank=J_rank, J_cond=J_cond,
        F_defined=F_def, tau_defined=tau_def, friction_defined=fr_def, M_CI_defined=M_CI_def,
        friction_iterations=iters, diagnostics=diagnostics,
    )


def to_canonical(result: PublishedResult) -> CanonicalForm:
    """Canonical actuator-space form tau = A vdot_A + b of a published result.

    A = S^-1 M, b = S^-1 (C v_A + G + tau_f + E) (docs/mechanism.md section 7); NaN where S is
    singular (all states of the default mechanism: rank S <= 2) or tau_f undefined.
    """
    r = result
    N = r.n
    defined = r.F_defined.copy()
    A = np.full((N, 3, 3), np.nan)
    if np.any(defined):
        A[defined] = np.linalg.solve(r.S[defined], r.M[defined])
    b_rhs = r.C_v + r.G + r.tau_f + r.E
    b_def = defined & np.all(np.isfinite(b_rhs), axis=1)
    b = _solve_masked(r.S, b_rhs, b_def)
    diags = []
    if np.any(~defined):
        diags.append(f"canonical form undefined at {int((~defined).sum())}/{N} states: S singular "
                     f"(rank {_ranks(r.S_rank[~defined])} of 3), A = S^-1 M and "
                     f"b = S^-1 (C v + G + tau_f + E) are NaN there")
    if np.any(defined & ~b_def):
        diags.append(f"b undefined at {int((defined & ~b_def).sum())}/{N} states: tau_f undefined (friction)")
    return CanonicalForm(A=A, b=b, defined=defined & b_def, diagnostics=diags)

