"""The paper's study: what ``check`` computes for the 3UPS/UP beyond the generic comparison.

Declared as :attr:`Pkm3UpsUp.studies` (the extension point of
:mod:`compare.mechanisms.study`). Its JSON sections:

- ``published_structure``: ranks and conditioning of the printed S, M, M_CI at every
  check state (:func:`~compare.mechanisms.pkm_3ups_up.structure.published_structure`);
- ``parameter_findings``: physically impossible inertias of the parameters
  (:func:`~compare.mechanisms.pkm_3ups_up.structure.inertia_findings`, on the circle);
- ``attribution``: the printed M_CI error with one printed ingredient at a time repaired;
- ``ablations``: reference F and M_CI with rotor inertia, spin inertias, gravity off and
  friction on/off, on the Eq. 31 circle (rotor inertia, gravity, friction: the generic
  study's ``reference_ablations`` under the paper's names; spin inertias: its own);
- ``attribution_F``: the printed driving forces (projection of Eq. 25 repaired) with one
  correction at a time;
- ``claims``: the paper's claims on the circle, lines and planes of the grid studies, with
  the conventions under which each verdict flips;
- ``figure_facts``: the numbers the captions of Figs. 6-11 cite (``fig7``: the driving
  forces of Fig. 7, every curve friction off, and how much friction changes them).

Option: ``--grid-step`` (the workspace planes Z = 1.2, 1.3, 1.4 m of the grid studies).
Figures: ``fig6.png`` .. ``fig11.png``.
"""

from __future__ import annotations

import math

import numpy as np

from compare.mechanisms.pkm_3ups_up.report import COVERS as REPORT_COVERS
from compare.mechanisms.study import CheckContext, Study, StudyOption, StudyResult

GRID_STEP = StudyOption("grid_step", 0.05, 0.005, 0.2, "m",
                        "grid step of the workspace planes Z = 1.2, 1.3, 1.4 m of the grid studies",
                        scope="grid studies")


def fig7_curves(params, t, r, v, a, ref_friction, ref_plain) -> dict:
    """Driving forces on the circle for Fig. 7, every curve under one condition, friction
    off: the reference, the exact variant, and the printed model with only the projection
    of Eq. 25 repaired (``explicit.pkm_3ups_up.exact.paper_form``; it has no friction terms
    of its own, so friction off is the one condition all three share). The paper's ADAMS
    run had friction on: ``summary["friction_effect"]`` is how much it changes the
    reference forces (relative to the peak friction-off force). ``summary`` holds the
    errors for the JSON document, each relative to the peak reference force."""
    from compare.mechanisms.pkm_3ups_up.models import exact_batch
    from explicit.pkm_3ups_up.exact import CORRECTIONS, paper_form

    F_ref = np.asarray(ref_plain["F"])
    F_exact = exact_batch(params, r, v, a, friction=False)["F"]
    revert = tuple(c for c in CORRECTIONS if c != "projection")
    F_printed = paper_form(params, r, v, a, revert=revert, check_workspace=False)["F"]
    scale = float(np.abs(F_ref).max())

    def rel(F, G=F_ref):
        return float(np.abs(F - G).max() / np.abs(G).max())

    summary = {"friction": False, "n": int(len(t)),
               "rel_err_exact": rel(F_exact), "rel_err_printed_repaired": rel(F_printed),
               "friction_effect": rel(np.asarray(ref_friction["F"])),
               "F_ref_range": [[float(F_ref[:, i].min()), float(F_ref[:, i].max())] for i in range(3)],
               "F_ref_max_abs": scale}
    return {"t": t, "friction": False, "curves": {"reference": F_ref, "exact": F_exact, "printed_repaired": F_printed},
            "summary": summary}


def _claim_alternatives(c: dict) -> str:
    """The conventions under which a claim's verdict flips, shortly: a flip under every reading
    with the opposite sign of F is said as the sign dependence it is (as in the report)."""
    alts = (c.get("data") or {}).get("conventions", [])
    flips = [a for a in alts if a["holds"] != c["holds"]]
    if not flips:
        return ""
    word = {True: "holds", False: "fails", None: "n/a"}
    pulling = [a for a in alts if "F_i > 0 pulling" in a["convention"]]
    parts = []
    if pulling and all(a in flips for a in pulling):
        n = len(pulling)
        parts.append(f"sign of F: {word[pulling[0]['holds']]} with F_i > 0 pulling"
                     + (f" (all {n} readings)" if n > 1 else ""))
        flips = [a for a in flips if a not in pulling]
    if flips:
        more = f" (+{len(flips) - 1} more)" if len(flips) > 1 else ""
        parts.append(f"{word[flips[0]['holds']]} with {flips[0]['convention']}{more}")
    return "; ".join(parts)


