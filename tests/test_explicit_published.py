"""Tests of explicit.pkm_3ups_up.published: the explicit model of [Guo2022] as printed (docs/mechanism.md section 5).

Expected values come from finite differences of the exact position maps, from
symmetry, from linear algebra, or from hand formulas, never from this code's output.
Tests named ``*_finding`` assert a measured disagreement of the printed model
(a result to report, not a bug to fix).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from explicit.pkm_3ups_up.geometry import pose, rot_z
from explicit.pkm_3ups_up.published import (
    PublishedResult,
    evaluate_published,
    fixed_point,
    friction_terms,
    to_canonical,
)
from urdf.errors import InputShapeError, WorkspaceError
from urdf.pkm_3ups_up.params import default_params

P = default_params()
H = 1e-6  # FD step, s (positions move by H * |v| ~ 1e-7 m)


def circle_states(t):
    """Eq. (31): X = 0.3 cos(wt), Y = 0.3 sin(wt), Z = 1.3 m, w = 0.4 pi rad/s."""
    w = 0.4 * math.pi
    t = np.asarray(t, dtype=float)
    c, s, z = np.cos(w * t), np.sin(w * t), np.zeros_like(t)
    r = np.stack([0.3 * c, 0.3 * s, z + 1.3], axis=1)
    v = np.stack([-0.3 * w * s, 0.3 * w * c, z], axis=1)
    a = np.stack([-0.3 * w * w * c, -0.3 * w * w * s, z], axis=1)
    return r, v, a


def random_states(n, seed=1):
    rng = np.random.default_rng(seed)
    r = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), rng.uniform(1.15, 1.45, n)])
    return r, 0.2 * rng.normal(size=(n, 3)), rng.normal(size=(n, 3))


def states():
    rc, vc, ac = circle_states(np.linspace(0.0, 5.0, 7))
    rr, vr, ar = random_states(12)
    return np.vstack([rc, rr]), np.vstack([vc, vr]), np.vstack([ac, ar])


R0, V0, A0 = states()
RES = evaluate_published(P, R0, V0, A0)


def mv(A, x):
    return np.einsum("...ij,...j->...i", A, x)


def rel(x, y):
    return np.max(np.abs(x - y)) / np.max(np.abs(y))


def fd_pose(r, v):
    """Central differences of the exact position maps along r + s v, d/ds at s = 0."""
    pp, pm = pose(P, r + H * v), pose(P, r - H * v)
    return pp, pm, lambda name: (getattr(pp, name) - getattr(pm, name)) / (2 * H)


def dropped_spin_velocity(r, v):
    """Velocity of A_i relative to A from the platform spin the paper drops, (N, 3, 3).

    The exact platform angular velocity (universal joint) is alphadot X + betadot v;
    its e4 component is s = alphadot sin(beta) (docs/mechanism.md section 2), the zero-spin model of
    Eq. 4 sets it to 0. alphadot by finite differences of the exact inverse map.
    """
    ps = pose(P, r)
    _, _, d = fd_pose(r, v)
    s = d("alpha") * np.sin(ps.beta)
    return s[:, None, None] * np.cross(ps.e4[:, None, :], ps.a), ps


# --------------------------------------------------------------- kinematics vs FD
def test_J_w_matches_fd_of_platform_normal():
    # de4/dt = omega x e4 holds for any omega with the right normal part; the printed
    # zero-spin J_w = e4_cross / l4 must reproduce it exactly
    _, _, d = fd_pose(R0, V0)
    pred = np.cross(RES.omega_m, RES.pose.e4)
    assert np.max(np.abs(pred - d("e4"))) < 1e-8
    # and it has no component along e4 (zero spin, Eq. 4)
    assert np.max(np.abs(np.einsum("ni,ni->n", RES.omega_m, RES.pose.e4))) < 1e-15


def test_J_4_matches_fd_of_up_length():
    _, _, d = fd_pose(R0, V0)
    assert np.max(np.abs(RES.ldot4 - d("l4"))) < 1e-8


def test_J_vs_fd_of_leg_lengths_finding():
    """J_i = e_i^T (E3 - a_i_cross J_w) misses the platform spin about e4.

    Finding: J v_A differs from dL/dt of the exact maps; the difference is exactly
    e_i . (s e4 x a_i), the length rate due to the dropped spin s = alphadot sin beta.
    """
    _, _, d = fd_pose(R0, V0)
    dL = d("L")
    err = rel(RES.Ldot, dL)
    assert 1e-6 < err < 1e-3, f"relative disagreement J v vs FD: {err:.3g}"
    delta, ps = dropped_spin_velocity(R0, V0)
    corrected = RES.Ldot + np.einsum("nij,nij->ni", ps.e, delta)
    assert np.max(np.abs(corrected - dL)) < 1e-8
    # the exact rate the model also exposes
    assert np.max(np.abs(RES.Ldot_exact - dL)) < 1e-8


def test_J_wi_vs_fd_of_leg_direction_finding():
    """edot_i = omega_i x e_i with omega_i = J_wi v_A, up to the dropped platform spin."""
    _, _, d = fd_pose(R0, V0)
    de = d("e")
    pred = np.cross(RES.omega_i, RES.pose.e)
    err = rel(pred, de)
    assert 1e-4 < err < 0.05, f"relative disagreement J_wi vs FD: {err:.3g}"
    delta, ps = dropped_spin_velocity(R0, V0)
    dn = delta - ps.e * np.einsum("nij,nij->ni", ps.e, delta)[..., None]
    assert np.max(np.abs(pred + dn / ps.L[..., None] - de)) < 1e-8
    # printed omega_i is normal to e_i (zero spin of the leg)
    assert np.max(np.abs(np.einsum("nij,nij->ni", RES.omega_i, ps.e))) < 1e-15


def _spin_correction_on_edot(r, v):
    delta, ps = dropped_spin_velocity(r, v)
    de_al = np.einsum("nij,nij->ni", ps.e, delta)
    dn = delta - ps.e * de_al[..., None]
    return de_al, dn / ps.L[..., None], ps


def test_J_Cri_matches_fd_of_rod_centroid():
    _, _, d = fd_pose(R0, V0)
    dc = d("c_rod")
    pred = mv(RES.J_Cri, V0[:, None, :])
    dl, de, ps = _spin_correction_on_edot(R0, V0)
    corr = dl[..., None] * ps.e + (ps.L - P.l_r1)[..., None] * de
    assert np.max(np.abs(pred + corr - dc)) < 1e-8


@pytest.mark.xfail(strict=True, reason="printed J_Cui = +l_u2 e_i_cross J_wi has the wrong sign "
                   "(cylinder centroid velocity is l_u2 omega_i x e_i = -l_u2 e_i_cross J_wi v_A)")
def test_J_Cui_matches_fd_of_cylinder_centroid():
    _, _, d = fd_pose(R0, V0)
    assert rel(mv(RES.J_Cui, V0[:, None, :]), d("c_cyl")) < 0.05


def test_J_Cui_printed_sign_finding():
    _, _, d = fd_pose(R0, V0)
    dc = d("c_cyl")
    pred = mv(RES.J_Cui, V0[:, None, :])
    err = rel(pred, dc)
    assert 1.9 < err < 2.1, f"J_Cui v vs FD: relative disagreement {err:.3g} (2 = opposite sign)"
    # it is exactly the negative, once the dropped spin is accounted for
    _, de, _ = _spin_correction_on_edot(R0, V0)
    assert np.max(np.abs(-pred + P.l_u2 * de - dc)) < 1e-8


@pytest.mark.xfail(strict=True, reason="printed J_Cr4 = e4 J4 - (l_c2/l4)(E3 - e4 e4^T): the normal "
                   "part has the wrong sign (UP-leg centroid (l4 - l_m - l_c1) e4 moves with +l_c2/l4)")
def test_J_Cr4_matches_fd_of_up_centroid():
    _, _, d = fd_pose(R0, V0)
    assert rel(mv(RES.J_Cr4, V0), d("c_up")) < 0.05


def test_J_Cr4_printed_sign_finding():
    _, _, d = fd_pose(R0, V0)
    dc = d("c_up")
    pred = mv(RES.J_Cr4, V0)
    e4 = RES.pose.e4
    ax = lambda x: e4 * np.einsum("ni,ni->n", e4, x)[:, None]  # noqa: E731
    # axial part right, normal part opposite
    assert np.max(np.abs(ax(pred) - ax(dc))) < 1e-8
    assert np.max(np.abs((pred - ax(pred)) + (dc - ax(dc)))) < 1e-8
    err_n = rel(pred - ax(pred), dc - ax(dc))
    assert 1.99 < err_n < 2.01, f"J_Cr4 v vs FD, normal part: relative disagreement {err_n:.3g}"
    assert rel(pred, dc) > 0.1


JAC_NAMES = ["J", "J_w", "J_wi", "J_4", "J_Cri", "J_Cui", "J_Cr4"]


@pytest.mark.parametrize("name", JAC_NAMES)
def test_Jdot_matches_fd_along_trajectory(name):
    # r(t) = r0 + v t + a t^2 / 2: J(r(t)) depends on the position only, so
    # dJ/dt at t = 0 is the derivative of the printed expression along velocity v
    rp = evaluate_published(P, R0 + H * V0 + 0.5 * H * H * A0, V0 + H * A0, A0)
    rm = evaluate_published(P, R0 - H * V0 + 0.5 * H * H * A0, V0 - H * A0, A0)
    fd = (getattr(rp, name) - getattr(rm, name)) / (2 * H)
    an = getattr(RES, "Jdot" + name[1:])
    assert np.max(np.abs(an - fd)) < 1e-7 * max(1.0, np.max(np.abs(an)))


def test_Jdot_v_terms_and_Lddot():
    rp = evaluate_published(P, R0 + H * V0 + 0.5 * H * H * A0, V0 + H * A0, A0)
    rm = evaluate_published(P, R0 - H * V0 + 0.5 * H * H * A0, V0 - H * A0, A0)
    # Lddot = d/dt (J v_A) along the trajectory
    assert np.max(np.abs(RES.Lddot - (rp.Ldot - rm.Ldot) / (2 * H))) < 1e-7
    # omega_m derivative = J_w vdot + Jdot_w v
    dom = (rp.omega_m - rm.omega_m) / (2 * H)
    assert np.max(np.abs(mv(RES.J_w, A0) + RES.Jdot_w_v - dom)) < 1e-7
    domi = (rp.omega_i - rm.omega_i) / (2 * H)
    assert np.max(np.abs(mv(RES.J_wi, A0[:, None]) + RES.Jdot_wi_v - domi)) < 1e-7
    for name, shape in (("Jdot_v", (3,)), ("Jdot_w_v", (3,)), ("Jdot_wi_v", (3, 3)), ("Jdot_4_v", ()),
                        ("Jdot_Cri_v", (3, 3)), ("Jdot_Cui_v", (3, 3)), ("Jdot_Cr4_v", (3,))):
        assert getattr(RES, name).shape == (len(R0),) + shape


# ------------------------------------------------------------------ batching
def _array_fields(res):
    out = {}
    for f in dataclasses.fields(res):
        v = getattr(res, f.name)
        if isinstance(v, np.ndarray):
            out[f.name] = v
    return out


def test_batch_equals_one_by_one():
    batch = _array_fields(RES)
    for k in range(len(R0)):
        one = _array_fields(evaluate_published(P, R0[k:k + 1], V0[k:k + 1], A0[k:k + 1]))
        for name, arr in batch.items():
            if name == "M_s":
                continue
            np.testing.assert_allclose(one[name][0], arr[k], rtol=1e-12, atol=1e-9, equal_nan=True,
                                       err_msg=f"{name} at state {k}")


def test_result_shapes_and_frozen():
    N = len(R0)
    shapes = {"J": (N, 3, 3), "J_w": (N, 3, 3), "J_wi": (N, 3, 3, 3), "J_4": (N, 3), "J_Cri": (N, 3, 3, 3),
              "J_Cui": (N, 3, 3, 3), "J_Cr4": (N, 3, 3), "M_i": (N, 3, 3, 3), "C_i": (N, 3, 3, 3),
              "C_i_v": (N, 3, 3), "G_i": (N, 3, 3), "tau_i": (N, 3, 3), "F_ai": (N, 3, 3), "M_m": (N, 3, 3),
              "P": (N, 3, 3, 3), "S": (N, 3, 3), "M": (N, 3, 3), "C": (N, 3, 3), "G": (N, 3), "F": (N, 3),
              "M_CI": (N, 3, 3), "lambda_": (N, 3), "MCI": (N, 3), "F_defined": (N,)}
    for name, shape in shapes.items():
        assert getattr(RES, name).shape == shape, name
    with pytest.raises(dataclasses.FrozenInstanceError):
        RES.M = None  # type: ignore[misc]
    assert isinstance(RES, PublishedResult)


# ------------------------------------------------------------------- symmetry
D = np.diag([1.0, -1.0, 1.0])  # mirror about the X-Z plane
SW = [0, 2, 1]  # legs: L1 -> L1, L2 <-> L3
PSW = np.eye(3)[SW]


@pytest.mark.parametrize("u_axis", ["tangential", "radial"])
def test_mirror_symmetry_L2_L3(u_axis):
    """Mirror y -> -y (gravity has gy = 0): L2 and L3 swap.

    Polar vectors transform as D x, pseudo-vectors (angular velocities, moments) as
    -D x, matrices accordingly. Both U-axis conventions are mirror symmetric as sets
    of axes: tangential x_i maps to -x_j, radial x_i to +x_j; the sign flips cancel for
    the diagonal body inertias and for the friction moments.
    """
    assert P.g[1] == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = P.replace(u_axis=u_axis)
    r, v, a = random_states(6, seed=7)
    A = evaluate_published(p, r, v, a, friction=True)
    B = evaluate_published(p, r @ D, v @ D, a @ D, friction=True)
    A0_ = evaluate_published(p, r, v, a)
    B0_ = evaluate_published(p, r @ D, v @ D, a @ D)
    checks = {
        "L": (A.pose.L[:, SW], B.pose.L),
        "J": (PSW @ A.J @ D, B.J),
        "J_w": (-D @ A.J_w @ D, B.J_w),
        "J_wi": ((-D @ A.J_wi @ D)[:, SW], B.J_wi),
        "J_Cri": ((D @ A.J_Cri @ D)[:, SW], B.J_Cri),
        "Jdot_wi": ((-D @ A.Jdot_wi @ D)[:, SW], B.Jdot_wi),
        "I_i": ((D @ A.I_i @ D)[:, SW], B.I_i),
        "M_i": ((D @ A.M_i @ D)[:, SW], B.M_i),
        "C_i_v": ((A.C_i_v @ D)[:, SW], B.C_i_v),
        "G_i": ((A.G_i @ D)[:, SW], B.G_i),
        "tau_i": ((A0_.tau_i @ D)[:, SW], B0_.tau_i),
        "M_m": (D @ A.M_m @ D, B.M_m),
        "S": (D @ A.S @ PSW, B.S),
        "M": (D @ A.M @ D, B.M),
        "C_v": (A.C_v @ D, B.C_v),
        "G": (A.G @ D, B.G),
        "M_CI": (PSW @ A.M_CI @ PSW, B.M_CI),
        "MCI": (A.MCI[:, SW], B.MCI),
        "omega_m_exact": (-A.omega_m_exact @ D, B.omega_m_exact),
        "tau_fi_viscous": ((A.friction.tau_fi_viscous @ D)[:, SW], B.friction.tau_fi_viscous),
        "tau_f_viscous": (A.friction.tau_f_viscous @ D, B.friction.tau_f_viscous),
    }
    for name, (x, y) in checks.items():
        scale = max(np.max(np.abs(y)), 1e-30)
        assert np.max(np.abs(x - y)) <= 1e-12 * scale, name


# ------------------------------------------------------ rank, solvability, M
def test_S_has_rank_two_and_Eq27_is_not_solved():
    N = len(R0)
    assert np.all(RES.S_rank == 2)
    assert np.all(RES.S_cond > 1e12)
    assert not np.any(RES.F_defined)
    assert np.all(np.isnan(RES.F)) and np.all(np.isnan(RES.F_nut))
    # every column of S is normal to e4 ...
    e4 = RES.pose.e4
    assert np.max(np.abs(np.einsum("ni,nij->nj", e4, RES.S))) < 1e-12 * np.max(np.abs(RES.S))
    # ... and so is the right side: consistent, underdetermined, null direction S_null
    assert np.max(np.abs(RES.rhs_e4)) < 1e-10 * np.max(np.abs(RES.rhs))
    assert np.max(np.abs(mv(RES.S, RES.S_null))) < 1e-12 * np.max(np.abs(RES.S))
    text = " ".join(RES.diagnostics)
    assert "S (Eq. 27): numerical rank 2 of 3" in text and f"{N}/{N} states" in text
    assert "cannot be solved" in text
    # what depends on F is NaN, what does not is a number
    for name in ("F_ai", "F_ai_axial", "F_bi", "F_nci", "F_B"):
        assert np.all(np.isnan(getattr(RES, name))), name
    for name in ("F_ai_normal", "tau_i", "M", "C", "G", "S", "M_CI", "MCI", "tau_f"):
        assert np.all(np.isfinite(getattr(RES, name))), name
    assert np.all(RES.tau_defined) and np.all(RES.M_CI_defined)
    can = to_canonical(RES)
    assert not np.any(can.defined) and np.all(np.isnan(can.A)) and np.all(np.isnan(can.b))
    assert "S singular" in can.diagnostics[0]


def test_M_structure_finding():
    """The printed M: rank 2 (e4^T M = 0) and not symmetric (M e4 != 0)."""
    r, v, a = random_states(40, seed=11)
    res = evaluate_published(P, r, v, a)
    M, e4 = res.M, res.pose.e4
    nM = np.linalg.norm(M, axis=(1, 2))
    assert np.all(res.M_rank == 2)
    assert np.max(np.linalg.norm(np.einsum("ni,nij->nj", e4, M), axis=1) / nM) < 1e-13
    Me4 = np.linalg.norm(mv(M, e4), axis=1) / nM
    asym = np.linalg.norm(M - np.swapaxes(M, 1, 2), axis=(1, 2)) / nM
    assert np.median(Me4) > 1e-3 and np.median(asym) > 1e-3, (np.median(Me4), np.median(asym))
    assert "M (Eq. 26): numerical rank 2 of 3" in " ".join(res.diagnostics)


def test_M_CI_eq32_finding():
    """M_CI = J^-T M J^-1 is defined, inherits rank 2 and asymmetry, and is not positive."""
    r, v, a = random_states(40, seed=12)
    res = evaluate_published(P, r, v, a)
    MCI_ = res.M_CI
    assert np.all(np.isfinite(MCI_))
    # Eq. 32 by definition: J^T M_CI J = M
    JT = np.swapaxes(res.J, 1, 2)
    np.testing.assert_allclose(JT @ MCI_ @ res.J, res.M, atol=1e-9 * np.max(np.abs(res.M)))
    n = np.linalg.norm(MCI_, axis=(1, 2))
    assert np.median(np.linalg.norm(MCI_ - np.swapaxes(MCI_, 1, 2), axis=(1, 2)) / n) > 1e-3
    sv = np.linalg.svd(MCI_, compute_uv=False)
    assert np.all(sv[:, 2] < 1e-12 * sv[:, 0])  # singular
    # a joint-space inertia would have a positive diagonal; this one is negative
    assert np.all(np.diagonal(MCI_, axis1=1, axis2=2) < 0)


def test_lambda_and_MCI_eq33():
    r, v, a = random_states(40, seed=13)
    res = evaluate_published(P, r, v, a)
    A = np.abs(res.M_CI)
    d = np.diagonal(A, axis1=1, axis2=2)
    lam = (A.sum(axis=2) - d) / (2 * d)
    np.testing.assert_allclose(res.lambda_, lam, rtol=1e-13)
    np.testing.assert_allclose(res.MCI, np.log(lam + 1.0), rtol=1e-13)
    # the paper's claim lambda in [0, 1] holds here ...
    assert np.all((res.lambda_ >= 0) & (res.lambda_ <= 1))
    # ... but M_CI is singular, so it cannot be strictly diagonally dominant
    # (Levy-Desplanques): max_i lambda_i >= 1/2 at every state
    assert np.all(res.lambda_.max(axis=1) >= 0.5 - 1e-12)


def test_centred_pose_lambda_half_finding():
    """At r_A = (0, 0, z) the 3-fold symmetry makes M_CI circulant; being singular, its
    off-diagonal entries are -1/2 of the diagonal: lambda = 1/2, MCI = ln 1.5 = 0.405 for
    every z (the paper reports a mean MCI "around 0.405" that grows with Z)."""
    z = np.array([1.2, 1.3, 1.4])
    r = np.column_stack([0 * z, 0 * z, z])
    res = evaluate_published(P, r, 0 * r, 0 * r)
    np.testing.assert_allclose(res.lambda_, 0.5, rtol=1e-9)
    np.testing.assert_allclose(res.MCI, math.log(1.5), rtol=1e-9)


# -------------------------------------------------------------------- friction
def test_friction_at_rest_is_zero_and_defined():
    r, _, a = random_states(5, seed=3)
    v = np.zeros_like(r)
    on = evaluate_published(P, r, v, a, friction=True)
    off = evaluate_published(P, r, v, a)
    assert np.all(on.friction_defined) and np.all(on.tau_f == 0.0) and np.all(on.tau_fi == 0.0)
    np.testing.assert_array_equal(on.tau_i, off.tau_i)
    assert off.friction is None and np.all(off.tau_f == 0.0)


def test_friction_undefined_when_moving():
    res = evaluate_published(P, R0, V0, A0, friction=True)
    assert not np.any(res.friction_defined)
    assert np.all(np.isnan(res.tau_f)) and np.all(np.isnan(res.tau_i))
    assert np.all(np.isfinite(res.friction.tau_f_viscous))
    assert np.any(res.friction.tau_f_viscous != 0)
    assert any("friction (Eqs. 28-30)" in d for d in res.diagnostics)
    # the frictionless terms are untouched
    np.testing.assert_array_equal(res.M, RES.M)
    np.testing.assert_array_equal(res.C_v, RES.C_v)


def test_friction_terms_by_hand():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = P.replace(mu_vh=0.7, mu_ch=0.3, mu_vs=0.4, mu_cs=0.2, mu_vb=50.0, mu_cb=0.1)
    r, v, a = R0[:4], V0[:4], A0[:4]
    res = evaluate_published(p, r, v, a)
    rng = np.random.default_rng(5)
    F_ai, F_bi, F_nci = (rng.normal(scale=500, size=(4, 3, 3)) for _ in range(3))
    F_B = rng.normal(scale=500, size=(4, 3))
    fr = friction_terms(p, res, F_ai=F_ai, F_bi=F_bi, F_nci=F_nci, F_B=F_B)
    for n in range(4):
        for i in range(3):
            om = res.omega_i[n, i]
            RL = res.pose.R_leg[n, i]
            x_ax = rot_z(p.psi[i]) @ [1.0, 0, 0]
            v_ax = RL[:, 1]
            w = np.array([x_ax @ om, v_ax @ om])
            Rb = np.array([p.R_bx, p.R_by])
            mb = Rb * (p.mu_vh * Rb * w + p.mu_ch * np.linalg.norm(F_bi[n, i]) * w / np.linalg.norm(w))
            np.testing.assert_allclose(fr.M_fbi[n, i], mb[0] * x_ax + mb[1] * v_ax, rtol=1e-12, atol=1e-15)
            ws = RL.T @ om
            Ra = np.array([p.R_ax, p.R_ay, p.R_aw])
            ma = Ra * (p.mu_vs * Ra * ws + p.mu_cs * np.linalg.norm(F_ai[n, i]) * ws / np.linalg.norm(ws))
            np.testing.assert_allclose(fr.M_fai[n, i], RL @ ma, rtol=1e-12, atol=1e-15)
            ld = res.J[n, i] @ v[n]
            e = res.pose.e[n, i]
            fs = (p.mu_vb * ld + p.mu_cb * np.linalg.norm(F_nci[n, i]) * np.sign(ld)) * e
            np.testing.assert_allclose(fr.F_fsi[n, i], fs, rtol=1e-12)
            tf = np.cross(e, fr.M_fbi[n, i] - fr.M_fai[n, i]) / res.pose.L[n, i] - fs
            np.testing.assert_allclose(fr.tau_fi[n, i], tf, rtol=1e-12)
    assert np.all(fr.F_fi == 0.0)


def test_friction_sgn_zero_is_zero_even_with_unknown_reactions():
    r = R0[:3]
    res = evaluate_published(P, r, np.zeros_like(r), A0[:3])
    nan = np.full((3, 3, 3), np.nan)
    fr = friction_terms(P, res, F_ai=nan, F_bi=nan, F_nci=nan, F_B=np.full((3, 3), np.nan))
    for f in ("M_fbi", "M_fai", "F_fsi", "M_fB", "tau_fi", "tau_f"):
        assert np.all(getattr(fr, f) == 0.0), f


def test_fixed_point_iteration():
    x0 = np.zeros((3, 2))
    active = np.array([True, True, False])

    def step(x, act):
        out = 0.5 * x + 1.0  # contraction to 2
        out[1] = np.nan  # row 1 breaks down
        return out

    x, it, conv = fixed_point(step, x0, active, atol=1e-12, rtol=0.0, max_iter=100)
    assert conv.tolist() == [True, False, False]
    np.testing.assert_allclose(x[0], 2.0, atol=1e-11)
    assert it[1] == 1 and it[2] == 0 and np.all(x[2] == 0.0)
    assert 35 < it[0] < 50  # 0.5^k * 2 <= 1e-12


# --------------------------------------------------------------- wrench, input
def test_external_wrench_E_m():
    r, v, a = R0[:4], V0[:4], A0[:4]
    e4 = RES.pose.e4[:4]
    l4 = RES.pose.l4[:4]
    rng = np.random.default_rng(9)
    F_w, M_w = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    res = evaluate_published(P, r, v, a, wrench=(F_w, M_w))
    # -(l4 - l_m) e4_cross^2 F_w = (l4 - l_m) (F_w normal to e4); -e4 x M_w
    Fn = F_w - e4 * np.einsum("ni,ni->n", e4, F_w)[:, None]
    np.testing.assert_allclose(res.E_m, (l4 - P.l_m)[:, None] * Fn - np.cross(e4, M_w), atol=1e-13)
    np.testing.assert_allclose(res.rhs - RES.rhs[:4], res.E_m, atol=1e-9)
    assert np.all(RES.E_m == 0.0)


def test_bad_inputs():
    r, v, a = R0[:2], V0[:2], A0[:2]
    with pytest.raises(InputShapeError, match="v_A"):
        evaluate_published(P, r, v[:1], a)
    with pytest.raises(InputShapeError, match="r_A"):
        evaluate_published(P, r[0], v[0], a[0])
    bad = a.copy()
    bad[1, 2] = np.nan
    with pytest.raises(InputShapeError, match="vdot_A"):
        evaluate_published(P, r, v, bad)
    with pytest.raises(InputShapeError, match="wrench"):
        evaluate_published(P, r, v, a, wrench=(np.zeros(3), np.zeros(3)))
    with pytest.raises(InputShapeError, match="wrench"):
        evaluate_published(P, r, v, a, wrench=np.zeros((2, 3)))
    with pytest.raises(InputShapeError, match="spherical_frame"):
        evaluate_published(P, r, v, a, spherical_frame="bogus")


def test_unreachable_pose_names_leg():
    r = np.array([[0.0, 0.0, 1.3], [-0.35, 0.6, 1.45]])  # l_2 = 1.793 m > l_max
    v = np.zeros_like(r)
    with pytest.raises(WorkspaceError) as ei:
        evaluate_published(P, r, v, v)
    assert ei.value.element == "L2" and "stroke" in ei.value.limit
    res = evaluate_published(P, r, v, v, check_workspace=False)
    assert np.all(np.isfinite(res.M))


# ------------------------------------- leg dynamics vs first-principles Newton-Euler
def _leg_newton_euler(res, omega, omegadot, ldot, lddot, g):
    """tau_i = F_nut e_i - F_ai of a UPS leg from Newton-Euler, in the paper's own kinematics.

    Zero-spin leg rotation omega (normal to e_i), its rate omegadot, stroke rate and
    acceleration; rod centroid b + (l - l_r1) e, cylinder centroid b + l_u2 e, with
    edot = omega x e, eddot = omegadot x e + omega x (omega x e).
    Rod along e (the nut force F_nut e acts on the rod): e.tau = m_l e.(a_Cr - g).
    Whole leg, moments about B_i (the U-joint reaction moment drops out because the
    body inertias have e_i as a principal axis; the nut force is internal):
    -l e x F_ai = H - [(l - l_r1) m_l + l_u2 m_u] e x g,
    H = sum m (c - b) x a_c + I omegadot + omega x I omega; the normal part of F_ai is
    -e x (e x F_ai), and tau = F_nut e - F_ai.
    """
    p = P
    ps = res.pose
    e, L = ps.e, ps.L
    ed = np.cross(omega, e)
    edd = np.cross(omegadot, e) + np.cross(omega, np.cross(omega, e))
    a_cr = lddot[..., None] * e + 2 * ldot[..., None] * ed + (L - p.l_r1)[..., None] * edd
    a_cu = p.l_u2 * edd
    I = res.I_i
    H = (p.m_l * (L - p.l_r1)[..., None] * np.cross(e, a_cr) + p.m_u * p.l_u2 * np.cross(e, a_cu)
         + mv(I, omegadot) + np.cross(omega, mv(I, omega)))
    Gm = ((L - p.l_r1) * p.m_l + p.l_u2 * p.m_u)[..., None] * np.cross(e, np.broadcast_to(g, e.shape))
    exF = -(H - Gm) / L[..., None]  # e x F_ai
    F_n = -np.cross(e, exF)  # normal part of F_ai
    tau_ax = (p.m_l * np.einsum("nij,nij->ni", e, a_cr - g))[..., None] * e
    return tau_ax - F_n


def _split(e, x):
    ax = e * np.einsum("nij,nij->ni", e, x)[..., None]
    return ax, x - ax


def _commutator(res, w):
    """(1/l)(e_cross I_i - I_i e_cross) w: Eq. 21's e_i_cross I_i omegadot vs Eq. 23's I_i e_i_cross."""
    e, L, I = res.pose.e, res.pose.L, res.I_i
    return (np.cross(e, mv(I, w)) - mv(I, np.cross(e, w))) / L[..., None]


def test_M_i_vs_newton_euler_finding():
    """M_i vdot (v = 0, g = 0) is Newton-Euler except the inertia ordering I_i e_cross."""
    r, _, a = random_states(8, seed=21)
    res = evaluate_published(P, r, 0 * r, a)
    omd = mv(res.J_wi, a[:, None])
    ref = _leg_newton_euler(res, 0 * omd, omd, 0 * res.Ldot, mv(res.J, a), np.zeros(3))
    got = mv(res.M_i, a[:, None])
    e = res.pose.e
    np.testing.assert_allclose(_split(e, got)[0], _split(e, ref)[0], atol=1e-12 * np.abs(ref).max())
    diff = got - ref
    comm = _commutator(res, omd)
    assert np.max(np.abs(diff - comm)) < 1e-12 * np.abs(ref).max()
    assert np.max(np.abs(comm)) > 1e-4 * np.abs(ref).max()  # the ordering matters (I_xx != I_yy)


def test_C_i_vs_newton_euler_sign_finding():
    """C_i v (vdot = 0, g = 0): axial part right; the normal part has the opposite sign of
    Newton-Euler (the (1/l_i){...} group enters C_i with + where M_i has -)."""
    r, v, _ = random_states(8, seed=22)
    res = evaluate_published(P, r, v, 0 * r)
    om, omd = res.omega_i, res.Jdot_wi_v
    ref = _leg_newton_euler(res, om, omd, res.Ldot, res.Jdot_v, np.zeros(3))
    got = res.C_i_v
    e = res.pose.e
    got_ax, got_n = _split(e, got)
    ref_ax, ref_n = _split(e, ref)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(got_ax, ref_ax, atol=1e-12 * scale)
    _, comm_n = _split(e, _commutator(res, omd))
    assert np.max(np.abs(got_n + ref_n + comm_n)) < 1e-12 * scale
    err = rel(got_n, ref_n)
    assert err > 1.5, f"normal part of C_i v vs Newton-Euler: relative disagreement {err:.3g}"


def test_G_i_vs_statics_sign_finding():
    """G_i: the static leg needs tau_normal = (1/l)[(l - l_r1) m_l + l_u2 m_u] e_cross^2 g;
    the printed G_i has -l_u2 m_u (the cylinder on the wrong side of B_i, like J_Cui)."""
    res = evaluate_published(P, R0, 0 * R0, 0 * R0)
    z = np.zeros_like(res.omega_i)
    ref = _leg_newton_euler(res, z, z, 0 * res.Ldot, 0 * res.Ldot, P.g)
    e, L = res.pose.e, res.pose.L
    exexg = np.cross(e, np.cross(e, np.broadcast_to(P.g, e.shape)))
    pred = ref - (2 * P.l_u2 * P.m_u / L)[..., None] * exexg
    np.testing.assert_allclose(res.G_i, pred, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(_split(e, res.G_i)[0], _split(e, ref)[0], atol=1e-12 * np.abs(ref).max())
    _, gn = _split(e, res.G_i)
    _, rn = _split(e, ref)
    assert rel(gn, rn) > 0.05
