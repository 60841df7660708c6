"""Tests of the exact explicit model (explicit/pkm_3ups_up/exact.py).

Two kinds of evidence:

- self-consistency that needs no reference: finite differences of the exact
  position maps (Jacobians, Jdot v_A terms, angular velocities from Rdot R^T), the
  kinetic-energy Hessian, the Lagrange equations and the power balance along the
  Eq. 31 circle, dissipativity of friction, mirror symmetry, batch = one by one,
  fast path = full evaluation;
- term-by-term agreement with the Pinocchio reference (pinmodel) at 22 states
  (12 random workspace poses with random v_A, vdot_A and 10 points of the Eq. 31
  circle), every term, friction off and on, relative error <= 1e-9 where
  relative = max|x - ref| / max|ref| over the states.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from explicit.pkm_3ups_up import geometry
from explicit.pkm_3ups_up.exact import (
    CORRECTIONS,
    JOINT_NAMES,
    FrictionConvergenceError,
    evaluate_exact,
    exact_forces,
    kinetic_energy,
    paper_form,
    potential_energy,
)
from urdf.errors import InputShapeError, SingularPoseError, WorkspaceError
from urdf.pkm_3ups_up.params import default_params

TOL = 1e-9  # agreement with the reference, relative over states
W31 = 0.4 * math.pi


def circle(t):
    """Eq. (31) in SI: X = 0.3 cos(0.4 pi t), Y = 0.3 sin(0.4 pi t), Z = 1.3 m; arrays (N, 3)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    c, s = np.cos(W31 * t), np.sin(W31 * t)
    z = np.zeros_like(t)
    r = np.column_stack([0.3 * c, 0.3 * s, z + 1.3])
    v = np.column_stack([-0.3 * W31 * s, 0.3 * W31 * c, z])
    a = np.column_stack([-0.3 * W31**2 * c, -0.3 * W31**2 * s, z])
    return r, v, a


def rel(x, y):
    x, y = np.asarray(x), np.asarray(y)
    return float(np.abs(x - y).max() / np.abs(y).max())


@pytest.fixture(scope="module")
def P():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return default_params()


@pytest.fixture(scope="module")
def states(P):
    """22 states: 12 random workspace poses (random v_A, vdot_A) + 10 on the Eq. 31 circle."""
    rng = np.random.default_rng(31)
    rs = []
    for _ in range(2000):  # bounded: a broken workspace check must fail here, not spin
        r = np.array([rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35), rng.uniform(1.1, 1.5)])
        try:
            geometry.pose(P, r[None], check_workspace=True)
        except WorkspaceError:
            continue
        rs.append(r)
        if len(rs) == 12:
            break
    else:
        pytest.fail(f"only {len(rs)} of 12 random poses in the box lie in the workspace (Eq. 34)")
    r1 = np.array(rs)
    v1 = rng.normal(0.0, 0.3, (12, 3))
    a1 = rng.normal(0.0, 1.0, (12, 3))
    r2, v2, a2 = circle(np.linspace(0.0, 5.0, 10, endpoint=False) + 0.17)
    return np.vstack([r1, r2]), np.vstack([v1, v2]), np.vstack([a1, a2])


@pytest.fixture(scope="module")
def wrenches(states):
    rng = np.random.default_rng(5)
    return rng.normal(0.0, 40.0, (len(states[0]), 6))


# ============================================================================ reference
@pytest.fixture(scope="module")
def reference(P, states, wrenches):
    """Every reference quantity at every state (friction off/on, with and without wrench)."""
    import pinmodel  # the reference; a broken reference must fail these tests, not skip them

    ref = pinmodel.ReferenceModel.from_params(P)
    vidx = np.array([ref.model.v_index(nm, "test") for nm in JOINT_NAMES])
    r, v, a = states
    out = {}

    def put(key, val):
        out.setdefault(key, []).append(np.array(val, dtype=float))

    for k in range(len(r)):
        st = ref.state(r[k], v[k], a[k])
        put("q", st.q[vidx])
        put("qdot", st.qdot[vidx])
        put("qddot", st.qddot[vidx])
        kin = ref.kinematics(st)
        for name in ("J", "Jdot_v", "J_w", "Jdot_w_v", "J_wi", "Jdot_wi_v", "J_Cr", "Jdot_Cr_v",
                     "J_Cu", "Jdot_Cu_v", "J_Cr4", "Jdot_Cr4_v"):
            put(name, getattr(kin, name))
        red = ref.reduced(st)
        for name in ("M_red", "h", "g", "M_CI", "lam", "MCI"):
            put(name, getattr(red, name))
        off = ref.inverse_dynamics(st, friction=False)
        on = ref.inverse_dynamics(st, friction=True)
        won = ref.inverse_dynamics(st, friction=True, wrench=wrenches[k])
        for tag, res in (("off", off), ("on", on), ("won", won)):
            for name in ("F", "F_a", "F_b", "F_n", "tau_leg"):
                put(f"{name}_{tag}", getattr(res, name))
        put("tau_f", on.tau_leg - off.tau_leg)
        put("f_red", red.J.T @ (on.F - off.F))
        # per-leg split: C_i v_A (vdot = 0, no gravity), G_i (static), M_i (columns)
        st0 = ref.state(r[k], v[k], np.zeros(3))
        put("Cv_i", ref.inverse_dynamics(st0, gravity=False).tau_leg)
        put("G_i", ref.inverse_dynamics(ref.state(r[k], np.zeros(3), np.zeros(3))).tau_leg)
        Mi = np.zeros((3, 3, 3))
        for c in range(3):
            stc = ref.state(r[k], np.zeros(3), np.eye(3)[c])
            Mi[:, :, c] = ref.inverse_dynamics(stc, gravity=False).tau_leg
        put("M_i", Mi)
        # canonical actuator-space form F = A vdot_A + b: A = J^-T M_red
        put("A", np.linalg.solve(red.J.T, red.M_red))
    return {key: np.array(val) for key, val in out.items()}


