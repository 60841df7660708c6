"""Prose lines for a person at a terminal, one line per message everywhere else.

Messages (errors, a command's closing summary, the mechanism listing) are written as one
line each, so that logs and pipes can be searched line by line. A line wider than the
terminal it lands on would be folded by the terminal at any character, paths and numbers
included; :func:`fit` folds it at spaces instead, at the terminal's width, continuing
under the text after the line's label (``"  terms:       "``) or, for a message, two
columns in. A word longer than the width (a path, a checksum) stays whole.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import textwrap
from typing import TextIO

__all__ = ["fit", "round_err", "say", "terminal_columns"]

#: a leading label whose value column the continuation lines align with: "  terms:   L, J"
_LABEL = re.compile(r"(\s*[A-Za-z][\w /-]{0,20}:\s+)\S")
MIN_COLUMNS = 40  # narrower than this, folding does more harm than good: leave the line


def terminal_columns(stream: TextIO | None = None) -> int | None:
    """Width in columns of the terminal ``stream`` writes to (default stdout), or None when
    it is not a terminal (a file, a pipe, pytest's capture)."""
    stream = sys.stdout if stream is None else stream
    try:
        if not stream.isatty():
            return None
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):  # closed or not a real file
        return None


def fit(text: str, columns: int | None) -> str:
    """``text`` with each line folded at spaces to at most ``columns`` (None: unchanged).

    A line of the form ``label: value`` continues under ``value`` when the label is short;
    any other line continues two columns in. Words are never broken.
    """
    if columns is None or columns < MIN_COLUMNS:
        return text
    out = []
    for line in text.split("\n"):
        if len(line) <= columns:
            out.append(line)
            continue
        m = _LABEL.match(line)
        lead = len(line) - len(line.lstrip(" "))
        indent = " " * (len(m.group(1)) if m and len(m.group(1)) <= columns // 3 else lead + 2)
        out.append(textwrap.fill(line, width=columns, subsequent_indent=indent, break_long_words=False,
                                 break_on_hyphens=False, drop_whitespace=True))
    return "\n".join(out)


def say(text: str, stream: TextIO | None = None) -> None:
    """Print ``text`` to ``stream`` (default stdout), folded to its terminal's width."""
    stream = sys.stdout if stream is None else stream
    print(fit(text, terminal_columns(stream)), file=stream)


def say_command(command: str, stream: TextIO | None = None, indent: int = 2) -> None:
    """Print a shell command for the user to copy, indented; wider than the terminal it is
    folded at spaces with `` \\`` line continuations, so that a copy of all its lines still
    runs as one command."""
    stream = sys.stdout if stream is None else stream
    columns = terminal_columns(stream)
    pad = " " * indent
    if columns is None or columns < MIN_COLUMNS or len(pad) + len(command) <= columns:
        print(pad + command, file=stream)
        return
    lines, cur = [], pad
    for word in command.split(" "):
        if cur.strip() and len(cur) + 1 + len(word) + 2 > columns:
            lines.append(cur + " \\")
            cur = pad + "    " + word
        else:
            cur = f"{cur} {word}" if cur.strip() else cur + word
    lines.append(cur)
    print("\n".join(lines), file=stream)


def round_err(x: float) -> str:
    """The one number format of the terminal summaries (``check``, ``check --terms``): two
    significant digits, in exponent form below 0.01."""
    return f"{x:.2g}" if x == 0 or abs(x) >= 0.01 else f"{x:.1e}"


def plural(n: int, word: str, many: str | None = None) -> str:
    """``n`` and ``word``, in the plural unless n is 1: "1 chunk", "3 chunks", "1 term agrees"
    is the caller's (``many`` for an irregular plural)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


@contextlib.contextmanager
def progress_bar(enabled: bool, description: str, total: int):
    """A transient bar on stderr (erased when done, as every command's): yields
    ``advance(k=1)``, or None when not ``enabled`` (``--quiet``, stderr not a terminal)."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress(description, BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=total)
        yield lambda k=1: bar.advance(task, k)
