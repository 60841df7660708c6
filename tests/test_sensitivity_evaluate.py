"""compare.sensitivity.evaluate and the declared states (compare.mechanisms.sensitivity,
the paper's compare.mechanisms.pkm_3ups_up.sensitivity): the two backends agree, the
outputs are what their definitions say, the paper's states are Eq. (31) and its plane."""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare import mechanisms
from compare.mechanisms.pkm_3ups_up import sensitivity as paper_sens
from compare.mechanisms.sensitivity import GENERIC, SensitivityStates, generic_states
from compare.sensitivity.evaluate import output_names, outputs, outputs_compiled


@pytest.fixture(scope="module")
def paper_states(params):
    mech = mechanisms.get("3ups_up")
    dyn = mech.dynamics(params)
    st = mech.sensitivity_setup().states(mech, params, {"grid_step": 0.4, "grid_extent": 0.8}, dyn, 6, "compiled")
    return mech, dyn, st


def test_compiled_outputs_match_the_python_route(fivebar_installed, paper_states):
    mech = fivebar_installed
    p = mech.default_params()
    dyn = mech.dynamics(p)
    for d, st in ((dyn, generic_states(mech, p, {"workspace_states": 3}, dyn, 12, "python")), paper_states[1:]):
        y_python, _, k_python = outputs(d, st)
        y_compiled, k_compiled = outputs_compiled(d, st)
        np.testing.assert_allclose(y_compiled, y_python, rtol=1e-12, atol=1e-12 * np.abs(y_python).max())
        assert k_compiled == k_python


def test_outputs_are_their_definitions(paper_states):
    """Peak |F| over the circle, the mean MCI over the plane's points, F and M_CI at the pose:
    each by the reference's own batch at those states."""
    mech, dyn, st = paper_states
    y, _, kmax = outputs(dyn, st)
    names = [n for n, _, _ in output_names(3, "N", "kg")]
    ref = mech.reference(mech.default_params())
    t = st.trajectory
    F = np.array([ref.inverse_dynamics(ref.state(t.x[k], t.xdot[k], t.xddot[k], check=False)).F for k in range(t.n)])
    mcis = np.array([ref.reduced(ref.state(x, check=False)).MCI for x in st.mean.x])
    s0 = ref.state(st.point.x[0], st.point.xdot[0], st.point.xddot[0])
    got = dict(zip(names, y, strict=True))
    for i in range(3):
        assert got[f"peak_abs_F{i + 1}"] == pytest.approx(np.abs(F[:, i]).max(), rel=1e-12)
        assert kmax[i] == int(np.argmax(np.abs(F[:, i])))
        assert got[f"mean_MCI{i + 1}"] == pytest.approx(mcis[:, i].mean(), rel=1e-12)
    assert got["mean_MCI"] == pytest.approx(mcis.mean(), rel=1e-12)
    np.testing.assert_allclose([got[f"F{i + 1}"] for i in range(3)], ref.inverse_dynamics(s0).F, rtol=1e-12)
    M = ref.reduced(s0).M_CI
    assert got["Mci_23"] == pytest.approx(M[1, 2], rel=1e-12) and len(names) == 16


def test_paper_default_pose_is_the_circle_at_t0(params):
    """Eq. (31) at t = 0: r = (0.3, 0, 1.3) m, v = (0, 0.3 w, 0), a = (-0.3 w^2, 0, 0), w = 0.4 pi."""
    w = 0.4 * math.pi
    mech = mechanisms.get("3ups_up")
    st = mech.sensitivity_setup().states(mech, params, {"grid_step": 0.5}, mech.dynamics(params), 4, "compiled")
    np.testing.assert_allclose(st.point.x[0], [0.3, 0.0, 1.3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(st.point.xdot[0], [0.0, 0.3 * w, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(st.point.xddot[0], [-0.3 * w * w, 0.0, 0.0], rtol=0, atol=1e-15)
    assert not np.signbit(st.point.xdot[0]).any()  # no -0.0 in a document
    assert st.point_check and st.point_options == ("--pose", "--vel", "--acc")
    # t_k = 5 k / 4 s: quarter turns
    np.testing.assert_allclose(st.trajectory.x[:, :2], [[0.3, 0], [0, 0.3], [-0.3, 0], [0, -0.3]], rtol=0, atol=1e-15)
    one = paper_sens.circle(1)  # one sample: t = 0 only
    assert one.x.shape == (1, 3) and np.allclose(one.x[0], st.point.x[0], rtol=0, atol=1e-15)
    given = mech.sensitivity_setup().states(mech, params, {"grid_step": 0.5, "pose": [0.2, 0.1, 1.3]},
                                            mech.dynamics(params), 4, "compiled")
    np.testing.assert_allclose(given.point.x[0], [0.2, 0.1, 1.3])
    np.testing.assert_allclose(given.point.xdot[0], st.point.xdot[0])  # the circle's rates where not given


def test_paper_plane_points_are_the_workspace_of_the_nominal_parameters(params):
    """The grid: x fastest, spacing and extent as given, Z fixed; every kept point is in the
    workspace of Eq. (34) (explicit test) and every dropped one is not; both backends keep the same."""
    g = paper_sens.grid(1.3, 0.5, 1.0)
    assert g.shape == (25, 3) and np.all(g[:, 2] == 1.3)
    np.testing.assert_allclose(g[:5, 0], [-1, -0.5, 0, 0.5, 1]) and np.testing.assert_allclose(g[:5, 1], -1)
    mech = mechanisms.get("3ups_up")
    dyn = mech.dynamics(params)
    kept = paper_sens.workspace_points(dyn, g, "compiled")
    np.testing.assert_array_equal(kept, paper_sens.workspace_points(dyn, g, "python"))
    inside = mech.in_workspace(params, g)
    np.testing.assert_array_equal(kept, g[inside])
    assert 0 < len(kept) < len(g)


def test_generic_declaration(fivebar_installed):
    mech = fivebar_installed
    assert mech.sensitivity_setup() is GENERIC and GENERIC.kinds() is None and not GENERIC.friction
    p = mech.default_params()
    st = generic_states(mech, p, {}, mech.dynamics(p), 7, "compiled")
    assert st.trajectory.n == 7 and st.mean.n == 20 and st.options == {"workspace_states": 20, "seed": 0}
    np.testing.assert_array_equal(st.point.x[0], mech.trajectory(7, p).x[0])
    np.testing.assert_array_equal(st.mean.x, mech.random_states(p, 20, 0).x)
    assert (st.trajectory_warm, st.mean_warm, st.point_check, st.point_options) == ("path", "cold", False, None)


def test_unknown_warm_start_is_refused(fivebar_installed):
    mech = fivebar_installed
    p = mech.default_params()
    st = generic_states(mech, p, {}, mech.dynamics(p), 3, "compiled")
    with pytest.raises(ValueError, match="warm start 'hot'"):
        SensitivityStates(st.trajectory, st.mean, st.point, "x", mean_warm="hot")


def test_mci_output_names_are_unambiguous_from_ten_actuators():
    from compare.sensitivity.evaluate import output_names

    three = [n for n, _, _ in output_names(3, "N", "kg") if n.startswith("Mci")]
    assert three == ["Mci_11", "Mci_12", "Mci_13", "Mci_22", "Mci_23", "Mci_33"]  # the paper's, as before
    twelve = [n for n, _, _ in output_names(12, "N*m", "kg*m^2") if n.startswith("Mci")]
    assert len(twelve) == len(set(twelve)) == 12 * 13 // 2
    assert "Mci_11_12" in twelve and "Mci_1_12" in twelve and "Mci_1112" not in twelve
