"""Every subcommand as a person runs it: in a terminal (stdout and stderr both a pseudo-
terminal), at 80 and at 160 columns.

Tests that capture output never see a terminal, so a failure that only happens at one (a
rich progress bar built with a wrong argument) passed them all. Here each typical
invocation runs as a subprocess on two ptys whose window size is set: exit 0, progress
visible on long work, tables within the width, floats with sensible precision, and no
warning or traceback on stderr.
"""

from __future__ import annotations

import fcntl
import os
import re
import select
import struct
import subprocess
import sys
import termios
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ANSI = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]|\x1b[()][0-9A-Za-z]|\x1b[=>]")
LONG_FLOAT = re.compile(r"\d\.\d{9,}")  # 10+ significant digits: 0.20230521085396186
TABLE_CHARS = set("│┃┏┓┗┛┡┩└┘┌┐├┤┼━─|")
WIDTHS = (80, 160)
TIMEOUT = 120.0  # s: a hang fails the test instead of blocking the suite


def _pty(cols: int) -> tuple[int, int]:
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, cols, 0, 0))
    return master, slave


def run_in_terminal(args: list[str], cols: int, cwd: Path) -> tuple[int, str, str]:
    """Run ``pkm-xval ARGS`` with stdin/stdout and stderr on two ptys of ``cols`` columns;
    return (exit code, stdout, stderr) with ANSI sequences removed and CRLF as LF."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("COLUMNS", "LINES", "NO_COLOR", "FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE")}
    env["TERM"] = "xterm-256color"
    out_m, out_s = _pty(cols)
    err_m, err_s = _pty(cols)
    cmd = [sys.executable, "-c", "import sys; from compare.cli import main; sys.exit(main())", *args]
    proc = subprocess.Popen(cmd, stdin=out_s, stdout=out_s, stderr=err_s, cwd=cwd, env=env, close_fds=True)
    os.close(out_s)
    os.close(err_s)
    bufs = {out_m: bytearray(), err_m: bytearray()}
    open_fds = set(bufs)
    t0 = time.monotonic()
    while open_fds and time.monotonic() - t0 < TIMEOUT:
        ready, _, _ = select.select(list(open_fds), [], [], 0.5)
        for fd in ready:
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # EIO: the child closed its end
                chunk = b""
            if chunk:
                bufs[fd] += chunk
            else:
                open_fds.discard(fd)
    if open_fds:
        proc.kill()
    code = proc.wait(timeout=30)
    for fd in bufs:
        os.close(fd)

    def text(b: bytearray) -> str:
        return ANSI.sub("", b.decode("utf-8", "replace")).replace("\r\n", "\n").replace("\r", "\n")

    return code, text(bufs[out_m]), text(bufs[err_m])


def _commands(tmp: Path) -> dict[str, list[str]]:
    return {
        "check": ["check", "--samples", "5", "--random", "3", "--grid-step", "0.2", "--out", str(tmp / "report")],
        "inverse": ["inverse", "--pose", "0.3", "0", "1.3", "--velocity", "0", "0.377", "0",
                    "--acceleration", "-0.474", "0", "-4.6e-17"],
        "urdf": ["urdf", "--out", str(tmp / "description")],
        "dataset": ["dataset", "--trajectory", "circle", "--samples", "300", "--chunk-size", "50",
                    "--out", str(tmp / "circle.parquet")],
        "sensitivity": ["sensitivity", "--only", "m_l,p", "--circle-samples", "4", "--grid-step", "0.5"],
        "mechanisms": ["mechanisms"],
        "states": ["states", "--trajectory", "circle", "--samples", "12", "--out", str(tmp / "states.csv")],
        "check-stewart": ["check", "--mechanism", "stewart", "--samples", "12", "--random", "4",
                          "--out", str(tmp / "stewart")],
        "inverse-stewart": ["inverse", "--mechanism", "stewart", "--pose", "0.02", "-0.01", "0.8", "0.05", "-4e-2",
                            "0.1"],
        "check-terms": ["check", "--terms", str(_own_terms(tmp)), "--states", str(tmp / "own-states.csv"),
                        "--out", str(tmp / "own")],
        "mechanisms-terms": ["mechanisms", "--terms", "3ups_up"],
        "mechanisms-terms-stewart": ["mechanisms", "--terms", "stewart"],
        "version": ["--version"],
        # a robot from its own files (Gepetto five-bar; the three-loop Delta-like with idle spins)
        "describe-robot": ["describe", "--robot", str(ROBOT_FILES / "gepetto_delta")],
        "inverse-robot": ["inverse", "--robot", str(ROBOT_FILES / "gepetto_fivebar"), "--pose", "1.0", "-0.26"],
        "sensitivity-robot": ["sensitivity", "--robot", str(ROBOT_FILES / "gepetto_fivebar"), "--only",
                              "m__link1,c__link1_y,armature__mot1"],
        "dataset-robot": ["dataset", "--robot", str(ROBOT_FILES / "gepetto_delta"), "--random", "20",
                          "--out", str(tmp / "robot.parquet")],
    }


#: the robot files of the test data (written in their communities' conventions)
ROBOT_FILES = Path(__file__).parent / "data" / "robots"


def _own_terms(tmp: Path) -> Path:
    """A user's terms file (MCI of the paper's mechanism at 4 states, values made up) and the
    states file it was evaluated at, written by ``states`` in-process."""
    from compare.cli import main

    states = tmp / "own-states.csv"
    if not states.exists():
        assert main(["states", "--random", "4", "--seed", "2", "--out", str(states)]) == 0
    terms = tmp / "own-terms.csv"
    terms.write_text("state_id,MCI_1,MCI_2,MCI_3\n" + "".join(f"{k},0.2,0.2,0.2\n" for k in range(4)),
                     encoding="utf-8")
    return terms


#: what shows that long work is progressing, on stderr
PROGRESS = {"check": ("reference (Pinocchio", "studies"), "dataset": ("samples",), "sensitivity": ("parameters",),
            "sensitivity-robot": ("parameters",),
            "check-stewart": ("reference (Pinocchio",)}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Every command at every width, three at a time (each is a fresh interpreter)."""
    jobs = {}
    for cols in WIDTHS:
        tmp = tmp_path_factory.mktemp(f"pty{cols}")
        for name, args in _commands(tmp).items():
            jobs[(name, cols)] = (args, tmp)
    with ThreadPoolExecutor(3) as ex:
        futs = {key: ex.submit(run_in_terminal, args, key[1], tmp) for key, (args, tmp) in jobs.items()}
        return {key: f.result() for key, f in futs.items()}


