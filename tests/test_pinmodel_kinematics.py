"""Independent checks of the reference's description (URDF) and closed-loop kinematics.

Routes used as the "truth" here, none of them the reference's own code path:
- the docs/mechanism.md tables and formulas (docs/mechanism.md sections 2-3) typed in;
- yourdfpy's parse and forward kinematics of the generated URDF;
- our own Pinocchio model built from the URDF text, run on the reference's q;
- ``indep`` (conftest): the docs/mechanism.md inverse kinematics and body placements in numpy,
  differentiated by complex steps;
- finite differences in time (along Eq. 31) or in r_A of position-level quantities.
"""

from __future__ import annotations

import io
import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

LEGS = ("L1", "L2", "L3")
MM, KG_MM2 = 1e-3, 1e-6

# ----------------------------------------------------------------------------- docs/mechanism.md values
# Tables 1-3 of docs/mechanism.md, typed in (not read from the project's TOML)
SPEC_LENGTHS = {"a": 150.00, "b": 400.00, "l_r1": 657.08, "l_r": 1289.00, "l_u2": 125.49,
                "l_c1": 820.02, "l_m": 70.00, "p": 6.00}
SPEC_MASSES = {"m_l": 29.19, "m_u": 70.80, "m": 32.66, "m_c": 117.83}
SPEC_INERTIA = {"I_l": (5942980, 5942846, 29240), "I_c": (33926032, 33944719, 628686),
                "I_m": (220578, 220579, 345594), "I_u": (14263739, 14597782, 203094)}
SPEC_I_MI = 782


def _yourdf(text):
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)


def _fd4(f, t, h):
    """4th-order central first derivative."""
    return (-f(t + 2 * h) + 8 * f(t + h) - 8 * f(t - h) + f(t - 2 * h)) / (12 * h)


def _fd4_2(f, t, h):
    """4th-order central second derivative."""
    return (-f(t + 2 * h) + 16 * f(t + h) - 30 * f(t) + 16 * f(t - h) - f(t - 2 * h)) / (12 * h * h)


def _vee(W):
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2.0


def _q_by_name(model, q):
    return {model.names[j]: q[model.joints[j].idx_q] for j in range(1, model.njoints)}


def _own_placements(pin_tree, q, params):
    """Our own FK on q: per body name (centroid, rotation) in {B}, from the link frames
    and the centroid offsets of docs/mechanism.md (section 3), not from the URDF inertials."""
    model, data = pin_tree
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    offsets = {"UP_leg": (0, 0, -(params.l_m + params.l_c1)), "platform": (0, 0, 0)}
    for n in LEGS:
        offsets[f"{n}_cylinder"] = (0, 0, params.l_u2)
        offsets[f"{n}_rod"] = (0, 0, -params.l_r1)
    out = {}
    for link, off in offsets.items():
        M = data.oMf[model.getFrameId(link)]
        out[link] = (M.translation + M.rotation @ np.asarray(off, float), M.rotation.copy())
    return out


# ----------------------------------------------------------------------------- 1. URDF
def test_default_parameters_are_the_spec_tables(params, ref):
    """The shipped parameters are Tables 1-4 converted to SI; M_s = (2 pi/p)^2 I_mi
    (Eq. 26) is on the armature of each UPS prismatic joint; gravity is the docs/mechanism.md."""
    for k, v in SPEC_LENGTHS.items():
        assert getattr(params, k) == pytest.approx(v * MM, rel=1e-15), k
    for k, v in SPEC_MASSES.items():
        assert getattr(params, k) == pytest.approx(v, rel=1e-15), k
    for k, v in SPEC_INERTIA.items():
        np.testing.assert_allclose(np.array(getattr(params, k)), np.diag(v) * KG_MM2, rtol=1e-15, atol=0)
    assert params.I_mi == pytest.approx(SPEC_I_MI * KG_MM2, rel=1e-15)
    M_s = (2 * math.pi / (6.0 * MM)) ** 2 * SPEC_I_MI * KG_MM2
    assert M_s == pytest.approx(857.56, abs=0.01)  # "about 858 kg"
    model = ref.model.model
    for j in range(1, model.njoints):
        arm = model.armature[model.joints[j].idx_v]
        want = M_s if model.names[j].endswith("_prismatic") and model.names[j] != "UP_prismatic" else 0.0
        assert arm == pytest.approx(want, rel=1e-14, abs=0), model.names[j]
    g = 9.81 * np.array([-math.sin(math.radians(30)), 0.0, math.cos(math.radians(30))])
    np.testing.assert_allclose(model.gravity.linear, g, rtol=0, atol=1e-14)
    assert (params.l_min, params.l_max) == pytest.approx((0.950, 1.770), rel=1e-15)


