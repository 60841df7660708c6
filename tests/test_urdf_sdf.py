"""SDF reader (urdf.sdf): frame conventions, spanning tree, loop closures, errors.

Independent routes: hand-computed poses of a small synthetic SDF at non-zero joint
coordinates; yourdfpy's forward kinematics of the written URDF against the SDF's
own model-frame poses; two Cassie files of example-robot-data that state the same
joints in different conventions (axes in the joint frame vs the model frame, joint
poses on different child links) must give the same joints in the model frame.
"""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
import yourdfpy

from urdf.cassie import cassie_files, cassie_sdf
from urdf.errors import DescriptionError
from urdf.sdf import (
    PLANAR_TOL,
    load_sdf,
    matrix_rpy,
    parse_sdf,
    pose_matrix,
    rpy_matrix,
    sdf_to_urdf,
    spanning_tree,
)


def _fk(urdf_text: str, cfg: dict | None = None) -> tuple[yourdfpy.URDF, dict]:
    robot = yourdfpy.URDF.load(io.StringIO(urdf_text), build_scene_graph=True, load_meshes=False)
    if cfg:
        robot.update_cfg(cfg)
    return robot, {lk.name: robot.get_transform(frame_to=lk.name, frame_from="world") for lk in robot.robot.links}


def _rot(axis, angle) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` about unit ``axis``."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


PENDULUM = """<?xml version="1.0"?>
<sdf version="{version}">
  <model name="pendulum">
    <link name="base"><pose>0 0 1 0 0 0</pose>
      <inertial><mass>2.0</mass><inertia><ixx>0.1</ixx><iyy>0.1</iyy><izz>0.1</izz></inertia></inertial>
    </link>
    <link name="arm"><pose>0.1 0 1 0.3 -0.2 1.5707963267948966</pose>
      <inertial><pose>0.25 0 0 0 0 0</pose><mass>1.5</mass>
        <inertia><ixx>0.001</ixx><iyy>0.03</iyy><izz>0.03</izz><ixy>0.0001</ixy></inertia></inertial>
    </link>
    <link name="slider"><pose>0.1 0.5 1 0 0 0</pose>
      <inertial><mass>0.5</mass><inertia><ixx>0.01</ixx><iyy>0.01</iyy><izz>0.01</izz></inertia></inertial>
    </link>
    <joint name="hinge" type="revolute">
      <pose>0.2 0 0 0.1 0.2 0.3</pose>
      <parent>base</parent><child>arm</child>
      <axis>{axis}<limit><lower>-2</lower><upper>2</upper></limit></axis>
    </joint>
    <joint name="slide" type="prismatic">
      <parent>arm</parent><child>slider</child>
      <axis><xyz>1 1 0</xyz><limit><lower>-1</lower><upper>1</upper></limit></axis>
    </joint>
  </model>
</sdf>
"""
AXIS_1_6 = "<xyz>0 1 0</xyz><use_parent_model_frame>1</use_parent_model_frame>"
AXIS_1_7 = '<xyz expressed_in="__model__">0 1 0</xyz>'


@pytest.mark.parametrize("version, axis", [("1.6", AXIS_1_6), ("1.7", AXIS_1_7)])
def test_pendulum_poses_at_nonzero_coordinates_by_hand(version, axis):
    """A revolute joint with a joint pose (X_CJ != I) and a model-frame axis, and a
    prismatic joint with a joint-frame axis: the written URDF moves the links as
    SDFormat says. By hand: the hinge rotates ``arm`` about the model-frame axis
    (0, 1, 0) through the joint origin p_J = X_MC (0.2, 0, 0); the slide translates
    ``slider`` by s along X_M,slider's rotation times (1, 1, 0)/sqrt(2) (joint pose
    identity, so the joint frame is the slider frame) - after the hinge has carried
    it. Measured: 1.1e-16."""
    model = parse_sdf(PENDULUM.format(version=version, axis=axis), source="pendulum.sdf")
    desc = sdf_to_urdf(model, "base")
    q, s = 0.7, 0.3
    _, T = _fk(desc.urdf, {"hinge": q, "slide": s})
    X_arm0 = model.link("arm").pose
    p_J = (X_arm0 @ np.array([0.2, 0, 0, 1.0]))[:3]
    R = _rot([0, 1, 0], q)
    X_arm = np.eye(4)
    X_arm[:3, :3] = R @ X_arm0[:3, :3]
    X_arm[:3, 3] = p_J + R @ (X_arm0[:3, 3] - p_J)
    X_sl0 = model.link("slider").pose
    # the slider rides on the arm: carry its zero pose by the hinge motion, then slide
    X_sl = np.eye(4)
    X_sl[:3, :3] = R @ X_sl0[:3, :3]
    X_sl[:3, 3] = p_J + R @ (X_sl0[:3, 3] - p_J)
    X_sl[:3, 3] += s * X_sl[:3, :3] @ (np.array([1.0, 1.0, 0.0]) / math.sqrt(2))
    assert np.abs(T["arm"] - X_arm).max() < 1e-14
    assert np.abs(T["slider"] - X_sl).max() < 1e-14
    assert np.abs(T["base"] - model.link("base").pose).max() == 0.0
    # inertial as written: yourdfpy's centroid in the link frame
    robot, _ = _fk(desc.urdf)
    arm = next(lk for lk in robot.robot.links if lk.name == "arm")
    assert np.allclose(arm.inertial.origin[:3, 3], [0.25, 0, 0], atol=0, rtol=0)
    assert arm.inertial.mass == 1.5 and arm.inertial.inertia[0, 1] == 1e-4


def test_relative_to_link_pose_is_composed():
    """SDFormat 1.7 ``relative_to`` a link: the pose composes with that link's."""
    text = PENDULUM.format(version="1.7", axis=AXIS_1_7).replace(
        "<link name=\"slider\"><pose>0.1 0.5 1 0 0 0</pose>",
        '<link name="slider"><pose relative_to="arm">0 0.4 0 0 0 0.5</pose>')
    model = parse_sdf(text)
    want = model.link("arm").pose @ pose_matrix([0, 0.4, 0], [0, 0, 0.5])
    assert np.abs(model.link("slider").pose - want).max() == 0.0


@pytest.mark.parametrize("pitch", [math.pi / 2, 1.5708, math.pi / 2 - 1e-9, -math.pi / 2, -1.5707, 0.3])
def test_rpy_round_trip_near_gimbal_lock(pitch):
    """matrix_rpy reproduces R to rounding even at pitch = +-pi/2, where roll and yaw
    are separately undetermined. Measured: <= 2.2e-16."""
    for roll, yaw in [(0.0, 0.0), (1.2, -0.4), (-3.0, 2.9), (math.pi, -math.pi)]:
        R = rpy_matrix(roll, pitch, yaw)
        assert np.abs(rpy_matrix(*matrix_rpy(R)) - R).max() < 2e-15


# ----------------------------------------------------------------------------- Cassie files
def test_example_robot_data_ships_the_five_cassie_sdfs():
    assert [p.name for p in cassie_files()] == ["cassie.sdf", "cassie_reduced.sdf", "cassie_simple.sdf",
                                                "cassie_v2.sdf", "cassie_wo_gearbox_spring.sdf"]


@pytest.mark.parametrize("path", cassie_files(), ids=lambda p: p.name)
def test_fk_of_written_urdf_equals_sdf_model_poses(path):
    """Every SDF link's world pose from yourdfpy's FK of the written URDF at zero
    coordinates equals the SDF's model-frame <pose>, for all five files (parts that
    cannot be represented are left out, strict=False). Measured: <= 3.6e-16."""
    model = load_sdf(path)
    desc = sdf_to_urdf(model, "pelvis", strict=False)
    _, T = _fk(desc.urdf)
    for link in model.links:
        assert np.abs(T[link.name] - link.pose).max() < 1e-14, link.name


def test_cassie_v2_tree_and_loops():
    """cassie_v2: 23 links, 22 revolute tree joints from the pelvis; the four ball
    joints (achilles rod at the hip pitch link, plantar rod at the foot) close the loops."""
    model = cassie_sdf("cassie_v2.sdf")
    tree = spanning_tree(model, "pelvis")
    assert len(model.links) == 23 and len(tree.tree_joints) == 22
    assert all(model.joint(n).type == "revolute" for n in tree.tree_joints)
    assert set(tree.loop_joints) == {f"{s}-{j}" for s in ("left", "right")
                                     for j in ("pitch-rod-joint", "plantar-foot-joint")}
    assert tree.root_joints == ()


def test_cassie_v2_closures_planar_plantar_loops():
    """The plantar loop (tarsus-crank, crank-rod, foot joints) is planar: its three
    revolute axes are parallel (left exactly, right within 7.4e-8 rad: the files round
    pi/2 to 1.5708 and the right foot and plantar rod have pitch 1.364 instead of 1.3439),
    normal -y; the world-y row of its point closure is dropped. The achilles loop is
    not planar and keeps all three rows."""
    desc = sdf_to_urdf(cassie_sdf("cassie_v2.sdf"), "pelvis")
    by_name = {c["name"]: c for c in desc.closures}
    for s in ("left", "right"):
        plantar, achilles = by_name[f"{s}-plantar-foot-joint"], by_name[f"{s}-pitch-rod-joint"]
        assert plantar["type"] == "point" and plantar["axes"] == [0, 2]
        assert (plantar["link1"], plantar["link2"]) == (f"{s}-foot", f"{s}-plantar-rod")
        assert "axes" not in achilles and (achilles["link1"], achilles["link2"]) == (f"{s}-hip-pitch",
                                                                                    f"{s}-achilles-rod")
        normal, drop = desc.planar_loops[f"{s}-plantar-foot-joint"]
        assert drop == 1 and normal[1] < -1 + 1e-10
    model = cassie_sdf("cassie_v2.sdf")
    ax = [model.joint_axis_model(f"right-{j}") for j in ("tarsus-crank-joint", "crank-rod-joint", "foot-op")]
    mis = max(math.asin(np.linalg.norm(np.cross(a, b))) for a in ax for b in ax)
    assert 1e-8 < mis < PLANAR_TOL
    assert set(desc.springs) == {f"{s}-{j}" for s in ("left", "right") for j in ("knee-shin-joint",
                                                                                 "tarsus-spring-joint")}


def test_two_files_two_conventions_same_joints():
    """cassie_v2.sdf gives axes in the joint frame; cassie_wo_gearbox_spring.sdf in the
    model frame (use_parent_model_frame). Read with the SDF rules, every common
    revolute joint has the same model-frame axis line (up to the sign of the
    coordinate): directions within 8.0e-4 rad (v2 writes -1.57 for -pi/2 in the hip pitch
    pose, the other file 0.000796 in the knee spring axis), origins on each other's line within 1e-6 m;
    except the heel spring (tarsus-spring-joint), whose axes differ by 0.078 rad
    between the files. The achilles-spring joint is written with parent and child
    swapped and its pose on a different child link (v2: achilles rod, pose 0.50 m
    out; the other: heel spring, 0.12 m out): it lands at the same point within
    1.3e-7 m. Measured as stated."""
    a, b = cassie_sdf("cassie_v2.sdf"), cassie_sdf("cassie_wo_gearbox_spring.sdf")
    checked = 0
    for ja in a.joints:
        jb = b.joint(ja.name)
        pa, pb = a.joint_frame(ja)[:3, 3], b.joint_frame(jb)[:3, 3]
        if ja.type != "revolute":
            assert np.linalg.norm(pa - pb) < 5e-5  # ball centres: the files round to 1e-5 m
            continue
        xa, xb = a.joint_axis_model(ja), b.joint_axis_model(jb)
        ang = math.asin(min(1.0, np.linalg.norm(np.cross(xa, xb))))
        if ja.name.endswith("tarsus-spring-joint"):
            assert ang == pytest.approx(0.0782, abs=1e-3)
        else:
            assert ang < 1e-3, ja.name
        assert np.linalg.norm(np.cross(xa, pa - pb)) < 1e-6, ja.name
        checked += 1
    assert checked == 22
    assert a.joint("left-achilles-spring-joint").child == b.joint("left-achilles-spring-joint").parent


def test_unrepresentable_parts_of_the_other_files():
    """cassie.sdf: gearbox loop joints (motor rotors) and prismatic/revolute loop
    joints; the others: ball joints in the tree, revolute loop joints, and the world
    joint of the pelvis. Strict conversion names the first; the lax one lists all."""
    with pytest.raises(DescriptionError, match="gearbox|ball joint has no URDF type"):
        sdf_to_urdf(cassie_sdf("cassie.sdf"), "pelvis")
    lax = sdf_to_urdf(cassie_sdf("cassie.sdf"), "pelvis", strict=False)
    kinds = " ".join(e for e, _ in lax.not_represented)
    assert kinds.count("(gearbox, loop)") == 10 and kinds.count("(prismatic, loop)") == 2
    assert kinds.count("(revolute, loop)") == 2 and kinds.count("(ball, tree)") == 2
    # the rotor stand-ins of cassie.sdf: the foot ones are no rigid body's inertia
    bad = [e for e, r in lax.notes if "triangle inequality" in r]
    assert bad == [f"<link name='{s}-foot-reference'>/<inertial>/<inertia>" for s in ("left", "right")]
    for name in ("cassie_simple.sdf", "cassie_wo_gearbox_spring.sdf"):
        lax = sdf_to_urdf(cassie_sdf(name), "pelvis", strict=False)
        kinds = " ".join(e for e, _ in lax.not_represented)
        assert kinds.count("(revolute, loop)") == 2 and kinds.count("(ball, tree)") == 2
        assert "<joint name='static'> (prismatic, world -> pelvis)" in " ".join(e for e, _ in lax.notes)


# ----------------------------------------------------------------------------- malformed input
GOOD = PENDULUM.format(version="1.6", axis=AXIS_1_6)


@pytest.mark.parametrize("edit, message", [
    (lambda t: "<sdf version='1.6'><model name='x'>", "not well-formed XML"),
    (lambda t: t.replace("<sdf version=\"1.6\">", "<robot>").replace("</sdf>", "</robot>"), "must be <sdf>"),
    (lambda t: t.replace('version="1.6"', 'version="2.0"'), "'2.0' is not a supported SDFormat version"),
    (lambda t: t.replace("<pose>0 0 1 0 0 0</pose>", "<pose>0 0 1 0 0</pose>"), "'0 0 1 0 0' must be 6 numbers"),
    (lambda t: t.replace("<mass>2.0</mass>", "<mass>-2.0</mass>"), "-2.0 must be > 0 kg"),
    (lambda t: t.replace("<mass>2.0</mass>", "<mass>two</mass>"), "'two' must be numeric"),
    (lambda t: t.replace("<mass>2.0</mass>", "<mass>nan</mass>"), "'nan' must be finite"),
    (lambda t: t.replace("<ixx>0.1</ixx>", "<ixx>-0.1</ixx>"), "must be >= 0"),
    (lambda t: t.replace("<xyz>1 1 0</xyz>", "<xyz>0 0 0</xyz>"), "zero length"),
    (lambda t: t.replace("<child>slider</child>", "<child>nope</child>"), "'nope' is not a link"),
    (lambda t: t.replace('type="prismatic"', 'type="hinge"'), "type='hinge'"),
    (lambda t: t.replace('<link name="slider">', '<link name="arm">'), "['arm'] are not unique"),
    (lambda t: t.replace("<parent>arm</parent><child>slider</child>", "<parent>slider</parent><child>arm</child>"),
     "cannot be reached from the root"),
    (lambda t: t.replace("<lower>-1</lower><upper>1</upper>", "<lower>1</lower><upper>-1</upper>"),
     "lower = 1.0 > upper = -1.0"),
    (lambda t: t.replace("<pose>0 0 1 0 0 0</pose>", '<pose frame="arm">0 0 1 0 0 0</pose>'), "frame='arm'"),
    (lambda t: t.replace("</model>", "<model name='inner'/></model>"), "<model> elements are not supported"),
    (lambda t: t.replace('<axis><xyz>1 1 0</xyz><limit><lower>-1</lower><upper>1</upper></limit></axis>', ""),
     "prismatic joint has no <axis>"),
    (lambda t: t.replace("<use_parent_model_frame>1", "<use_parent_model_frame>yes"), "'yes' must be 0, 1"),
])
def test_malformed_sdf_raises_description_error_naming_the_value(edit, message):
    with pytest.raises(DescriptionError, match=_re(message)):
        sdf_to_urdf(parse_sdf(edit(GOOD), source="bad.sdf"), "base")


def _re(s: str) -> str:
    import re

    return re.escape(s)


def test_error_messages_name_file_and_element():
    with pytest.raises(DescriptionError) as exc:
        parse_sdf(GOOD.replace("<mass>1.5</mass>", "<mass>0</mass>"), source="bad.sdf")
    assert str(exc.value) == "bad.sdf: <link name='arm'>/<inertial>/<mass>: 0.0 must be > 0 kg"


def test_unreadable_file_and_unknown_root(tmp_path):
    with pytest.raises(DescriptionError, match="cannot read SDF file"):
        load_sdf(tmp_path / "missing.sdf")
    with pytest.raises(DescriptionError, match="no link 'torso'"):
        spanning_tree(parse_sdf(GOOD), "torso")


def test_revolute_loop_joint_is_refused_with_reason():
    """A loop closed by a revolute joint needs 5 of the 6 rows of a 6D closure in the
    joint's frame; the closure file selects world rows only."""
    text = GOOD.replace("</model>", """<joint name="loop" type="revolute"><parent>slider</parent><child>base</child>
      <axis><xyz>0 0 1</xyz></axis></joint></model>""")
    with pytest.raises(DescriptionError, match="'loop'.*selects rows in world axes only"):
        sdf_to_urdf(parse_sdf(text), "base")
    lax = sdf_to_urdf(parse_sdf(text), "base", strict=False)
    assert lax.closures == () and lax.tree.loop_joints == ("loop",)


# ------------------------------------------------------------------ closure extraction by hand
LOOP = """<?xml version="1.0"?>
<sdf version="1.7">
  <model name="loop">
    <link name="base"><pose>0 0 0 0 0 0</pose></link>
    <link name="a"><pose>1 0 0 0 0 0</pose>{inertial}</link>
    <link name="b"><pose>1 0 2 0 {pitch_b} 0</pose>{inertial}</link>
    <link name="c"><pose>0 0 2 0 {pitch_c} 0</pose>{inertial}</link>
    <joint name="ja" type="revolute"><parent>base</parent><child>a</child><axis><xyz>0 1 0</xyz></axis></joint>
    <joint name="jb" type="revolute"><parent>a</parent><child>b</child><axis><xyz>0 1 0</xyz></axis></joint>
    <joint name="jc" type="revolute"><parent>base</parent><child>c</child><axis><xyz>0 1 0</xyz></axis></joint>
    <joint name="loop" type="{loop}"><pose>-0.5 0 0.3 0 0 0</pose><parent>c</parent><child>b</child></joint>
  </model>
</sdf>
"""
INERTIAL = "<inertial><mass>1</mass><inertia><ixx>0.1</ixx><iyy>0.1</iyy><izz>0.1</izz></inertia></inertial>"


def _ry(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def test_a_ball_loop_joint_becomes_a_point_closure_between_its_links():
    """Loop base -> a -> b, base -> c, closed by a ball joint of parent c and child b, its
    pose (-0.5, 0, 0.3) in b (SDFormat: relative to the child). link1 = b with that point;
    link2 = c with the same model point, (1, 0, 2) + R_y(0.6) (-0.5, 0, 0.3) in model axes,
    seen from c at (0, 0, 2) pitched by -0.4: R_y(-0.4)^T (that point - (0, 0, 2)). All
    three revolute axes are +y: the loop is planar and the closure keeps the rows x, z."""
    desc = sdf_to_urdf(parse_sdf(LOOP.format(inertial=INERTIAL, pitch_b=0.6, pitch_c=-0.4, loop="ball")), "base")
    (cl,) = desc.closures
    point = np.array([1.0, 0.0, 2.0]) + _ry(0.6) @ np.array([-0.5, 0.0, 0.3])
    in_c = _ry(-0.4).T @ (point - np.array([0.0, 0.0, 2.0]))
    assert (cl["name"], cl["type"], cl["link1"], cl["link2"]) == ("loop", "point", "b", "c")
    np.testing.assert_allclose(cl["xyz1"], [-0.5, 0.0, 0.3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(cl["xyz2"], in_c, rtol=0, atol=1e-15)
    assert cl["axes"] == [0, 2]
    normal, drop = desc.planar_loops["loop"]
    assert drop == 1 and abs(abs(normal[1]) - 1.0) < 1e-12
    assert desc.tree.loop_joints == ("loop",)


def test_a_fixed_loop_joint_becomes_a_6d_closure_when_the_frames_agree():
    """The same loop welded (b and c unpitched, so their frames have one orientation):
    a 6D closure, the point (-0.5, 0, 0.3) in b and (0.5, 0, 0.3) in c; pitched frames
    cannot be written (the closure file's 6D frames have the link's orientation)."""
    desc = sdf_to_urdf(parse_sdf(LOOP.format(inertial=INERTIAL, pitch_b=0.0, pitch_c=0.0, loop="fixed")), "base")
    (cl,) = desc.closures
    assert (cl["type"], cl["link1"], cl["link2"]) == ("6d", "b", "c")
    np.testing.assert_allclose(cl["xyz1"], [-0.5, 0.0, 0.3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(cl["xyz2"], [0.5, 0.0, 0.3], rtol=0, atol=1e-15)
    with pytest.raises(DescriptionError, match="differ"):
        sdf_to_urdf(parse_sdf(LOOP.format(inertial=INERTIAL, pitch_b=0.6, pitch_c=-0.4, loop="fixed")), "base")