@pytest.mark.parametrize("cols", WIDTHS)
@pytest.mark.parametrize("name", ["check", "inverse", "urdf", "dataset", "sensitivity", "mechanisms", "states",
                                  "check-stewart", "inverse-stewart", "check-terms", "mechanisms-terms",
                                  "mechanisms-terms-stewart", "version", "describe-robot", "inverse-robot",
                                  "sensitivity-robot", "dataset-robot"])
def test_command_in_a_terminal(runs, name, cols):
    code, out, err = runs[(name, cols)]
    # check --terms exits 1 when the user's terms differ from the reference (the made-up MCI do)
    assert code == (1 if name == "check-terms" else 0), f"exit {code}\nstdout:\n{out}\nstderr:\n{err}"
    assert "Traceback" not in err and "Warning" not in err and "error" not in err.lower(), err
    for word in PROGRESS.get(name, ()):
        assert word in err, f"no progress ({word!r}) on stderr:\n{err}"
    for line in out.splitlines():
        if TABLE_CHARS & set(line):
            assert len(line) <= cols, f"table line of {len(line)} > {cols} columns: {line!r}"
    _lines_fit(out + err, cols)
    assert not LONG_FLOAT.search(out), f"float with too many digits: {LONG_FLOAT.search(out).group()}"
    assert out.strip()


def _lines_fit(text: str, cols: int) -> None:
    """Every line within the terminal, except one word too long to fold (a path, a checksum)
    and a command printed whole to be copied."""
    for line in text.splitlines():
        if len(line) > cols and len(line.split()) > 1 and not line.startswith("  pkm-xval "):
            raise AssertionError(f"line of {len(line)} > {cols} columns: {line!r}")


#: bad input at a terminal: exit 2, the message folded to the width, the words of the one-line form
BAD = {
    "missing-params": (["check", "--params", "/nonexistent/p.toml"], ("cannot read parameter file",
                                                                       "'/nonexistent/p.toml'")),
    "unreachable-pose": (["inverse", "--pose", "5", "0", "1.3"], ("beta_B", "outside the valid range")),
    "not-parquet": (["dataset", "--trajectory", "circle", "--samples", "30", "--out", "x.csv"],
                    ("written as Parquet only", "pyarrow.csv.write_csv")),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_input_in_a_terminal_is_folded_to_its_width(tmp_path, name):
    args, fragments = BAD[name]
    code, out, err = run_in_terminal(args, 80, tmp_path)
    assert code == 2, f"exit {code}\nstdout:\n{out}\nstderr:\n{err}"
    assert "Traceback" not in err and err.startswith(f"pkm-xval {args[0]}: error: "), err
    _lines_fit(err, 80)
    assert len(err.splitlines()) > 1, f"expected a message wider than 80 columns, folded:\n{err}"
    joined = " ".join(err.split())
    for f in fragments:
        assert f in joined, f"{f!r} not in {joined!r}"


def test_the_terminal_really_is_one(tmp_path):
    """The harness itself: the child sees two ttys of the requested width (else the tests above
    would prove nothing)."""
    code, out, err = run_in_terminal(["--help"], 80, tmp_path)
    assert code == 0
    probe = [sys.executable, "-c", "import os, sys; print(sys.stdout.isatty(), sys.stderr.isatty(), "
             "os.get_terminal_size(1).columns)"]
    out_m, out_s = _pty(80)
    err_m, err_s = _pty(80)
    proc = subprocess.Popen(probe, stdout=out_s, stderr=err_s)
    os.close(out_s)
    os.close(err_s)
    proc.wait(timeout=30)
    data = os.read(out_m, 1024).decode()
    os.close(out_m)
    os.close(err_m)
    assert data.split() == ["True", "True", "80"]