@pytest.fixture(scope="module")
def exact(P, states, wrenches):
    r, v, a = states
    return {
        "off": evaluate_exact(P, r, v, a, friction=False),
        "on": evaluate_exact(P, r, v, a, friction=True),
        "won": evaluate_exact(P, r, v, a, friction=True, wrench=wrenches),
    }


KIN_TERMS = ("q", "qdot", "qddot", "J", "Jdot_v", "J_w", "Jdot_w_v", "J_wi", "Jdot_wi_v", "J_Cr",
             "Jdot_Cr_v", "J_Cu", "Jdot_Cu_v", "J_Cr4", "Jdot_Cr4_v")


@pytest.mark.parametrize("term", KIN_TERMS)
def test_kinematics_match_reference(exact, reference, term):
    assert rel(getattr(exact["off"], term), reference[term]) <= TOL


@pytest.mark.parametrize("term", ("M_i", "Cv_i", "G_i"))
def test_leg_terms_match_reference(exact, reference, term):
    assert rel(getattr(exact["off"], term), reference[term]) <= TOL


def test_leg_friction_term_matches_reference(exact, reference):
    assert np.abs(reference["tau_f"]).max() > 0.1  # friction really acts at these states
    assert rel(exact["on"].tau_fi, reference["tau_f"]) <= TOL


@pytest.mark.parametrize("tag", ("off", "on", "won"))
@pytest.mark.parametrize("term", ("F", "F_a", "F_b", "F_n", "tau_i"))
def test_forces_match_reference(exact, reference, tag, term):
    key = ("tau_leg" if term == "tau_i" else term) + "_" + tag
    assert rel(getattr(exact[tag], term), reference[key]) <= TOL


@pytest.mark.parametrize("term", ("M_red", "h", "g", "M_CI", "lam", "MCI"))
def test_reduced_terms_match_reference(exact, reference, term):
    assert rel(getattr(exact["off"], term), reference[term]) <= TOL


def test_friction_split_matches_reference(exact, reference):
    """The friction part of J^T F, and the friction change of F itself."""
    assert rel(exact["on"].f, reference["f_red"]) <= TOL
    assert rel(exact["on"].F - exact["off"].F, reference["F_on"] - reference["F_off"]) <= TOL


def test_assembly_matches_reference(exact, reference):
    """Eq. 27 form S F = M vdot + C v + G (+ tau_f + E): S^-1 M = J^-T M_red, and the
    bias parts agree with the reference's h and g in actuator space."""
    x = exact["off"]
    A = np.linalg.solve(x.S, x.M)
    assert rel(A, reference["A"]) <= TOL
    JT = np.swapaxes(reference["J"], 1, 2)
    b_ref = np.linalg.solve(JT, (reference["h"] + reference["g"])[..., None])[..., 0]
    assert rel(np.linalg.solve(x.S, (x.Cv + x.G)[..., None])[..., 0], b_ref) <= TOL
    assert np.linalg.matrix_rank(x.S).min() == 3  # unlike the printed S (rank 2)


def test_fast_path_matches_reference(P, states, wrenches, reference):
    r, v, a = states
    for tag, kw in (("off", {}), ("on", {"friction": True}), ("won", {"friction": True, "wrench": wrenches})):
        ff = exact_forces(P, r, v, a, **kw)
        for term in ("F", "F_a", "F_b", "F_n"):
            assert rel(getattr(ff, term), reference[f"{term}_{tag}"]) <= TOL
        assert rel(ff.tau_i, reference[f"tau_leg_{tag}"]) <= TOL
    for term in ("J", "M_red", "M_CI", "MCI"):
        assert rel(getattr(ff, term), reference[term]) <= TOL


