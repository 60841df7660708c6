"""urdf.cassie: files of example-robot-data, the closure spec, the command line."""

from __future__ import annotations

import json

import pytest

from urdf.cassie import (
    cassie_description,
    coordinate_joints,
    main,
    robot_data_file,
    srdf_state,
    stance,
)
from urdf.closure import load_closure_spec, parse_closure_spec
from urdf.errors import DescriptionError
from urdf.validate import load_urdf_checked


def test_files_come_from_the_installed_distribution():
    path = robot_data_file("cassie_description/robots/cassie_v2.sdf")
    assert path.is_file() and path.parts[-3:] == ("cassie_description", "robots", "cassie_v2.sdf")
    with pytest.raises(DescriptionError, match="does not ship 'cassie_description/robots/nope.sdf'"):
        robot_data_file("cassie_description/robots/nope.sdf")


def test_spec_coordinates_stance_and_srdf():
    desc, spec = cassie_description()
    assert spec.coordinate_joints == spec.actuated_joints == coordinate_joints()
    assert len(coordinate_joints()) == 12 and len(spec.closures) == 4
    assert sum(len(c.axes) for c in spec.closures) == 10
    srdf = srdf_state()
    x = dict(zip(coordinate_joints(), stance(), strict=True))
    for s in ("left", "right"):
        for j in ("pitch-op", "knee-op", "foot-op"):
            assert x[f"{s}-{j}"] == srdf[f"{s}-{j}"]
        assert x[f"{s}-roll-op"] == x[f"{s}-yaw-op"] == x[f"{s}-knee-shin-joint"] == 0.0
    assert spec.gravity == (0.0, 0.0, -9.8)
    assert parse_closure_spec(json.loads(spec.dumps())) == spec
    moving = [j for j in load_urdf_checked(desc.urdf).robot.joints if j.type != "fixed"]
    assert len(moving) == 22


def test_cli_writes_description_once_and_never_overwrites(tmp_path, capsys):
    assert main(["--out", str(tmp_path)]) == 0
    urdf_path, closure_path = tmp_path / "cassie_v2.urdf", tmp_path / "cassie_v2.closures.json"
    assert capsys.readouterr().out.split() == [str(urdf_path), str(closure_path)]
    desc, spec = cassie_description()
    assert urdf_path.read_text() == desc.urdf and load_closure_spec(closure_path) == spec
    before = urdf_path.read_bytes()
    assert main(["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists" in err and "never overwritten" in err
    assert urdf_path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cassie_v2.closures.json", "cassie_v2.urdf"]


@pytest.mark.parametrize("argv, message", [
    ([], "one of the arguments --out --report is required"),
    (["--sdf", "cassie.sdf", "--out", "{tmp}"], "(ball, tree)"),
    (["--sdf", "nope.sdf", "--out", "{tmp}"], "does not ship"),
    (["--report", "--out", "{tmp}"], "not allowed with argument"),
])
def test_cli_bad_input_exit_2_one_line(tmp_path, capsys, argv, message):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert list(tmp_path.iterdir()) == []


def test_cli_report(capsys):
    """One block per shipped SDF; only the v2 and reduced files are representable."""
    assert main(["--report"]) == 0
    blocks: dict[str, list[str]] = {}
    for line in capsys.readouterr().out.splitlines():
        if not line.startswith(" "):
            name = line.split(":")[0]
        blocks.setdefault(name, []).append(line)
    assert sorted(blocks) == ["cassie.sdf", "cassie_reduced.sdf", "cassie_simple.sdf", "cassie_v2.sdf",
                              "cassie_wo_gearbox_spring.sdf"]
    verdict = {k: next(x.strip() for x in v if "representable" in x) for k, v in blocks.items()}
    assert verdict == {"cassie.sdf": "representable: no (16 parts)", "cassie_reduced.sdf": "representable: yes",
                       "cassie_simple.sdf": "representable: no (4 parts)", "cassie_v2.sdf": "representable: yes",
                       "cassie_wo_gearbox_spring.sdf": "representable: no (4 parts)"}
    assert blocks["cassie_v2.sdf"][0].startswith("cassie_v2.sdf: SDFormat 1.6, 23 links, 22 tree joints")


@pytest.mark.parametrize("cols", [80, 60])
def test_report_in_a_terminal_fits_its_width_and_folds_no_name(cols):
    """``python -m urdf.cassie --report`` at a terminal of ``cols`` columns: every line fits
    (lines of up to 554 columns before), and folding splits no joint name: the folded text,
    joined again, holds every loop joint's name whole."""
    import fcntl
    import os
    import struct
    import subprocess
    import sys
    import termios

    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, cols, 0, 0))
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    proc = subprocess.Popen([sys.executable, "-m", "urdf.cassie", "--report"], stdout=slave, stderr=slave,
                            stdin=slave, env=env, close_fds=True)
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # EIO: the child closed its end
            break
        if not chunk:
            break
        chunks.append(chunk)
    assert proc.wait(timeout=120) == 0
    os.close(master)
    text = b"".join(chunks).decode().replace("\r\n", "\n")
    lines = text.splitlines()
    assert len(lines) > 20 and all(len(line) <= cols for line in lines), max(lines, key=len)
    joined = " ".join(line.strip() for line in lines)
    for name in ("left-pitch-rod-joint", "right-tarsus-spring-joint", "left-plantar-foot-joint"):
        assert name in joined
