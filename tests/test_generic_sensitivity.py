"""Sensitivities of any mechanism (compare.generic_sensitivity), on the five-bar example.

Independent expectations: central differences of rebuilt models (the regressor route
must match them), and closed forms of the five-bar: a crank's own inertia I_a enters
the joint-space inertia M_CI (crank coordinates) as +1 on its diagonal and nowhere
else, and the crank torque as I_a thetaddot_i.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare import generic_sensitivity as gs


@pytest.fixture
def setup(fivebar_installed):
    mech = fivebar_installed
    p = mech.default_params()
    dyn = mech.dynamics(p)
    return mech, p, dyn, mech.trajectory(12, p), mech.random_states(p, 4, 0, dyn).x


def test_routes_follow_the_model(setup):
    mech, p, *_ = setup
    res = gs.sensitivity_table(mech, p, circle_samples=8, workspace_states=3)
    route = {r["parameter"]: r["route"] for r in res["rows"]}
    assert {k for k, v in route.items() if v == "regressor"} == {"m_a", "m_b", "I_a", "I_b"}
    # a centroid offset moves pi quadratically (m c c^T): not a linear inertial parameter
    assert route["c_a"] == route["c_b"] == route["g"] == route["a"] == "central-difference"


@pytest.mark.parametrize("name", ["m_a", "m_b", "I_a", "I_b"])
def test_regressor_route_matches_rebuilt_models(setup, name):
    mech, p, dyn, traj, pts = setup
    d_pi = gs.inertial_direction(mech, p, name, dyn)
    y0, dy = gs._outputs(mech, dyn, traj, pts, d_pi[0][:, None], d_pi[1][:, None])
    p0 = gs.param_value(p, name)
    h = 1e-4 * p0
    yp, _ = gs._outputs(mech, mech.dynamics(gs.with_param(p, name, p0 + h)), traj, pts)
    ym, _ = gs._outputs(mech, mech.dynamics(gs.with_param(p, name, p0 - h)), traj, pts)
    cd = (yp - ym) / (2 * h)
    np.testing.assert_allclose(dy[:, 0], cd, rtol=1e-6, atol=1e-8 * np.abs(y0).max())


def test_crank_inertia_closed_form(setup):
    mech, p, dyn, traj, pts = setup
    from pinmodel import solve_state

    d_pi = gs.inertial_direction(mech, p, "I_a", dyn)
    st = solve_state(dyn.m, traj.x[0], traj.xdot[0], traj.xddot[0])
    _, _, dM, _ = gs._mci(dyn, st, d_pi[0][:, None], d_pi[1][:, None])
    np.testing.assert_allclose(dM[:, :, 0], np.eye(2), atol=1e-12)
    _, dF = gs._forces(dyn, st, d_pi[0][:, None], d_pi[1][:, None])
    np.testing.assert_allclose(dF[:, 0], st.qddot[dyn.m.act_v], rtol=1e-12, atol=1e-12)


def test_unknown_parameter_is_named(setup):
    mech, p, *_ = setup
    with pytest.raises(gs.GenericSensitivityError, match="m_z"):
        gs.sensitivity_table(mech, p, names=["m_z"], circle_samples=4, workspace_states=2)