def test_omega_i_friction_mode_matches_reference(P, states):
    import pinmodel

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented Table 3 I_u violation
        p = P.replace(spherical_friction_frame="omega_i")
    ref = pinmodel.ReferenceModel.from_params(p)
    r, v, a = (x[::4] for x in states)
    x = evaluate_exact(p, r, v, a, friction=True)
    xf = exact_forces(p, r, v, a, friction=True)
    sts = [ref.state(r[k], v[k], a[k]) for k in range(len(r))]
    F_ref = np.array([ref.inverse_dynamics(st, friction=True).F for st in sts])
    F_off = np.array([ref.inverse_dynamics(st).F for st in sts])
    assert rel(x.F, F_ref) <= TOL and rel(xf.F, F_ref) <= TOL
    assert rel(x.F - evaluate_exact(p, r, v, a).F, F_ref - F_off) <= TOL


# ============================================================================ self-consistency
def _fd(f, h):
    """4th-order central first derivative of f(s) at s = 0."""
    return (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)


def _fd2(f, h):
    return (-f(2 * h) + 16 * f(h) - 30 * f(0.0) + 16 * f(-h) - f(-2 * h)) / (12 * h * h)


def _vee(W):
    return 0.5 * np.stack([W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0],
                           W[..., 1, 0] - W[..., 0, 1]], axis=-1)


def test_jacobians_by_finite_differences(P, states):
    """Position maps differentiated along the straight line r_A + s v_A (vdot_A = 0):
    first derivatives give the Jacobians times v_A, second ones the Jdot v_A terms."""
    r, v, _ = states
    x = evaluate_exact(P, r, v, np.zeros_like(v))
    h = 1e-4

    def ps(s):
        return geometry.pose(P, r + s * v, check_workspace=False)

    checks = {
        "L": (lambda s: ps(s).L, x.Ldot, x.Jdot_v),
        "c_rod": (lambda s: ps(s).c_rod, np.einsum("nikj,nj->nik", x.J_Cr, v), x.Jdot_Cr_v),
        "c_cyl": (lambda s: ps(s).c_cyl, np.einsum("nikj,nj->nik", x.J_Cu, v), x.Jdot_Cu_v),
        "c_up": (lambda s: ps(s).c_up, np.einsum("nkj,nj->nk", x.J_Cr4, v), x.Jdot_Cr4_v),
    }
    for name, (f, vel, acc) in checks.items():
        assert rel(_fd(f, h), vel) < 1e-9, name
        assert rel(_fd2(f, h), acc) < 1e-6, name
    assert rel(np.einsum("nij,nj->ni", x.J, v), x.Ldot) < 1e-14
    # angular velocities: omega_cross = Rdot R^T
    R0, Rl0 = ps(0.0).R, ps(0.0).R_leg
    w_m = _vee(_fd(lambda s: ps(s).R, h) @ np.swapaxes(R0, -1, -2))
    w_i = _vee(_fd(lambda s: ps(s).R_leg, h) @ np.swapaxes(Rl0, -1, -2))
    assert rel(w_m, x.omega_m) < 1e-9 and rel(np.einsum("nij,nj->ni", x.J_w, v), x.omega_m) < 1e-14
    assert rel(w_i, x.omega_i) < 1e-9
    # the platform really spins about e4 (alphadot sin(beta)): not the paper's e4 x v_A / l4
    spin = np.einsum("ni,ni->n", x.omega_m, x.e4)
    assert np.abs(spin).max() > 1e-3
    # angular accelerations at vdot_A = 0: derivative of J_w(r(s)) v_A
    wd_m = _fd(lambda s: evaluate_exact(P, r + s * v, v, 0 * v, check_workspace=False).omega_m, h)
    wd_i = _fd(lambda s: evaluate_exact(P, r + s * v, v, 0 * v, check_workspace=False).omega_i, h)
    assert rel(wd_m, x.Jdot_w_v) < 1e-8 and rel(wd_i, x.Jdot_wi_v) < 1e-8


def test_mass_matrix_is_kinetic_energy_hessian(P, states):
    r, v, a = states
    x = evaluate_exact(P, r, v, a)
    n = len(r)
    E = np.eye(3)
    H = np.zeros((n, 3, 3))
    for i in range(3):
        Ti = kinetic_energy(P, r, np.tile(E[i], (n, 1)))
        H[:, i, i] = 2.0 * Ti
        for j in range(i + 1, 3):
            Tij = kinetic_energy(P, r, np.tile(E[i] + E[j], (n, 1)))
            Tj = kinetic_energy(P, r, np.tile(E[j], (n, 1)))
            H[:, i, j] = H[:, j, i] = Tij - Ti - Tj
    assert rel(x.M_red, H) < 1e-12
    # the Newton-Euler assembly gives the same inertia: M_red = G_m^-T M
    q = x.q
    cb, l4 = np.cos(q[:, 1]), q[:, 2]
    Gm = np.stack([-(l4 * cb)[:, None] * x.R[..., 1], l4[:, None] * x.R[..., 0], x.e4], axis=-1)
    assert rel(np.linalg.solve(np.swapaxes(Gm, 1, 2), x.M), x.M_red) < 1e-12
    assert np.abs(x.M_red - np.swapaxes(x.M_red, 1, 2)).max() == 0.0
    assert np.linalg.eigvalsh(x.M_red).min() > 0.0
    assert np.linalg.eigvalsh(x.M_CI).min() > 0.0


