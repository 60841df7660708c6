"""``pkm-xval check``: the term-by-term cross-check, the paper's claims, the report.

Exit code 0 when the check ran and the exact variant agrees with the reference in
every term (the published variant's disagreements are findings, not failures);
1 when the exact variant disagrees somewhere (the tool's own consistency broke);
2 on bad input.
"""

from __future__ import annotations

import argparse
import inspect
import math
import sys
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from compare.mechanisms.pkm_3ups_up.models import evaluate_batch, reference_batch
from compare.mechanisms.pkm_3ups_up.states import MECHANISM, random_states
from compare.mechanisms.pkm_3ups_up.studies import circle_states
from compare.models import add_backend_option, backend_of
from compare.provenance import PACKAGES, versions  # noqa: F401 - PACKAGES: its old home
from compare.registry import DEFAULT_RTOL, TERM_BY_NAME, TERMS, compare_batches
from compare.terminal import say

MIN_SAMPLES = 5  # the claims' trends need a few circle samples; 5 keeps a smoke run fast
#: states of each kind a check evaluates at most (its tables, figures and studies hold every
#: state in memory: about 10 KB per state; datasets are the route to millions)
MAX_STATES = 100_000
CHECK_DEFAULTS = {"samples": 500, "random": 100, "seed": 0, "grid_step": 0.05}


@contextmanager
def _progress(enabled: bool):
    if not enabled:
        yield lambda *a, **k: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    # rich >= 14 has no `stream` argument: the console says where the bar goes
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), transient=False, console=Console(stderr=True)) as prog:
        def task(description: str, total: int):
            tid = prog.add_task(description, total=total)
            return lambda k=1: prog.advance(tid, k)

        yield task


def _annotate_terms(terms: list[dict], r: np.ndarray, t_circle: np.ndarray) -> list[dict]:
    """Per term: unit, declared inputs and cause, and the peak state as coordinates (r_A, m)
    and, on the circle, time (s) instead of a bare index."""
    out = []
    for d in terms:
        reg = TERM_BY_NAME[d["term"]]
        k = d.get("peak_state")
        d = dict(d, meaning=reg.meaning, eq=reg.eq, unit=reg.unit, depends=list(reg.depends),
                 declared_cause=reg.cause)
        d["peak_r_A"] = None if k is None else [float(x) for x in r[k]]
        d["peak_t"] = float(t_circle[k]) if k is not None and k < len(t_circle) else None
        out.append(d)
    return out


def _root_causes(terms: list[dict]) -> dict:
    """Per variant: the lowest differing / undefined terms, and per term its non-agreeing
    inputs and roots (:mod:`compare.rootcause` over the registry's declared inputs)."""
    from compare.rootcause import analyse, lowest_differing, lowest_undefined

    deps = {t.name: t.depends for t in TERMS}
    out = {}
    for variant in dict.fromkeys(t["variant"] for t in terms):
        verdicts = {t["term"]: t["verdict"] for t in terms if t["variant"] == variant}
        d = {k: v for k, v in deps.items() if k in verdicts}
        out[variant] = {"lowest_differing": lowest_differing(verdicts, d),
                        "lowest_undefined": lowest_undefined(verdicts, d),
                        "terms": {k: rc.to_dict() for k, rc in analyse(verdicts, d).items()}}
    return out