class PaperStudy(Study):
    """The claims, structure, attributions, ablations and Figs. 6-11 of [Guo2022]."""

    name = "guo2022"
    covers = REPORT_COVERS  # its Conventions and Ablations sections
    sections = ("published_structure", "parameter_findings", "attribution", "ablations", "attribution_F", "claims",
                "figure_facts")
    options = (GRID_STEP,)
    grids = True  # the claims' grid studies; ``check`` without them (run(studies=False)) skips claims and figures

    @property
    def figure_files(self) -> tuple[str, ...]:  # type: ignore[override]
        from compare.mechanisms.pkm_3ups_up.figures import FIGURES

        return tuple(f"{n}.png" for n in FIGURES)

    def run(self, ctx: CheckContext) -> StudyResult:
        from compare.mechanisms.pkm_3ups_up.attribution import ablations, attribute_forces, attribute_mci
        from compare.mechanisms.pkm_3ups_up.models import reference_batch
        from compare.mechanisms.pkm_3ups_up.structure import inertia_findings, published_structure

        params, st, R, ref, backend = ctx.params, ctx.states, ctx.reference, ctx.ref, ctx.backend
        n_c = ctx.samples
        tc, rc, vc, ac = st.t[:n_c], st.x[:n_c], st.xdot[:n_c], st.xddot[:n_c]
        out: dict = {"published_structure": published_structure(params, st.x, st.xdot, st.xddot),
                     "parameter_findings": inertia_findings(params, rc, vc, ac),
                     "attribution": [x.to_dict() for x in attribute_mci(params, R)]}
        # ablations on the circle: one friction-off and one friction-on reference, one reused from R
        if ctx.friction:
            Rf, base = R.take(slice(0, n_c)), reference_batch(ref, rc, vc, ac, decompose=False, backend=backend)
        else:
            base, Rf = R.take(slice(0, n_c)), reference_batch(ref, rc, vc, ac, friction=True, decompose=False,
                                                              backend=backend)
        # the generic study's ablations are those of the circle against a frictionless base when the
        # check runs without friction; with friction, the same function against the frictionless base
        generic = ctx.sections.get("reference_ablations") if not ctx.friction else None
        out["ablations"] = [x.to_dict() for x in ablations(params, rc, vc, ac, base, mech=ctx.mech, generic=generic,
                                                           backend=backend)]
        out["attribution_F"] = [x.to_dict() for x in attribute_forces(params, base)]
        fig7 = fig7_curves(params, tc, rc, vc, ac, Rf, base)
        out["claims"] = []
        figures = []
        if self.grids and ctx.options.get("studies", True):
            from compare.mechanisms.pkm_3ups_up import figures as figs
            from compare.mechanisms.pkm_3ups_up.claims import evaluate_claims
            from compare.mechanisms.pkm_3ups_up.studies import run_studies, study_size
            from compare.mechanisms.pkm_3ups_up.thresholds import with_thresholds

            grid_step = ctx.options.get("grid_step", GRID_STEP.default)
            total = study_size(params, n_circle=n_c, grid_step=grid_step)
            studies = run_studies(params, ref, n_circle=n_c, friction=ctx.friction, grid_step=grid_step,
                                  progress=ctx.task("studies (circle, lines, planes)", total), backend=backend)
            out["claims"] = [with_thresholds(c).to_dict() for c in evaluate_claims(studies)]
            out["figure_facts"] = figs.figure_facts(studies) | {"fig7": fig7["summary"]}
            if ctx.out_dir is not None:
                figures = figs.make_figures(studies, ctx.out_dir, forces=fig7)
        return StudyResult(out, figures)

    def report(self, doc: dict, figures) -> list:
        """The paper's report, findings first (:mod:`compare.mechanisms.pkm_3ups_up.report`)."""
        from compare.mechanisms.pkm_3ups_up.report import build

        return build(doc, figures)

    def summary(self, doc: dict) -> list:
        """The printed model's structural failure, its force attribution, the mean-MCI claim
        and the claims table (rich)."""
        from rich import box
        from rich.table import Table

        lines: list = []
        st = doc.get("published_structure")
        und = doc.get("lowest_undefined", {}).get("published")
        if und and st:
            names = [t["term"] for t in doc["terms"] if t["variant"] == "published" and t["verdict"] == "undefined"]
            lines.append(f"published cannot compute {', '.join(names)}: S has rank {st['S_rank'][1]} "
                         "(Eq. 27 has lost the force balance along e4)")
        att = doc.get("attribution_F") or []
        if len(att) > 2:
            best = max(att[1:-1], key=lambda a: a["removed_fraction"])
            lines.append(f"driving forces, projection repaired: {att[0]['max_rel_err']:.0%} off; "
                         f"{best['substituted']} alone removes {best['removed_fraction']:.0%} of it")
        mean = {c.get("model"): c for c in doc.get("claims", []) if c["id"] == "mean_mci_0405"}
        if "published" in mean and "reference" in mean and mean["published"]["holds"] is not None:
            lines.append(f"mean MCI on Z = 1300 mm: printed {mean['published']['data']['mean']:.3f} (ln 1.5 = "
                         f"{math.log(1.5):.3f}), reference {mean['reference']['data']['mean']:.3f}")
        if doc.get("claims"):
            ct = Table(box=box.SIMPLE_HEAD, pad_edge=False, title="claims of the paper", title_justify="left")
            for col in ("claim", "reference", "published", "reference, other conventions"):
                ct.add_column(col)
            word = {True: "[green]holds[/]", False: "[red]fails[/]", None: "[yellow]n/a[/]"}
            claims = {(c["id"], c.get("model", "reference")): c for c in doc["claims"]}
            for cid in dict.fromkeys(c["id"] for c in doc["claims"]):
                r, p = claims.get((cid, "reference")), claims.get((cid, "published"))
                ct.add_row(cid, word[r["holds"]] if r else "-", word[p["holds"]] if p else "-",
                           _claim_alternatives(r) if r else "")
            lines.append(ct)
        return lines


STUDY = PaperStudy()
