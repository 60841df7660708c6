"""The Delta robot's explicit models against independent routes.

- closed-form inverse kinematics (K1) against the reference's assembly (Newton on the
  closures, from the home pose);
- every term of ``exact`` against the reference (generic builders) to 1e-9;
- M_red against the reference's kinetic energy, h against finite differences of
  M_red (Lagrange), g against finite differences of the reference's potential energy;
- the inverse dynamics against Pinocchio's constrained forward dynamics;
- ``lumped`` reduced to ``exact`` where its assumptions hold (massless rods; all rod
  mass in point masses at the ends), and differing otherwise.
"""

import numpy as np
import pytest

from explicit.delta import evaluate_exact, evaluate_lumped, kinetic_energy, workspace_mask, workspace_values
from pinmodel.delta import ANGULAR_BODIES, CENTROID_BODIES, DeltaReference, per_body
from pinmodel.terms import StateTerms
from urdf.delta import ARM_NAMES, default_delta_params
from urdf.errors import ParameterError, WorkspaceError


@pytest.fixture(scope="module")
def p():
    return default_delta_params()


@pytest.fixture(scope="module")
def ref(p):
    return DeltaReference(p)


def _states(p, n, seed):
    rng = np.random.default_rng(seed)
    cand = p.home_pose + rng.uniform(-1, 1, (40 * n, 3)) * [0.45, 0.45, 0.3]
    x = cand[workspace_mask(p, cand)][:n]
    assert len(x) == n
    return x, rng.uniform(-2, 2, (n, 3)), rng.uniform(-30, 30, (n, 3))


def _reference_terms(ref, x, v, a):
    st = ref.state(x, v, a)
    s = StateTerms.at(ref.dyn, st)
    r = s.reduced()
    return st, {"J": s.actuator_jacobian(), "Jdot_v": s.actuator_drift(),
                "J_w": per_body(s, "angular", False), "Jdot_w_v": per_body(s, "angular", True),
                "J_C": per_body(s, "centroid", False), "Jdot_C_v": per_body(s, "centroid", True),
                "M_red": r.M_red, "h": r.h, "g": r.g, "tau": s.actuator_forces(), "M_CI": r.M_CI, "MCI": r.MCI}


def test_closed_form_inverse_kinematics_matches_the_reference_assembly(p, ref):
    x, v, a = _states(p, 12, 0)
    E = evaluate_exact(p, x, v, a)
    m = ref.model.model
    iq = [m.joints[m.getJointId(f"{arm}_shoulder")].idx_q for arm in ARM_NAMES]
    for k in range(len(x)):
        st = ref.state(x[k])  # Newton from home, knows nothing of (K1)
        assert st.q[iq] == pytest.approx(E["theta"][k], abs=1e-11)


def test_every_exact_term_agrees_with_the_reference(p, ref):
    x, v, a = _states(p, 10, 1)
    E = evaluate_exact(p, x, v, a)
    assert E["J_w"].shape[1] == len(ANGULAR_BODIES) and E["J_C"].shape[1] == len(CENTROID_BODIES)
    for k in range(len(x)):
        _, R = _reference_terms(ref, x[k], v[k], a[k])
        for key, val in R.items():
            scale = np.abs(val).max()
            assert np.abs(E[key][k] - val).max() <= 1e-9 * scale, (key, k)


def test_M_red_is_the_kinetic_energy_of_the_reference(p, ref):
    x, _, _ = _states(p, 4, 2)
    E = evaluate_exact(p, x, np.zeros_like(x), np.zeros_like(x))
    for k in range(len(x)):
        def T(vel, xk=x[k]):
            return ref.kinetic_energy(ref.state(xk, vel))

        ex = np.eye(3)
        M = np.array([[T(ex[i] + ex[j]) - T(ex[i] - ex[j]) for j in range(3)] for i in range(3)]) / 2
        assert E["M_red"][k] == pytest.approx(M, rel=1e-10, abs=1e-12)
        vel = np.array([0.7, -1.1, 0.4])
        assert kinetic_energy(p, x[k:k + 1], vel[None])[0] == pytest.approx(T(vel), rel=1e-12)


