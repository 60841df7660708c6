"""compare.sensitivity.routes: the regressor route against central differences of rebuilt
models, closed forms, and the difference stencil.

Independent expectations: central differences of the paper's reference rebuilt with
``params.replace(...)`` (independent of ``with_param``) at a general state; the paper's
tree torques by Pinocchio's RNEA; closed forms of the five-bar: a crank's own inertia
I_a enters M_CI (crank coordinates) as +1 on its diagonal and nowhere else, and the
crank torque as I_a thetaddot_i.

Tolerances: central differences with relative step h = 1e-4 have truncation error
~h^2 ~ 1e-8 and round-off ~1e-13 / h ~ 1e-9 relative for parameters of order one; for
the smallest parameters (I_l_zz ~ 0.03 kg m^2, whose effect is ~1e-4 of the output)
round-off grows to ~1e-6, so derivatives are compared with rtol = 1e-5 relative to the
largest derivative of that output group.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from compare import mechanisms
from compare.mechanisms.pkm_3ups_up.sensitivity import INERTIAL_PARAMS
from compare.sensitivity import param_value, with_param
from compare.sensitivity.routes import difference, forces, inertial_direction, mci
from pinmodel import ReferenceModel, solve_state

STATE = ([0.25, -0.15, 1.35], [0.2, 0.3, -0.1], [-0.8, 0.5, 0.4])  # r_A, v_A, vdot_A (SI)
TOL = 1e-5


def _perturbed(params, name, value):
    """params with one parameter changed, through params.replace (independent of with_param)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if name.startswith("I_") and name != "I_mi":
            base, k = name[:3], {"xx": 0, "yy": 1, "zz": 2}[name[4:]]
            I = np.array(getattr(params, base))
            I[k, k] = value
            return params.replace(**{base: I})
        return params.replace(**{name: value})


def _value(params, name):
    if name.startswith("I_") and name != "I_mi":
        k = {"xx": 0, "yy": 1, "zz": 2}[name[4:]]
        return float(np.array(getattr(params, name[:3]))[k, k])
    return float(getattr(params, name))


@pytest.fixture(scope="module")
def paper(params):
    """The paper's dynamics, the general state, and the directions of every inertial parameter."""
    mech = mechanisms.get("3ups_up")
    dyn = mech.dynamics(params)
    dirs = [inertial_direction(mech, params, n, dyn) for n in INERTIAL_PARAMS]
    assert all(d is not None for d in dirs)  # every declared inertial parameter is found inertial
    dpi = np.stack([d[0] for d in dirs], axis=1)
    darm = np.stack([d[1] for d in dirs], axis=1)
    return mech, dyn, solve_state(dyn.m, *STATE), dpi, darm


@pytest.fixture(scope="module")
def central(params):
    """Central differences of F, M_CI, MCI of the rebuilt reference, every inertial parameter."""
    out = {}
    for name in INERTIAL_PARAMS:
        p0 = _value(params, name)
        h = 1e-4 * p0
        res = []
        for v in (p0 + h, p0 - h):
            ref = ReferenceModel.from_params(_perturbed(params, name, v))
            st = ref.state(*STATE)
            red = ref.reduced(st)
            res.append((ref.inverse_dynamics(st).F, red.M_CI, red.MCI))
        out[name] = tuple((a - b) / (2 * h) for a, b in zip(res[0], res[1], strict=True))
    return out


def test_regressor_driving_force_derivatives_equal_central_differences(paper, central):
    _, dyn, st, dpi, darm = paper
    _, dF = forces(dyn, st, dpi, darm)
    scale = np.abs(np.array([central[n][0] for n in INERTIAL_PARAMS])).max()
    for k, name in enumerate(INERTIAL_PARAMS):
        err = np.abs(dF[:, k] - central[name][0]).max()
        bound = TOL * max(np.abs(central[name][0]).max(), 1e-6 * scale)
        assert err <= bound, (name, dF[:, k], central[name][0])


def test_regressor_mci_derivatives_equal_central_differences(paper, central):
    _, dyn, st, dpi, darm = paper
    _, _, dM, dmci = mci(dyn, st, dpi, darm)
    for k, name in enumerate(INERTIAL_PARAMS):
        cd_M, cd_mci = central[name][1], central[name][2]
        assert np.abs(dM[:, :, k] - cd_M).max() <= TOL * np.abs(cd_M).max() + 1e-12, name
        assert np.abs(dmci[:, k] - cd_mci).max() <= TOL * np.abs(cd_mci).max() + 1e-14, name


def test_regressor_reproduces_the_tree_torques(params, paper):
    """Y(q, qdot, qddot) sum_k (dpi/dp_k) p_k + sum_k (darm/dp_k) p_k qddot = RNEA: pi is
    homogeneous of degree one in the masses and the (here diagonal) inertias, and the
    armature M_s = (2 pi / p)^2 I_mi in I_mi, so the directions are complete."""
    import pinocchio as pin

    mech, dyn, st, dpi, darm = paper
    for name in ("I_l", "I_u", "I_m", "I_c"):  # the premise: no off-diagonal part
        I = np.array(getattr(params, name))
        assert np.all(I == np.diag(np.diag(I))), name
    phi = np.array([param_value(params, n) for n in INERTIAL_PARAMS])
    model, data = dyn.m.model, dyn.m.data
    Y = pin.computeJointTorqueRegressor(model, data, st.q, st.qdot, st.qddot)
    tau = pin.rnea(model, data, st.q, st.qdot, st.qddot)
    M_s = (2 * math.pi / params.p) ** 2 * params.I_mi
    arm = np.zeros(model.nv)
    arm[dyn.m.act_v] = M_s * st.qddot[dyn.m.act_v]
    assert np.allclose(darm @ phi, model.armature, rtol=0, atol=1e-12 * M_s)
    assert np.allclose(Y @ dpi @ phi + arm, tau, rtol=0, atol=1e-9 * np.abs(tau).max())


