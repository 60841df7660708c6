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
