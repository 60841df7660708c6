"""The Stewart reference (generic pinmodel on the generated description) against
independent routes: closed-form inverse kinematics, finite differences of positions
written in tests/stewart_cases.py, constrained forward dynamics, energy and power
balance, and Newton's law body by body."""

import math

import numpy as np
import pytest
import stewart_cases as sc

from pinmodel.stewart import DECOMPOSITION_KEYS, DYNAMIC_KEYS, KINEMATIC_KEYS, StewartReference
from urdf.errors import InputShapeError, WorkspaceError
from urdf.stewart import default_stewart_params

N = 12


@pytest.fixture(scope="module")
def p():
    return default_stewart_params()


@pytest.fixture(scope="module")
def ref(p):
    return StewartReference.from_params(p)


@pytest.fixture(scope="module")
def cases(p):
    return sc.workspace_states(p, N, seed=11)


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


def test_closure_residual_and_closed_form_leg_lengths(p, ref, cases):
    x, xd, xdd = cases
    data = ref.model.data
    import pinocchio as pin

    for k in range(N):
        st = ref.state(x[k], xd[k], xdd[k])
        assert st.closure_residual < 1e-12
        d = sc.leg_vectors(p, x[k])
        assert st.L == pytest.approx(np.linalg.norm(d, axis=1), rel=0, abs=1e-12)
        pin.framesForwardKinematics(ref.model.model, data, st.q)
        coms, rots = sc.bodies(p, x[k])
        for j, n in enumerate(("L1", "L2", "L3", "L4", "L5", "L6")):
            fr = data.oMf[ref.model.body_frames[f"{n}_cylinder"].frame_id]
            assert np.abs(fr.rotation - rots[j]).max() < 1e-12  # U-joint angles as documented
        plat = data.oMf[ref.model.body_frames["platform"].frame_id]
        assert np.abs(plat.rotation - sc.rpy_matrix(*x[k, 3:])).max() < 1e-14
        assert np.abs(plat.translation - x[k, :3]).max() < 1e-14


def test_jacobians_match_finite_differences_of_positions(p, ref, cases):
    x, xd, _ = cases
    for k in range(0, N, 3):
        st = ref.state(x[k], xd[k])
        kin = ref.kinematics(st)
        vc, w, Ld = sc.body_velocities(p, x[k], xd[k])
        assert _rel(kin.J @ xd[k], Ld) < 1e-9
        assert _rel(st.Ldot, Ld) < 1e-9
        assert _rel(kin.J_Cui @ xd[k], vc[:6]) < 1e-9
        assert _rel(kin.J_Cri @ xd[k], vc[6:12]) < 1e-9
        assert _rel(kin.J_Cp @ xd[k], vc[12]) < 1e-9
        assert _rel(kin.J_wi @ xd[k], w[:6]) < 1e-9
        assert _rel(kin.J_wi @ xd[k], w[6:12]) < 1e-9  # the rod does not spin on the cylinder
        assert _rel(kin.J_w @ xd[k], w[12]) < 1e-9
        # twist Jacobian: Ldot = J_tw [v_P; omega]
        assert _rel(kin.J_tw @ np.concatenate([xd[k, :3], w[12]]), Ld) < 1e-9


def test_drift_terms_match_second_differences(p, ref, cases):
    """Jdot xdot = d^2/dt^2 of the positions along the straight task line x + t xdot."""
    x, xd, _ = cases
    h = 1e-3
    for k in range(1, N, 4):
        st = ref.state(x[k], xd[k])
        kin = ref.kinematics(st)
        pos = {s: sc.bodies(p, x[k] + s * h * xd[k])[0] for s in (-2, -1, 0, 1, 2)}
        acc = (-pos[2] + 16 * pos[1] - 30 * pos[0] + 16 * pos[-1] - pos[-2]) / (12 * h * h)
        lens = {s: np.linalg.norm(sc.leg_vectors(p, x[k] + s * h * xd[k]), axis=1) for s in pos}
        Ldd = (-lens[2] + 16 * lens[1] - 30 * lens[0] + 16 * lens[-1] - lens[-2]) / (12 * h * h)
        assert _rel(kin.Jdot_v, Ldd) < 1e-6
        assert _rel(kin.Jdot_Cui_v, acc[:6]) < 1e-6
        assert _rel(kin.Jdot_Cri_v, acc[6:12]) < 1e-6
        assert _rel(kin.Jdot_Cp_v, acc[12]) < 1e-6
        wd = sc.d_dt(lambda t, k=k: sc.body_velocities(p, x[k] + t * xd[k], xd[k])[1], h)
        assert _rel(kin.Jdot_wi_v, wd[:6]) < 1e-6
        assert _rel(kin.Jdot_w_v, wd[12]) < 1e-6