def test_lagrange_equations_and_power_balance(P):
    """Along Eq. 31: d/dt (dT/dv) - dT/dr + dV/dr = J^T F and F . Ldot = d(T + V)/dt."""
    t0 = np.linspace(0.0, 5.0, 7, endpoint=False) + 0.3
    r, v, a = circle(t0)
    x = evaluate_exact(P, r, v, a)
    h = 1e-3

    def p_of(s):
        rs, vs, _ = circle(t0 + s)
        return np.einsum("nij,nj->ni", evaluate_exact(P, rs, vs, 0 * vs).M_red, vs)

    dp_dt = _fd(p_of, h)
    hr = 1e-5
    dT_dr = np.zeros_like(r)
    dV_dr = np.zeros_like(r)
    for k in range(3):
        d = np.zeros(3)
        d[k] = 1.0
        dT_dr[:, k] = _fd(lambda s, d=d: kinetic_energy(P, r + s * d, v), hr)
        dV_dr[:, k] = _fd(lambda s, d=d: potential_energy(P, r + s * d), hr)
    lhs = dp_dt - dT_dr + dV_dr
    JtF = np.einsum("nji,nj->ni", x.J, x.F)
    assert rel(lhs, JtF) < 1e-9

    def energy(s):
        rs, vs, _ = circle(t0 + s)
        return kinetic_energy(P, rs, vs) + potential_energy(P, rs)

    power = np.einsum("ni,ni->n", x.F, x.Ldot)
    assert rel(_fd(energy, h), power) < 1e-9


def test_friction_is_dissipative(P, states):
    r, v, a = states
    off = evaluate_exact(P, r, v, a)
    on = evaluate_exact(P, r, v, a, friction=True)
    assert on.friction_iterations >= 2 and on.friction_change <= 1e-12
    assert np.all(on.friction_power < 0.0)
    # actuator power spent on friction: (F_on - F_off) . Ldot = -(friction power)
    extra = np.einsum("ni,ni->n", on.F - off.F, on.Ldot)
    assert rel(extra, -on.friction_power) < 1e-9
    # and the friction generalised force in task space does negative work on v_A
    assert np.all(np.einsum("ni,ni->n", on.f, v) > 0.0)
    # at rest the Coulomb terms vanish (sgn(0) = 0) and the viscous ones too
    rest = evaluate_exact(P, r, 0 * v, a, friction=True)
    assert np.abs(rest.F - evaluate_exact(P, r, 0 * v, a).F).max() == 0.0


def test_friction_convergence_error(P, states):
    r, v, a = states
    with pytest.raises(FrictionConvergenceError, match="did not converge"):
        evaluate_exact(P, r, v, a, friction=True, friction_max_iter=1)
    with pytest.raises(FrictionConvergenceError, match="did not converge"):
        exact_forces(P, r, v, a, friction=True, friction_max_iter=1)


def test_batch_equals_one_by_one(P, states, wrenches):
    r, v, a = states
    x = evaluate_exact(P, r, v, a, friction=True, wrench=wrenches)
    for k in (0, 7, 15, 21):
        y = evaluate_exact(P, r[k:k + 1], v[k:k + 1], a[k:k + 1], friction=True, wrench=wrenches[k])
        xk = x.take(k)
        for name in ("F", "F_a", "F_b", "F_n", "tau_i", "M_i", "M", "S", "M_red", "M_CI", "MCI", "J_wi"):
            np.testing.assert_allclose(getattr(xk, name), getattr(y, name), rtol=1e-13, atol=1e-12)


def test_fast_path_equals_full_evaluation(P):
    rng = np.random.default_rng(3)
    r, v, a = circle(rng.uniform(0, 5, 3000))
    v = v + rng.normal(0, 0.2, v.shape)
    a = a + rng.normal(0, 1.0, a.shape)
    w = rng.normal(0, 30, (3000, 6))
    for fr in (False, True):
        x = evaluate_exact(P, r, v, a, friction=fr, wrench=w)
        f = exact_forces(P, r, v, a, friction=fr, wrench=w, chunk=1000)
        for name in ("F", "F_a", "F_b", "F_n", "tau_i", "L", "Ldot", "Lddot", "J", "M_red", "M_CI", "lam",
                     "MCI"):
            assert rel(getattr(f, name), getattr(x, name)) < 1e-12, name


