"""The generic reference on a robot nobody here designed: Cassie (example-robot-data).

urdf.cassie reads cassie_v2.sdf into a URDF of the spanning tree (22 revolute
joints, pelvis fixed) and a closure file (4 ball joints; 10 rows); the generic
pinmodel API does the rest. Independent routes:

- Pinocchio's FK of the tree at zero against the SDF's model-frame poses;
- the full 3D gap of every ball joint after assembly (the closure file keeps only
  2 rows of the planar plantar loops), and example-robot-data's own SRDF stance;
- constrained forward dynamics (KKT solve) against inverse dynamics;
- power balance along a smooth trajectory: actuator power F . Ldot against d(T+V)/dt,
  with T and V summed body by body from the SDF's own inertials (not the URDF's)
  and d/dt by a 4th-order central difference in time.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from pinmodel import ClosedLoopModel, Dynamics, solve_state
from urdf.cassie import cassie_description, cassie_sdf, coordinate_joints, srdf_state, stance
from urdf.sdf import spanning_tree, tree_path

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def cassie():
    desc, spec = cassie_description()
    return ClosedLoopModel(desc.urdf, spec), desc, cassie_sdf()


@pytest.fixture(scope="module")
def x0():
    return np.array(stance())


def _gap(m: ClosedLoopModel, q: np.ndarray) -> dict[str, float]:
    """Full 3D distance between the two points of every ball joint (all rows), m."""
    pin.forwardKinematics(m.model, m.data, q)
    pin.updateFramePlacements(m.model, m.data)
    return {c.name: float(np.linalg.norm(m.data.oMf[f1.frame_id].translation - m.data.oMf[f2.frame_id].translation))
            for c, f1, f2, _ in m.closure_frames}


def test_dimensions(cassie):
    """22 tree DOF = 10 closure rows + 12 coordinates (per leg: 5 motors, knee spring)."""
    m, _, _ = cassie
    assert (m.model.nv, m.nc, m.nt) == (22, 10, 12)
    assert m.spec.actuated_joints == m.spec.coordinate_joints == coordinate_joints()
    assert Dynamics(m).forward_route == "kkt"  # row subsets: Pinocchio's constraints cannot drop rows


def test_pinocchio_fk_at_zero_equals_sdf_poses(cassie):
    """Every SDF link frame, by Pinocchio's FK of the reference's tree at q = 0, equals
    the link's model-frame <pose> (the URDF's world is the SDF model frame).
    Measured: 1.2e-15."""
    m, _, sdf = cassie
    pin.forwardKinematics(m.model, m.data, pin.neutral(m.model))
    pin.updateFramePlacements(m.model, m.data)
    for link in sdf.links:
        T = m.data.oMf[m.body_frames[link.name].frame_id].homogeneous
        assert np.abs(T - link.pose).max() < 1e-14, link.name


def _right_plantar_bound(sdf, q_of) -> float:
    """Upper bound of the right plantar ball's out-of-plane gap: its loop's revolute
    axes are parallel only within delta (rad), so a rotation theta_j of loop joint j
    moves the ball out of the plane by at most delta * r_j * |theta_j|, r_j <= 0.5 m
    its distance from the axis (the rod is 0.35 m long)."""
    tree = spanning_tree(sdf, "pelvis")
    j = sdf.joint("right-plantar-foot-joint")
    path = tree_path(sdf, tree, j.parent, j.child)
    ax = [sdf.joint_axis_model(n) for n in path]
    delta = max(math.asin(min(1.0, np.linalg.norm(np.cross(a, b)))) for a in ax for b in ax)
    return delta * 0.5 * sum(abs(q_of(n)) for n in path)


def test_closure_residual_after_assembly_near_stance(cassie, x0):
    """At the stance and 8 random coordinate sets around it (+-0.1 rad): the closure
    rows are met to <= 1e-12 m, and the full 3D gap of every ball joint (including
    the rows the closure file leaves out) is <= 1e-12 m, except the right plantar ball,
    whose out-of-plane gap stays under the bound set by its loop's 7.4e-8 rad axis
    misalignment. Measured: rows 4.4e-15, gaps 4.6e-15 (achilles, left plantar),
    2.8e-8 m (right plantar; bound >= 1.8e-7); cond [J_c; J_t] 117..137."""
    m, _, sdf = cassie
    rng = np.random.default_rng(9)
    for x in [x0] + [x0 + rng.uniform(-0.1, 0.1, 12) for _ in range(8)]:
        st = solve_state(m, x)
        assert st.closure_residual <= 1e-12
        assert np.array_equal(st.q[m.coord_v], x)
        gaps = _gap(m, st.q)
        for name, g in gaps.items():
            if name == "right-plantar-foot-joint":
                assert g <= _right_plantar_bound(sdf, lambda n, st=st: st.q[m.v_index(n, "")])
            else:
                assert g <= 1e-12, name


def test_srdf_stance_foot_loop_agrees_knee_loop_does_not(cassie, x0):
    """example-robot-data's cassie_v2.srdf "standing" state, written for cassie.sdf:
    at its hip pitch, knee and foot motor values, our assembled foot crank and plantar
    rod angles equal the SRDF's to 1.3e-6 rad (a frame error would show at >= 1e-3).
    Its knee loop values (shin-tarsus 0.693, heel spring -0.633 rad) do not close
    cassie_v2's achilles rod: the ball joint gap is 1.1e-2 m (our assembly: 0.067 and
    0.219 rad). Measured as stated."""
    m, _, _ = cassie
    srdf = srdf_state()
    st = solve_state(m, x0)
    for s in ("left", "right"):
        for j in ("tarsus-crank-joint", "crank-rod-joint"):
            assert st.q[m.v_index(f"{s}-{j}", "")] == pytest.approx(srdf[f"{s}-{j}"], abs=5e-6)
    q = st.q.copy()
    for s in ("left", "right"):
        for j in ("shin-tarsus-joint", "tarsus-spring-joint", "achilles-spring-joint"):
            q[m.v_index(f"{s}-{j}", "")] = srdf[f"{s}-{j}"]
    gaps = _gap(m, q)
    assert gaps["left-pitch-rod-joint"] > 1e-2 and gaps["right-pitch-rod-joint"] > 1e-2


def test_knee_loop_has_two_degrees_of_freedom(cassie, x0):
    """The achilles rod is a ball at the hip and a revolute joint at the heel spring:
    its 3 closure rows are independent on the loop's 5 joints (knee, knee spring,
    shin-tarsus, heel spring, achilles-spring), so the loop has 2 DOF: the heel spring
    is not free once knee and knee spring are given. Smallest / largest singular
    value measured: 0.019 (left and right)."""
    m, desc, sdf = cassie
    tree = spanning_tree(sdf, "pelvis")
    st = solve_state(m, x0)
    dyn = Dynamics(m)
    dyn._kinematics(st)
    Jc = dyn.constraint_jacobian()
    row = 0
    for c, _, _, axes in m.closure_frames:
        if c.name.endswith("pitch-rod-joint"):
            j = sdf.joint(c.name)
            cols = [m.v_index(n, "") for n in tree_path(sdf, tree, j.parent, j.child)]
            assert len(cols) == 5
            sv = np.linalg.svd(Jc[row:row + 3][:, cols], compute_uv=False)
            assert sv[-1] / sv[0] > 1e-2
        row += len(axes)


def test_inverse_then_forward_dynamics_returns_the_accelerations(cassie, x0):
    """F = inverse(state); forward(state, F) = qddot of the state, at 6 random states
    near the stance (rates ~0.5 rad/s, accelerations ~2 rad/s^2), with gravity.
    Measured: <= 7.9e-14 relative to max |qddot|."""
    m, _, _ = cassie
    dyn = Dynamics(m)
    rng = np.random.default_rng(3)
    for _ in range(6):
        st = solve_state(m, x0 + rng.uniform(-0.08, 0.08, 12), rng.normal(0, 0.5, 12), rng.normal(0, 2.0, 12))
        F = dyn.inverse(st).F
        qdd = dyn.forward(st, F)
        assert np.abs(qdd - st.qddot).max() <= 1e-9 * np.abs(st.qddot).max()
        assert np.abs(dyn.task_acceleration(st, qdd) - st.xddot).max() <= 1e-9 * np.abs(st.xddot).max()


def _energy(m: ClosedLoopModel, sdf, q, qdot) -> tuple[float, float]:
    """(T, V) summed over the SDF links from the SDF's inertials: centroid velocity
    v_c = v_o + w x (R c), T = 1/2 m |v_c|^2 + 1/2 w^T (R R_I I R_I^T R^T) w,
    V = -m g . c (g = the closure file's gravity); link velocities from FK."""
    model, data = m.model, m.data
    pin.forwardKinematics(model, data, q, qdot)
    pin.updateFramePlacements(model, data)
    g = np.asarray(m.spec.gravity)
    T = V = 0.0
    for link in sdf.links:
        ine = link.inertial
        fid = m.body_frames[link.name].frame_id
        R, p = data.oMf[fid].rotation, data.oMf[fid].translation
        vel = pin.getFrameVelocity(model, data, fid, LWA)
        w = vel.angular
        rc = R @ ine.pose[:3, 3]
        vc = vel.linear + np.cross(w, rc)
        Iw = R @ ine.pose[:3, :3] @ ine.inertia @ ine.pose[:3, :3].T @ R.T
        T += 0.5 * ine.mass * vc @ vc + 0.5 * w @ Iw @ w
        V -= ine.mass * g @ (p + rc)
    return T, V


def test_power_balance_along_smooth_trajectory(cassie, x0):
    """x(t) = x0 + a sin(2 pi f t + phi) (a = 0.04..0.1 rad, f = 0.7..1.3 Hz), 11
    samples over 1 s: the actuator power F . Ldot (motors and knee springs) equals
    d(T + V)/dt, T and V body by body from the SDF inertials, d/dt by a 4th-order
    central difference. Its truncation error ~ h^4 dominates: halving h from 1e-3 s
    to 5e-4 s must divide the discrepancy by ~16 (>= 8 asserted), so what is left
    is the difference scheme, not the model. Also T = 1/2 qdot^T M(q) qdot with M
    from the URDF tree (<= 1e-12 relative). Measured: peak |power| 8.0 W; discrepancy
    7.8e-10 (h = 1e-3 s) and 4.9e-11 (h = 5e-4 s) of it, ratio 16; T by M 2.6e-15."""
    m, _, sdf = cassie
    dyn = Dynamics(m)
    rng = np.random.default_rng(11)
    amp = np.tile([0.05, 0.05, 0.1, 0.1, 0.04, 0.1], 2)
    freq = rng.uniform(0.7, 1.3, 12) * 2 * math.pi
    phase = rng.uniform(0, 2 * math.pi, 12)

    def traj(t):
        s, c = np.sin(freq * t + phase), np.cos(freq * t + phase)
        return x0 + amp * s, amp * freq * c, -amp * freq**2 * s

    prev = None

    def state(t):
        nonlocal prev
        prev = solve_state(m, *traj(t), previous=prev)
        return prev

    def energy_rate(t, h):
        E = {k: sum(_energy(m, sdf, s.q, s.qdot)) for k in (-2, -1, 1, 2) for s in [state(t + k * h)]}
        return (-E[2] + 8 * E[1] - 8 * E[-1] + E[-2]) / (12 * h)

    powers, coarse, fine = [], [], []
    for t in np.linspace(0.0, 1.0, 11):
        st = state(t)
        P = float(dyn.inverse(st).F @ st.Ldot)
        T, _ = _energy(m, sdf, st.q, st.qdot)
        assert 0.5 * st.qdot @ dyn.mass_matrix(st.q) @ st.qdot == pytest.approx(T, rel=1e-12)
        powers.append(abs(P))
        coarse.append(abs(P - energy_rate(t, 1e-3)))
        fine.append(abs(P - energy_rate(t, 5e-4)))
    assert max(powers) > 1.0  # the motion does work
    assert max(fine) <= 1e-9 * max(powers)
    assert max(coarse) >= 8 * max(fine)
