"""The generic mechanism base (compare/mechanisms/base.py) on a mechanism where each rule matters.

The test mechanism is the crank-rocker with a viscous friction pair of
``tests/generic_cases.py``: with friction on, the crank torque must grow by the closed
form of the power balance (sum mu_v r^2 qdot_j^2 / thetadot) on both routes of the
reference batch; the random states must fill their own boxes (rates within the rate
bound, accelerations within the acceleration bound, 100 times larger here); bad state
arrays are refused; ``check``'s random states follow the seed.
"""

from __future__ import annotations

import numpy as np
import pytest
from generic_cases import A_MAX, MECHANISM, V_MAX, friction_torque, joint_rates

from urdf.errors import InputShapeError


@pytest.fixture(scope="module")
def mech():
    return MECHANISM


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_friction_reaches_the_reference_on_every_route(mech, backend):
    """reference_batch(friction=True) - reference_batch(friction=False) = the viscous pair's
    dissipated power over thetadot, at every trajectory state, on both backends."""
    p = mech.default_params()
    st = mech.trajectory(12, p)
    on = mech.reference_batch(p, st.x, st.xdot, st.xddot, friction=True, backend=backend)
    off = mech.reference_batch(p, st.x, st.xdot, st.xddot, friction=False, backend=backend)
    rates = joint_rates(mech, p, st.x, st.xdot)
    want = friction_torque(rates[:, 0], rates[:, 1], st.xdot[:, 0])
    got = on["F"][:, 0] - off["F"][:, 0]
    assert np.abs(want).min() > 1e-3  # N*m: the friction shows
    assert np.abs(got - want).max() <= 1e-7 * np.abs(want).max()


def test_random_states_draw_rates_and_accelerations_each_within_its_own_bound(mech):
    """400 states: |xdot| <= V_MAX and |xddot| <= A_MAX (A_MAX = 100 V_MAX), and each fills
    its own interval on both sides (a uniform draw misses the outer tenth of an interval
    with probability 0.9^400 ~ 5e-19 per side)."""
    p = mech.default_params()
    st = mech.random_states(p, 400, seed=11)
    lo, hi, vmax, amax = mech.random_box(p)
    assert (vmax, amax) == (V_MAX, A_MAX)
    assert np.all((st.x >= lo) & (st.x <= hi))
    assert np.abs(st.xdot).max() <= vmax and np.abs(st.xddot).max() <= amax
    for v, bound in ((st.xdot, vmax), (st.xddot, amax)):
        assert v.max() > 0.9 * bound and v.min() < -0.9 * bound
    assert np.isnan(st.t).all()


def test_random_states_follow_the_seed_through_check(mech):
    """check's states: the trajectory, then random_states with the given seed (same seed,
    same states; another seed, other states)."""
    p = mech.default_params()
    a = mech.check_states(p, 5, 6, seed=3)
    b = mech.check_states(p, 5, 6, seed=4)
    r = mech.random_states(p, 6, seed=3)
    assert a.n == 11
    assert np.array_equal(a.x[5:], r.x) and np.array_equal(a.xdot[5:], r.xdot)
    assert np.array_equal(a.x[:5], b.x[:5]) and not np.array_equal(a.x[5:], b.x[5:])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("which", [0, 1, 2])
def test_state_arrays_with_a_non_finite_entry_are_refused(mech, bad, which):
    arrays = [np.array([[0.3], [0.5]]), np.array([[0.1], [0.2]]), np.array([[1.0], [2.0]])]
    arrays[which][1, 0] = bad
    with pytest.raises(InputShapeError, match="must be finite"):
        mech.as_states(*arrays)


def test_inverse_of_a_generic_mechanism_gets_the_friction_option(mech):
    """inverse --mechanism NAME --friction (Mechanism.inverse): the reference adds the friction
    pair's torque, its closed form (sum mu_v r^2 qdot_j^2 / thetadot)."""
    p = mech.default_params()
    x, xd, xdd = np.array([[0.8]]), np.array([[1.7]]), np.array([[-0.6]])
    on = mech.inverse("reference", p, x, xd, xdd, friction=True)
    off = mech.inverse("reference", p, x, xd, xdd, friction=False)
    rates = joint_rates(mech, p, x, xd)
    want = float(friction_torque(rates[0, 0], rates[0, 1], 1.7))
    assert want > 1e-3
    assert abs(on["F"][0, 0] - off["F"][0, 0] - want) <= 1e-7 * want