def _fig7_curves(params, t, r, v, a, ref_friction, ref_plain) -> dict:
    """Driving forces on the circle for Fig. 7, friction on as in the paper's ADAMS run:
    the reference, the exact variant, and the printed model with only the projection of
    Eq. 25 repaired (``explicit.pkm_3ups_up.exact.paper_form``; it has no friction terms, so that curve
    is frictionless). ``summary`` holds the errors for the JSON document."""
    from compare.mechanisms.pkm_3ups_up.models import exact_batch
    from explicit.pkm_3ups_up.exact import CORRECTIONS, paper_form

    F_ref = np.asarray(ref_friction["F"])
    F_exact = exact_batch(params, r, v, a, friction=True)["F"]
    revert = tuple(c for c in CORRECTIONS if c != "projection")
    F_printed = paper_form(params, r, v, a, revert=revert, check_workspace=False)["F"]
    scale = float(np.abs(F_ref).max())

    def rel(F, G=F_ref):
        return float(np.abs(F - G).max() / np.abs(G).max())

    summary = {"friction": True, "printed_friction": False, "n": int(len(t)),
               "rel_err_exact": rel(F_exact), "rel_err_printed_repaired": rel(F_printed),
               "rel_err_printed_repaired_vs_frictionless": rel(F_printed, np.asarray(ref_plain["F"])),
               "friction_effect": rel(np.asarray(ref_plain["F"])),
               "F_ref_range": [[float(F_ref[:, i].min()), float(F_ref[:, i].max())] for i in range(3)],
               "F_ref_max_abs": scale}
    return {"t": t, "curves": {"reference": F_ref, "exact": F_exact, "printed_repaired": F_printed},
            "summary": summary}


def run(params, *, samples: int = 500, random_n: int = 100, seed: int = 0, friction: bool = False,
        out_dir: Path | None = None, json_path: Path | None = None, progress: bool = False,
        studies: bool = True, grid_step: float = 0.05, backend: str = "compiled") -> dict:
    """Run the whole check and return the JSON document (see the README's schema);
    ``backend``: the reference's (:func:`compare.mechanisms.pkm_3ups_up.models.reference_batch`)."""
    from compare.mechanisms.pkm_3ups_up.attribution import ablations, attribute_forces, attribute_mci
    from compare.mechanisms.pkm_3ups_up.structure import inertia_findings, published_structure
    from pinmodel import ReferenceModel

    t_start = time.perf_counter()
    ref = ReferenceModel.from_params(params)
    tc, rc, vc, ac = circle_states(samples)
    rr, vr, ar = random_states(params, random_n, seed)
    r, v, a = np.vstack([rc, rr]), np.vstack([vc, vr]), np.vstack([ac, ar])
    n = len(r)
    doc: dict = {"mechanism": MECHANISM, "friction": friction, "rtol": DEFAULT_RTOL,
                 "states": {"n": n, "description": f"{samples} samples of the Eq. 31 circle (one period) + "
                            f"{random_n} random workspace states (seed {seed})"}}
    with _progress(progress) as task:
        step = task("reference (Pinocchio, term split)", n)
        R = reference_batch(ref, r, v, a, friction=friction, progress=step, backend=backend)
        terms, diagnostics = [], []
        for name in ("exact", "published"):
            B = evaluate_batch(name, params, r, v, a, friction=friction)
            terms += [t.to_dict() for t in compare_batches(B, R)]
            diagnostics += B.diagnostics
        doc["terms"] = _annotate_terms(terms, r, tc)
        doc["root_cause"] = _root_causes(doc["terms"])
        doc["diagnostics"] = sorted(set(diagnostics))
        doc["published_structure"] = published_structure(params, r, v, a)
        doc["parameter_findings"] = inertia_findings(params, rc, vc, ac)
        doc["attribution"] = [x.to_dict() for x in attribute_mci(params, R)]
        # ablations on the circle: one friction-off and one friction-on reference, one reused from R
        if friction:
            Rf, base = R.take(slice(0, samples)), reference_batch(ref, rc, vc, ac, decompose=False, backend=backend)
        else:
            base, Rf = R.take(slice(0, samples)), reference_batch(ref, rc, vc, ac, friction=True, decompose=False,
                                                                  backend=backend)
        doc["ablations"] = [x.to_dict() for x in ablations(params, rc, vc, ac, base, friction_batch=Rf,
                                                           backend=backend)]
        doc["attribution_F"] = [x.to_dict() for x in attribute_forces(params, base)]
        fig7 = _fig7_curves(params, tc, rc, vc, ac, Rf, base)
        figures: list[Path] = []
        doc["claims"] = []
        if studies:
            from compare.mechanisms.pkm_3ups_up.claims import evaluate_claims
            from compare.mechanisms.pkm_3ups_up.studies import run_studies, study_size

            total = study_size(params, n_circle=samples, grid_step=grid_step)
            st = run_studies(params, ref, n_circle=samples, friction=friction, grid_step=grid_step,
                             progress=task("studies (circle, lines, planes)", total), backend=backend)
            doc["claims"] = [c.to_dict() for c in evaluate_claims(st)]
            from compare.mechanisms.pkm_3ups_up.figures import figure_facts

            doc["figure_facts"] = figure_facts(st) | {"fig7": fig7["summary"]}
            if out_dir is not None:
                from compare.mechanisms.pkm_3ups_up.figures import make_figures

                figures = make_figures(st, out_dir, forces=fig7)
    doc["parameters"] = params.to_dict()
    doc["versions"] = versions()
    doc["reference_backend"] = backend
    return _finish(doc, t_start, figures, out_dir, json_path)


