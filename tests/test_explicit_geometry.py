"""Tests of explicit.pkm_3ups_up.geometry: exact position maps of the 3UPS/UP manipulator
(docs/mechanism.md section 2)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from explicit.pkm_3ups_up.geometry import as_states, pose, rot_x, rot_y, rot_z, skew, workspace_values
from urdf.errors import InputShapeError, SingularPoseError, WorkspaceError
from urdf.pkm_3ups_up.params import default_params

P = default_params()


def circle(t):
    """Eq. (31): X = 0.3 cos(0.4 pi t), Y = 0.3 sin(0.4 pi t), Z = 1.3 m."""
    w = 0.4 * math.pi
    t = np.asarray(t, dtype=float)
    return np.stack([0.3 * np.cos(w * t), 0.3 * np.sin(w * t), np.full_like(t, 1.3)], axis=1)


def random_workspace(n, seed=0):
    rng = np.random.default_rng(seed)
    r = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), rng.uniform(1.15, 1.45, n)])
    return r


POSES = np.vstack([circle(np.linspace(0, 5, 9)), random_workspace(20)])


def test_rotations_and_skew():
    ang = np.array([0.3, -1.1])
    for Rf, axis in ((rot_x, 0), (rot_y, 1), (rot_z, 2)):
        R = Rf(ang)
        assert R.shape == (2, 3, 3)
        np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-15)
        np.testing.assert_allclose(np.linalg.det(R), 1.0)
        ex = np.eye(3)[axis]
        np.testing.assert_allclose(R @ ex, np.broadcast_to(ex, (2, 3)), atol=1e-15)
    # right-handed: Rz(pi/2) x = y, Rx(pi/2) y = z, Ry(pi/2) z = x
    np.testing.assert_allclose(rot_z(math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rot_x(math.pi / 2) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(rot_y(math.pi / 2) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    x, y = np.array([[1.0, 2.0, 3.0]]), np.array([[-0.5, 0.7, 0.2]])
    np.testing.assert_allclose(np.einsum("nij,nj->ni", skew(x), y), np.cross(x, y))


def test_closure_of_position_maps():
    ps = pose(P, POSES)
    # |b_i + l_i e_i - (r_A + R a0i)| = 0 (Eq. 2)
    lhs = P.b_points[None] + ps.L[..., None] * ps.e
    rhs = POSES[:, None, :] + np.einsum("njk,ik->nij", ps.R, P.a0_points)
    assert np.max(np.linalg.norm(lhs - rhs, axis=2)) < 1e-14
    np.testing.assert_allclose(np.linalg.norm(ps.e, axis=2), 1.0, atol=1e-15)
    np.testing.assert_allclose(ps.A_pts, rhs, atol=1e-15)
    # UP leg: r_A = l4 e4, e4 = w = third column of R
    np.testing.assert_allclose(ps.l4[:, None] * ps.e4, POSES, atol=1e-15)
    np.testing.assert_allclose(ps.R[:, :, 2], ps.e4, atol=1e-15)


def test_rotations_orthonormal():
    ps = pose(P, POSES)
    eye = np.eye(3)
    np.testing.assert_allclose(ps.R @ np.swapaxes(ps.R, -1, -2), np.broadcast_to(eye, ps.R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(ps.R), 1.0, atol=1e-14)
    RL = ps.R_leg
    np.testing.assert_allclose(RL @ np.swapaxes(RL, -1, -2), np.broadcast_to(eye, RL.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(RL), 1.0, atol=1e-14)
    # leg frame: w_i = e_i; far axis x_i = Rz(psi_i) e_x is normal to the near axis v_i
    np.testing.assert_allclose(RL[..., :, 2], ps.e, atol=1e-14)
    x_axes = np.stack([np.cos(P.psi), np.sin(P.psi), np.zeros(3)], axis=1)
    assert np.max(np.abs(np.einsum("ij,nij->ni", x_axes, RL[..., :, 1]))) < 1e-14
    # tangential convention: x_i = Z x b_i/|b_i|
    bh = P.b_points / np.linalg.norm(P.b_points, axis=1, keepdims=True)
    np.testing.assert_allclose(x_axes, np.cross([0.0, 0.0, 1.0], bh), atol=1e-15)


def test_inverse_map_round_trip():
    rng = np.random.default_rng(3)
    alpha = rng.uniform(-0.2, 0.2, 15)
    beta = rng.uniform(-0.2, 0.2, 15)
    l4 = rng.uniform(1.15, 1.45, 15)
    R = rot_x(alpha) @ rot_y(beta)
    r_A = l4[:, None] * R[:, :, 2]
    ps = pose(P, r_A)
    np.testing.assert_allclose(ps.alpha, alpha, atol=1e-14)
    np.testing.assert_allclose(ps.beta, beta, atol=1e-14)
    np.testing.assert_allclose(ps.l4, l4, atol=1e-14)
    np.testing.assert_allclose(ps.R, R, atol=1e-14)
    # leg angles: Rz(psi_i) Rx(theta1_i) Ry(theta2_i) e_z reproduces e_i
    e_rec = np.einsum("ijk,nikl,nilm,m->nij", rot_z(P.psi), rot_x(ps.theta1), rot_y(ps.theta2), [0, 0, 1.0])
    np.testing.assert_allclose(e_rec, ps.e, atol=1e-14)


def test_level_pose_by_hand():
    z = 1.3
    ps = pose(P, np.array([[0.0, 0.0, z]]))
    np.testing.assert_allclose(ps.R[0], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(ps.L[0], math.hypot(P.b - P.a, z), rtol=1e-14)
    ang = math.atan2(P.b - P.a, z)
    w = workspace_values(P, ps)
    np.testing.assert_allclose(w["alpha_A"][0], ang, rtol=1e-12)
    np.testing.assert_allclose(w["beta_B"][0], ang, rtol=1e-12)
    # leg 1 (b1 = -b X) tilts towards +X in the X-Z plane. Its far axis is x_1 = -Y, so the
    # whole tilt is a rotation about x_1: theta2 = 0, and a right-hand rotation of Z about -Y
    # by -ang leans it towards +X, so theta1 = -ang.
    np.testing.assert_allclose(ps.theta2[0, 0], 0.0, atol=1e-15)
    np.testing.assert_allclose(ps.theta1[0, 0], -ang, rtol=1e-12)


def test_centroid_positions():
    ps = pose(P, POSES)
    # rod centroid l_r1 from A_i on the leg axis, cylinder centroid l_u2 from B_i
    np.testing.assert_allclose(np.linalg.norm(ps.c_rod - ps.A_pts, axis=2), P.l_r1, rtol=1e-13)
    np.testing.assert_allclose(np.einsum("nij,nij->ni", ps.c_rod - ps.A_pts, ps.e), -P.l_r1, rtol=1e-13)
    np.testing.assert_allclose(np.einsum("nij,nij->ni", ps.c_cyl - P.b_points, ps.e), P.l_u2, rtol=1e-13)
    d = POSES - ps.c_up
    np.testing.assert_allclose(np.einsum("ni,ni->n", d, ps.e4), P.l_m + P.l_c1, rtol=1e-13)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), P.l_m + P.l_c1, rtol=1e-13)


def test_paper_trajectory_inside_workspace():
    w = workspace_values(P, pose(P, circle(np.linspace(0, 5, 50))))
    assert np.all((w["stroke"] >= P.l_min) & (w["stroke"] <= P.l_max))
    assert np.all(w["alpha_A"] <= P.alpha_A_max) and np.all(w["beta_B"] <= P.beta_B_max)


def test_workspace_error_names_the_leg():
    # only L2 is too long here: l_2 = 1.793 m > l_max = 1.77 m, l_1, l_3 about 1.54 m
    r = np.array([[0.0, 0.0, 1.3], [-0.35, 0.6, 1.45]])
    with pytest.raises(WorkspaceError) as ei:
        pose(P, r)
    err = ei.value
    assert err.element == "L2"
    assert "stroke" in err.limit
    assert err.value > P.l_max and err.valid == (P.l_min, P.l_max)
    assert err.state_index == 1
    assert "L2" in str(err) and "1.77" in str(err)
    # the check can be switched off
    ps = pose(P, r, check_workspace=False)
    assert ps.L[1, 1] > P.l_max


def test_workspace_error_short_and_angles():
    with pytest.raises(WorkspaceError) as ei:
        pose(P, np.array([[0.0, 0.0, 0.9]]))  # every leg shorter than l_min
    assert ei.value.element == "L1" and ei.value.value < P.l_min
    # universal-joint angle: far along +X, leg 1 tilts beyond 45 deg
    with pytest.raises(WorkspaceError) as ei:
        pose(P, np.array([[1.0, 0.0, 1.0]]))
    assert ei.value.element == "L1" and "universal" in ei.value.limit
    assert ei.value.value > P.beta_B_max
    # spherical-joint angle with a tighter limit: level pose has alpha_A = atan(0.25/1.3) = 0.19 rad
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented Table 3 I_u warning
        p2 = P.replace(alpha_A_max=0.17)
    with pytest.raises(WorkspaceError) as ei:
        pose(p2, np.array([[0.0, 0.0, 1.3]]))
    assert "spherical" in ei.value.limit
    np.testing.assert_allclose(ei.value.value, math.atan2(0.25, 1.3), rtol=1e-10)


@pytest.mark.parametrize("bad", [
    np.zeros(3), np.zeros((2, 2)), np.zeros((2, 3, 1)), np.zeros((0, 3)), [[1.0, 2.0]],
    [[0.0, np.nan, 1.3]], [[np.inf, 0.0, 1.3]], [["a", "b", "c"]],
])
def test_bad_shapes_raise(bad):
    with pytest.raises(InputShapeError) as ei:
        pose(P, bad)
    assert "r_A" in str(ei.value)


def test_as_states_count_and_shape_message():
    with pytest.raises(InputShapeError, match=r"\(3,\)"):
        as_states("v_A", np.zeros(3))
    with pytest.raises(InputShapeError, match="expected N = 2"):
        as_states("v_A", np.zeros((3, 3)), n=2)


def test_zero_length_is_singular():
    with pytest.raises(SingularPoseError):
        pose(P, np.zeros((1, 3)), check_workspace=False)


# ------------------------------------------------------------------ inclusive limits (Eq. 34)
# (parameter, workspace quantity, which leg decides, side): a pose is put exactly on a limit
# by setting the limit to the value the pose has, so "on the limit" holds to the last bit.
BOUNDARIES = [("l_max", "stroke", np.argmax, "upper"), ("l_min", "stroke", np.argmin, "lower"),
              ("alpha_A_max", "alpha_A", np.argmax, "upper"), ("beta_B_max", "beta_B", np.argmax, "upper")]
BOUNDARY_POSE = np.array([[0.21, -0.13, 1.36]])  # asymmetric: one leg is extreme in each quantity


def _on_limit(field, key, pick, r=BOUNDARY_POSE):
    """(params with the limit ``field`` equal to the pose's value, leg index, value)."""
    vals = workspace_values(P, pose(P, r, check_workspace=False))[key][0]
    i = int(pick(vals))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented Table 3 I_u warning
        return P.replace(**{field: float(vals[i])}), i, float(vals[i])


@pytest.mark.parametrize(("field", "key", "pick", "side"), BOUNDARIES, ids=[b[0] for b in BOUNDARIES])
def test_limits_are_inclusive_to_the_last_bit(field, key, pick, side):
    """Eq. (34) limits are closed intervals widened by the workspace rule's LIMIT_TOL
    (urdf/workspace.py): a pose whose leg length (or joint angle) equals the limit exactly
    is accepted, and so is one inside the tolerance; the same pose with the limit moved
    twice the tolerance inwards is rejected, naming the leg and the limit."""
    from urdf.workspace import LIMIT_TOL

    p_on, i, value = _on_limit(field, key, pick)
    assert getattr(p_on, field) == value
    pose(p_on, BOUNDARY_POSE)  # exactly on the limit: inside
    sign = -1.0 if side == "upper" else 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pose(P.replace(**{field: float(value + 0.5 * sign * LIMIT_TOL)}), BOUNDARY_POSE)  # within the tolerance
    inward = value + 2.0 * sign * LIMIT_TOL
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p_in = P.replace(**{field: float(inward)})
    with pytest.raises(WorkspaceError) as ei:
        pose(p_in, BOUNDARY_POSE)
    assert ei.value.element == ("L1", "L2", "L3")[i]
    assert ei.value.value == value
    # the mask shared by the studies applies the same rule
    from explicit.pkm_3ups_up.geometry import workspace_mask

    assert workspace_mask(p_on, pose(p_on, BOUNDARY_POSE, check_workspace=False)).all()
    assert not workspace_mask(p_in, pose(p_in, BOUNDARY_POSE, check_workspace=False)).any()