def test_mirror_symmetry(P, states):
    """Legs L2 and L3 mirror each other about the XZ plane (b_i, a_0i, x_i, gravity and
    the diagonal inertias are all mirror symmetric), so y -> -y swaps F_2 and F_3."""
    r, v, a = states
    m = np.array([1.0, -1.0, 1.0])
    for fr in (False, True):
        x = evaluate_exact(P, r, v, a, friction=fr)
        y = evaluate_exact(P, r * m, v * m, a * m, friction=fr)
        assert rel(y.F[:, [0, 2, 1]], x.F) < 1e-12
        assert rel(y.MCI[:, [0, 2, 1]], x.MCI) < 1e-12


def test_spin_free_legs_when_axis_normal():
    """Sanity of the U-joint kinematics: omega_i . e_i = theta1dot sin(theta2)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = default_params()
    r, v, a = circle(np.array([0.4, 1.9]))
    x = evaluate_exact(p, r, v, a)
    spin = np.einsum("nij,nij->ni", x.omega_i, x.e)
    t1d = x.qdot[:, [3, 6, 9]]
    t2 = x.q[:, [4, 7, 10]]
    np.testing.assert_allclose(spin, t1d * np.sin(t2), rtol=1e-12, atol=1e-15)


# ============================================================================ errors
def test_bad_inputs(P):
    r, v, a = circle(np.array([0.0, 1.0]))
    for fn in (evaluate_exact, exact_forces):
        with pytest.raises(InputShapeError):
            fn(P, r[0], v[0], a[0])  # (3,) is not (N, 3)
        with pytest.raises(InputShapeError):
            fn(P, r, v[:1], a)
        with pytest.raises(InputShapeError):
            fn(P, np.zeros((2, 4)), v, a)
        bad = a.copy()
        bad[1, 2] = np.nan
        with pytest.raises(InputShapeError):
            fn(P, r, v, bad)
        with pytest.raises(InputShapeError):
            fn(P, r, v, a, wrench=np.zeros(5))
        with pytest.raises(InputShapeError):
            fn(P, r, v, a, wrench=np.full(6, np.inf))


def test_workspace_and_singular_errors(P):
    r, v, a = circle(np.array([0.0, 1.0, 2.0]))
    far = r.copy()
    far[1] = [0.0, 0.0, 2.3]  # legs longer than l_max
    for fn in (evaluate_exact, exact_forces):
        with pytest.raises(WorkspaceError) as info:
            fn(P, far, v, a)
        assert info.value.element in ("L1", "L2", "L3") and "stroke" in info.value.limit
        assert getattr(info.value, "state_index", 1) == 1
        fn(P, far, v, a, check_workspace=False)  # evaluable outside Eq. 34
        with pytest.raises(SingularPoseError):
            fn(P, np.zeros((1, 3)), v[:1], a[:1], check_workspace=False)
        with pytest.raises(SingularPoseError, match="gimbal lock"):
            fn(P, np.array([[1.3, 0.0, 1e-10]]), v[:1], a[:1], check_workspace=False)


def test_wrench_forms_agree(P, states, wrenches):
    r, v, a = states
    x = evaluate_exact(P, r, v, a, wrench=wrenches)
    y = evaluate_exact(P, r, v, a, wrench=(wrenches[:, :3], wrenches[:, 3:]))
    np.testing.assert_array_equal(x.F, y.F)
    z = exact_forces(P, r[:1], v[:1], a[:1], wrench=(wrenches[0, :3], wrenches[0, 3:]))
    assert rel(z.F, x.F[:1]) < 1e-13
    # J^T (F(w) - F(0)) = w_red, and a pure force at A (the task point) gives w_red = -F_w
    pure = np.hstack([wrenches[:, :3], np.zeros((len(r), 3))])
    xp = evaluate_exact(P, r, v, a, wrench=pure)
    np.testing.assert_allclose(xp.w, -wrenches[:, :3], rtol=1e-12, atol=1e-9)
    x0 = evaluate_exact(P, r, v, a)
    np.testing.assert_allclose(np.einsum("nji,nj->ni", x0.J, xp.F - x0.F), xp.w, rtol=1e-9, atol=1e-8)


# ============================================================================ attribution
def test_paper_form_spans_exact_and_published(P, states):
    """Eqs. 21-27/32 in the printed form with the CORRECTIONS applied reproduce the exact
    model; with all of them put back, the printed model of explicit.pkm_3ups_up.published. So the
    list of corrections in docs/exact_corrections.md is complete."""
    from explicit.pkm_3ups_up import published

    r, v, a = states
    x = evaluate_exact(P, r, v, a)
    pf = paper_form(P, r, v, a)
    for name in ("M_i", "Cv_i", "G_i", "M", "S", "Cv", "G", "F", "M_CI", "MCI"):
        assert rel(pf[name], getattr(x, name)) < 1e-12, name
    pub = published.evaluate_published(P, r, v, a)
    pa = paper_form(P, r, v, a, revert=CORRECTIONS)
    for name, ref in (("M_i", pub.M_i), ("Cv_i", pub.C_i_v), ("G_i", pub.G_i), ("M", pub.M), ("S", pub.S),
                      ("Cv", pub.C_v), ("G", pub.G), ("J", pub.J), ("M_CI", pub.M_CI), ("MCI", pub.MCI)):
        assert rel(pa[name], ref) < 1e-12, name
    assert np.all(pa["S_rank"] == 2) and np.all(np.isnan(pa["F"]))
    # every correction matters somewhere (or is a pure definition: screw_in_leg)
    for c in CORRECTIONS:
        pc = paper_form(P, r, v, a, revert=(c,))
        changed = max(rel(pc[k], pf[k]) for k in ("M_i", "Cv_i", "G_i", "M", "Cv", "G", "S", "M_CI"))
        assert changed > 1e-7, c
    with pytest.raises(ValueError, match="unknown corrections"):
        paper_form(P, r, v, a, revert=("nope",))


def test_smooth_friction_matches_reference(P):
    """The smooth Coulomb option (w / sqrt(|w|^2 + s^2)) of the reference, also at the
    mirror-symmetric states of Eq. 31 (t = 0, 2.5 s) where ldot_1 = 0 exactly: there
    sgn(0) = 0 is decided by round-off (1e-32 m/s in one model, 0 in the other) and only
    a smooth (or dead-band) Coulomb law is comparable."""
    import pinmodel

    ref = pinmodel.ReferenceModel.from_params(P)
    opts = pinmodel.FrictionOptions(smooth=1e-3)
    r, v, a = circle(np.array([0.0, 0.4, 2.5, 3.3]))
    x = evaluate_exact(P, r, v, a, friction=True, friction_smooth=1e-3)
    xf = exact_forces(P, r, v, a, friction=True, friction_smooth=1e-3)
    out = [ref.inverse_dynamics(ref.state(r[k], v[k], a[k]), friction=True, options=opts) for k in range(4)]
    F_ref = np.array([o.F for o in out])
    assert rel(x.F, F_ref) <= TOL and rel(xf.F, F_ref) <= TOL
    assert rel(x.F_b, np.array([o.F_b for o in out])) <= TOL
    assert np.abs(x.F - evaluate_exact(P, r, v, a, friction=True).F).max() > 1e-3  # it does smooth
    with pytest.raises(InputShapeError):
        evaluate_exact(P, r, v, a, friction=True, friction_smooth=-1.0)


def test_zero_rate_dead_band(P):
    """friction_zero_rate: a round-off rate counts as zero in the Coulomb terms."""
    r, v, a = circle(np.array([0.0, 0.7]))
    v = v.copy()
    x0 = evaluate_exact(P, r, v, a, friction=True)
    v[0] += 1e-15 * np.array([0.3, 0.7, -0.2])  # perturbs the zero ldot_1 at t = 0 by round-off size
    x1 = evaluate_exact(P, r, v, a, friction=True, friction_zero_rate=1e-12)
    f1 = exact_forces(P, r, v, a, friction=True, friction_zero_rate=1e-12)
    assert rel(x1.F, x0.F) < 1e-12 and rel(f1.F, x0.F) < 1e-12
    x2 = evaluate_exact(P, r, v, a, friction=True, friction_zero_rate=0.0)  # no band: the sign switches on
    assert np.abs(x2.F[0] - x0.F[0]).max() > 0.1


# ============================================================================ Eq. 34 at the boundary
BOUNDARY_POSE = np.array([[0.21, -0.13, 1.36]])  # L1 longest and most tilted, L2 shortest and most inclined at A
BOUNDARY_POSES = np.array([[0.21, -0.13, 1.36], [-0.17, 0.24, 1.27], [0.05, 0.29, 1.41], [-0.26, -0.08, 1.33],
                           [0.12, 0.11, 1.22], [-0.02, -0.27, 1.38]])
LIMITS = (("l_max", "stroke", np.argmax, -np.inf), ("l_min", "stroke", np.argmin, np.inf),
          ("alpha_A_max", "alpha_A", np.argmax, -np.inf), ("beta_B_max", "beta_B", np.argmax, -np.inf))


def _replace(P, **changes):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented Table 3 I_u warning
        return P.replace(**changes)


def _accepts(fn, p, r) -> bool:
    z = np.zeros_like(r)
    try:
        fn(p, r, z, z)
    except WorkspaceError:
        return False
    return True


@pytest.mark.parametrize(("field", "key", "pick", "inward"), LIMITS, ids=[x[0] for x in LIMITS])
def test_both_entry_points_accept_a_pose_exactly_on_a_limit(P, field, key, pick, inward):
    """Closed limits (Eq. 34) in evaluate_exact and in the fast path: the limit set to the
    pose's own value (leg length from the explicit position map; it is the same to the
    last bit in both entry points at this pose) is accepted; moved twice the workspace
    rule's LIMIT_TOL inwards (m or rad) it is rejected by both, naming the leg."""
    from urdf.workspace import LIMIT_TOL

    z = np.zeros_like(BOUNDARY_POSE)
    vals = geometry.workspace_values(P, geometry.pose(P, BOUNDARY_POSE, check_workspace=False))[key][0]
    i = int(pick(vals))
    if key == "stroke":  # precondition of "exactly on the limit in both"
        assert exact_forces(P, BOUNDARY_POSE, z, z, check_workspace=False).L[0, i] == vals[i]
    on = _replace(P, **{field: float(vals[i])})
    assert _accepts(evaluate_exact, on, BOUNDARY_POSE) and _accepts(exact_forces, on, BOUNDARY_POSE)
    beyond = _replace(P, **{field: float(vals[i] + 2 * LIMIT_TOL * (-1 if inward < 0 else 1))})
    for fn in (evaluate_exact, exact_forces):
        with pytest.raises(WorkspaceError) as ei:
            fn(beyond, BOUNDARY_POSE, z, z)
        assert ei.value.element == geometry.LEG_NAMES[i]


