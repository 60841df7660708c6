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

__all__ = ["LumpingStudy", "run_lumping"]


def run_lumping(mech, params, states, tau_ref, backend: str = "compiled", out_dir=None) -> tuple[dict, list[Path]]:
    """(JSON section, figure paths) of the lumping study at ``states`` (the check's)."""
    def reference_tau(q):
        return mech.reference_batch(q, states.x, states.xdot, states.xddot, backend=backend)["F"]

    study = lumping_study(params, states, np.asarray(tau_ref), reference_tau)
    figures = [make_lumping_figure(study, out_dir)] if out_dir is not None else []
    doc = to_json(study)
    doc["summary"] = summary_lines(study)
    doc["cycle"] = states.description
    return doc, figures


class LumpingStudy:
    """The lumping study (a ``check`` study: sections, figure files, ``run``, ``summary``)."""

    name = "lumping"
    sections = ("lumping",)
    options = ()
    figure_files = (f"{FIGURE}.png",)

    def run(self, ctx):
        doc, figures = run_lumping(ctx.mech, ctx.params, ctx.states, ctx.reference["F"], ctx.backend, ctx.out_dir)
        return {"lumping": doc}, figures

    def summary(self, doc: dict) -> list:
        return ["lumping study (lumped torque error vs the reference):"] + [
            "  " + line for line in doc.get("lumping", {}).get("summary", [])]
