"""``pkm-xval describe``: what was read, in 80 columns or JSON; ``--write`` gives a
translation that reads back as input (a) with the same dynamics; bad input exits 2 in
one line naming the file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from compare.commands.describe import describe_lines
from pinmodel import Dynamics, solve_state
from pinmodel.describe import describe
from pinmodel.redundancy import RedundantModel
from urdf.readers.read import read_robot

ROBOTS = Path(__file__).parent / "data" / "robots"
CASES = [
    ([str(ROBOTS / "gepetto_fivebar")], 2, [], ["mot1", "mot2"]),
    ([str(ROBOTS / "gepetto_delta")], 6, ["spherical1", "spherical2", "spherical3"], ["mot1", "mot2", "mot3"]),
    ([str(ROBOTS / "onshape_fourbar" / "robot.urdf"), "--actuated", "crank_joint"], 1, [], ["crank_joint"]),
    ([str(ROBOTS / "mjcf_fourbar" / "fourbar.xml")], 1, [], ["crank_joint"]),
    ([str(ROBOTS / "mjcf_rssr" / "rssr.xml")], 2, ["coupler_ball__rz"], ["crank_joint"]),
]


@pytest.mark.parametrize("argv,mobility,idle,actuators", CASES)
def test_json_keys(capsys, argv, mobility, idle, actuators):
    assert main(["describe", *argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["mobility"] == mobility and d["actuators"] == actuators
    assert [j for m in d["idle"] for j in m["joints"]] == idle
    assert d["forces_exist"] and d["forces_unique"]


@pytest.mark.parametrize("argv", [c[0] for c in CASES])
def test_closure_force_terms_are_the_mechanisms_and_flagged(capsys, argv):
    """The JSON's ``closure_forces`` names the terms ``mechanisms --terms --robot`` declares,
    with ``unique`` as the mechanism's JSON flags them: least-norm ones where rows are
    redundant (the five-bar closed in 6D, the onshape hinge), none otherwise."""
    import argparse

    from compare.mechanisms.from_files.inputs import mechanism_of

    assert main(["describe", *argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    ns = argparse.Namespace(robot=argv[0], mechanism=None, closures=None, fastened="", task=None, home=None,
                            actuated=argv[2] if len(argv) > 2 else "")
    terms = {t["name"]: t["unique"] for t in mechanism_of(ns).describe()["terms"] if t["name"].startswith("lam_")}
    assert {c["term"]: c["unique"] for c in d["closure_forces"]} == terms
    assert any(not u for u in terms.values()) == bool(d["redundant_rows"])


@pytest.mark.parametrize("argv", [c[0] for c in CASES])
def test_text_fits_80_columns(capsys, argv):
    assert main(["describe", *argv]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines and max(len(line) for line in lines) <= 80
    assert sum("mesh" in line and "not found" in line for line in lines) <= 1  # said once


def test_missing_meshes_said_once():
    f = describe(read_robot(ROBOTS / "onshape_fourbar" / "robot.urdf", actuated=["crank_joint"]))
    text = "\n".join(describe_lines(f))
    assert text.count("mesh files not found") == 1 and "4 mesh files" in text


def test_write_gives_input_a_with_the_same_dynamics(tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["describe", str(ROBOTS / "gepetto_fivebar"), "--write", str(out)]) == 0
    assert "written:" in capsys.readouterr().out
    back = read_robot(out / "five_bar.urdf")
    assert back.kind == "urdf+closures"
    orig = read_robot(ROBOTS / "gepetto_fivebar")
    a, b = RedundantModel(orig.urdf, orig.spec), RedundantModel(back.urdf, back.spec)
    x = np.array([a.spec.home["mot1"], a.spec.home["mot2"]]) + [0.05, -0.02]
    Fs = []
    for rm in (a, b):
        st = solve_state(rm.model, x, [0.3, 0.1], [-0.4, 0.6])
        Fs.append(Dynamics(rm.model).inverse(st).F)
    np.testing.assert_allclose(Fs[1], Fs[0], rtol=1e-12)
    # never over an existing file
    before = (out / "five_bar.urdf").read_text()
    assert main(["describe", str(ROBOTS / "gepetto_fivebar"), "--write", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "five_bar" in err
    assert (out / "five_bar.urdf").read_text() == before


def test_unassemblable_description_exits_2_and_writes_nothing(tmp_path, capsys):
    d = tmp_path / "r"
    d.mkdir()
    urdf = (ROBOTS / "gepetto_fivebar" / "robot.urdf").read_text()
    # distal links 10 times too short: the two chains cannot meet
    (d / "robot.urdf").write_text(urdf.replace('<origin xyz="0.2 0 0"', '<origin xyz="0.02 0 0"')
                                  .replace('"0.15 0 0"', '"0.015 0 0"'))
    (d / "robot.yaml").write_text((ROBOTS / "gepetto_fivebar" / "robot.yaml").read_text())
    assert main(["describe", str(d), "--write", str(tmp_path / "w")]) == 2
    cap = capsys.readouterr()
    (line,) = cap.err.strip().splitlines()
    assert "robot.urdf" in line and "largest closure gap" in line and "closedloop1_A__closedloop1_B" in line
    assert "nothing written" in line and not (tmp_path / "w").exists()


@pytest.mark.parametrize("argv,pattern", [
    (["describe", str(ROBOTS / "onshape_fourbar" / "robot.urdf")], "--actuated J1,J2"),
    (["describe", str(ROBOTS / "gepetto_delta"), "--task", "platform:0,0"], "--task 'platform:0,0'"),
    (["describe", str(ROBOTS / "gepetto_delta"), "--task", "plate"], "robot.yaml: --task: 'plate' is neither"),
    (["describe", str(ROBOTS / "nowhere.urdf")], "nowhere.urdf: no such file"),
])
def test_bad_input_one_line_exit_2(capsys, argv, pattern):
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("pkm-xval describe: error: ") and pattern in line


def test_a_robot_written_in_millimetres_is_flagged_by_its_size(tmp_path, capsys):
    """Every length of the five-bar times 1000 (a CAD export in mm): the dynamics still solve,
    so only its size can tell; describe says so, in the text and the JSON."""
    import re

    src = ROBOTS / "gepetto_fivebar"

    def mm(m: re.Match) -> str:
        return f'{m.group(1)}="' + " ".join(f"{1000 * float(v):g}" for v in m.group(2).split()) + '"'

    urdf = re.sub(r'(xyz)="([^"]*)"', mm, (src / "robot.urdf").read_text())
    (tmp_path / "robot.urdf").write_text(urdf)
    (tmp_path / "robot.yaml").write_text((src / "robot.yaml").read_text())
    assert main(["describe", str(tmp_path)]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "size: " in out and "larger than any robot (> 20 m)" in out and "written in millimetres?" in out
    assert main(["describe", str(tmp_path), "--json"]) == 0
    (msg,) = json.loads(capsys.readouterr().out)["size_problems"]
    assert "m across" in msg
    assert main(["describe", str(src), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["size_problems"] == []


def test_one_length_in_millimetres_shows_in_the_translation_gap(tmp_path, capsys):
    """One joint origin written in mm (-100 for -0.1 m): the loop cannot close, and the one
    line gives the translation gap in metres beside the largest (angular) gap."""
    src = ROBOTS / "gepetto_fivebar"
    urdf = (src / "robot.urdf").read_text()
    assert urdf.count('<origin xyz="-0.1 0 0"') == 1
    (tmp_path / "robot.urdf").write_text(urdf.replace('<origin xyz="-0.1 0 0"', '<origin xyz="-100 0 0"'))
    (tmp_path / "robot.yaml").write_text((src / "robot.yaml").read_text())
    assert main(["describe", str(tmp_path)]) == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "largest translation gap 99.4 m (row x" in line and "check the file's lengths (metres)" in line


def test_describe_takes_the_robot_as_every_command_does(capsys):
    """``describe --robot PATH`` (the option of every other command) is ``describe PATH``."""
    path = str(ROBOTS / "gepetto_delta")
    assert main(["describe", path, "--json"]) == 0
    positional = json.loads(capsys.readouterr().out)
    assert main(["describe", "--robot", path, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == positional
    assert main(["describe"]) == 2
    assert "one of the arguments PATH --robot is required" in capsys.readouterr().err
    assert main(["describe", path, "--robot", path]) == 2
    assert "not allowed with" in capsys.readouterr().err


def test_each_idle_dof_says_the_joint_rates_of_its_motion(capsys):
    assert main(["describe", str(ROBOTS / "gepetto_delta")]) == 0
    out = capsys.readouterr().out
    for k in (1, 2, 3):
        assert f"  idle {k}, the joint rates of its motion: spherical{k} 1\n" in out


def test_springs_and_dampers_carry_their_units_and_hyphenated_names_fold_whole(capsys):
    """Cassie (example-robot-data's SDF): its leg springs in N*m/rad, its dampers in
    N*m*s/rad, and its joint names (left-knee-op) never split at their hyphens."""
    from urdf.cassie import CASSIE_SDF, robot_data_file

    sdf = robot_data_file(f"robots/cassie_description/robots/{CASSIE_SDF}")
    motors = ",".join(f"{s}-{j}-op" for s in ("left", "right") for j in ("roll", "yaw", "pitch", "knee", "foot"))
    assert main(["describe", "--robot", str(sdf), "--actuated", motors]) == 0
    out = capsys.readouterr().out
    flat = " ".join(out.split())
    assert "spring: left-knee-shin-joint: stiffness 1500 N*m/rad, reference 0 rad" in flat
    assert "damper: left-roll-op: 1 N*m*s/rad" in flat
    assert not [ln for ln in out.splitlines() if ln.rstrip().endswith("-")], "a name split at a hyphen"
    assert main(["describe", "--robot", str(sdf), "--actuated", motors, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["springs"]["left-tarsus-spring-joint"] == {"stiffness": 1250.0, "reference": 0.0,
                                                        "stiffness_unit": "N*m/rad", "reference_unit": "rad"}
    assert d["damper_units"]["left-roll-op"] == "N*m*s/rad"


def _written_forces(tmp_path, capsys, argv, pose, rates):
    """F of ``inverse --json`` on a robot's files and on their ``describe --write`` translation."""
    out = tmp_path / "w"
    assert main(["describe", *argv, "--write", str(out)]) == 0
    capsys.readouterr()
    (urdf,) = out.glob("*.urdf")
    Fs = []
    for robot in (argv, [str(urdf)]):
        assert main(["inverse", "--robot", *robot, "--pose", *map(repr, pose), "--velocity", *map(repr, rates),
                     "--json"]) == 0
        Fs.append(np.array(json.loads(capsys.readouterr().out)["F"]))
    return Fs, urdf


def test_write_keeps_the_files_dampers(tmp_path, capsys):
    """The MJCF four-bar's crank damper (0.01 N*m*s/rad) goes into the translation's URDF as
    <dynamics damping>, which input (a) reads: the same F at a moving state."""
    (F, back), urdf = _written_forces(tmp_path, capsys, [str(ROBOTS / "mjcf_fourbar" / "fourbar.xml")], [0.3], [2.0])
    assert 'damping="0.01"' in urdf.read_text()
    np.testing.assert_allclose(back, F, rtol=1e-12)
    assert read_robot(urdf).dampers == {"crank_joint": 0.01}


def test_write_keeps_cassies_leg_springs(tmp_path, capsys):
    """Cassie's SDF springs (knee 1500, heel 1250 N*m/rad) go into the closure file's
    ``springs``, its dampers into the URDF: the translation gives the same F."""
    from urdf.cassie import _GUESS, CASSIE_SDF, SIDES, coordinate_joints, robot_data_file, stance

    sdf = str(robot_data_file(f"robots/cassie_description/robots/{CASSIE_SDF}"))
    home = {f"{s}-{j}": v for s in SIDES for j, v in _GUESS.items()} | dict(zip(coordinate_joints(), stance(),
                                                                                 strict=True))
    argv = [sdf, "--actuated", ",".join(coordinate_joints()), "--home", ",".join(f"{j}={v!r}" for j, v in home.items())]
    (F, back), urdf = _written_forces(tmp_path, capsys, argv, [v + 0.01 for v in stance()], [0.2] * 12)
    np.testing.assert_allclose(back, F, rtol=1e-10, atol=1e-10 * np.abs(F).max())
    again = read_robot(urdf)
    assert again.springs["left-knee-shin-joint"] == (1500.0, 0.0) and len(again.springs) == 4
    assert again.dampers["left-roll-op"] == 1.0


def test_urdf_dynamics_damping_is_read_and_checked(tmp_path, capsys):
    import shutil

    d = tmp_path / "fivebar"
    shutil.copytree(ROBOTS / "gepetto_fivebar", d)
    text = (d / "robot.urdf").read_text()
    head, rest = text.split('<joint name="mot1"', 1)
    rest = rest.replace("</joint>", '<dynamics damping="0.2" friction="0.1"/></joint>', 1)
    (d / "robot.urdf").write_text(head + '<joint name="mot1"' + rest)
    assert read_robot(d).dampers == {"mot1": 0.2}
    assert main(["describe", str(d)]) == 0
    assert "damper: mot1: 0.2 N*m*s/rad" in capsys.readouterr().out
    (d / "robot.urdf").write_text(head + '<joint name="mot1"' + rest.replace('damping="0.2"', 'damping="-1"'))
    assert main(["describe", str(d)]) == 2
    err = capsys.readouterr().err
    assert "robot.urdf: joint 'mot1': <dynamics damping='-1'> must be a finite number >= 0" in " ".join(err.split())


def test_a_bad_springs_key_is_refused_by_name(tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["describe", str(ROBOTS / "gepetto_fivebar"), "--write", str(out)]) == 0
    cj = out / "five_bar.closures.json"
    data = json.loads(cj.read_text())
    data["springs"] = {"mot1": {"stiffness": -3}}
    cj.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["describe", str(out / "five_bar.urdf")]) == 2
    assert "springs['mot1']: stiffness -3 must be a finite number >= 0" in capsys.readouterr().err
    data["springs"] = {"nope": {"stiffness": 3}}
    cj.write_text(json.dumps(data))
    assert main(["describe", str(out / "five_bar.urdf")]) == 2
    assert "springs" in capsys.readouterr().err