def test_urdf_inertials_equal_parameters(params, urdf_text):
    """yourdfpy's parse of make_urdf(params): mass, centroid offset and inertia of
    every massive link; the U-joint cross links and guides are massless."""
    robot = _yourdf(urdf_text)
    assert robot.validate(), robot.errors
    want = {"UP_leg": (params.m_c, (0, 0, -(params.l_m + params.l_c1)), params.I_c),
            "platform": (params.m, (0, 0, 0), params.I_m)}
    for n in LEGS:
        want[f"{n}_cylinder"] = (params.m_u, (0, 0, params.l_u2), params.I_u)
        want[f"{n}_rod"] = (params.m_l, (0, 0, -params.l_r1), params.I_l)
    massive = {ln.name for ln in robot.robot.links if ln.inertial is not None and ln.inertial.mass}
    assert massive == set(want)
    for name, (mass, com, inertia) in want.items():
        ine = robot.link_map[name].inertial
        assert ine.mass == mass, name
        np.testing.assert_array_equal(np.asarray(ine.origin)[:3, :3], np.eye(3), err_msg=name)
        np.testing.assert_allclose(np.asarray(ine.origin)[:3, 3], com, rtol=0, atol=1e-15, err_msg=name)
        np.testing.assert_array_equal(np.asarray(ine.inertia), np.array(inertia), err_msg=name)
    # the docs/mechanism.md centroid distances, spelled out
    assert want["UP_leg"][1][2] == pytest.approx(-(70.00 + 820.02) * MM, rel=1e-15)
    assert want["L1_rod"][1][2] == pytest.approx(-657.08 * MM, rel=1e-15)
    assert want["L1_cylinder"][1][2] == pytest.approx(125.49 * MM, rel=1e-15)


def test_urdf_joint_placements_equal_geometry(params, urdf_text):
    """Joint tree, origins and axes: U joint i at b_i (Eq. 1) with frame Rz(psi_i),
    x_i = Z x b_i/|b_i| (tangential convention); near axis y; prismatic along z;
    UP joint at B with far axis X; stroke limits of Eq. (34)."""
    robot = _yourdf(urdf_text)
    jm = robot.joint_map
    s, c = math.sin(math.pi / 6), math.cos(math.pi / 6)
    b_pts = 0.400 * np.array([[-1, 0, 0], [s, -c, 0], [s, c, 0]])
    assert len(robot.actuated_joint_names) == 12
    for i, n in enumerate(LEGS):
        u1, u2, pr = jm[f"{n}_u1"], jm[f"{n}_u2"], jm[f"{n}_prismatic"]
        assert (u1.type, u1.parent, u1.child) == ("revolute", "base", f"{n}_cross")
        assert (u2.type, u2.parent, u2.child) == ("revolute", f"{n}_cross", f"{n}_cylinder")
        assert (pr.type, pr.parent, pr.child) == ("prismatic", f"{n}_cylinder", f"{n}_rod")
        T = np.asarray(u1.origin)
        np.testing.assert_allclose(T[:3, 3], b_pts[i], rtol=0, atol=1e-15)
        x_i = np.cross([0, 0, 1.0], b_pts[i] / np.linalg.norm(b_pts[i]))
        np.testing.assert_allclose(T[:3, 0], x_i, rtol=0, atol=1e-15)
        np.testing.assert_allclose(T[:3, 2], [0, 0, 1], rtol=0, atol=1e-15)
        psi = math.atan2(T[1, 0], T[0, 0])
        assert math.remainder(psi - float(params.psi[i]), 2 * math.pi) == pytest.approx(0, abs=1e-15)
        np.testing.assert_array_equal(u1.axis, [1, 0, 0])
        np.testing.assert_array_equal(u2.axis, [0, 1, 0])
        np.testing.assert_array_equal(pr.axis, [0, 0, 1])
        for j in (u2, pr):
            np.testing.assert_array_equal(np.asarray(j.origin), np.eye(4))
        assert (pr.limit.lower, pr.limit.upper) == pytest.approx((0.950, 1.770), rel=1e-15)
        assert (u1.limit.lower, u1.limit.upper) == pytest.approx((-math.pi / 4, math.pi / 4), rel=1e-15)
    for name, parent, child, axis in (("UP_u1", "base", "UP_cross", [1, 0, 0]),
                                      ("UP_u2", "UP_cross", "UP_guide", [0, 1, 0]),
                                      ("UP_prismatic", "UP_guide", "UP_leg", [0, 0, 1])):
        j = jm[name]
        assert (j.parent, j.child) == (parent, child)
        np.testing.assert_array_equal(j.axis, axis)
        np.testing.assert_array_equal(np.asarray(j.origin), np.eye(4))
    fixed = jm["platform_fixed"]
    assert (fixed.type, fixed.parent, fixed.child) == ("fixed", "UP_leg", "platform")
    np.testing.assert_array_equal(np.asarray(fixed.origin), np.eye(4))


