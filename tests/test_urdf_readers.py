"""urdf.readers: each convention's files -> URDF of the open tree + closure spec.

Independent routes: the onshape-style and MJCF four-bars are the four-bar of
tests/data/fourbar.urdf + fourbar.closures.json (the established reference) written the
way those exporters write it, so the driving torque and M_CI must agree at the same
physical state; Cassie's SDF through the generic reader must give the URDF and closures
of urdf.cassie; the Gepetto five-bar, open at zero by 0.47 m and 3 pi / 4, must assemble and
pass inverse against constrained forward dynamics.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pinmodel import ClosedLoopModel, Dynamics, solve_state
from pinmodel.redundancy import RedundantModel, _rows, idle_motions
from urdf.closure import load_closure_spec
from urdf.errors import DescriptionError
from urdf.readers.read import read_robot

DATA = Path(__file__).parent / "data"
ROBOTS = DATA / "robots"
FOURBAR_CRANK0 = 1.05  # rad: the crank angle at the zero of the onshape and MJCF four-bars


def fourbar_reference(gravity):
    spec = dataclasses.replace(load_closure_spec(DATA / "fourbar.closures.json"), gravity=gravity)
    return ClosedLoopModel((DATA / "fourbar.urdf").read_text(), spec)


def terms(m, x, xd, xdd):
    st = solve_state(m, [x], [xd], [xdd])
    dyn = Dynamics(m)
    return dyn.inverse(st).F[0], dyn.reduced(st).M_CI[0, 0]


@pytest.mark.parametrize("path,kw,rtol", [
    # the closing frames' placeholder inertials (1e-9 kg) are removed: as close as the MJCF (was 1e-7 with them)
    (ROBOTS / "onshape_fourbar" / "robot.urdf", {"actuated": ["crank_joint"]}, 1e-10),
    (ROBOTS / "mjcf_fourbar" / "fourbar.xml", {}, 1e-10),
])
def test_exported_fourbars_match_the_reference(path, kw, rtol):
    d = read_robot(path, **kw)
    rm = RedundantModel(d.urdf, d.spec)
    ref = fourbar_reference(d.spec.gravity)
    for dx, xd, xdd in ((0.0, 0.0, 0.0), (0.1, 0.8, -2.0), (-0.2, -1.1, 0.5)):
        F, M = terms(rm.model, dx, xd, xdd)
        F0, M0 = terms(ref, FOURBAR_CRANK0 + dx, xd, xdd)
        assert F == pytest.approx(F0, rel=rtol)
        assert M == pytest.approx(M0, rel=rtol)


def test_onshape_reader():
    d = read_robot(ROBOTS / "onshape_fourbar" / "robot.urdf", actuated=["crank_joint"])
    assert d.kind == "onshape"
    assert [(c.name, c.type, c.link1, c.link2) for c in d.spec.closures] == [
        ("pin", "point", "closing_pin_1", "closing_pin_2"), ("pin_z", "point", "closing_pin_1_z", "closing_pin_2_z")]
    assert d.missing_meshes == tuple(f"package://assets/{n}.stl" for n in ("ground", "crank", "coupler", "rocker"))
    assert d.spec.coordinate_joints == ("crank_joint",)
    assert any("continuous -> revolute" in w for _, w in d.notes)
    frames = [w for e, w in d.notes if e.startswith("closing frames")]
    assert frames == ["onshape-to-robot's placeholder inertials (mass 1e-09 kg) removed: frames, massless"]
    from urdf.validate import link_inertials, load_urdf_checked

    assert not {"closing_pin_1", "closing_pin_2_z"} & set(link_inertials(load_urdf_checked(d.urdf)))
    rm = RedundantModel(d.urdf, d.spec)
    assert (len(rm.rows.names), rm.rows.rank) == (6, 2)


def test_onshape_fastened_needs_no_z_frames():
    with pytest.raises(DescriptionError, match=r"robot.urdf: --fastened pin: this mate has _z frames"):
        read_robot(ROBOTS / "onshape_fourbar" / "robot.urdf", actuated=["crank_joint"], fastened=["pin"])


def test_mjcf_reader():
    d = read_robot(ROBOTS / "mjcf_fourbar" / "fourbar.xml")
    assert d.kind == "mjcf" and d.spec.actuated_joints == ("crank_joint",)
    assert d.spec.gravity == (0.0, 0.0, 9.81)
    (c,) = d.spec.closures
    assert (c.type, c.link1, c.link2) == ("point", "coupler", "rocker")
    np.testing.assert_allclose(c.xyz2, [0.25, 0, 0], atol=1e-15)  # the anchor where it is at zero
    assert d.dampers == {"crank_joint": 0.01}


def test_cassie_sdf_through_the_generic_reader():
    from urdf.cassie import cassie_description, coordinate_joints, robot_data_file

    path = robot_data_file("cassie_description/robots/cassie_v2.sdf")
    d = read_robot(path, actuated=coordinate_joints())
    desc, spec = cassie_description()
    assert d.kind == "sdf" and d.urdf == desc.urdf and d.spec.closures == spec.closures
    assert d.spec.coordinate_joints == coordinate_joints()
    assert set(d.springs) == {f"{s}-{j}" for s in ("left", "right")
                              for j in ("knee-shin-joint", "tarsus-spring-joint")} & set(d.springs)
    assert len(d.springs) == 4
    # SDFormat's default gravity is 9.8, not the 9.81 a derivation may use: said
    assert d.spec.gravity == (0.0, 0.0, -9.8) and ("gravity", "SDFormat's default (0, 0, -9.8) m/s^2 (a "
                                                   "<world><gravity> is not read; not 9.81)") in d.notes


def test_gepetto_fivebar_assembles_from_far_open_zero():
    d = read_robot(ROBOTS / "gepetto_fivebar")
    assert d.kind == "gepetto" and d.spec.actuated_joints == ("mot1", "mot2")
    (c,) = d.spec.closures
    assert (c.type, c.link1, c.link2) == ("6d", "closedloop1_A", "closedloop1_B_link")
    rm = RedundantModel(d.urdf, d.spec)
    r0, _, lin = _rows(rm.full, np.zeros(rm.full.model.nv))
    assert np.linalg.norm(r0[lin]) == pytest.approx(0.4682, abs=1e-4)  # 0.47 m apart at zero
    assert np.abs(r0[~lin]).max() == pytest.approx(3 * np.pi / 4)  # and turned by 135 degrees
    assert (len(rm.rows.names), rm.rows.rank, rm.rows.mobility) == (6, 3, 2)
    r, _, _ = _rows(rm.full, rm.rows.q_home)
    assert np.abs(r).max() < 1e-12
    # inverse against constrained forward dynamics at a moving state
    m = rm.model
    x0 = np.array([rm.spec.home["mot1"], rm.spec.home["mot2"]])
    st = solve_state(m, x0 + [0.05, -0.03], [0.4, -0.7], [1.5, 0.9])
    dyn = Dynamics(m)
    res = dyn.inverse(st)
    np.testing.assert_allclose(dyn.forward(st, res.F), st.qddot, rtol=1e-8, atol=1e-8)
    r, _, _ = _rows(rm.full, st.q)
    assert np.abs(r).max() < 1e-12  # the dropped rows hold too


def test_gepetto_delta_idle_spins():
    d = read_robot(ROBOTS / "gepetto_delta" / "robot.yaml")
    assert d.replaced["spherical2"] == ("SPHERICAL", ("spherical2", "spherical2__ry", "spherical2__rz"))
    assert [c.type for c in d.spec.closures] == ["point"] * 3
    assert RedundantModel(d.urdf, d.spec).idle_joints == ("spherical1", "spherical2", "spherical3")
    t = read_robot(ROBOTS / "gepetto_delta" / "robot.yaml", task=("platform", (0.0, 0.0, 0.0)))
    assert t.spec.reference_link == "platform" and t.spec.coordinate_joints == ()
    assert RedundantModel(t.urdf, t.spec).task  # the platform's point sees the idle spins as the motors do
    # a point off a rod's axis is moved by the rod's spin: it does not determine the non-idle motion
    off = read_robot(ROBOTS / "gepetto_delta" / "robot.yaml", task=("rod1", (0.0, 0.02, 0.0)))
    with pytest.raises(DescriptionError, match=r"^mobility 6 \(tree DOF 15 - 9 independent closure rows, rank "
                       r"tolerance 1e-09\), 3 idle, 3 task coordinates: rank \[J_c; J_t\] = 11, rank \[J_c; J_t; "
                       r"S\] = 13, both must be tree DOF - idle = 12"):
        RedundantModel(off.urdf, off.spec)
    from pinmodel.redundancy import closure_rows

    rows, full = closure_rows(d.urdf, d.spec)
    assert rows.gap < 1e-12  # closed at zero
    idle = idle_motions(full, rows)
    assert len(idle) == 3
    # the idle motions are the rods' spins: the first (x, along the rod) joint of each
    # spherical joint and nothing else
    assert all(set(v) <= {"spherical1", "spherical2", "spherical3"} for v in idle)


def test_closure_json_with_sibling_file_and_names_checked(tmp_path):
    d = read_robot(DATA / "fourbar.urdf")
    assert d.kind == "urdf+closures" and d.spec.closures[0].name == "coupler_rocker_pin"
    bad = (DATA / "fourbar.closures.json").read_text().replace('"link2": "rocker"', '"link2": "rockr"')
    (tmp_path / "fb.closures.json").write_text(bad)
    with pytest.raises(DescriptionError, match=r"^fb.closures.json: closures\[0\].link2 = 'rockr' is not a link"):
        read_robot(DATA / "fourbar.urdf", closures=tmp_path / "fb.closures.json")


# ------------------------------------------------------------------ bad input: file, key, rule
def _gepetto(tmp_path, yaml_text, urdf=None):
    d = tmp_path / "robot"
    d.mkdir()
    (d / "robot.urdf").write_text(urdf or (ROBOTS / "gepetto_fivebar" / "robot.urdf").read_text())
    (d / "robot.yaml").write_text(yaml_text)
    return d


GOOD = 'name_mot: ["mot1", "mot2"]\nclosed_loop:\n  - ["closedloop1_A", "closedloop1_B"]\ntype: ["6d"]\n'


@pytest.mark.parametrize("yaml_text,pattern", [
    ("name_mot: [mot1\nclosed_loop: x", r"^robot.yaml: malformed YAML at line \d+"),
    (GOOD.replace("closedloop1_A", "closedloop9_A"), r"^robot.yaml: closed_loop\[0\]\[0\]: 'closedloop9_A' is neither"),
    (GOOD.replace('"6d"', '"planar"'), r"^robot.yaml: type\[0\] = 'planar' is not a closure type"),
    (GOOD.replace('"mot2"', '"mot3"'), r"^robot.yaml: name_mot\[1\]: 'mot3' is not a moving joint"),
    (GOOD.replace('"mot2"', '"mot1"'), r"^robot.yaml: name_mot: joints \['mot1'\] are named twice"),
    (GOOD.replace('type: ["6d"]', 'type: ["6d", "3d"]'), r"^robot.yaml: type has 2 entries for 1 closed_loop"),
    (GOOD + 'joint_name: ["passive1"]\njoint_type: ["HELICAL"]\n', r"^robot.yaml: joint_type\[0\].*'HELICAL'"),
    (GOOD + 'joint_name: ["passive1"]\n', r"^robot.yaml: joint_name has 1 entries and joint_type 0"),
    ("- 1\n- 2\n", r"^robot.yaml: top level must be a mapping"),
    (GOOD.replace('name_mot: ["mot1", "mot2"]', 'name_mot: []'), r"^robot.yaml: name_mot = \[\] must be"),
])
def test_gepetto_bad_input(tmp_path, yaml_text, pattern):
    with pytest.raises(DescriptionError, match=pattern) as exc:
        read_robot(_gepetto(tmp_path, yaml_text))
    assert "\n" not in str(exc.value)


def test_xml_entities_refused(tmp_path):
    bomb = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]>\n'
            '<robot name="x"><link name="&lol2;"/></robot>\n')
    with pytest.raises(DescriptionError, match=r"^robot.urdf: XML refused: EntitiesForbidden"):
        read_robot(_gepetto(tmp_path, GOOD, urdf=bomb))


def test_malformed_urdf(tmp_path):
    with pytest.raises(DescriptionError, match=r"^robot.urdf: not well-formed XML"):
        read_robot(_gepetto(tmp_path, GOOD, urdf="<robot><link name='a'></robot>"))


@pytest.mark.parametrize("edit,pattern", [
    (('<connect name="pin" body1="coupler"', '<connect name="pin" body1="couplr"'),
     r"^fourbar.xml: <equality>/<connect name='pin'> body1='couplr': no such <body>"),
    (('<motor name="crank_motor" joint="crank_joint"', '<motor name="crank_motor" tendon="t"'),
     r"^fourbar.xml: <actuator>/<motor> #0: transmission \['tendon'\] is not a joint"),
    (('<motor name="crank_motor" joint="crank_joint"', '<motor name="crank_motor" joint="crank"'),
     r"^fourbar.xml: <actuator>/<motor> #0 joint='crank': not a hinge or slide joint"),
    (('<connect name="pin"', '<joint name="pin" joint1="crank_joint"/><connect name="pin2"'),
     r"^fourbar.xml: <equality>/<joint name='pin'>: only connect and weld"),
    (('<inertial pos="0.125 0 0" mass="1.8" diaginertia="1.5e-05 0.009375 0.009389999999999999"/>', ''),
     r"^fourbar.xml: <body name='rocker'>: has <geom> and no <inertial>"),
    (('<mujoco model="fourbar">', '<mujoco model="fourbar"><include file="x.xml"/>'),
     r"^fourbar.xml: <include>"),
    (('type="hinge" axis="0 1 0" damping="0.01"', 'type="hinge" axis="0 1 nan"'),
     r"^fourbar.xml: <body name='crank'>/<joint name='crank_joint'> axis = '0 1 nan' must be 3 finite"),
])
def test_mjcf_bad_input(tmp_path, edit, pattern):
    text = (ROBOTS / "mjcf_fourbar" / "fourbar.xml").read_text()
    assert edit[0] in text
    (tmp_path / "fourbar.xml").write_text(text.replace(*edit))
    with pytest.raises(DescriptionError, match=pattern):
        read_robot(tmp_path / "fourbar.xml")


def test_onshape_bad_input(tmp_path):
    p = ROBOTS / "onshape_fourbar" / "robot.urdf"
    with pytest.raises(DescriptionError, match=r"^robot.urdf: no closure file .* --actuated J1,J2"):
        read_robot(p)
    with pytest.raises(DescriptionError, match=r"^robot.urdf: --actuated: 'crank' is not a moving joint"):
        read_robot(p, actuated=["crank"])
    with pytest.raises(DescriptionError, match=r"^robot.urdf: --actuated: joints \['crank_joint'\] are named twice"):
        read_robot(p, actuated=["crank_joint", "crank_joint"])
    (tmp_path / "robot.urdf").write_text(p.read_text().replace('closing_pin_2"', 'closing_pim_2"'))
    with pytest.raises(DescriptionError, match=r"^robot.urdf: closing_pim_1: frame missing"):
        read_robot(tmp_path / "robot.urdf", actuated=["crank_joint"])


def test_oversized_and_special_files_refused(tmp_path):
    with pytest.raises(DescriptionError, match=r"no such file"):
        read_robot(tmp_path / "none.urdf")
    with pytest.raises(DescriptionError, match=r"suffix '.txt' is not a robot file"):
        (tmp_path / "r.txt").write_text("x")
        read_robot(tmp_path / "r.txt")


def _fivebar_with_yaml(tmp_path, edit) -> Path:
    src = ROBOTS / "gepetto_fivebar"
    (tmp_path / "robot.urdf").write_text((src / "robot.urdf").read_text())
    (tmp_path / "robot.yaml").write_text(edit((src / "robot.yaml").read_text()))
    return tmp_path


def test_a_misspelt_gepetto_key_is_named(tmp_path):
    d = _fivebar_with_yaml(tmp_path, lambda t: t.replace("closed_loop:", "closed_loops:"))
    with pytest.raises(DescriptionError, match=r"robot.yaml: key 'closed_loop' missing; 'closed_loops' is not a key "
                                               r"of this convention \(did you mean 'closed_loop'\?\)"):
        read_robot(d)


def test_a_missing_gepetto_key_lists_the_conventions_keys(tmp_path):
    def drop(text: str) -> str:
        return "\n".join(line for line in text.splitlines() if not line.startswith("name_mot"))

    with pytest.raises(DescriptionError, match="robot.yaml: key 'name_mot' missing; the keys of this convention "
                                               "are closed_loop, type, name_mot, joint_name, joint_type"):
        read_robot(_fivebar_with_yaml(tmp_path, drop))


def test_an_mjcf_without_actuators_says_how_to_name_them(tmp_path):
    import re

    text = (ROBOTS / "mjcf_fourbar" / "fourbar.xml").read_text()
    (tmp_path / "f.xml").write_text(re.sub(r"<actuator>.*?</actuator>", "", text, flags=re.S))
    with pytest.raises(DescriptionError, match=r"<actuator>: no actuated joint given \(add <actuator> elements, or "
                                               r"give --actuated J1,J2,...\)"):
        read_robot(tmp_path / "f.xml")


def test_a_joint_name_with_another_separator_gets_the_close_name():
    with pytest.raises(DescriptionError, match=r"'crank-joint' is not a moving joint .*did you mean 'crank_joint'\?"):
        read_robot(ROBOTS / "onshape_fourbar" / "robot.urdf", actuated=["crank-joint"])
