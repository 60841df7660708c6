"""The exact explicit Stewart model: every term against the Pinocchio reference to
<= 1e-9 relative, on the default and on a deliberately asymmetric platform; plus its
own energy balance, finite differences and input errors."""

import math

import numpy as np
import pytest
import stewart_cases as sc

from explicit.stewart import TERM_KEYS, TERMS, evaluate_exact, kinematics, workspace_values
from explicit.stewart.exact import kinetic_energy, potential_energy
from pinmodel.stewart import StewartReference
from urdf.errors import InputShapeError, SingularPoseError, WorkspaceError
from urdf.stewart import default_stewart_params

RTOL = 1e-9


def _rot(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def asymmetric_params():
    """Full (non-diagonal) inertia tensors, an off-axis platform centroid, a tilted base:
    nothing the default file's symmetry could hide."""
    p = default_stewart_params()
    Rc, Rr, Rp = _rot([1, 2, 3], 0.4), _rot([-2, 1, 0.5], 0.7), _rot([0.3, -1, 2], 0.5)
    tilt = math.radians(20)
    return p.replace(
        I_cylinder=tuple(map(tuple, Rc @ np.diag([0.08, 0.075, 0.006]) @ Rc.T)),
        I_rod=tuple(map(tuple, Rr @ np.diag([0.05, 0.048, 0.003]) @ Rr.T)),
        I_platform=tuple(map(tuple, Rp @ np.diag([0.6, 0.8, 1.3]) @ Rp.T)),
        platform_com=(0.03, -0.02, 0.06), m_rod=2.1, cylinder_com=0.18, rod_com=0.27, rotor_inertia=3e-5,
        gravity=(9.81 * math.sin(tilt), 0.0, -9.81 * math.cos(tilt)),
    )


@pytest.fixture(scope="module", params=["default", "asymmetric"])
def setup(request):
    p = default_stewart_params() if request.param == "default" else asymmetric_params()
    ref = StewartReference.from_params(p)
    x, xd, xdd = sc.workspace_states(p, 16, seed=5)
    return p, ref, (x, xd, xdd), ref.evaluate(x, xd, xdd)


def test_every_term_agrees_with_the_reference(setup):
    p, _, (x, xd, xdd), r = setup
    e = evaluate_exact(p, x, xd, xdd).as_dict()
    assert set(e) == set(TERM_KEYS) == set(r)
    worst = {}
    for t in TERMS:
        assert e[t.key].shape == (len(x),) + t.shape, t.key
        assert r[t.key].shape == e[t.key].shape, t.key
        worst[t.key] = float(np.abs(e[t.key] - r[t.key]).max() / np.abs(r[t.key]).max())
    bad = {k: v for k, v in worst.items() if not v <= RTOL}
    assert not bad, bad


def test_external_wrench(setup):
    p, ref, (x, xd, xdd), _ = setup
    w = np.array([12.0, -7.0, 30.0, 2.0, -1.5, 0.8])
    out = evaluate_exact(p, x[:4], xd[:4], xdd[:4], wrench=w)
    for k in range(4):
        F = ref.inverse_dynamics(ref.state(x[k], xd[k], xdd[k]), wrench=w).F
        assert np.abs(out.F[k] - F).max() <= RTOL * np.abs(F).max()


def test_task_space_identity_and_symmetry(setup):
    p, _, (x, xd, xdd), _ = setup
    o = evaluate_exact(p, x, xd, xdd)
    lhs = np.einsum("nji,nj->ni", o.J, o.F)
    rhs = np.einsum("nij,nj->ni", o.M_red, xdd) + o.h + o.g
    assert np.abs(lhs - rhs).max() < 1e-12 * np.abs(lhs).max()
    # M_red comes from Newton-Euler (E7), not from an energy: symmetry is a check of the derivation
    assert np.abs(o.M_red - np.swapaxes(o.M_red, 1, 2)).max() < 1e-12 * np.abs(o.M_red).max()
    T = kinetic_energy(p, x, xd)
    assert 0.5 * np.einsum("ni,nij,nj->n", xd, o.M_red, xd) == pytest.approx(T, rel=1e-12)
    assert T == pytest.approx([sc.kinetic_energy(p, x[k], xd[k]) for k in range(len(x))], rel=1e-9)
    assert potential_energy(p, x) == pytest.approx([sc.potential_energy(p, x[k]) for k in range(len(x))],
                                                   rel=1e-12)


def test_power_balance_along_a_trajectory():
    p = asymmetric_params()
    t = np.linspace(0.0, 3.0, 7)
    h = 1e-3
    x, xd, xdd = sc.trajectory(p, t)
    o = evaluate_exact(p, x, xd, xdd)
    power = (o.F * o.Ldot).sum(axis=1)

    def energy(dt):
        xs, xds, _ = sc.trajectory(p, t + dt)
        return kinetic_energy(p, xs, xds) + potential_energy(p, xs)

    dE = sc.d_dt(energy, h)
    assert np.abs(power - dE).max() < 1e-8 * np.abs(power).max()


def test_kinematics_against_finite_differences():
    p = default_stewart_params()
    x, xd, _ = sc.workspace_states(p, 5, seed=9)
    k = kinematics(p, x, xd)
    h = 1e-3
    Ls = {s: workspace_values(p, x + s * h * xd)["L"] for s in (-2, -1, 0, 1, 2)}
    Ld = (Ls[-2] - 8 * Ls[-1] + 8 * Ls[1] - Ls[2]) / (12 * h)
    Ldd = (-Ls[2] + 16 * Ls[1] - 30 * Ls[0] + 16 * Ls[-1] - Ls[-2]) / (12 * h * h)
    assert np.abs(k.Ldot - Ld).max() < 1e-9 * np.abs(Ld).max()
    assert np.abs(k.Jdot_v - Ldd).max() < 1e-6 * np.abs(Ldd).max()
    # J column by column
    for c in range(6):
        dx = np.zeros(6)
        dx[c] = 1e-5
        col = (workspace_values(p, x + dx)["L"] - workspace_values(p, x - dx)["L"]) / 2e-5
        assert np.abs(k.J[:, :, c] - col).max() < 1e-8


def test_batch_equals_one_by_one():
    p = default_stewart_params()
    x, xd, xdd = sc.workspace_states(p, 6, seed=2)
    batch = evaluate_exact(p, x, xd, xdd)
    for k in range(6):
        one = evaluate_exact(p, x[k:k + 1], xd[k:k + 1], xdd[k:k + 1])
        for key in TERM_KEYS:
            assert np.array_equal(getattr(one, key)[0], getattr(batch, key)[k]) or np.allclose(
                getattr(one, key)[0], getattr(batch, key)[k], rtol=1e-14, atol=1e-14), key
    sub = batch.take([1, 3])
    assert sub.n == 2 and np.array_equal(sub.F, batch.F[[1, 3]])


def test_input_errors():
    p = default_stewart_params()
    z = np.zeros((1, 6))
    home = p.home_pose[None]
    with pytest.raises(InputShapeError, match=r"x: shape \(1, 3\)"):
        evaluate_exact(p, np.zeros((1, 3)), z, z)
    with pytest.raises(InputShapeError, match="xddot: shape"):
        evaluate_exact(p, home, z, np.zeros((2, 6)))
    with pytest.raises(InputShapeError, match="not finite"):
        evaluate_exact(p, home, [[0, 0, 0, math.inf, 0, 0]], z)
    with pytest.raises(InputShapeError, match="wrench"):
        evaluate_exact(p, home, z, z, wrench=[1, 2, 3])
    with pytest.raises(WorkspaceError, match="L.*stroke"):
        evaluate_exact(p, home + [0, 0, 0.4, 0, 0, 0], z, z)
    with pytest.raises(WorkspaceError, match="spherical-joint angle"):
        evaluate_exact(p, home + [0, 0, 0, 0, 0.5, 0], z, z)
    with pytest.raises(WorkspaceError, match="pitch"):
        evaluate_exact(p, home + [0, 0, 0, 0, math.pi / 2, 0], z, z)
    with pytest.raises(SingularPoseError, match="gimbal lock"):
        evaluate_exact(p, home + [0, 0, 0, 0, math.pi / 2, 0], z, z, check_workspace=False)