def _claim_alternatives(c: dict) -> str:
    """The conventions under which a claim's verdict flips, shortly."""
    alts = [a for a in (c.get("data") or {}).get("conventions", []) if a["holds"] != c["holds"]]
    if not alts:
        return ""
    word = {True: "holds", False: "fails", None: "n/a"}
    first = alts[0]
    more = f" (+{len(alts) - 1} more)" if len(alts) > 1 else ""
    return f"{word[first['holds']]} with {first['convention']}{more}"


def _round(x: float) -> str:
    """Two significant digits, in exponent form below 0.01."""
    return f"{x:.2g}" if x == 0 or abs(x) >= 0.01 else f"{x:.1e}"


def _finish(doc: dict, t_start: float, figures: list[Path], out_dir: Path | None, json_path: Path | None) -> dict:
    """Verdict counts per variant, the run time, and the report files (when asked for)."""
    summary: dict = {}
    for t in doc["terms"]:
        s = summary.setdefault(t["variant"], {"agrees": 0, "differs": 0, "undefined": 0})
        s[t["verdict"]] += 1
    doc["summary"] = summary
    doc["elapsed_s"] = round(time.perf_counter() - t_start, 2)
    if out_dir is not None or json_path is not None:
        from compare.report import write_reports

        write_reports(doc, out_dir if out_dir is not None else json_path.parent, figures, json_path)
    return doc


