"""The massless-legs Stewart model: what it drops is measured, and explained exactly.

Its difference from the reference is a finding, not a failure; these tests assert
that the difference is there and is exactly the legs' share: the legs' potential
energy gradient at rest, the legs' kinetic energy in M_red, and linear in the legs'
inertial parameters."""

import numpy as np
import pytest
import stewart_cases as sc

from explicit.stewart import evaluate_exact, evaluate_massless_legs
from pinmodel.stewart import KINEMATIC_KEYS, StewartReference
from urdf.stewart import default_stewart_params


@pytest.fixture(scope="module")
def p():
    return default_stewart_params()


@pytest.fixture(scope="module")
def states(p):
    return sc.workspace_states(p, 24, seed=21)


def _legs_only(p, scale):
    """The leg bodies' masses and inertias scaled by ``scale`` (the platform unchanged)."""
    I_c, I_r = p.inertia("I_cylinder") * scale, p.inertia("I_rod") * scale
    return p.replace(m_cylinder=p.m_cylinder * scale, m_rod=p.m_rod * scale,
                     I_cylinder=tuple(map(tuple, I_c)), I_rod=tuple(map(tuple, I_r)))


def test_kinematics_identical_to_exact(p, states):
    x, xd, xdd = states
    m, e = evaluate_massless_legs(p, x, xd, xdd), evaluate_exact(p, x, xd, xdd)
    for key in KINEMATIC_KEYS:
        assert np.array_equal(getattr(m, key), getattr(e, key)), key
    assert np.all(m.tau_i == 0) and np.all(m.F_n == 0) and np.array_equal(m.F_a, m.F_b)


def test_massless_is_the_zero_leg_mass_limit_of_the_reference(p, states):
    """F_ref is affine in the legs' inertial parameters; massless_legs is its value at 0."""
    x, xd, xdd = states
    x, xd, xdd = x[:6], xd[:6], xdd[:6]
    m = evaluate_massless_legs(p, x, xd, xdd)
    d1 = StewartReference.from_params(p).evaluate(x, xd, xdd, decompose=False)
    d2 = StewartReference.from_params(_legs_only(p, 2.0)).evaluate(x, xd, xdd, decompose=False)
    for key in ("F", "M_red", "h", "g"):
        e1, e2 = d1[key] - getattr(m, key), d2[key] - getattr(m, key)
        assert np.abs(e1).max() > 1e-3 * np.abs(d1[key]).max(), key  # the legs matter
        assert np.abs(e2 - 2.0 * e1).max() < 1e-9 * np.abs(d1[key]).max(), key
    tiny = evaluate_exact(_legs_only(p, 1e-12), x, xd, xdd)
    assert np.abs(tiny.F - m.F).max() < 1e-9 * np.abs(m.F).max()


def test_static_error_is_the_legs_potential_energy_gradient(p, states):
    """At rest, J^T (F_exact - F_massless) = dV_legs/dx (virtual work), V_legs by finite
    differences of the leg centroids of tests/stewart_cases.py."""
    x = states[0][:5]
    z = np.zeros_like(x)
    dF = evaluate_exact(p, x, z, z).F - evaluate_massless_legs(p, x, z, z).F
    J = evaluate_exact(p, x, z, z).J
    legs = p.replace(m_platform=1e-300)  # V of the legs alone (the platform's weight vanishes)
    for k in range(len(x)):
        grad = np.array([sc.d_dt(lambda t, c=c, k=k: sc.potential_energy(legs, x[k] + t * np.eye(6)[c]), 1e-4)
                         for c in range(6)])
        assert np.abs(J[k].T @ dF[k] - grad).max() < 1e-8 * np.abs(grad).max()
    # the order of the error: a sizeable part of each leg's weight, not more than all of it
    weight = (p.m_cylinder + p.m_rod) * 9.81
    assert 0.1 * weight < np.abs(dF).max() < 2.0 * weight


def test_inertia_error_is_the_legs_kinetic_energy(p, states):
    x, xd, xdd = states
    dM = evaluate_exact(p, x, xd, xdd).M_red - evaluate_massless_legs(p, x, xd, xdd).M_red
    legs = p.replace(m_platform=1e-300, I_platform=((1e-300, 0, 0), (0, 1e-300, 0), (0, 0, 1e-300)),
                     rotor_inertia=0.0)
    for k in range(0, len(x), 6):
        T_legs = sc.kinetic_energy(legs, x[k], xd[k])
        assert 0.5 * xd[k] @ dM[k] @ xd[k] == pytest.approx(T_legs, rel=1e-9)
    assert np.all(np.linalg.eigvalsh(dM) > 0)  # ignoring massive legs always underestimates inertia
