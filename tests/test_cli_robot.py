"""``--robot PATH`` beside ``--mechanism`` on inverse, states, check --terms, urdf and
mechanisms --terms: a robot from files goes through the commands with no Python
written; bad input is one line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from compare.mechanisms.from_files.mechanism import RobotMechanism
from urdf.readers.read import read_robot

ROBOTS = Path(__file__).parent / "data" / "robots"
FIVEBAR = str(ROBOTS / "gepetto_fivebar")
ONSHAPE = [str(ROBOTS / "onshape_fourbar" / "robot.urdf"), "--actuated", "crank_joint"]


def test_inverse_json_has_q_by_joint_name(capsys):
    assert main(["inverse", "--robot", FIVEBAR, "--pose", "1.0", "0.3", "--velocity", "0.2", "-0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out["q"]) == ["mot1", "passive1", "mot2", "passive2", "closedloop1_B"]
    assert out["q"]["mot1"] == 1.0 and out["q"]["mot2"] == 0.3
    mech = RobotMechanism(read_robot(FIVEBAR))
    b = mech.reference_batch(None, [[1.0, 0.3]], [[0.2, -0.1]], backend="python")
    np.testing.assert_allclose(out["F"], b["F"][0], rtol=1e-10, atol=1e-15)


def test_states_then_check_terms_round_trip(tmp_path, capsys):
    states = tmp_path / "st.csv"
    assert main(["states", "--robot", *ONSHAPE, "--trajectory", "default", "--samples", "6",
                 "--out", str(states)]) == 0
    hint = capsys.readouterr().out
    assert f"pkm-xval check --robot {ONSHAPE[0]} --actuated crank_joint --terms" in hint
    # the user's model: here the reference itself, written as their terms file
    from compare.own_terms import read_states, write_terms

    mech = RobotMechanism(read_robot(ONSHAPE[0], actuated=["crank_joint"]))
    spec = mech.terms_spec()
    st = read_states(states, spec)
    ref = mech.reference_batch(None, st.q, st.qd, st.qdd, backend="python")
    ref.values["M_red"] = ref.values["M_red"] * (1 + 1e-4)  # one error
    write_terms(tmp_path / "mine.csv", ref, spec, terms=["J", "M_red", "F"])
    rc = main(["check", "--robot", *ONSHAPE, "--terms", str(tmp_path / "mine.csv"), "--states", str(states),
               "--out", str(tmp_path / "rep"), "--json", str(tmp_path / "rep.json")])
    assert rc == 1  # differs
    doc = json.loads((tmp_path / "rep.json").read_text())
    verdicts = {t["term"]: t["verdict"] for t in doc["terms"]}
    assert verdicts == {"J": "agrees", "M_red": "differs", "F": "agrees"}
    assert doc["lowest_differing"][doc["variant"]] == ["M_red"]


def test_urdf_writes_the_independent_description(tmp_path, capsys):
    assert main(["urdf", "--robot", *ONSHAPE, "--out", str(tmp_path)]) == 0
    back = read_robot(tmp_path / "fourbar.urdf")
    assert [len(c.axes) for c in back.spec.closures] == [2]  # the independent rows of the hinge
    assert main(["urdf", "--robot", *ONSHAPE, "--out", str(tmp_path)]) == 2  # never over its own files
    assert "exists" in capsys.readouterr().err


def test_mechanisms_terms_of_a_robot(capsys):
    assert main(["mechanisms", "--terms", "--robot", str(ROBOTS / "mjcf_fourbar" / "fourbar.xml")]) == 0
    out = capsys.readouterr().out
    assert "crank_joint_ddot  [rad/s^2]" in out and "J_C_coupler  [m/s per x/s]" in out and "lam_pin" in out
    assert "F  [N*m]" in out


@pytest.mark.parametrize("argv,pattern", [
    (["check", "--robot", FIVEBAR], "has no explicit variants to compare; check your own model's values"),
    (["inverse", "--robot", FIVEBAR, "--mechanism", "stewart", "--pose", "1", "2"], "--robot and --mechanism"),
    (["inverse", "--pose", "0", "0", "1", "--actuated", "a"], "--actuated applies to --robot PATH only"),
    (["inverse", "--robot", FIVEBAR, "--pose", "1"], "five_bar has 2 task coordinates (mot1 [rad], mot2 [rad])"),
    (["states", "--robot", FIVEBAR, "--params", "x.toml", "--random", "3", "--out", "s.csv"],
     "the robot's parameters are its files"),
])
def test_bad_robot_input_one_line(capsys, argv, pattern):
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert pattern in line


def test_home_picks_the_assembly_branch(capsys):
    """The same motor angles on two branches: the other elbow gives other passive angles
    and other torques; both close (the reference closes every row)."""
    pose = ["--pose", "1.0", "-0.2", "--acceleration", "1.0", "-0.5"]
    assert main(["inverse", "--robot", FIVEBAR, *pose, "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    # the tip mirrored across the line of the two elbows (the other circle intersection)
    other = "mot1=1.0032044,passive1=-2.378,mot2=-0.2658418,passive2=2.592"
    assert main(["inverse", "--robot", FIVEBAR, "--home", other, *pose, "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["q"]["mot1"] == b["q"]["mot1"] == 1.0
    assert a["q"]["passive1"] > 0 > b["q"]["passive1"]
    assert abs(a["F"][0] - b["F"][0]) > 1e-3 * abs(a["F"][0])


@pytest.mark.parametrize("home,pattern", [
    ("mot9=1", "--home: 'mot9' is not a moving joint"),
    ("mot1=x", "--home 'mot1=x': 'mot1=x' must be JOINT=VALUE"),
    ("mot1=1,mot1=2", "joint 'mot1' is given twice"),
])
def test_bad_home(capsys, home, pattern):
    assert main(["describe", FIVEBAR, "--home", home]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert pattern in line


def test_inverse_of_a_robot_with_idle_dofs(capsys):
    assert main(["inverse", "--robot", str(ROBOTS / "gepetto_delta"), "--pose", "0.1", "-0.05", "0.2",
                 "--velocity", "0.5", "-0.3", "0.8", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    from pinmodel.idle import solve_idle

    mech = RobotMechanism(read_robot(ROBOTS / "gepetto_delta"))
    sol = solve_idle(mech.redundant, [0.1, -0.05, 0.2], [0.5, -0.3, 0.8])
    np.testing.assert_allclose(out["F"], sol.F, rtol=1e-10)
    assert out["actuators"] == ["mot1", "mot2", "mot3"]
    assert out["q"]["spherical2__ry"] == pytest.approx(sol.state.q[6], abs=1e-12)
    assert not any("Python reference" in d for d in out["diagnostics"])  # the compiled core solves idle DOFs


def test_idle_rates_through_states_and_check(tmp_path, capsys):
    """``states --robot`` writes the idle-rate columns (zero); a user sets them, and ``check
    --terms`` evaluates the reference at those rates; a file with some of them only is
    exit 2 in one line naming the file and the expected columns."""
    from compare.tables import read_table, write_table

    delta = str(ROBOTS / "gepetto_delta")
    st = tmp_path / "st.csv"
    assert main(["states", "--robot", delta, "--random", "3", "--out", str(st)]) == 0
    t = read_table(st)
    cols = dict(t.columns)
    cols["spherical1_dot"] = np.array([4.0, -2.0, 3.0])
    spun = write_table(tmp_path / "spun.csv", cols, t.metadata, t.units, struct_name="states")
    mech = RobotMechanism(read_robot(ROBOTS / "gepetto_delta"))
    q = np.column_stack([t.columns[f"mot{i}"] for i in (1, 2, 3)])
    qd = np.column_stack([t.columns[f"mot{i}_dot"] for i in (1, 2, 3)])
    qdd = np.column_stack([t.columns[f"mot{i}_ddot"] for i in (1, 2, 3)])
    rates = np.column_stack([cols["spherical1_dot"], np.zeros(3), np.zeros(3)])
    ref = mech.reference_batch(None, q, qd, qdd, backend="python", idle_rates=rates)
    terms = tmp_path / "mine.csv"
    write_table(terms, {"state_id": t.columns["state_id"], **{f"F_{i + 1}": ref["F"][:, i] for i in range(3)}})
    capsys.readouterr()
    assert main(["check", "--robot", delta, "--terms", str(terms), "--states", str(spun),
                 "--out", str(tmp_path / "rep")]) == 0
    assert "1 agree, 0 differ" in capsys.readouterr().out
    # F at zero idle rates differs (gyroscopic terms of the spinning rod, ~1e-6 relative)
    still = mech.reference_batch(None, q, qd, qdd, backend="python")
    write_table(terms, {"state_id": t.columns["state_id"], **{f"F_{i + 1}": still["F"][:, i] for i in range(3)}})
    assert main(["check", "--robot", delta, "--terms", str(terms), "--states", str(spun),
                 "--out", str(tmp_path / "rep2")]) == 1
    assert "0 agree, 1 differ" in capsys.readouterr().out
    del cols["spherical3_dot"]
    part = write_table(tmp_path / "part.csv", cols, t.metadata, t.units, struct_name="states")
    assert main(["check", "--robot", delta, "--terms", str(terms), "--states", str(part)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "part.csv: 2 of the 3 idle-rate columns (spherical1_dot, spherical2_dot); give all of spherical1_dot, " \
           "spherical2_dot, spherical3_dot, or none" in line


# ------------------------------------------------------------------ what a new user tripped on
def test_a_robots_states_file_read_without_its_robot_names_the_robot_option(tmp_path, capsys):
    states = tmp_path / "st.csv"
    assert main(["states", "--robot", FIVEBAR, "--random", "3", "--out", str(states)]) == 0
    (tmp_path / "t.csv").write_text("state_id,F_1\n0,1\n")
    capsys.readouterr()
    assert main(["check", "--terms", str(tmp_path / "t.csv"), "--states", str(states), "--out",
                 str(tmp_path / "r")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert f"written for mechanism 'five_bar', not '3ups_up': use --robot {FIVEBAR}" in line


def test_a_states_file_missing_a_column_says_what_a_states_file_has(tmp_path, capsys):
    states = tmp_path / "st.csv"
    assert main(["states", "--robot", FIVEBAR, "--random", "3", "--out", str(states)]) == 0
    lines = states.read_text().splitlines()
    header = lines[1].split(",")
    k = header.index("mot1_dot")
    cut = [",".join(c for i, c in enumerate(row.split(",")) if i != k) for row in lines[1:]]
    states.write_text("\n".join([lines[0], *cut]) + "\n")
    (tmp_path / "t.csv").write_text("state_id,F_1\n0,1\n")
    capsys.readouterr()
    assert main(["check", "--robot", FIVEBAR, "--terms", str(tmp_path / "t.csv"), "--states", str(states),
                 "--out", str(tmp_path / "r")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "missing state column 'mot1_dot' (a states file has state_id and every one of mot1, mot2, mot1_dot" in line
    assert "--states" not in line.split("missing state column")[1]


def test_a_terms_column_past_a_terms_shape_names_the_terms_columns(tmp_path, capsys):
    states = tmp_path / "st.csv"
    assert main(["states", "--robot", FIVEBAR, "--random", "2", "--out", str(states)]) == 0
    (tmp_path / "t.csv").write_text("state_id,F_3\n0,1\n1,1\n")
    capsys.readouterr()
    assert main(["check", "--robot", FIVEBAR, "--terms", str(tmp_path / "t.csv"), "--states", str(states),
                 "--out", str(tmp_path / "r")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "unknown column 'F_3' (did you mean " in line
    assert "(F has 2 columns, F_1 ... F_2: per-state shape 2)" in line


def test_random_states_of_a_robot_say_their_box(tmp_path, capsys):
    assert main(["states", "--robot", FIVEBAR, "--random", "3", "--out", str(tmp_path / "st.csv")]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "3 random workspace states (seed 0), within +-(0.1 rad, 0.1 rad) of home" in out


def test_a_pose_far_from_home_says_where_the_workspace_is(capsys):
    # the five-bar's home is mot1 = 1.0032, mot2 = -0.2658: a pose typed as an offset from it
    assert main(["inverse", "--robot", FIVEBAR, "--pose", "0.05", "-0.05"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "outside the valid range" in line
    assert "the pose is absolute (not from home): five_bar's random states lie in" in line
    assert "around 1.0032 -0.265842" in line
    assert main(["inverse", "--robot", FIVEBAR, "--pose", "1.0032", "-0.265842"]) == 0


def test_a_pose_in_degrees_gets_the_radians_hint(capsys):
    assert main(["inverse", "--robot", FIVEBAR, "--pose", "60", "20"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--pose 60 20:" in line and "inputs are in radians (SI): did you mean 1.0472 0.349066?" in line


def test_joint_angles_one_turn_away_are_the_same_pose(tmp_path, capsys):
    """A MATLAB atan2 gives a passive angle in (-pi, pi]; the continuation may have reached it
    as that plus 2 pi: the same pose, so q agrees; an angle off by 1e-3 rad still differs."""
    from compare.own_terms import read_states, write_terms

    states = tmp_path / "st.csv"
    assert main(["states", "--robot", FIVEBAR, "--random", "4", "--out", str(states)]) == 0
    mech = RobotMechanism(read_robot(FIVEBAR))
    spec = mech.terms_spec()
    st = read_states(states, spec)
    ref = mech.reference_batch(None, st.q, st.qd, st.qdd, backend="python")
    k = mech.joint_names.index("passive1")
    for shift, verdict in ((2 * np.pi, "agrees"), (-4 * np.pi, "agrees"), (1e-3, "differs")):
        ref.values["q"] = ref.values["q"].copy()
        ref.values["q"][:, k] += shift
        write_terms(tmp_path / "mine.csv", ref, spec, terms=["q"])
        ref.values["q"][:, k] -= shift
        main(["check", "--robot", FIVEBAR, "--terms", str(tmp_path / "mine.csv"), "--states", str(states),
              "--out", str(tmp_path / "rep"), "--json", str(tmp_path / "rep.json")])
        doc = json.loads((tmp_path / "rep.json").read_text())
        assert doc["terms"][0]["verdict"] == verdict, (shift, doc["terms"][0])


def _fivebar_with_mot1_limits(tmp_path: Path, lower: float, upper: float) -> str:
    """The Gepetto five-bar with mot1 limited to [lower, upper] rad: its assembled home
    (mot1 = 1.0032) then lies outside."""
    import shutil

    d = tmp_path / "fivebar"
    shutil.copytree(ROBOTS / "gepetto_fivebar", d)
    text = (d / "robot.urdf").read_text()
    head, rest = text.split('<joint name="mot1"', 1)
    rest = rest.replace('lower="-3.14" upper="3.14"', f'lower="{lower}" upper="{upper}"', 1)
    (d / "robot.urdf").write_text(head + '<joint name="mot1"' + rest)
    return str(d)


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_limits_hold_at_the_requested_states_not_on_the_way_there(tmp_path, capsys, backend):
    """The continuation from home to a state passes poses nobody asked for: a home outside
    the joint limits (a file's zero, a far --home) is no error when the state is inside,
    and a state outside is named by its own value, not by one of the path's."""
    robot = _fivebar_with_mot1_limits(tmp_path, -0.5, 0.5)
    assert main(["inverse", "--robot", robot, "--pose", "0.4", "-0.3", "--json", "--backend", backend]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["q"]["mot1"] == pytest.approx(0.4, abs=1e-12)
    assert main(["inverse", "--robot", robot, "--pose", "0.7", "-0.3", "--backend", backend]) == 2
    err = capsys.readouterr().err
    assert "joint mot1 (URDF limits): position = 0.7 rad outside the valid range [-0.5, 0.5] rad" in " ".join(
        err.split())


def test_limits_on_the_way_were_the_error_before(tmp_path):
    # the path from home (mot1 = 1.0032) to mot1 = 0.4 crosses mot1 = 0.5..1.0, outside
    # [-0.5, 0.5]: solved with the limits checked at every pose, it fails there
    from pinmodel import solve_state

    mech = RobotMechanism(read_robot(_fivebar_with_mot1_limits(tmp_path, -0.5, 0.5)))
    X, _, _, keep = mech._continuation(np.array([[0.4, -0.3]]), np.zeros((1, 2)), np.zeros((1, 2)))
    assert len(X) > 1 and X[0, 0] > 0.5
    from urdf.errors import WorkspaceError

    with pytest.raises(WorkspaceError):
        solve_state(mech.redundant.model, X[0])


def test_cassie_from_its_sdf_with_a_home_and_hyphenated_joint_names(tmp_path, capsys):
    """example-robot-data's Cassie from its SDF, no Python: its motors and knee springs as
    coordinates, the stance (SRDF) and the branch of its passive joints as --home. The
    motors stay where the home puts them (the loops close on the passive joints), and its
    hyphenated joint names give identifier columns (left-knee-op -> left_knee_op)."""
    from urdf.cassie import _GUESS, CASSIE_SDF, SIDES, coordinate_joints, robot_data_file, stance

    sdf = str(robot_data_file(f"robots/cassie_description/robots/{CASSIE_SDF}"))
    home = {f"{s}-{j}": v for s in SIDES for j, v in _GUESS.items()} | dict(zip(coordinate_joints(), stance(),
                                                                                 strict=True))
    args = ["--robot", sdf, "--actuated", ",".join(coordinate_joints()),
            "--home", ",".join(f"{j}={v!r}" for j, v in home.items())]
    assert main(["describe", *args, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["mobility"] == 12 and d["idle"] == [] and d["forces_unique"]
    for j, v in zip(coordinate_joints(), stance(), strict=True):
        assert d["home"][j] == pytest.approx(v, abs=1e-12), j
    states = tmp_path / "st.csv"
    assert main(["states", *args, "--random", "3", "--out", str(states)]) == 0
    header = next(ln for ln in states.read_text().splitlines() if not ln.startswith("#"))
    assert header.startswith("state_id,left_roll_op,left_yaw_op,left_pitch_op,")
    capsys.readouterr()
    assert main(["inverse", *args, "--pose", *(repr(v) for v in stance()), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in doc["coordinates"]][:2] == ["left_roll_op", "left_yaw_op"]
    assert doc["q"]["left-foot-op"] == pytest.approx(stance()[4], abs=1e-12)  # q: by the file's joint names


def test_a_home_the_motors_cannot_hold_falls_back_to_every_joint_free(capsys):
    # mot1 = 3, mot2 = -3 rad puts the five-bar's elbows out of reach: held there the loop
    # cannot close; with every joint free it does, as without the home
    assert main(["describe", FIVEBAR, "--home", "mot1=3,mot2=-3", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["gap"] < 1e-12 and not d["error"]
    assert d["home"]["mot1"] != pytest.approx(3.0, abs=1e-3)


def test_two_joints_that_give_one_column_are_refused_by_name(tmp_path, capsys):
    import shutil

    d = tmp_path / "fivebar"
    shutil.copytree(ROBOTS / "gepetto_fivebar", d)
    text = (d / "robot.urdf").read_text().replace('"mot1"', '"m-1"').replace('"mot2"', '"m_1"')
    (d / "robot.urdf").write_text(text)
    (d / "robot.yaml").write_text((d / "robot.yaml").read_text().replace('"mot1", "mot2"', '"m-1", "m_1"'))
    assert main(["states", "--robot", str(d), "--random", "2", "--out", str(tmp_path / "st.csv")]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "joints 'm-1' and 'm_1' both give the states-file column 'm_1'" in err
    assert not (tmp_path / "st.csv").exists()


def test_a_term_undefined_at_some_states_is_said_at_the_terminal_and_in_the_report(tmp_path, capsys):
    states = tmp_path / "st.csv"
    assert main(["states", "--robot", FIVEBAR, "--random", "5", "--out", str(states)]) == 0
    rows = "".join(f"{k},{'nan' if k == 2 else 1.0},{'nan' if k == 2 else 1.0}\n" for k in range(5))
    (tmp_path / "t.csv").write_text("state_id,F_1,F_2\n" + rows)
    capsys.readouterr()
    assert main(["check", "--robot", FIVEBAR, "--terms", str(tmp_path / "t.csv"), "--states", str(states),
                 "--out", str(tmp_path / "r")]) == 1
    out = " ".join(capsys.readouterr().out.split())
    assert "compared at part of the states (NaN in the file at the others): F compared at 4 of 5 states" in out
    report = " ".join((tmp_path / "r" / "report.md").read_text().split())
    assert "**Compared at part of the states** (undefined at the others: NaN in every column there): " \
           "`F`: compared at 4 of 5 states." in report


def test_a_home_in_degrees_gets_the_radians_hint(capsys):
    assert main(["describe", FIVEBAR, "--home", "mot1=60"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--home mot1=60: rad outside [-2 pi, 2 pi]; --home is in radians (SI): did you mean mot1=1.0472?" in line


def test_every_command_warns_of_a_robot_written_in_millimetres(tmp_path, capsys):
    """describe says it in its facts; inverse and states, whose dynamics still solve, on stderr."""
    import re
    import shutil

    d = tmp_path / "fivebar"
    shutil.copytree(ROBOTS / "gepetto_fivebar", d)
    text = (d / "robot.urdf").read_text()
    # every length x 1000 (origins' xyz; the masses and inertias stay: only the size tells)
    text = re.sub(r'xyz="([^"]*)"', lambda m: 'xyz="' + " ".join(repr(float(v) * 1000) for v in m[1].split()) + '"',
                  text)
    (d / "robot.urdf").write_text(text)
    code = main(["inverse", "--robot", str(d), "--pose", "1.0", "-0.26"])
    err = " ".join(capsys.readouterr().err.split())
    assert "m across, larger than any robot (> 20 m): the file's lengths are read as metres (SI); were they " \
           "written in millimetres?" in err, (code, err)


def test_a_cause_not_supplied_is_not_ruled_out(tmp_path, capsys):
    """F differs after g, which differs too; F is also computed from the terms not in the
    file (the damper's Q_passive among them): the terminal says those are not ruled out."""
    robot = str(ROBOTS / "mjcf_fourbar" / "fourbar.xml")
    states = tmp_path / "st.csv"
    assert main(["states", "--robot", robot, "--random", "3", "--out", str(states)]) == 0
    (tmp_path / "t.csv").write_text("state_id,g_1,F_1\n" + "".join(f"{k},1.0,1.0\n" for k in range(3)))
    capsys.readouterr()
    assert main(["check", "--robot", robot, "--terms", str(tmp_path / "t.csv"), "--states", str(states),
                 "--out", str(tmp_path / "r")]) == 1
    out = " ".join(capsys.readouterr().out.split())
    assert "F: computed also from" in out and "Q_passive" in out and "not ruled out as the cause (besides g)" in out


def test_the_workspace_hint_prints_a_home_at_zero_as_zero(capsys):
    robot = str(ROBOTS / "onshape_crank_slider" / "robot.urdf")
    assert main(["inverse", "--robot", robot, "--actuated", "dof_crank", "--pose", "3"]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "random states lie in -0.1 .. 0.1, around 0" in err and "e-17" not in err
