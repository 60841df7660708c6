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


def test_difference_is_one_sided_at_a_bound_and_central_inside():
    """exp(p), defined only for p >= 0: forward three-point formula at 0 (truncation
    ~h^2 / 3 ~ 3e-9 at h = 1e-4), central inside, and no route where neither side is valid."""
    from urdf.errors import ParameterError

    def f(p):
        if p < 0:
            raise ParameterError(f"p = {p!r}: must be >= 0")
        return np.array([np.exp(p)])

    d, route = gs.difference(f, 0.0, 1e-4, f(0.0))
    assert route == "forward-difference" and d[0] == pytest.approx(1.0, abs=1e-8)
    d, route = gs.difference(lambda p: -f(-p), 0.0, 1e-4, -f(0.0))  # mirrored: valid for p <= 0 only
    assert route == "backward-difference" and d[0] == pytest.approx(1.0, abs=1e-8)
    d, route = gs.difference(f, 1.0, 1e-4, f(1.0))
    assert route == "central-difference" and d[0] == pytest.approx(np.e, rel=1e-7)

    def point(p):
        if p != 0.0:
            raise ParameterError(f"p = {p!r}: must be 0")
        return np.array([1.0])

    d, route = gs.difference(point, 0.0, 1e-4, point(0.0))
    assert d is None and route.startswith("not differentiable (p = ") and "must be 0" in route


def test_one_sided_difference_of_the_model_matches_the_central_one(setup):
    """The model's own outputs: with the upper side refused, the backward formula at the
    same step agrees with the central difference (both O(h^2))."""
    mech, p, dyn, traj, pts = setup
    from urdf.errors import ParameterError

    p0 = gs.param_value(p, "a")

    def y_at(v, limit=None):
        if limit is not None and v > limit:
            raise ParameterError(f"a = {v!r}: above {limit!r}")
        return gs._outputs(mech, mech.dynamics(gs.with_param(p, "a", v)), traj, pts)[0]

    y0 = y_at(p0)
    cd, r_cd = gs.difference(y_at, p0, 1e-4 * p0, y0)
    bd, r_bd = gs.difference(lambda v: y_at(v, limit=p0), p0, 1e-4 * p0, y0)
    assert (r_cd, r_bd) == ("central-difference", "backward-difference")
    np.testing.assert_allclose(bd, cd, rtol=1e-5, atol=1e-7 * np.abs(y0).max())


def test_a_parameter_listed_twice_is_refused(setup):
    mech, p, *_ = setup
    with pytest.raises(gs.GenericSensitivityError, match="m_a listed twice"):
        gs.sensitivity_table(mech, p, names=["m_a", "I_a", "m_a"], circle_samples=4, workspace_states=2)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"rel_steps": (0.0, 0.0)}, "--rel-steps 0 0: need 0 < H2 < H1 < 0.5"),
    ({"rel_steps": (float("nan"), 1e-4)}, "--rel-steps nan 0.0001"),
    ({"step_tol": -1.0}, "--step-tol -1"),
])
def test_bad_steps_are_refused(setup, kwargs, fragment):
    mech, p, *_ = setup
    with pytest.raises(gs.GenericSensitivityError, match=fragment.replace(".", r"\.")):
        gs.sensitivity_table(mech, p, names=["a"], circle_samples=4, workspace_states=2, **kwargs)


def test_step_and_route_checks_are_reported(setup):
    mech, p, *_ = setup
    res = gs.sensitivity_table(mech, p, names=["m_a", "a"], circle_samples=8, workspace_states=3, check=True,
                               rel_steps=(1e-3, 1e-4))
    assert res["rel_steps"] == [1e-3, 1e-4]
    for r in res["rows"]:
        if r["parameter"] == "m_a":  # regressor vs its central-difference check
            assert r["route"] == "regressor" and not np.isfinite(r["step_diff"])
            assert r["check_diff"] < 1e-5 or not np.isfinite(r["S"]), r
        else:
            assert r["route"] == "central-difference" and not np.isfinite(r["check_diff"])
            assert r["step_diff"] < 1e-3 or not np.isfinite(r["S"]), r
    for fmt in ("md", "csv", "json"):
        assert "nan" not in gs.format_table(res, fmt).lower()


def test_compiled_outputs_match_the_python_route(setup):
    mech, p, dyn, traj, pts = setup
    y_python, _ = gs._outputs(mech, dyn, traj, pts)
    y_compiled = gs._outputs_compiled(dyn, traj, pts)
    np.testing.assert_allclose(y_compiled, y_python, rtol=1e-12, atol=1e-12 * np.abs(y_python).max())


def test_backends_give_the_same_table(setup):
    mech, p, *_ = setup
    kw = dict(circle_samples=8, workspace_states=3, check=True)
    c = gs.sensitivity_table(mech, p, backend="compiled", **kw)
    py = gs.sensitivity_table(mech, p, backend="python", **kw)
    assert not gs.disagreements(c, py)


def test_disagreements_finds_what_rounding_cannot_explain(setup):
    mech, p, *_ = setup
    a = gs.sensitivity_table(mech, p, names=["a", "m_a"], circle_samples=8, workspace_states=3)
    assert not gs.disagreements(a, a)
    row = next(i for i, r in enumerate(a["rows"]) if r["route"] == "central-difference" and abs(r["S"]) > 0.01)
    for key, factor in (("S", 1 + 1e-6), ("y", 1 + 1e-9)):
        b = {**a, "rows": [dict(r) for r in a["rows"]]}
        b["rows"][row][key] *= factor
        assert [r["why"] for r in gs.disagreements(b, a)] == [key]
    b = {**a, "rows": [dict(r) for r in a["rows"]]}
    b["rows"][row]["route"] = "forward-difference"
    assert [r["why"] for r in gs.disagreements(b, a)] == ["output, parameter or route"]


def test_an_unknown_backend_is_refused(setup):
    mech, p, *_ = setup
    with pytest.raises(Exception, match="backend"):
        gs.sensitivity_table(mech, p, backend="fortran")