def test_geometric_parameters_are_not_inertial(params, paper):
    mech, dyn, *_ = paper
    for name in ("a", "b", "l_r1", "l_u2", "l_c1", "l_m", "p"):
        assert inertial_direction(mech, params, name, dyn) is None, name


# --------------------------------------------------------------- the five-bar plugin
@pytest.fixture
def fivebar(fivebar_installed):
    from compare.mechanisms.sensitivity import generic_states

    mech = fivebar_installed
    p = mech.default_params()
    dyn = mech.dynamics(p)
    return mech, p, dyn, generic_states(mech, p, {"workspace_states": 4}, dyn, 12, "python")


@pytest.mark.parametrize("name", ["m_a", "m_b", "I_a", "I_b"])
def test_regressor_route_matches_rebuilt_models(fivebar, name):
    from compare.sensitivity.evaluate import outputs

    mech, p, dyn, st = fivebar
    d_pi = inertial_direction(mech, p, name, dyn)
    y0, dy, _ = outputs(dyn, st, dpi=d_pi[0][:, None], darm=d_pi[1][:, None])
    p0 = param_value(p, name)
    h = 1e-4 * p0
    yp = outputs(mech.dynamics(with_param(p, name, p0 + h)), st)[0]
    ym = outputs(mech.dynamics(with_param(p, name, p0 - h)), st)[0]
    np.testing.assert_allclose(dy[:, 0], (yp - ym) / (2 * h), rtol=1e-6, atol=1e-8 * np.abs(y0).max())


def test_crank_inertia_closed_form(fivebar):
    mech, p, dyn, st = fivebar
    d_pi = inertial_direction(mech, p, "I_a", dyn)
    t = st.trajectory
    s = solve_state(dyn.m, t.x[0], t.xdot[0], t.xddot[0])
    _, _, dM, _ = mci(dyn, s, d_pi[0][:, None], d_pi[1][:, None])
    np.testing.assert_allclose(dM[:, :, 0], np.eye(2), atol=1e-12)
    _, dF = forces(dyn, s, d_pi[0][:, None], d_pi[1][:, None])
    np.testing.assert_allclose(dF[:, 0], s.qddot[dyn.m.act_v], rtol=1e-12, atol=1e-12)


def test_difference_is_one_sided_at_a_bound_and_central_inside():
    """exp(p), defined only for p >= 0: forward three-point formula at 0 (truncation
    ~h^2 / 3 ~ 3e-9 at h = 1e-4), central inside, and no route where neither side is valid."""
    from urdf.errors import ParameterError

    def f(p):
        if p < 0:
            raise ParameterError(f"p = {p!r}: must be >= 0")
        return np.array([np.exp(p)])

    d, route = difference(f, 0.0, 1e-4, f(0.0))
    assert route == "forward-difference" and d[0] == pytest.approx(1.0, abs=1e-8)
    d, route = difference(lambda p: -f(-p), 0.0, 1e-4, -f(0.0))  # mirrored: valid for p <= 0 only
    assert route == "backward-difference" and d[0] == pytest.approx(1.0, abs=1e-8)
    d, route = difference(f, 1.0, 1e-4, f(1.0))
    assert route == "central-difference" and d[0] == pytest.approx(np.e, rel=1e-7)

    def point(p):
        if p != 0.0:
            raise ParameterError(f"p = {p!r}: must be 0")
        return np.array([1.0])

    d, route = difference(point, 0.0, 1e-4, point(0.0))
    assert d is None and route.startswith("not differentiable (p = ") and "must be 0" in route


def test_one_sided_difference_of_the_model_matches_the_central_one(fivebar):
    """The model's own outputs: with the upper side refused, the backward formula at the
    same step agrees with the central difference (both O(h^2))."""
    from compare.sensitivity.evaluate import outputs
    from urdf.errors import ParameterError

    mech, p, dyn, st = fivebar
    p0 = param_value(p, "a")

    def y_at(v, limit=None):
        if limit is not None and v > limit:
            raise ParameterError(f"a = {v!r}: above {limit!r}")
        return outputs(mech.dynamics(with_param(p, "a", v)), st)[0]

    y0 = y_at(p0)
    cd, r_cd = difference(y_at, p0, 1e-4 * p0, y0)
    bd, r_bd = difference(lambda v: y_at(v, limit=p0), p0, 1e-4 * p0, y0)
    assert (r_cd, r_bd) == ("central-difference", "backward-difference")
    np.testing.assert_allclose(bd, cd, rtol=1e-5, atol=1e-7 * np.abs(y0).max())