def test_models_agree_on_poses_exactly_on_a_stroke_limit(P):
    """The documented contract: one inclusive workspace rule in every model. Each pose
    is put exactly on l_max (then l_min) as computed by one of the three evaluators
    (explicit position map, fast path, Pinocchio reference); all three must give the
    same verdict there. Before the one workspace rule (urdf/workspace.py), 11 of the 36
    cases disagreed, all where the bound is the reference's Newton leg length, which
    differs from the closed form by a few ulps (up to 1e-14 m)."""
    import pinmodel

    ref = pinmodel.ReferenceModel.from_params(P)
    z = np.zeros((1, 3))
    disagree = []
    for r in BOUNDARY_POSES:
        r1 = r[None]
        lengths = {"geometry": geometry.pose(P, r1, check_workspace=False).L[0],
                   "fast path": exact_forces(P, r1, z, z, check_workspace=False).L[0],
                   "reference": ref.state(r, check=False).L}
        for field, pick in (("l_max", np.argmax), ("l_min", np.argmin)):
            for source, L in lengths.items():
                i = int(pick(L))
                p = _replace(P, **{field: float(L[i])})
                verdict = {"evaluate_exact": _accepts(evaluate_exact, p, r1),
                           "exact_forces": _accepts(exact_forces, p, r1)}
                try:
                    pinmodel.ReferenceModel.from_params(p).state(r)
                    verdict["reference"] = True
                except WorkspaceError:
                    verdict["reference"] = False
                if len(set(verdict.values())) > 1:
                    disagree.append((r.tolist(), field, source, verdict))
    assert not disagree, f"{len(disagree)} of {len(BOUNDARY_POSES) * 6} boundary cases disagree: {disagree[:3]}"


