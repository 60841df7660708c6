"""The documents of ``pkm-xval sensitivity``, one form for every mechanism: JSON, CSV,
markdown, the terminal table and the tornado plot.

Every document has the same keys and columns (:data:`COLUMNS`); numbers are written in
full precision (JSON, CSV) or with 6 significant digits (markdown; 3 at a terminal, where
the full precision is one ``--format`` away); a value that does not exist (S where y = 0,
step_diff of the regressor route) is JSON null, an empty cell elsewhere; every form states
the step tolerance of its flags.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from urdf.files import write_new

COLUMNS = ("output", "unit", "parameter", "kind", "p", "y", "dy_dp", "S", "route", "S_h1", "step_diff", "check_S",
           "check_diff", "flag")


def cell(x, digits: int = 6) -> str:
    """One table cell; a non-finite number (no value) is left empty, a flag is FLAG."""
    if isinstance(x, bool):
        return "FLAG" if x else ""
    if isinstance(x, float):
        return f"{x:.{digits}g}" if math.isfinite(x) else ""
    return "" if x is None else str(x)


def title(result: dict[str, Any]) -> str:
    return f"Normalised sensitivities S = (dy/dp)(p/y) of the {result['mechanism']} reference"


def tolerance(result: dict[str, Any]) -> str:
    """The sentence that states the tolerance of the flags ("" without one)."""
    if "step_tol" not in result:
        return ""
    return (f"flag: step_diff or check_diff > {result['step_tol']:g} (relative; abs(S) below "
            f"{result.get('s_floor', 1e-3):g} absolute)")


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


def setup_sentence(result: dict[str, Any]) -> str:
    """What was evaluated, in one paragraph (markdown)."""
    s = result["setup"]
    h1, h2 = result["rel_steps"]
    st = s["state"]
    return (f"Trajectory: {s['trajectory']}. Mean MCI over {s['mean_states']}. F and M_CI at "
            f"{st['description']}: x = {_vec(st['x'])}, xdot = {_vec(st['xdot'])}, xddot = {_vec(st['xddot'])} "
            f"(SI). Friction {'on' if s['friction'] else 'off'}. Difference steps h1 = {h1:g}, h2 = {h2:g} "
            f"(S at h2); {tolerance(result)}.")


def format_table(result: dict[str, Any], fmt: str = "md") -> str:
    """A sensitivity result as ``fmt``: "json" (every key; NaN as null), "csv" (:data:`COLUMNS`;
    NaN as an empty cell, flags as 0/1) or "md" (a paragraph and the table)."""
    rows = result["rows"]
    if fmt == "json":
        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v
        doc = {k: v for k, v in result.items() if k != "rows"}
        doc["rows"] = [{k: clean(v) for k, v in r.items()} for r in rows]
        return json.dumps(doc, indent=1) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([int(r[c]) if isinstance(r[c], bool) else
                        "" if isinstance(r[c], float) and not math.isfinite(r[c]) else r[c] for c in COLUMNS])
        return buf.getvalue()
    lines = [f"# {title(result)}", "", setup_sentence(result), "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        lines.append("| " + " | ".join(cell(r[c]) for c in COLUMNS) + " |")
    return "\n".join(lines) + "\n"


_TERMINAL_COLS = ("output", "unit", "parameter", "y", "S", "step_diff", "route", "flag")


def print_table(result: dict[str, Any], file=None) -> None:
    """The table for a terminal in the style of every command's (``check``'s), fitted to its
    width, cells folded not cut; 3 significant digits (the full precision is in --format
    md/csv/json); then the tolerance of the flags."""
    from rich import box
    from rich.console import Console
    from rich.table import Table

    tol = tolerance(result)
    # collapse_padding: one space of padding between columns (8 columns at 80)
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True, title=title(result),
                  title_justify="left")
    cols = list(_TERMINAL_COLS)
    # a number folded over two lines reads as another number: numbers and routes keep their
    # line (3 significant digits, the route's first word) and the names fold instead
    cells = [[cell(r.get(c), 3) if c != "route" else re.split("[-+]", str(r.get(c)))[0] for c in cols]
             for r in result["rows"]]
    # a column empty in every row (no step_diff when every S is the regressor's, no flag
    # when none is flagged: the closing line counts them) gives its width to the names
    dropped = [c for i, c in enumerate(cols) if c in ("step_diff", "flag") and not any(row[i] for row in cells)]
    keep = [i for i, c in enumerate(cols) if c not in dropped]
    cols, cells = [cols[i] for i in keep], [[row[i] for i in keep] for row in cells]
    if "step_diff" in dropped:
        tol = "step_diff: none (every S from the regressor, exact: no difference quotient)"
    fold = ("output", "parameter")
    console = Console(file=file)
    widths = [max([len(c)] + [len(row[i]) for row in cells]) for i, c in enumerate(cols)]
    names = [i for i, c in enumerate(cols) if c in ("output", "parameter", "unit")]
    io_, ip = cols.index("output"), cols.index("parameter")
    # what the names may take: the width less the whole other columns, the rule and padding between
    # columns (2 each) and the two edges
    avail = console.width - sum(w for i, w in enumerate(widths) if i not in (io_, ip)) - 2 * (len(cols) - 1) - 2
    if avail < 12:  # too narrow for the grid: one line per row, folded at spaces
        from compare.terminal import fit

        out = file or sys.stdout
        print(fit(table.title, console.width), file=out)
        for row in cells:
            print(fit(" / ".join(row[i] for i in names) + ": "
                      + ", ".join(f"{c} {v}" for c, v in zip(cols, row, strict=True)
                                  if v and c not in ("output", "parameter", "unit")), console.width), file=out)
        for line in (tol, _zero_note(result)):
            if line:
                print(fit(line, console.width), file=out)
        return
    if widths[io_] + widths[ip] > avail:  # the names fold, the output's last (its index is its meaning)
        widths[io_] = min(widths[io_], avail - 6)
        widths[ip] = avail - widths[io_]
    for i, c in enumerate(cols):
        table.add_column(c, justify="right" if c in ("y", "S", "step_diff") else "left",
                         overflow="fold", no_wrap=c not in fold, width=widths[i])
    for row in cells:
        table.add_row(*row)
    console.print(table)
    for line in (tol, _zero_note(result)):
        if line:
            console.print(line, highlight=False, soft_wrap=False)


def _zero_note(result: dict[str, Any]) -> str:
    """Where S = (dy/dp)(p/y) is 0 because p is (a centre of mass at a link's origin): say
    so, and where dy/dp, which is not 0 there, is printed."""
    zero = sorted({r["parameter"] for r in result["rows"] if r.get("p") == 0 and r.get("dy_dp")})
    if not zero:
        return ""
    shown = ", ".join(zero[:3]) + (f" and {len(zero) - 3} more" if len(zero) > 3 else "")
    return (f"S is 0 where the parameter is 0 ({shown}), whatever y's slope: dy/dp is in --format csv, md "
            "or json")


_ROUTE_WORDS = {"central-difference": "central differences", "forward-difference": "one-sided differences",
                "backward-difference": "one-sided differences", "regressor": "regressor",
                "regressor+envelope": "regressor", "regressor+chain": "regressor"}


def _legend(result: dict[str, Any]) -> str:
    """Title of the tornado plot: the colours and the routes actually used for each kind."""
    parts = []
    for kind, colour in (("inertial", "blue"), ("geometric", "orange"), ("other", "orange")):
        used = sorted({_ROUTE_WORDS.get(r["route"], r["route"]) for r in result["rows"]
                       if r["kind"] == kind and math.isfinite(r["S"])})
        if used:
            parts.append(f"{colour} {kind} ({', '.join(used)})")
    friction = " with friction" if result.get("setup", {}).get("friction") else ""
    return (f"Normalised sensitivity S = (dy/dp)(p/y){friction}; " + ", ".join(parts)
            + "; hatched: step check flagged")


def tornado_plot(result: dict[str, Any], path: str | Path, top: int = 10) -> str:
    """One tornado panel per output: the ``top`` largest |S|, bars sorted, flagged rows hatched.
    Returns the figure title (colours and the differentiation routes used)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outs = [o["name"] for o in result["outputs"]]
    top = max(1, min(top, len({r["parameter"] for r in result["rows"]})))  # a panel has no more bars
    ncol = 4 if len(outs) <= 16 else 6  # a 6-actuator mechanism has 39 outputs
    nrow = math.ceil(len(outs) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 0.32 * top * nrow + 1.2 * nrow), squeeze=False)
    for ax, out in zip(axes.ravel()[: len(outs)], outs, strict=True):
        rows = [r for r in result["rows"] if r["output"] == out and math.isfinite(r["S"])]
        rows = sorted(rows, key=lambda r: abs(r["S"]), reverse=True)[:top][::-1]
        yk = np.arange(len(rows))
        colors = ["tab:blue" if r["kind"] == "inertial" else "tab:orange" for r in rows]
        bars = ax.barh(yk, [r["S"] for r in rows], color=colors)
        for b, r in zip(bars, rows, strict=True):
            if r["flag"]:
                b.set_hatch("//")
                b.set_edgecolor("red")
        ax.set_yticks(yk, [r["parameter"] for r in rows], fontsize=8)
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_title(out, fontsize=9)
        ax.tick_params(axis="x", labelsize=7)
    for ax in axes.ravel()[len(outs):]:
        ax.axis("off")
    title = _legend(result)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format=Path(path).suffix.lstrip(".").lower() or "png")
    plt.close(fig)
    write_new(path, buf.getvalue(), "--plot")
    return title