def test_inverse_vs_constrained_forward_dynamics(ref, cases):
    x, xd, xdd = cases
    for k in range(N):
        st = ref.state(x[k], xd[k], xdd[k])
        F = ref.inverse_dynamics(st).F
        assert _rel(ref.forward_dynamics(st, F), xdd[k]) < 1e-9
        # and a different force: forward then inverse returns it
        F2 = F + np.linspace(-20.0, 30.0, 6)
        a2 = ref.forward_dynamics(st, F2)
        st2 = ref.state(x[k], xd[k], a2)
        assert _rel(ref.inverse_dynamics(st2).F, F2) < 1e-9


def test_power_balance_along_a_trajectory(p, ref):
    """F . Ldot = d(T + V)/dt, with T and V body by body from tests/stewart_cases.py."""
    h = 1e-3
    for t0 in (0.0, 0.7, 1.9, 3.1):
        x, xd, xdd = sc.trajectory(p, np.array([t0]))
        st = ref.state(x[0], xd[0], xdd[0])
        power = float(ref.inverse_dynamics(st).F @ st.Ldot)

        def energy(t, t0=t0):
            xt, xdt, _ = sc.trajectory(p, np.array([t0 + t]))
            return sc.kinetic_energy(p, xt[0], xdt[0]) + sc.potential_energy(p, xt[0])

        dE = sc.d_dt(energy, h)
        assert power == pytest.approx(dE, rel=1e-7, abs=1e-7 * 100)
        T_ref, V_ref = ref.energies(st)
        assert T_ref == pytest.approx(sc.kinetic_energy(p, x[0], xd[0]), rel=1e-9)
        assert V_ref == pytest.approx(sc.potential_energy(p, x[0]), rel=1e-12)


def test_newton_per_leg_and_platform(p, ref):
    """Each leg, each rod and the platform: sum of forces = m a_C (a_C by second differences
    of the centroid positions along the trajectory); platform moments about its centroid."""
    h = 1e-3
    m_c, m_r, m_p, g = p.m_cylinder, p.m_rod, p.m_platform, p.g
    for t0 in (0.4, 2.2):
        x, xd, xdd = sc.trajectory(p, np.array([t0]))
        st = ref.state(x[0], xd[0], xdd[0])
        out = ref.inverse_dynamics(st)
        pos = {s: sc.bodies(p, sc.trajectory(p, np.array([t0 + s * h]))[0][0])[0] for s in (-2, -1, 0, 1, 2)}
        acc = (-pos[2] + 16 * pos[1] - 30 * pos[0] + 16 * pos[-1] - pos[-2]) / (12 * h * h)
        a_cu, a_cr, a_cp = acc[:6], acc[6:12], acc[12]
        scale = float(np.abs(out.F_a).max())
        leg = -out.F_a + out.F_b + (m_c + m_r) * g - m_c * a_cu - m_r * a_cr
        assert np.abs(leg).max() < 1e-6 * scale
        rod = -out.F_a + out.F_n + out.F_nut[:, None] * out.e + m_r * g - m_r * a_cr
        assert np.abs(rod).max() < 1e-6 * scale
        assert np.abs(np.einsum("ij,ij->i", out.F_n, out.e)).max() < 1e-9 * scale
        plat = out.F_a.sum(axis=0) + m_p * g - m_p * a_cp
        assert np.abs(plat).max() < 1e-6 * scale
        # Euler for the platform about its centroid: I alpha + w x I w = sum (A_j - C) x F_a
        coms, rots = sc.bodies(p, x[0])
        R = rots[12]
        A = x[0, :3] + p.a_points @ R.T
        moment = np.cross(A - coms[12], out.F_a).sum(axis=0)
        _, w, _ = sc.body_velocities(p, x[0], xd[0])

        def omega(t, t0=t0):
            xt, xdt, _ = sc.trajectory(p, np.array([t0 + t]))
            return sc.body_velocities(p, xt[0], xdt[0])[1]

        wd = sc.d_dt(omega, h)
        Iw = R @ p.inertia("I_platform") @ R.T
        euler = Iw @ wd[12] + np.cross(w[12], Iw @ w[12])
        assert np.abs(moment - euler).max() < 1e-6 * max(1.0, float(np.abs(moment).max()))