# ============================================================================ platform + UP body, term by term
def _up_body_equations(indep, P, r, v, a, g):
    """Generalised forces of the platform + UP leg on q_m = (alpha, beta, l4) demanded by
    its motion (spec-formula model): the UP universal joint at B transmits no moment
    along X and v and the UP slide no force along e4, so with Hdot_B the rate of angular
    momentum about B and N_g the gravity moment about B,
    Q_m = [X . (Hdot_B - N_g), v . (Hdot_B - N_g), e4 . (m a_A + m_c a_C4 - (m + m_c) g)]."""
    k = {n: j for j, n in enumerate(indep.names)}
    coms, rots = indep.bodies(r)
    ac = indep.centroid_accelerations(r, v, a)
    aw = indep.angular_accelerations(r, v, a)
    _, Jw, _ = indep.jacobians(r)
    H = np.zeros(3)
    N_g = np.zeros(3)
    F = np.zeros(3)
    for name in ("UP_leg", "platform"):
        b = k[name]
        Iw = rots[b] @ indep.inertia[b] @ rots[b].T
        w = Jw[b] @ v
        H += np.cross(coms[b], indep.mass[b] * ac[b]) + Iw @ aw[b] + np.cross(w, Iw @ w)
        N_g += np.cross(coms[b], indep.mass[b] * g)
        F += indep.mass[b] * (ac[b] - g)
    vm = rots[k["platform"]][:, 1]
    e4 = r / np.linalg.norm(r)
    return np.array([H[0] - N_g[0], vm @ (H - N_g), e4 @ F]), vm, e4