def test_yourdfpy_fk_equals_pinocchio_fk(ref, urdf_text):
    """Every link's placement: yourdfpy FK vs Pinocchio FK (the reference's model) at
    random configurations (14 links x 10 configurations). Measured: 4.4e-16 m, 3.3e-16 in rotation."""
    robot = _yourdf(urdf_text)
    model = ref.model.model
    data = model.createData()
    rng = np.random.default_rng(3)
    names = robot.actuated_joint_names
    worst_p = worst_R = 0.0
    for _ in range(10):
        cfg = {n: (rng.uniform(0.9, 1.8) if n.endswith("prismatic") else rng.uniform(-1.2, 1.2))
               for n in names}
        robot.update_cfg(cfg)
        q = np.zeros(model.nq)
        for n, v in cfg.items():
            q[model.joints[model.getJointId(n)].idx_q] = v
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for link in robot.link_map:
            T = robot.get_transform(frame_to=link, frame_from=robot.base_link)
            M = data.oMf[model.getFrameId(link, pin.FrameType.BODY)]
            worst_p = max(worst_p, np.abs(T[:3, 3] - M.translation).max())
            worst_R = max(worst_R, np.abs(T[:3, :3] - M.rotation).max())
    assert worst_p <= 1e-12
    assert worst_R <= 1e-12


