"""The lumping study as a study of ``check --mechanism delta`` (JSON section ``lumping``,
the figure ``delta_lumping_split.png``, lines in the terminal summary).

The computation is :func:`compare.mechanisms.delta.lumping.lumping_study`; here it is run
at the check's states with the check's reference torques, the reference evaluated again
(with the run's backend) for the other mass ratios and rod mass distributions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.mechanisms.delta.figures import FIGURE, make_lumping_figure
from compare.mechanisms.delta.lumping import lumping_study, summary_lines, to_json
from compare.mechanisms.study import CheckContext, Study, StudyResult

__all__ = ["LumpingStudy", "run_lumping"]


def run_lumping(mech, params, states, tau_ref, backend: str = "compiled", out_dir=None,
                progress=None) -> tuple[dict, list[Path]]:
    """(JSON section, figure paths) of the lumping study at ``states`` (the check's);
    ``progress(1)`` after each further design the reference is evaluated for."""
    def reference_tau(q):
        tau = mech.reference_batch(q, states.x, states.xdot, states.xddot, backend=backend)["F"]
        if progress is not None:
            progress(1)
        return tau

    study = lumping_study(params, states, np.asarray(tau_ref), reference_tau)
    figures = [make_lumping_figure(study, out_dir)] if out_dir is not None else []
    doc = to_json(study)
    doc["summary"] = summary_lines(study)
    doc["cycle"] = states.description
    return doc, figures


class LumpingStudy(Study):
    """The lumping study of ``check --mechanism delta``: JSON section ``lumping``, the figure
    ``delta_lumping_split.png``, its numbers in the terminal summary and the figure's caption."""

    name = "lumping"
    sections = ("lumping",)
    figure_files = (f"{FIGURE}.png",)

    def __init__(self) -> None:
        self.last_summary: list[str] = []  # of the last run, for the figure's caption

    def run(self, ctx: CheckContext) -> StudyResult:
        advance = ctx.task("lumping study (reference at 7 more designs)", 7)
        doc, figures = run_lumping(ctx.mech, ctx.params, ctx.states, ctx.reference["F"], ctx.backend, ctx.out_dir,
                                   progress=advance)
        self.last_summary = list(doc["summary"])
        return StudyResult({"lumping": doc}, figures)

    def report_blocks(self, D) -> list:
        return _report_blocks(D)

    def summary(self, doc: dict) -> list:
        """A table of the error at 2/3 and at the best splits, and three short lines (80 columns)."""
        from rich import box
        from rich.table import Table

        lump = doc.get("lumping")
        if not lump:
            return []
        t = Table(box=box.SIMPLE_HEAD, pad_edge=False, title="lumping study: lumped tau vs the reference's",
                  title_justify="left")
        for col in ("states", "2/3: max", "2/3: RMS", "best s: max", "best s: RMS"):
            t.add_column(col)
        for name, r in lump["sets"].items():
            d, bm, br = r["at_default"], r["best_for_max"], r["best_for_rms"]
            t.add_row(f"{name} ({r['n']})", _pct(d["max_rel"]), _pct(d["rms_rel"]),
                      f"{bm['split']:.3f}: {_pct(bm['max_rel'])}", f"{br['split']:.3f}: {_pct(br['rms_rel'])}")
        rows = lump["mass_ratios"]
        first = next(iter(lump["sets"]))
        ratios = "/".join(f"{r['ratio']:g}" for r in rows)
        errs = "/".join(f"{100 * r['sets'][first]['best_for_max']['max_rel']:.2g}" for r in rows)
        c = lump["causes"][first]
        return [t, f"best s independent of 6 m_rod/m_platform = {ratios};",
                f"  its {first} max error {errs} %",
                f"{first}: repairing the mass split alone removes "
                f"{_pct(c['mass_split_repaired']['share_max'])}, the rod inertia "
                f"{_pct(c['rod_inertia_repaired']['share_max'])}",
                "(negative: the two errors cancel); more in the JSON section 'lumping'"]


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _report_blocks(D) -> list:
    """The lumping study's section of the report: the error at the 2/3 split and at the best
    splits per set of states, how the best split moves with the mass ratio and the rods' mass
    distribution, and the two causes (every number a JSON pointer into ``lumping``)."""
    lump = D.doc.get("lumping")
    if not lump:
        return []

    def pct(ptr: str):
        return D.num(ptr, ".3g", scale=100, suffix=" %")

    out: list = [("h", 2, "Lumping study: the Codourey model against the reference", "lumping"),
                 ("p", ["The lumped model (each forearm rod's mass split between the elbow and the platform, "
                        "rod rotational inertia neglected) against the reference's shoulder torques. Errors are "
                        "max over states of max |tau_lumped - tau_ref| over the three motors, divided by max |tau_ref| "
                        "over the same states (RMS: the root mean square of the differences over states and motors, "
                        "divided by that of the reference torques). Split s = the fraction of a rod's mass put at "
                        "the elbow. States: ",
                        lump.get("cycle", ""), "."])]
    head = ["states", "s = 2/3: max", "s = 2/3: RMS", "best s for max", "its max", "best s for RMS", "its RMS"]
    rows = []
    for name, r in lump["sets"].items():
        b = f"/lumping/sets/{name}"
        rows.append([[f"{name} ({r['n']})"], [pct(f"{b}/at_default/max_rel")], [pct(f"{b}/at_default/rms_rel")],
                     [D.num(f"{b}/best_for_max/split", ".3f")], [pct(f"{b}/best_for_max/max_rel")],
                     [D.num(f"{b}/best_for_rms/split", ".3f")], [pct(f"{b}/best_for_rms/rms_rel")]])
    out.append(("table", head, rows, [""] * len(rows)))
    sets = list(lump["sets"])
    head2 = ["6 m_rod / m_platform"] + [f"{n}: best s / its max" for n in sets]
    rows2 = [[[D.num(f"/lumping/mass_ratios/{k}/ratio", "g")]]
             + [[D.num(f"/lumping/mass_ratios/{k}/sets/{n}/best_for_max/split", ".3f"), " / ",
                 pct(f"/lumping/mass_ratios/{k}/sets/{n}/best_for_max/max_rel")] for n in sets]
             for k in range(len(lump["mass_ratios"]))]
    out += [("p", ["How the best split moves with the forearm-to-platform mass ratio (the figure draws the "
                   "error against s for each):"]), ("table", head2, rows2, [""] * len(rows2))]
    if lump.get("end_fractions"):
        head3 = ["rod mass in its end fittings"] + [f"{n}: best s / its max" for n in sets]
        rows3 = [[[D.num(f"/lumping/end_fractions/{k}/end_fraction", "g")]]
                 + [[D.num(f"/lumping/end_fractions/{k}/sets/{n}/best_for_max/split", ".3f"), " / ",
                     pct(f"/lumping/end_fractions/{k}/sets/{n}/best_for_max/max_rel")] for n in sets]
                 for k in range(len(lump["end_fractions"]))]
        out += [("p", ["How it moves with the rods' mass distribution (fraction of each rod's mass in "
                       "point masses at its ends):"]), ("table", head3, rows3, [""] * len(rows3))]
    items = []
    for name in lump.get("causes", {}):
        b = f"/lumping/causes/{name}"
        items.append([f"{name}: repairing the mass split alone removes ", pct(f"{b}/mass_split_repaired/share_max"),
                      " of the largest error, the rod inertia alone ", pct(f"{b}/rod_inertia_repaired/share_max"),
                      " (a negative share: repairing one cause alone makes the error larger, the two cancel "
                      "in part); both together leave ", D.num(f"{b}/both_repaired/max_abs", ".2g", suffix=" N*m"),
                      " (the exact model)."])
    if items:
        out += [("p", ["The error split between its two causes, one term repaired at a time:"]), ("ul", items)]
    return out