def test_platform_terms_are_the_euler_equations_of_the_up_body(P, states, wrenches, indep):
    """M_m, Cv_m, G_m, E_m each against the UP body's equations (above), split by
    linearity: M_m column j at rest for vdot_A = e_j without gravity, Cv_m at vdot_A = 0
    without gravity, G_m at rest, E_m = -[X . (r_A x F_w + M_w), v . (...), e4 . F_w].
    Measured: M_m, G_m <= 4e-16 relative; Cv_m <= 2.8e-12 N m of ~13 N m (differences in
    the spec model's accelerations)."""
    r, v, a = states
    x = evaluate_exact(P, r, v, a, wrench=wrenches)
    g = P.g
    z = np.zeros(3)
    for s in range(0, len(r), 3):
        M = np.stack([_up_body_equations(indep, P, r[s], z, np.eye(3)[j], z)[0] for j in range(3)], axis=-1)
        assert rel(x.M_m[s], M) < 1e-12
        C, vm, e4 = _up_body_equations(indep, P, r[s], v[s], z, z)
        np.testing.assert_allclose(x.Cv_m[s], C, rtol=0, atol=1e-12 * max(1.0, np.abs(C).max()))
        G = _up_body_equations(indep, P, r[s], z, z, g)[0]
        assert rel(x.G_m[s], G) < 1e-12
        Fw, Mw = wrenches[s, :3], wrenches[s, 3:]
        N = np.cross(r[s], Fw) + Mw
        assert rel(x.E_m[s], -np.array([N[0], vm @ N, e4 @ Fw])) < 1e-12


def test_platform_moment_arms_are_the_derivatives_of_the_joint_points(P, states):
    """P_i^T = dA_i/dq_m, q_m = (alpha, beta, l4), r_A = l4 Rx(alpha) Ry(beta) e_z: central
    differences of the explicit position map; and S = (J G_m)^T with G_m = dr_A/dq_m
    (column i of S = P_i e_i). Tolerance 1e-9 relative (central differences, h = 1e-6)."""
    r, v, a = states
    x = evaluate_exact(P, r, v, a)
    q_m = x.q[:, :3]
    h = 1e-6

    def points(q):
        R = geometry.rot_x(q[:, 0]) @ geometry.rot_y(q[:, 1])
        rA = q[:, 2, None] * R[..., 2]
        return geometry.pose(P, rA, check_workspace=False).A_pts, rA

    dA = np.zeros((len(r), 3, 3, 3))  # (state, leg, component, q_m coordinate)
    dr = np.zeros((len(r), 3, 3))
    for c in range(3):
        dq = np.zeros(3)
        dq[c] = h
        (Ap, rp), (Am, rm) = points(q_m + dq), points(q_m - dq)
        dA[..., c] = (Ap - Am) / (2 * h)
        dr[..., c] = (rp - rm) / (2 * h)
    assert rel(np.swapaxes(x.P, -1, -2), dA) < 1e-9
    assert rel(x.S, np.swapaxes(x.J @ dr, -1, -2)) < 1e-9


def test_friction_elements_are_eqs_28_to_30(P, states, indep):
    """M_fb (U joints, Eq. 28), M_fa (spherical couple on the rod, Eq. 29, "relative"
    convention), F_fs (ball screw, Eq. 30) written out from the joint rates of the spec
    model and the reaction norms of the returned result; the platform term tau_fm =
    -[X . sum(-M_fa), v . sum(-M_fa), 0]; friction_power = sum of the element powers."""
    r, v, a = states
    x = evaluate_exact(P, r, v, a, friction=True)
    k = {n: j for j, n in enumerate(indep.names)}
    Rb = np.array([P.R_bx, P.R_by])
    Ra = np.array([P.R_ax, P.R_ay, P.R_aw])
    for s in range(0, len(r), 2):
        _, Jw, Jl = indep.jacobians(r[s])
        legs = indep.legs(r[s])
        power = 0.0
        for i, n in enumerate(("L1", "L2", "L3")):
            Ri = legs[i][2]
            w_leg = Jw[k[f"{n}_cylinder"]] @ v[s]
            rates = np.array([indep.x_axes[i] @ w_leg, Ri[:, 1] @ w_leg])
            nb, na, nn = (np.linalg.norm(f[s, i]) for f in (x.F_b, x.F_a, x.F_n))
            M_b = Rb * (P.mu_vh * Rb * rates + P.mu_ch * nb * rates / np.linalg.norm(rates))
            np.testing.assert_allclose(x.M_fb[s, i], M_b, rtol=1e-10, atol=1e-14)
            w_rel = (Jw[k[f"{n}_rod"]] - Jw[k["platform"]]) @ v[s]
            wl = Ri.T @ w_rel
            C_rod = -Ri @ (Ra * (P.mu_vs * Ra * wl + P.mu_cs * na * wl / np.linalg.norm(wl)))
            np.testing.assert_allclose(x.M_fa[s, i], C_rod, rtol=1e-10, atol=1e-14)
            ld = Jl[i] @ v[s]
            assert x.F_fs[s, i] == pytest.approx(P.mu_vb * ld + P.mu_cb * nn * np.sign(ld), rel=1e-10)
            power += -M_b @ rates + C_rod @ w_rel - x.F_fs[s, i] * ld
        Cp = -x.M_fa[s].sum(axis=0)  # couples on the platform
        vm = x.R[s][:, 1]
        np.testing.assert_allclose(x.tau_fm[s], -np.array([Cp[0], vm @ Cp, 0.0]), rtol=0, atol=1e-12)
        assert x.friction_power[s] == pytest.approx(power, rel=1e-9)
