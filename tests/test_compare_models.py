"""compare.models: every key of the reference (and exact) batch against an independent route.

``reference_batch`` turns the Pinocchio reference into the quantities ``check`` compares
(nut convention of Eq. 24, the split tau_i = M_i vdot_A + C_i v_A + G_i + tau_fi,
F_a_normal, the canonical form F = A vdot_A + b, M_CI, lambda, MCI). Each key is
checked here, by itself, against the spec-formula model ``indep`` (conftest): exact
Jacobians by complex steps, accelerations by differences of them, and for the per-leg
resultant tau_i the Newton-Euler equations of leg i written out below. No explicit
model and no output of the reference other than the reaction norms that set the
Coulomb friction magnitudes (as Eqs. 28-30 prescribe) enters an expectation.
``exact_batch`` (the exact explicit model in the same conventions) is held to the same
expectations.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.mechanisms.pkm_3ups_up.models import KEYS, as_states, exact_batch, reference_batch
from compare.mechanisms.pkm_3ups_up.studies import circle_states

LEGS = ("L1", "L2", "L3")


@pytest.fixture(scope="module")
def states(random_states):
    _, rc, vc, ac = circle_states(20)
    r = np.vstack([[s[0] for s in random_states[:4]], rc[[3, 11]]])
    v = np.vstack([[s[1] for s in random_states[:4]], vc[[3, 11]]])
    a = np.vstack([[s[2] for s in random_states[:4]], ac[[3, 11]]])
    return r, v, a


@pytest.fixture(scope="module")
def batches(ref, params, states):
    # the reference on both backends: the Python one is the oracle the compiled one is checked against
    return {("reference", False): reference_batch(ref, *states), ("reference", True): reference_batch(
        ref, *states, friction=True), ("reference_python", False): reference_batch(ref, *states, backend="python"),
        ("reference_python", True): reference_batch(ref, *states, friction=True, backend="python"),
        ("exact", False): exact_batch(params, *states), ("exact", True): exact_batch(params, *states, friction=True)}


@pytest.fixture(scope="module", params=["reference", "reference_python", "exact"])
def model(request):
    return request.param


@pytest.fixture(scope="module")
def batch(batches, model):
    return batches[(model, False)]


@pytest.fixture(scope="module")
def batch_friction(batches, model):
    return batches[(model, True)]


def _unit(w):
    n = np.linalg.norm(w)
    return w / n if n > 1e-12 else 0 * w


def leg_resultants(indep, params, r, v, a, g, reactions=None):
    """tau_i = F_nut,i e_i - F_ai (3, 3) from the Newton-Euler equations of leg i
    (cylinder + rod), spec-formula model, gravity ``g``; with ``reactions`` = (F_a, F_b,
    F_n) the friction of Eqs. 28-30 is included (magnitudes from those reaction norms).

    - rod along e_i: F_nut - e_i . F_ai = m_l e_i . (a_cr - g) + f_s, f_s the ball-screw
      friction (mu_vb ldot + mu_cb |F_n| sgn ldot, Eq. 30), so e_i . tau_i is that;
    - leg about B_i along the U-joint axes x_i, v_i: the U joint transmits no moment
      about them but its friction torques -M_b (Eq. 28), so
      l_i u . (e_i x F_ai) = -M_b,u + u . (N_g + C_rod - Hdot_B), u = x_i, v_i, with N_g the
      gravity moment, C_rod the spherical couple on the rod (Eq. 29) and Hdot_B the rate
      of angular momentum about B_i; this fixes the part of F_ai normal to e_i, and the
      normal part of tau_i is minus it."""
    k = {n: j for j, n in enumerate(indep.names)}
    coms, rots = indep.bodies(r)
    ac = indep.centroid_accelerations(r, v, a)
    aw = indep.angular_accelerations(r, v, a)
    _, Jw, Jl = indep.jacobians(r)
    legs = indep.legs(r)
    out = np.zeros((3, 3))
    Rb = np.array([params.R_bx, params.R_by])
    Ra = np.array([params.R_ax, params.R_ay, params.R_aw])
    for i, n in enumerate(LEGS):
        l, e, Ri = legs[i]
        B, x, vi = indep.b[i], indep.x_axes[i], Ri[:, 1]
        H = np.zeros(3)
        N_g = np.zeros(3)
        for body in (f"{n}_cylinder", f"{n}_rod"):
            b = k[body]
            Iw = rots[b] @ indep.inertia[b] @ rots[b].T
            w = Jw[b] @ v
            H += np.cross(coms[b] - B, indep.mass[b] * ac[b]) + Iw @ aw[b] + np.cross(w, Iw @ w)
            N_g += np.cross(coms[b] - B, indep.mass[b] * g)
        M_b = np.zeros(2)
        C_rod = np.zeros(3)
        f_s = 0.0
        if reactions is not None:
            F_a, F_b, F_n = (np.asarray(x_)[i] for x_ in reactions)
            w_leg = Jw[k[f"{n}_cylinder"]] @ v
            rates = np.array([x @ w_leg, vi @ w_leg])  # theta1dot, theta2dot (x_i, v_i orthonormal)
            M_b = Rb * (params.mu_vh * Rb * rates + params.mu_ch * np.linalg.norm(F_b) * _unit(rates))
            wl = Ri.T @ ((Jw[k[f"{n}_rod"]] - Jw[k["platform"]]) @ v)
            C_rod = -Ri @ (Ra * (params.mu_vs * Ra * wl + params.mu_cs * np.linalg.norm(F_a) * _unit(wl)))
            ld = Jl[i] @ v
            f_s = params.mu_vb * ld + params.mu_cb * np.linalg.norm(F_n) * (np.sign(ld) if abs(ld) > 1e-12 else 0.0)
        rhs = N_g + C_rod - H
        K = np.array([np.cross(x, e), np.cross(vi, e), e])  # u . (e x y) = y . (u x e)
        F_perp = np.linalg.solve(K, [(x @ rhs - M_b[0]) / l, (vi @ rhs - M_b[1]) / l, 0.0])
        out[i] = (params.m_l * e @ (ac[k[f"{n}_rod"]] - g) + f_s) * e - F_perp
    return out


def rel(x, y):
    return float(np.abs(np.asarray(x) - np.asarray(y)).max() / np.abs(np.asarray(y)).max())


# ------------------------------------------------------------------ shape and keys
def test_every_key_is_produced_with_its_shape(batch, states):
    n = len(states[0])
    shapes = {"L": (3,), "J": (3, 3), "J_wi": (3, 3, 3), "M_i": (3, 3, 3), "tau_i": (3, 3), "F": (3,),
              "M_CI": (3, 3), "A": (3, 3), "b": (3,), "MCI": (3,)}
    assert set(batch.values) == set(KEYS)
    for key, shp in shapes.items():
        assert batch[key].shape == (n, *shp), key
    assert np.all(batch.mask("F"))


def test_as_states_rejects_bad_shapes():
    from urdf.errors import InputShapeError

    with pytest.raises(InputShapeError, match="r_A"):
        as_states(np.zeros(3))
    with pytest.raises(InputShapeError, match="v_A"):
        as_states(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(InputShapeError, match="finite"):
        as_states(np.array([[0.0, np.nan, 1.3]]))


# ------------------------------------------------------------------ kinematics
def test_leg_lengths_rates_and_jacobian(batch, indep, states):
    """L, Ldot, Lddot, J, Jdot_v: the spec's closed-form leg lengths, their exact
    Jacobian and its rate. Measured: L, J <= 1.3e-15; Lddot, Jdot_v <= 1.4e-13 m/s^2."""
    for s, (r, v, a) in enumerate(zip(*states, strict=True)):
        _, _, Jl = indep.jacobians(r)
        np.testing.assert_allclose(batch["L"][s], indep.lengths(r), rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch["J"][s], Jl, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch["Ldot"][s], Jl @ v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch["Lddot"][s], indep.length_accelerations(r, v, a), rtol=0, atol=1e-10)
        np.testing.assert_allclose(batch["Jdot_v"][s], indep.length_accelerations(r, v, 0 * a), rtol=0, atol=1e-10)


@pytest.mark.parametrize("key, body, kind", [
    ("J_w", "platform", "angular"), ("J_wi", "rod", "angular"), ("J_Cri", "rod", "centroid"),
    ("J_Cui", "cylinder", "centroid"), ("J_Cr4", "UP_leg", "centroid")])
def test_body_jacobians_and_drift_terms(batch, indep, states, key, body, kind):
    """Each velocity Jacobian and its Jdot v_A term (acceleration at vdot_A = 0) against
    the spec model's complex-step Jacobians and their differences along v_A. Measured:
    Jacobians <= 1.4e-15, drift terms <= 6.5e-14."""
    names = [f"{n}_{body}" for n in LEGS] if key in ("J_wi", "J_Cri", "J_Cui") else [body]
    dkey = "Jdot_" + key[2:] + "_v"
    for s, (r, v, a) in enumerate(zip(*states, strict=True)):
        Jc, Jw, _ = indep.jacobians(r)
        J = Jw if kind == "angular" else Jc
        acc = (indep.angular_accelerations if kind == "angular" else indep.centroid_accelerations)(r, v, 0 * a)
        idx = [indep.names.index(nm) for nm in names]
        got_J, got_d = batch[key][s], batch[dkey][s]
        want_J, want_d = (J[idx], acc[idx]) if len(idx) == 3 else (J[idx[0]], acc[idx[0]])
        np.testing.assert_allclose(got_J, want_J, rtol=0, atol=1e-12, err_msg=key)
        np.testing.assert_allclose(got_d, want_d, rtol=0, atol=1e-10, err_msg=dkey)


# ------------------------------------------------------------------ per-leg terms (Eqs. 22-24)
def test_leg_resultant_and_its_split(batch, indep, params, states):
    """tau_i (nut convention), and its split by linearity: M_i column j = tau_i at rest
    for vdot_A = e_j without gravity, C_i v_A = tau_i at vdot_A = 0 without gravity,
    G_i = tau_i at rest with gravity; all from the leg Newton-Euler equations above.
    Also F_a_normal = -(E3 - e e^T) tau_i. Measured <= 3.1e-14 relative."""
    g = np.asarray(params.gravity)
    zero = np.zeros(3)
    for s, (r, v, a) in enumerate(zip(*states, strict=True)):
        tau = leg_resultants(indep, params, r, v, a, g)
        scale = np.abs(tau).max()
        np.testing.assert_allclose(batch["tau_i"][s], tau, rtol=0, atol=1e-11 * scale)
        M = np.stack([leg_resultants(indep, params, r, zero, np.eye(3)[j], zero) for j in range(3)], axis=-1)
        np.testing.assert_allclose(batch["M_i"][s], M, rtol=0, atol=1e-11 * np.abs(M).max())
        C = leg_resultants(indep, params, r, v, zero, zero)
        np.testing.assert_allclose(batch["C_i"][s], C, rtol=0, atol=1e-11 * scale)
        G = leg_resultants(indep, params, r, zero, zero, g)
        np.testing.assert_allclose(batch["G_i"][s], G, rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(batch["tau_fi"][s], 0.0, rtol=0, atol=0)  # friction off
        e = np.array([leg[1] for leg in indep.legs(r)])
        normal = -(tau - np.einsum("ij,ij->i", tau, e)[:, None] * e)
        np.testing.assert_allclose(batch["F_a_normal"][s], normal, rtol=0, atol=1e-11 * scale)


def test_leg_friction_part(batch, batch_friction, indep, params, states):
    """With friction, tau_i from the leg equations with Eqs. 28-30 (magnitudes from the
    reference's reaction norms), and tau_fi = tau_i(friction) - tau_i(no friction).
    Measured <= 3e-14 relative; the friction part is up to 1.3 % of tau_i."""
    g = np.asarray(params.gravity)
    B = batch_friction
    for s, (r, v, a) in enumerate(zip(*states, strict=True)):
        reac = (B["F_a"][s], B["F_b"][s], B["F_n"][s])
        on = leg_resultants(indep, params, r, v, a, g, reactions=reac)
        off = leg_resultants(indep, params, r, v, a, g)
        scale = np.abs(on).max()
        np.testing.assert_allclose(B["tau_i"][s], on, rtol=0, atol=1e-11 * scale)
        assert np.abs(on - off).max() > 1e-4 * scale
        np.testing.assert_allclose(B["tau_fi"][s], on - off, rtol=0, atol=1e-11 * scale)
    # the split holds with friction too: tau_i = M_i vdot + C_i v + G_i + tau_fi
    r, v, a = states
    parts = np.einsum("nijk,nk->nij", B["M_i"], a) + B["C_i"] + B["G_i"] + B["tau_fi"]
    assert rel(parts, B["tau_i"]) < 1e-12
    assert rel(B["M_i"], batch["M_i"]) < 1e-14 and rel(B["C_i"], batch["C_i"]) < 1e-14


# ------------------------------------------------------------------ reactions
def test_reactions_by_newton_of_the_leg_bodies(batch, indep, params, states):
    """F_b: leg i (cylinder + rod) F_b - F_a + (m_u + m_l) g = m_u a_cu + m_l a_cr;
    F_n: normal part of the rod's prismatic force m_l (a_cr - g) + F_a; F_a from the
    nut convention F_a = F_nut e - tau_i with F_nut = F - M_s Lddot (tolerance 1e-11
    relative to max |F_b|)."""
    g = np.asarray(params.gravity)
    k = {n: j for j, n in enumerate(indep.names)}
    for s, (r, v, a) in enumerate(zip(*states, strict=True)):
        ac = indep.centroid_accelerations(r, v, a)
        e = np.array([leg[1] for leg in indep.legs(r)])
        F_a = batch["F_a"][s]
        scale = np.abs(batch["F_b"][s]).max()
        for i, n in enumerate(LEGS):
            a_cu, a_cr = ac[k[f"{n}_cylinder"]], ac[k[f"{n}_rod"]]
            np.testing.assert_allclose(batch["F_b"][s, i], params.m_u * a_cu + params.m_l * a_cr
                                       - (params.m_u + params.m_l) * g + F_a[i], rtol=0, atol=1e-11 * scale)
            fp = params.m_l * (a_cr - g) + F_a[i]
            np.testing.assert_allclose(batch["F_n"][s, i], fp - (fp @ e[i]) * e[i], rtol=0, atol=1e-11 * scale)
        nut = batch["F"][s] - params.M_s * indep.length_accelerations(r, v, a)
        np.testing.assert_allclose(F_a, nut[:, None] * e - batch["tau_i"][s], rtol=0, atol=1e-11 * scale)


# ------------------------------------------------------------------ task space (Eqs. 27, 32, 33)
def _fd4(f, h):
    return (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)


def _lagrange(indep, r, v, a, h=1e-3):
    """d/dt(dT/dv) - dT/dr + dV/dr with T = 1/2 v^T M(r) v, V of the spec model; the
    derivatives of M by 4th-order differences (truncation ~(h |v|)^4)."""
    M = indep.mass_matrix(r)
    dM_v = _fd4(lambda s: indep.mass_matrix(r + s * v), h)
    dT_dr = np.array([_fd4(lambda s, k=k: 0.5 * v @ indep.mass_matrix(r + s * np.eye(3)[k]) @ v, h)
                      for k in range(3)])
    Jc, _, _ = indep.jacobians(r)
    dV_dr = -np.einsum("b,bij,i->j", indep.mass, Jc, indep.g)
    return M @ a + dM_v @ v - dT_dr + dV_dr


def test_forces_and_canonical_form_by_lagrange(batch, indep, states):
    """F: J^T F = d/dt(dT/dv) - dT/dr + dV/dr (T, V of the spec model); A = J^-T M_red
    with M_red the kinetic-energy Hessian; b = F at vdot_A = 0 (the Lagrange side at
    a = 0). Measured: F, b <= 5.1e-13 relative (difference truncation), A <= 8.6e-16."""
    for s, (r, v, a) in enumerate(zip(*states, strict=True)):
        _, _, Jl = indep.jacobians(r)
        JT = Jl.T
        F = np.linalg.solve(JT, _lagrange(indep, r, v, a))
        np.testing.assert_allclose(batch["F"][s], F, rtol=0, atol=1e-10 * np.abs(F).max())
        A = np.linalg.solve(JT, indep.mass_matrix(r))
        np.testing.assert_allclose(batch["A"][s], A, rtol=0, atol=1e-11 * np.abs(A).max())
        b = np.linalg.solve(JT, _lagrange(indep, r, v, 0 * a))
        np.testing.assert_allclose(batch["b"][s], b, rtol=0, atol=1e-10 * np.abs(F).max())


def test_joint_space_inertia_and_coupling_index(batch, indep, states):
    """M_CI = J^-T M_red J^-1 (Eq. 32, exact inertia); lambda_i = sum_{k != i}
    |M_CI(i,k)| / (2 |M_CI(i,i)|) and MCI_i = ln(1 + lambda_i) (Eq. 33), written out here."""
    for s, r in enumerate(states[0]):
        Jinv = np.linalg.inv(indep.jacobians(r)[2])
        M_CI = Jinv.T @ indep.mass_matrix(r) @ Jinv
        np.testing.assert_allclose(batch["M_CI"][s], M_CI, rtol=0, atol=1e-11 * np.abs(M_CI).max())
        for i in range(3):
            lam = sum(abs(M_CI[i, k]) for k in range(3) if k != i) / (2 * abs(M_CI[i, i]))
            assert batch["lam"][s, i] == pytest.approx(lam, rel=1e-10)
            assert batch["MCI"][s, i] == pytest.approx(np.log(1 + lam), rel=1e-10)