def test_reduced_terms_are_consistent(p, ref, cases):
    x, xd, xdd = cases
    for k in range(0, N, 2):
        st = ref.state(x[k], xd[k], xdd[k])
        red = ref.reduced(st)
        F = ref.inverse_dynamics(st).F
        assert _rel(st.J.T @ F, red.M_red @ xdd[k] + red.h + red.g) < 1e-10
        assert np.all(np.linalg.eigvalsh(red.M_red) > 0)
        # 0.5 xdot M_red xdot is the body-by-body kinetic energy
        assert 0.5 * xd[k] @ red.M_red @ xd[k] == pytest.approx(sc.kinetic_energy(p, x[k], xd[k]), rel=1e-9)
        Jinv = np.linalg.inv(st.J)
        assert _rel(red.M_CI, Jinv.T @ red.M_red @ Jinv) < 1e-12
        A = np.abs(red.M_CI)
        lam = (A.sum(axis=1) - np.diag(A)) / (2 * np.diag(A))
        assert red.lam == pytest.approx(lam, rel=1e-12)
        assert red.MCI == pytest.approx(np.log(1 + lam), rel=1e-12)


def test_decomposition_adds_up(ref, cases):
    x, xd, xdd = cases
    st = ref.state(x[0], xd[0], xdd[0])
    dec = ref.decompose(st)
    tau = ref.inverse_dynamics(st).tau_leg
    assert _rel(dec["M_i"] @ xdd[0] + dec["C_i"] + dec["G_i"], tau) < 1e-10


def test_evaluate_keys_and_shapes(ref, cases):
    x, xd, xdd = cases
    out = ref.evaluate(x[:3], xd[:3], xdd[:3])
    assert set(out) == set(KINEMATIC_KEYS + DYNAMIC_KEYS + DECOMPOSITION_KEYS)
    assert out["J"].shape == (3, 6, 6) and out["J_wi"].shape == (3, 6, 3, 6) and out["M_i"].shape == (3, 6, 3, 6)
    one = ref.evaluate(x[2:3], xd[2:3], xdd[2:3], decompose=False)
    assert "M_i" not in one
    assert np.abs(one["F"][0] - out["F"][2]).max() < 1e-9 * np.abs(out["F"][2]).max()


def test_errors(p, ref):
    with pytest.raises(InputShapeError, match=r"\(N, 6\)"):
        ref.evaluate(np.zeros((2, 3)))
    with pytest.raises(InputShapeError, match="not finite"):
        ref.evaluate([p.home_pose], [[0, 0, math.nan, 0, 0, 0]])
    with pytest.raises(WorkspaceError, match="stroke"):
        ref.state(p.home_pose + [0, 0, 0.4, 0, 0, 0])
    # pitch 0.5 rad: strokes and U joints fine, spherical joints tilt by 53 deg > 45 deg
    with pytest.raises(WorkspaceError, match="spherical-joint angle"):
        ref.state(p.home_pose + [0, 0, 0, 0, 0.5, 0])