def test_h_by_lagrange_from_finite_differences_of_M_red_and_g_of_the_potential(p, ref):
    x, v, _ = _states(p, 3, 3)
    eps = 1e-6
    for k in range(len(x)):
        def M(xx):  # noqa: B023 - used within the iteration
            return evaluate_exact(p, xx[None], np.zeros((1, 3)), np.zeros((1, 3)), check_workspace=False)["M_red"][0]

        dM = [(M(x[k] + eps * e) - M(x[k] - eps * e)) / (2 * eps) for e in np.eye(3)]
        # h = (dM/dt) v - dT/dx = sum_j v_j (dM/dx_j) v - 0.5 [v^T (dM/dx_i) v]_i
        h_fd = sum(v[k, j] * dM[j] @ v[k] for j in range(3)) - 0.5 * np.array([v[k] @ D @ v[k] for D in dM])
        E = evaluate_exact(p, x[k:k + 1], v[k:k + 1], np.zeros((1, 3)))
        assert E["h"][0] == pytest.approx(h_fd, rel=1e-6, abs=1e-6 * np.abs(h_fd).max())

        def V(xx):  # noqa: B023 - used within the iteration
            return ref.potential_energy(ref.state(xx))

        g_fd = np.array([(V(x[k] + eps * e) - V(x[k] - eps * e)) / (2 * eps) for e in np.eye(3)])
        assert E["g"][0] == pytest.approx(g_fd, rel=1e-6, abs=1e-6 * np.abs(g_fd).max())


def test_inverse_dynamics_against_constrained_forward_dynamics(p, ref):
    x, v, a = _states(p, 6, 4)
    tau = evaluate_exact(p, x, v, a)["tau"]
    for k in range(len(x)):
        back = ref.forward_dynamics(ref.state(x[k], v[k]), tau[k])
        assert back == pytest.approx(a[k], rel=1e-8, abs=1e-8 * np.abs(a[k]).max())


_LUMPED = ("J", "Jdot_v", "M_red", "h", "g", "tau", "M_CI", "MCI")


def test_lumped_equals_exact_for_massless_rods(p):
    q = p.replace(m_rod=0.0, I_rod=0.0)
    x, v, a = _states(q, 20, 5)
    E = evaluate_exact(q, x, v, a)
    for split in (0.0, 2 / 3, 1.0):
        L = evaluate_lumped(q, x, v, a, split=split)
        for key in _LUMPED:
            assert L[key] == pytest.approx(E[key], rel=1e-13, abs=1e-13 * np.abs(E[key]).max()), (key, split)


@pytest.mark.parametrize("split", [2 / 3, 0.5, 0.2])
def test_lumped_equals_exact_for_rods_of_two_point_masses(p, split):
    L_B, m = p.forearm_length, p.m_rod
    q = p.replace(rod_com=(1 - split) * L_B, I_rod=m * split * (1 - split) * L_B ** 2)  # on the I_rod bound
    x, v, a = _states(q, 20, 6)
    E = evaluate_exact(q, x, v, a)
    L = evaluate_lumped(q, x, v, a, split=split)
    for key in _LUMPED:
        assert L[key] == pytest.approx(E[key], rel=1e-12, abs=1e-12 * np.abs(E[key]).max()), key


def test_lumped_differs_for_a_uniform_rod_and_the_split_is_checked(p):
    x, v, a = _states(p, 20, 7)
    E, L = evaluate_exact(p, x, v, a), evaluate_lumped(p, x, v, a)
    err = np.abs(L["tau"] - E["tau"]).max() / np.abs(E["tau"]).max()
    assert 1e-4 < err < 0.2  # a real but moderate error: measured in docs/delta.md
    with pytest.raises(ParameterError, match=r"split = 1.5: .* \[0, 1\]"):
        evaluate_lumped(p, x, v, a, split=1.5)


def test_batched_equals_one_state_at_a_time(p):
    x, v, a = _states(p, 5, 8)
    E = evaluate_exact(p, x, v, a)
    for k in range(5):
        one = evaluate_exact(p, x[k:k + 1], v[k:k + 1], a[k:k + 1])
        for key, val in one.items():
            assert np.array_equal(val[0], E[key][k]), key


def test_workspace_errors_name_the_arm_and_range(p):
    with pytest.raises(WorkspaceError, match="arm A1"):
        evaluate_exact(p, [[0.0, 0.0, -1.3]], [[0, 0, 0]], [[0, 0, 0]])
    # a pose within reach and the arm-angle limits whose elbow cone alone is violated
    g = np.linspace(-0.7, 0.7, 71)
    cand = np.stack(np.meshgrid(g, g, np.linspace(-1.1, -0.55, 12)), -1).reshape(-1, 3)
    w = workspace_values(p, cand)
    only = (np.all(w["reach"] >= 0, 1) & np.all((w["theta"] >= p.theta_min) & (w["theta"] <= p.theta_max), 1)
            & (w["elbow"].max(1) > p.elbow_cone_max + 0.01) & (w["platform"].max(1) < p.platform_cone_max))
    assert only.any()
    with pytest.raises(WorkspaceError,
                       match=r"elbow ball-joint cone = [0-9.]+ rad outside the valid range \[0, 1.0472\] rad"):
        evaluate_exact(p, cand[only][:1], [[0, 0, 0]], [[0, 0, 0]])
    assert not workspace_mask(p, cand[only]).any()
