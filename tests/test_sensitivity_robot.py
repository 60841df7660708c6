"""``sensitivity --robot PATH``: every link's inertial parameters and every joint's armature
of a robot from files. Masses, inertia diagonals and armatures take the exact regressor
route; its values agree with central differences of models rebuilt from the rewritten
URDF (``--check``: an independent route through the URDF text and a new assembly)."""

from __future__ import annotations

import csv
from pathlib import Path

from compare.cli import main
from compare.sensitivity.routes import regressor_route

ROBOTS = Path(__file__).parent / "data" / "robots"


def test_sensitivity_of_a_robot_from_files(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["sensitivity", "--robot", str(ROBOTS / "mjcf_fourbar" / "fourbar.xml"), "--circle-samples", "5",
                 "--check", "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    params = {r["parameter"] for r in rows}
    assert {"m__coupler", "c__coupler_x", "I__coupler_yy", "armature__rocker_joint"} <= params
    for r in rows:
        if r["parameter"].startswith(("m__", "I__", "armature__")):
            assert r["route"] == regressor_route(r["output"]), r
            if r["check_diff"]:
                assert float(r["check_diff"]) < 1e-6, r
        if r["parameter"].startswith("c__"):
            assert r["route"] == "central-difference", r  # pi is quadratic in the centre of mass
    # F1 depends on the coupler's mass (it is lifted against gravity)
    (f,) = [r for r in rows if r["output"] == "F1" and r["parameter"] == "m__coupler"]
    assert abs(float(f["S"])) > 0.1


def test_robot_parameters_are_validated():
    import dataclasses

    import pytest

    from compare.mechanisms.from_files.mechanism import RobotMechanism
    from urdf.errors import ParameterError
    from urdf.readers.read import read_robot

    mech = RobotMechanism(read_robot(ROBOTS / "mjcf_fourbar" / "fourbar.xml"))
    p = mech.default_params()
    with pytest.raises(ParameterError, match="m__coupler = -1.0: must be a finite number >= 0"):
        dataclasses.replace(p, m__coupler=-1.0)
    heavier = dataclasses.replace(p, m__coupler=3.0)
    st = mech.trajectory(3)
    a = mech.reference_batch(p, st.x, st.xdot, st.xddot, backend="python")["F"]
    b = mech.reference_batch(heavier, st.x, st.xdot, st.xddot, backend="python")["F"]
    assert abs(b - a).max() > 1e-3