# ----------------------------------------------------------------------------- 2. closure
def test_closure_and_spec_inverse_kinematics(ref, indep, pin_tree, params, workspace_points):
    """At 15 workspace poses: closure residual <= 1e-12 m (reported and recomputed by
    our FK), platform point A = r_A, and every tree coordinate equals the docs/mechanism.md
    closed-form inverse map (Eq. 2; alpha, beta, l4 of section 2). Measured: residual
    <= 9.4e-14 m (Newton stops below its 1e-13 tolerance), |q - q_spec| <= 1.2e-13."""
    model = pin_tree[0]
    for r in workspace_points:
        st = ref.state(r)
        assert st.closure_residual <= 1e-12
        assert np.allclose(st.x, r, rtol=0, atol=0)
        place = _own_placements(pin_tree, st.q, params)
        A, R = place["platform"]
        np.testing.assert_allclose(A, r, rtol=0, atol=1e-12)
        data = pin_tree[1]
        for i, n in enumerate(LEGS):
            tip = data.oMf[model.getFrameId(f"{n}_rod")].translation
            np.testing.assert_allclose(tip, A + R @ indep.a0[i], rtol=0, atol=1e-12)
        qs = indep.joint_q(r)
        for name, val in _q_by_name(model, st.q).items():
            assert val == pytest.approx(qs[name], abs=1e-12), name
        np.testing.assert_allclose(st.L, indep.lengths(r), rtol=0, atol=1e-12)
        np.testing.assert_allclose(R @ [0, 0, 1], r / np.linalg.norm(r), rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- 3. rates
@pytest.mark.parametrize("t", [0.3, 1.7, 3.9])
def test_leg_rates_along_trajectory_vs_finite_differences(ref, indep, traj, t):
    """Ldot, Lddot vs 4th-order central differences in time (h = 2e-3 s) of the leg
    lengths along Eq. (31): of the reference's own L(t) (position solver only) and of
    the docs/mechanism.md closed form |r_A + a_i - b_i|. Truncation ~(h w)^4 ~ 1e-11 relative.
    Measured: <= 2.7e-13 m/s and <= 2.8e-10 m/s^2."""
    h = 2e-3
    st = ref.state(*traj(t))

    def L_ref(s):
        return ref.state(traj(s)[0]).L

    def L_spec(s):
        return indep.lengths(traj(s)[0])

    for f in (L_ref, L_spec):
        np.testing.assert_allclose(st.Ldot, _fd4(f, t, h), rtol=0, atol=1e-11)
        np.testing.assert_allclose(st.Lddot, _fd4_2(f, t, h), rtol=0, atol=3e-9)
    assert np.abs(st.Ldot).max() > 0.05 and np.abs(st.Lddot).max() > 0.05  # not trivially zero


@pytest.mark.parametrize("t", [0.9, 2.6])
def test_tree_rates_along_trajectory_vs_finite_differences(ref, traj, t):
    """qdot, qddot of all 12 tree joints vs 4th-order central differences in time of
    q(t) from the position solver. Measured: <= 8.4e-13 rad/s, <= 2.2e-10 rad/s^2."""
    h = 2e-3
    st = ref.state(*traj(t))

    def q(s):
        return ref.state(traj(s)[0]).q

    np.testing.assert_allclose(st.qdot, _fd4(q, t, h), rtol=0, atol=1e-11)
    np.testing.assert_allclose(st.qddot, _fd4_2(q, t, h), rtol=0, atol=3e-9)


def _jacobians_by_fk_differences(ref, pin_tree, params, r, h=1e-5):
    """Centroid and angular-velocity Jacobians w.r.t. r_A of every body: central
    differences in r_A of our own FK on the solved q (error ~h^2 ~ 1e-10)."""
    Jc, Jw = {}, {}
    base = _own_placements(pin_tree, ref.state(r).q, params)
    for k in range(3):
        dr = np.zeros(3)
        dr[k] = h
        pp = _own_placements(pin_tree, ref.state(r + dr).q, params)
        pm = _own_placements(pin_tree, ref.state(r - dr).q, params)
        for link in base:
            Jc.setdefault(link, np.zeros((3, 3)))[:, k] = (pp[link][0] - pm[link][0]) / (2 * h)
            Rdot = (pp[link][1] - pm[link][1]) / (2 * h)
            Jw.setdefault(link, np.zeros((3, 3)))[:, k] = _vee(Rdot @ base[link][1].T)
    return Jc, Jw


def test_task_jacobians_vs_fk_differences(ref, indep, pin_tree, params, workspace_points):
    """kin.J_w, J_wi, J_Cr, J_Cu, J_Cr4 and J vs (a) central differences in r_A of our
    FK on the solved q and (b) the complex-step Jacobians of the docs/mechanism.md closed form.
    Measured: (a) <= 2.9e-11, (b) <= 5.8e-15 (dimensionless or rad/m)."""
    for r in workspace_points[:4]:
        st = ref.state(r)
        kin = ref.kinematics(st)
        Jc_fd, Jw_fd = _jacobians_by_fk_differences(ref, pin_tree, params, r)
        Jc_cs, Jw_cs, Jl_cs = indep.jacobians(r)
        cs = {n: k for k, n in enumerate(indep.names)}
        pairs = [(kin.J_w, "platform", Jw_fd, Jw_cs), (kin.J_w, "UP_leg", Jw_fd, Jw_cs),
                 (kin.J_Cr4, "UP_leg", Jc_fd, Jc_cs)]
        for i, n in enumerate(LEGS):
            pairs += [(kin.J_wi[i], f"{n}_rod", Jw_fd, Jw_cs), (kin.J_wi[i], f"{n}_cylinder", Jw_fd, Jw_cs),
                      (kin.J_Cr[i], f"{n}_rod", Jc_fd, Jc_cs), (kin.J_Cu[i], f"{n}_cylinder", Jc_fd, Jc_cs)]
        for got, link, fd, exact in pairs:
            np.testing.assert_allclose(got, fd[link], rtol=0, atol=1e-9, err_msg=link)
            np.testing.assert_allclose(got, exact[cs[link]], rtol=0, atol=1e-13, err_msg=link)
        np.testing.assert_allclose(st.J, Jl_cs, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.J, Jl_cs, rtol=0, atol=1e-12)
        # the platform point A moves with v_A: its Jacobian is the identity
        np.testing.assert_allclose(Jc_fd["platform"], np.eye(3), rtol=0, atol=1e-9)


@pytest.mark.parametrize("t", [0.4, 3.1])
def test_body_accelerations_along_trajectory_vs_second_differences(ref, pin_tree, params, traj, t):
    """J a_A + Jdot v_A of every centroid and body angular acceleration vs second
    differences in time of our FK on q(t) (4th order, h = 2e-3 s; angular:
    omegadot = vee(skew(Rddot R^T))). Measured: <= 1.6e-10 m/s^2 or rad/s^2; body
    angular velocities <= 9.2e-13 rad/s."""
    h = 2e-3
    r, v, a = traj(t)
    st = ref.state(r, v, a)
    kin = ref.kinematics(st)

    def place(s):
        return _own_placements(pin_tree, ref.state(traj(s)[0]).q, params)

    samples = {s: place(t + s * h) for s in (-2, -1, 0, 1, 2)}

    def acc(link):
        c = {s: samples[s][link][0] for s in samples}
        return (-c[2] + 16 * c[1] - 30 * c[0] + 16 * c[-1] - c[-2]) / (12 * h * h)

    def ang_acc(link):
        R = {s: samples[s][link][1] for s in samples}
        Rdd = (-R[2] + 16 * R[1] - 30 * R[0] + 16 * R[-1] - R[-2]) / (12 * h * h)
        return _vee(Rdd @ R[0].T)

    def ang_vel(link):
        R = {s: samples[s][link][1] for s in samples}
        Rd = (-R[2] + 8 * R[1] - 8 * R[-1] + R[-2]) / (12 * h)
        return _vee(Rd @ R[0].T)

    tol = 3e-9
    np.testing.assert_allclose(kin.J_w @ a + kin.Jdot_w_v, ang_acc("platform"), rtol=0, atol=tol)
    np.testing.assert_allclose(kin.J_w @ v, ang_vel("platform"), rtol=0, atol=1e-11)
    np.testing.assert_allclose(kin.J_Cr4 @ a + kin.Jdot_Cr4_v, acc("UP_leg"), rtol=0, atol=tol)
    np.testing.assert_allclose(acc("platform"), a, rtol=0, atol=tol)
    for i, n in enumerate(LEGS):
        np.testing.assert_allclose(kin.J_wi[i] @ a + kin.Jdot_wi_v[i], ang_acc(f"{n}_rod"), rtol=0, atol=tol)
        np.testing.assert_allclose(kin.J_wi[i] @ v, ang_vel(f"{n}_cylinder"), rtol=0, atol=1e-11)
        np.testing.assert_allclose(kin.J_Cr[i] @ a + kin.Jdot_Cr_v[i], acc(f"{n}_rod"), rtol=0, atol=tol)
        np.testing.assert_allclose(kin.J_Cu[i] @ a + kin.Jdot_Cu_v[i], acc(f"{n}_cylinder"), rtol=0, atol=tol)
    # the spin of the platform about e4 (alphadot sin beta, docs/mechanism.md section 2) is kept
    e4 = r / np.linalg.norm(r)
    q = _q_by_name(pin_tree[0], st.q)
    qd = _q_by_name(pin_tree[0], st.qdot)
    assert e4 @ (kin.J_w @ v) == pytest.approx(qd["UP_u1"] * math.sin(q["UP_u2"]), abs=1e-14)
    assert abs(e4 @ (kin.J_w @ v)) > 1e-3


def test_drift_terms_at_random_states_vs_spec_model(ref, indep, random_states):
    """Off the trajectory, with random v_A and a_A: every centroid and body angular
    acceleration J a_A + Jdot v_A of the reference vs the docs/mechanism.md closed form
    (exact Jacobians, Jdot by 4th-order differences, h = 1e-3 m). Measured <= 3.3e-13."""
    for r, v, a in random_states:
        st = ref.state(r, v, a)
        kin = ref.kinematics(st)
        ac = indep.centroid_accelerations(r, v, a)
        aw = indep.angular_accelerations(r, v, a)
        k = {n: j for j, n in enumerate(indep.names)}
        tol = 1e-11
        np.testing.assert_allclose(kin.J_w @ a + kin.Jdot_w_v, aw[k["platform"]], rtol=0, atol=tol)
        np.testing.assert_allclose(kin.J_Cr4 @ a + kin.Jdot_Cr4_v, ac[k["UP_leg"]], rtol=0, atol=tol)
        for i, n in enumerate(LEGS):
            np.testing.assert_allclose(kin.J_wi[i] @ a + kin.Jdot_wi_v[i], aw[k[f"{n}_rod"]],
                                       rtol=0, atol=tol)
            np.testing.assert_allclose(kin.J_Cr[i] @ a + kin.Jdot_Cr_v[i], ac[k[f"{n}_rod"]],
                                       rtol=0, atol=tol)
            np.testing.assert_allclose(kin.J_Cu[i] @ a + kin.Jdot_Cu_v[i], ac[k[f"{n}_cylinder"]],
                                       rtol=0, atol=tol)
        # Lddot = J a + Jdot v: second derivative of the docs/mechanism.md leg lengths
        np.testing.assert_allclose(st.Lddot, indep.length_accelerations(r, v, a), rtol=0, atol=tol)
        np.testing.assert_allclose(st.Ldot, indep.jacobians(r)[2] @ v, rtol=0, atol=1e-13)
