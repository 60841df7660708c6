"""compare.terminal: messages folded at spaces to a terminal's width, unchanged elsewhere."""

from __future__ import annotations

import io
import os

import pytest

from compare.terminal import MIN_COLUMNS, fit, say, terminal_columns

LONG = ("pkm-xval check: error: cannot read parameter file '/a/rather/long/path/to/params.toml': "
        "No such file or directory")


def test_not_a_terminal_keeps_one_line():
    assert fit(LONG, None) == LONG
    buf = io.StringIO()
    assert terminal_columns(buf) is None
    say(LONG, buf)
    assert buf.getvalue() == LONG + "\n"


@pytest.mark.parametrize("cols", [40, 60, 80, 100])
def test_folded_at_spaces_within_the_width_words_whole(cols):
    out = fit(LONG, cols)
    lines = out.split("\n")
    assert len(LONG) > cols and len(lines) > 1
    assert all(len(x) <= cols for x in lines), lines
    assert out.split() == LONG.split()  # the same words, none broken, in order


def test_a_label_line_continues_under_its_value():
    line = "  terms:       " + ", ".join(f"T{i}" for i in range(40))
    out = fit(line, 60).split("\n")
    assert len(out) > 1 and all(len(x) <= 60 for x in out)
    assert all(x.startswith(" " * 15) and x[15] != " " for x in out[1:]), out


def test_a_word_longer_than_the_width_stays_whole():
    digest = "ab" * 40
    out = fit(f"file.parquet: checksum OK (sha256 {digest})", 50).split("\n")
    assert any(digest in x for x in out)
    assert all(len(x) <= 50 for x in out if digest not in x)


def test_short_lines_and_narrow_terminals_unchanged():
    assert fit("wrote x: 3 rows", 80) == "wrote x: 3 rows"
    assert fit(LONG, MIN_COLUMNS - 1) == LONG
    assert fit("a\n" + LONG, 60).split("\n")[0] == "a"


def test_terminal_columns_of_a_pty():
    import fcntl
    import struct
    import termios

    master, slave = os.openpty()
    try:
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 72, 0, 0))
        with os.fdopen(slave, "w", closefd=False) as f:
            assert terminal_columns(f) == 72
    finally:
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize("cols", [40, 60, 80, 200])
def test_a_command_to_copy_folds_with_continuations_that_the_shell_joins(monkeypatch, cols):
    import shlex

    import compare.terminal as T

    cmd = ("pkm-xval check --robot robots/my_slider/slider.xml --terms YOURS.mat --states "
           "/tmp/a/rather/long/states.mat")
    monkeypatch.setattr(T, "terminal_columns", lambda stream=None: cols)
    buf = io.StringIO()
    T.say_command(cmd, buf)
    lines = buf.getvalue().rstrip("\n").split("\n")
    assert all(len(x) <= cols for x in lines), lines
    assert all(x.endswith(" \\") for x in lines[:-1]) and not lines[-1].endswith("\\")
    # what a shell makes of the copied lines: backslash-newline joins them into the one command
    assert shlex.split(buf.getvalue().replace("\\\n", " ")) == shlex.split(cmd)
    assert (len(lines) == 1) == (len(cmd) + 2 <= cols)