def test_angles_rounded_in_the_file_are_named_as_the_cause(tmp_path, capsys):
    """An onshape-style crank-slider (written for these tests by a trial user, exporter
    names, 1e-9 kg frames, missing meshes) with its pi/2 angles rounded to 1.5708, as hand
    edits and some exporters write them: the hinge's axes tilt by 3.7e-6 rad and the loop
    cannot close exactly; the error says that, not 'check the lengths'."""
    src = ROBOTS / "onshape_crank_slider" / "robot.urdf"
    assert main(["describe", str(src), "--actuated", "dof_crank"]) == 0
    assert "closing frames closing_pin_1, closing_pin_1_z" in " ".join(capsys.readouterr().out.split())
    bad = tmp_path / "robot.urdf"
    bad.write_text(src.read_text().replace("1.5707963267948966", "1.5708"))
    assert main(["describe", str(bad), "--actuated", "dof_crank"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "the loops cannot be closed exactly: the smallest closure gap reached is" in line
    assert "rpy 1.5708 for pi/2 tilts an axis by 3.7e-6 rad" in line and "check the file's lengths" not in line


def test_a_hinge_closing_a_planar_sdf_loop_is_its_point_closure(tmp_path, capsys):
    """An SDF crank-rocker as Gazebo users write it (written for these tests by a trial
    user: poses, inertial poses, model:// meshes, a damper), its loop closed by a ball;
    the same with the loop joint a revolute about the loop's normal: the same 2 rows and
    the same F (in the plane a hinge about the normal is a point coincidence)."""
    ball = ROBOTS / "sdf_fourbar" / "model.sdf"
    hinge = tmp_path / "model.sdf"
    hinge.write_text(ball.read_text().replace('<joint name="coupler_rocker_ball" type="ball">',
                                              '<joint name="coupler_rocker_ball" type="revolute">\n'
                                              '      <axis><xyz>0 1 0</xyz></axis>'))
    Fs = []
    for path in (ball, hinge):
        assert main(["describe", str(path), "--actuated", "crank_joint", "--json"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["rows"] == 2 and d["mobility"] == 1 and not d["error"]
        assert main(["inverse", "--robot", str(path), "--actuated", "crank_joint", "--pose", "0.3", "--velocity",
                     "2", "--acceleration", "1", "--json"]) == 0
        Fs.append(json.loads(capsys.readouterr().out)["F"])
    np.testing.assert_allclose(Fs[1], Fs[0], rtol=1e-12)
    tilted = tmp_path / "tilted.sdf"
    tilted.write_text(hinge.read_text().replace("<axis><xyz>0 1 0</xyz></axis>", "<axis><xyz>0 0 1</xyz></axis>"))
    assert main(["describe", str(tilted), "--actuated", "crank_joint"]) == 2
    assert "this joint's axis is not the normal of a planar loop" in capsys.readouterr().err