def print_summary(doc: dict, file=None, report: Path | None = None, also=(), width: int = 80) -> None:
    """Terminal summary in at most ``width`` (80) columns: per term the verdict of each
    variant with its rounded relative error, the findings in a few lines, the claims,
    and last the path of the report."""
    from rich import box
    from rich.console import Console
    from rich.table import Table

    console = Console(file=file or sys.stdout, width=width, highlight=False)
    by = {(t["term"], t["variant"]): t for t in doc["terms"]}

    def cell(t):
        if t is None:
            return "-"
        rel = t["max_rel_err"]
        if t["verdict"] == "agrees":
            return "[green]agrees[/] " + ("(trivial)" if t.get("reference_zero") else f"{rel or 0:.0e}")
        if t["verdict"] == "differs":
            return "[red]differs[/] " + (_round(rel) if rel is not None else f"abs {_round(t['max_abs_err'])}")
        return "[yellow]undefined[/]"

    console.print(f"[bold]pkm-xval check[/]: {doc['states']['n']} states, friction "
                  f"{'on' if doc['friction'] else 'off'}, {doc.get('elapsed_s', 0):.0f} s")
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, title="terms vs the reference (relative error)",
                  title_justify="left")
    table.add_column("term")
    table.add_column("exact variant")
    table.add_column("printed model")
    for t in TERMS:
        table.add_row(t.name, cell(by.get((t.name, "exact"))), cell(by.get((t.name, "published"))))
    console.print(table)
    for v, name in (("exact", "exact variant"), ("published", "printed model")):
        s = doc["summary"].get(v)
        if s:
            console.print(f"{name}: {s['agrees']} agree, {s['differs']} differ, {s['undefined']} undefined")
    rc = doc.get("root_cause", {}).get("published")
    st = doc.get("published_structure")
    if rc and rc["lowest_undefined"] and st:
        und = [t["term"] for t in doc["terms"] if t["variant"] == "published" and t["verdict"] == "undefined"]
        console.print(f"printed model cannot compute {', '.join(und)}: S has rank {st['S_rank'][1]} "
                      "(Eq. 27 has lost the force balance along e4)")
    if rc and rc["lowest_differing"]:
        errs = ", ".join(f"{n} {_round(by[(n, 'published')]['max_rel_err'])}" for n in rc["lowest_differing"])
        console.print(f"printed errors start in: {errs}")
    att = doc.get("attribution_F") or []
    if len(att) > 2:
        best = max(att[1:-1], key=lambda a: a["removed_fraction"])
        console.print(f"driving forces, projection repaired: {att[0]['max_rel_err']:.0%} off; "
                      f"{best['substituted']} alone removes {best['removed_fraction']:.0%} of it")
    mean = {c.get("model"): c for c in doc.get("claims", []) if c["id"] == "mean_mci_0405"}
    if "published" in mean and "reference" in mean and mean["published"]["holds"] is not None:
        console.print(f"mean MCI on Z = 1300 mm: printed {mean['published']['data']['mean']:.3f} (ln 1.5 = "
                      f"{math.log(1.5):.3f}), reference {mean['reference']['data']['mean']:.3f}")
    if doc.get("claims"):
        ct = Table(box=box.SIMPLE_HEAD, pad_edge=False, title="claims of the paper", title_justify="left")
        for col in ("claim", "reference", "printed", "reference, other conventions"):
            ct.add_column(col)
        word = {True: "[green]holds[/]", False: "[red]fails[/]", None: "[yellow]n/a[/]"}
        claims = {(c["id"], c.get("model", "reference")): c for c in doc["claims"]}
        for cid in dict.fromkeys(c["id"] for c in doc["claims"]):
            r, p = claims.get((cid, "reference")), claims.get((cid, "published"))
            ct.add_row(cid, word[r["holds"]] if r else "-", word[p["holds"]] if p else "-",
                       _claim_alternatives(r) if r else "")
        console.print(ct)
    if also:
        console.print("also written: " + ", ".join(str(p) for p in also), overflow="fold")
    if report is not None:
        console.print(f"report: {report}", overflow="fold")


def build_check_parser(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--mechanism", default=None, metavar="NAME",
                   help="mechanism (default: the paper's 3ups_up; `pkm-xval mechanisms` lists them)")
    from compare.mechanisms.from_files.inputs import add_robot_option

    add_robot_option(p)
    p.add_argument("--params", help="parameter TOML file (default: the paper's values)")
    p.add_argument("--out", default="report", help="report directory (report.md, report.html, figures)")
    p.add_argument("--json", help="also write the JSON document here")
    p.add_argument("--friction", action=argparse.BooleanOptionalAction, default=False,
                   help="joint friction (Eqs. 28-30) in every model")
    # defaults None: a sampling option given with --terms (which brings its own states), or
    # --grid-step for a mechanism without the paper's grid studies, is refused, not ignored
    p.add_argument("--samples", type=int, default=None,
                   help=f"samples on the trajectory ({MIN_SAMPLES}..{MAX_STATES}, default {CHECK_DEFAULTS['samples']})")
    p.add_argument("--random", type=int, default=None,
                   help=f"random workspace states added (0..{MAX_STATES}, default {CHECK_DEFAULTS['random']})")
    p.add_argument("--seed", type=int, default=None, help="seed of the random states (>= 0, default 0)")
    p.add_argument("--grid-step", type=float, default=None,
                   help="grid step of the workspace planes Z = 1.2, 1.3, 1.4 m, m (0.005..0.2, default 0.05; "
                        "3ups_up only)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_backend_option(p)
    from compare.commands.own_terms import add_terms_options

    return add_terms_options(p)


def run_check(args) -> int:
    from urdf.errors import ParameterError

    given = [f"--{k.replace('_', '-')}" for k in CHECK_DEFAULTS if getattr(args, k, None) is not None]
    if any(getattr(args, k, None) is not None for k in ("terms", "states", "name")):  # the user's own values
        from compare.commands.own_terms import run_terms_check

        if given:
            raise ParameterError(f"{given[0]} does not apply to check --terms: the states are those of the "
                                 "terms file (or of --states)")
        return run_terms_check(args)
    from compare.mechanisms import DEFAULT
    from compare.mechanisms.from_files.inputs import mechanism_of

    mech = mechanism_of(args)
    if not mech.variants:  # e.g. a robot from files: only the user's own values can be checked
        raise ParameterError(f"check: {mech.name} has no explicit variants to compare; check your own model's "
                             "values with --terms FILE (states from `pkm-xval states`)")
    if mech.name != DEFAULT and args.grid_step is not None:
        raise ParameterError(f"--grid-step: check --mechanism {mech.name} has no grid studies (the paper's "
                             "3ups_up only); its states are --samples on the trajectory and --random")
    for k, v in CHECK_DEFAULTS.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if not MIN_SAMPLES <= args.samples <= MAX_STATES:
        raise ParameterError(f"--samples = {args.samples}: must be in {MIN_SAMPLES}..{MAX_STATES}")
    if not 0 <= args.random <= MAX_STATES:
        raise ParameterError(f"--random = {args.random}: must be in 0..{MAX_STATES}")
    if args.seed < 0:
        raise ParameterError(f"--seed = {args.seed}: must be >= 0")
    if not 0.005 <= args.grid_step <= 0.2:
        raise ParameterError(f"--grid-step = {args.grid_step} m: must lie in [0.005, 0.2]")
    from compare.report import check_report_targets

    # before the run: a report or figure file of the same name that pkm-xval did not write is kept
    check_report_targets(Path(args.out), Path(args.json) if args.json else None, mech.figure_files())
    if mech.name != DEFAULT:
        return _run_check_mechanism(mech, args)
    backend = backend_of(args)
    params = mech.load_params(args.params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        doc = run(params, samples=args.samples, random_n=args.random, seed=args.seed, friction=args.friction,
                  out_dir=Path(args.out), json_path=Path(args.json) if args.json else None,
                  progress=not args.no_progress and sys.stderr.isatty(), grid_step=args.grid_step,
                  backend=backend)
    print_summary(doc, report=Path(args.out) / "report.html",
                  also=[Path(args.out) / "report.md"] + ([Path(args.json)] if args.json else []))
    exact = doc["summary"].get("exact", {})
    return 0 if exact.get("differs", 0) == 0 else 1


# ------------------------------------------------------------------ any mechanism
def run_mechanism(mech, params, *, samples: int = 500, random_n: int = 100, seed: int = 0,
                  friction: bool = False, out_dir: Path | None = None, json_path: Path | None = None,
                  progress: bool = False, backend: str = "compiled") -> dict:
    """The check of any :class:`compare.mechanisms.Mechanism`: every declared variant against
    the generic reference at the trajectory plus random workspace states, with root causes.
    ``backend``: the reference's (:meth:`compare.mechanisms.Mechanism.reference_batch`).

    Same JSON keys as :func:`run` where they apply, plus ``mechanism_name``,
    ``lowest_differing`` (variant -> terms) and ``input_attribution``.
    """
    from compare.engine import compare_variant

    t_start = time.perf_counter()
    ref = mech.reference(params)
    states = mech.check_states(params, samples, random_n, seed, ref)
    doc: dict = {"mechanism": f"{mech.title} ({mech.citation})" if mech.citation else mech.title,
                 "mechanism_name": mech.name, "friction": friction, "rtol": DEFAULT_RTOL,
                 "states": {"n": states.n, "description": states.description}}
    batches = {}
    with _progress(progress) as task:
        R = mech.reference_batch(params, states.x, states.xdot, states.xddot, friction=friction, ref=ref,
                                 progress=task("reference (Pinocchio)", states.n), backend=backend)
        terms, lowest, shares, diagnostics = [], {}, [], []
        for name in mech.variants:
            B = mech.evaluate(name, params, states.x, states.xdot, states.xddot, friction=friction)
            batches[name] = B
            res = compare_variant(B, R, mech.terms, params)
            terms += res["terms"]
            lowest[name] = res["lowest_differing"]
            shares += res["input_attribution"]
            diagnostics += B.diagnostics
    by_name = {t.name: t for t in mech.terms}
    for t in terms:  # the peak state as coordinates (and time on the trajectory), the term's unit
        term = by_name.get(t["term"])
        t["unit"], t["meaning"], t["eq"] = (term.unit, term.meaning, term.eq) if term else ("", "", "")
        k = t.get("peak_state")
        t["peak_x"] = None if k is None else [float(v) for v in states.x[k]]
        t["peak_t"] = None if k is None or not np.isfinite(states.t[k]) else float(states.t[k])
    doc.update(terms=terms, lowest_differing=lowest, input_attribution=shares, check_variant=mech.check_variant,
               coordinates=[{"name": c.name, "unit": c.unit, "meaning": c.meaning} for c in mech.coordinates],
               diagnostics=sorted(set(diagnostics)), claims=[])
    figures: list[Path] = []
    if out_dir is not None:
        extra = {"backend": backend} if "backend" in inspect.signature(mech.figures).parameters else {}
        figures = mech.figures(params, states, {"reference": R, **batches}, out_dir, **extra)
        doc["figure_captions"] = mech.figure_captions(figures)
    doc["parameters"] = mech.params_dict(params)
    doc["versions"] = versions()
    doc["reference_backend"] = backend
    return _finish(doc, t_start, figures, out_dir, json_path)


def _run_check_mechanism(mech, args) -> int:
    backend = backend_of(args)
    params = mech.load_params(args.params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        doc = run_mechanism(mech, params, samples=args.samples, random_n=args.random, seed=args.seed,
                            friction=args.friction, out_dir=Path(args.out),
                            json_path=Path(args.json) if args.json else None,
                            progress=not args.no_progress and sys.stderr.isatty(), backend=backend)
    print_mechanism_summary(mech, doc)
    say(f"report: {Path(args.out) / 'report.md'}, {Path(args.out) / 'report.html'}"
        + (f", {args.json}" if args.json else ""))
    own = doc["summary"].get(mech.check_variant, {}) if mech.check_variant else {}
    return 0 if own.get("differs", 0) == 0 else 1


def print_mechanism_summary(mech, doc: dict, file=sys.stdout) -> None:
    """Terminal summary of :func:`run_mechanism`: verdict per term and variant, root causes."""
    from rich.console import Console
    from rich.table import Table

    console = Console(file=file, width=min(100, Console(file=file).width))
    by = {(t["term"], t["variant"]): t for t in doc["terms"]}
    table = Table(title=f"{mech.name}: terms vs the reference ({doc['states']['n']} states, rtol {doc['rtol']:g})")
    table.add_column("term")
    for v in mech.variants:
        table.add_column(v)
    for term in mech.terms:
        cells = []
        for v in mech.variants:
            t = by.get((term.name, v))
            rel = None if t is None else t["max_rel_err"]
            if t is None or t["verdict"] == "undefined":
                cells.append("[yellow]undefined[/]")
            elif t["verdict"] == "agrees":
                cells.append("[green]agrees[/]" + (f" {rel:.1e}" if rel is not None else ""))
            else:
                cells.append("[red]differs[/]" + (f" {rel:.2g}" if rel is not None else ""))
        table.add_row(term.name, *cells)
    console.print(table)
    for v, names in doc["lowest_differing"].items():
        if names:
            console.print(f"{v}: the error enters at {', '.join(names)} (lowest differing terms)")
    for v, s in doc["summary"].items():
        console.print(f"{v}: {s['agrees']} agree, {s['differs']} differ, {s['undefined']} undefined")
