"""``pkm-xval check``: the term-by-term cross-check of any mechanism, its studies, the report.

One road for every mechanism (:func:`run_mechanism`): the reference and every declared
variant at the trajectory and random workspace states, compared term by term
(:func:`compare.engine.compare_variant`: verdicts, lowest differing and undefined terms,
root cause per term, input attribution), the figures of the declared terms, then the
mechanism's declared studies (:attr:`compare.mechanisms.Mechanism.studies`: each adds
its JSON sections, terminal lines and figures; the paper's claims, structure,
attributions, ablations and Figs. 6-11 are the 3UPS/UP's study). The document's keys:
``docs/json.md`` (``schema_version`` :data:`SCHEMA_VERSION`).

Exit code 0 when the check ran and the mechanism's ``check_variant`` agrees with the
reference in every term (the other variants' disagreements are findings, not failures);
1 when it disagrees somewhere (the tool's own consistency broke); 2 on bad input.
"""

from __future__ import annotations

import argparse
import inspect
import sys
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from compare.models import add_backend_option, backend_of
from compare.provenance import PACKAGES, versions  # noqa: F401 - PACKAGES: its old home
from compare.registry import DEFAULT_RTOL
from compare.terminal import round_err

SCHEMA_VERSION = 2  # 1: the paper's document and the generic one before issue 21 (docs/json.md)
MIN_SAMPLES = 5  # the claims' trends need a few circle samples; 5 keeps a smoke run fast
#: states of each kind a check evaluates at most (its tables, figures and studies hold every
#: state in memory: about 10 KB per state; datasets are the route to millions)
MAX_STATES = 100_000
CHECK_DEFAULTS = {"samples": 500, "random": 100, "seed": 0}


@contextmanager
def _progress(enabled: bool):
    if not enabled:
        yield lambda *a, **k: (lambda *a, **k: None)
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    # rich >= 14 has no `stream` argument: the console says where the bar goes; erased when
    # done, as every command's bars (the summary follows)
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), transient=True, console=Console(stderr=True)) as prog:
        def task(description: str, total: int):
            tid = prog.add_task(description, total=total)
            return lambda k=1: prog.advance(tid, k)

        yield task


def _annotate_terms(mech, terms: list[dict], states) -> None:
    """Per term: unit, meaning, Eq., declared inputs and cause, and the peak state as
    coordinates (``peak_x``) and, on the trajectory, time (``peak_t``, s)."""
    by_name = {t.name: t for t in mech.terms}
    for d in terms:
        term = by_name.get(d["term"])
        d.update(unit=term.unit if term else "", meaning=term.meaning if term else "", eq=term.eq if term else "",
                 depends=list(term.depends) if term else [], declared_cause=term.cause if term else "")
        k = d.get("peak_state")
        d["peak_x"] = None if k is None else [float(v) for v in states.x[k]]
        d["peak_t"] = None if k is None or not np.isfinite(states.t[k]) else float(states.t[k])


def run_mechanism(mech, params, *, samples: int = 500, random_n: int = 100, seed: int = 0,
                  friction: bool = False, out_dir: Path | None = None, json_path: Path | None = None,
                  progress: bool = False, backend: str = "compiled", studies: bool = True,
                  options: dict | None = None) -> dict:
    """The check of any :class:`compare.mechanisms.Mechanism`: every declared variant against
    the reference at the trajectory plus random workspace states, root causes, input
    attribution, figures, then the declared studies (``studies=False``: the studies run
    without their grid work where they declare one, e.g. the paper's claims). ``options``:
    the studies' options (name -> value; defaults from their declarations). ``backend``:
    the reference's (:meth:`compare.mechanisms.Mechanism.reference_batch`). Returns the
    JSON document (``docs/json.md``)."""
    from compare.engine import compare_variant
    from compare.mechanisms.study import CheckContext

    t_start = time.perf_counter()
    ref = mech.reference(params)
    states = mech.check_states(params, samples, random_n, seed, ref)
    doc: dict = {"schema_version": SCHEMA_VERSION,
                 "mechanism": f"{mech.title} ({mech.citation})" if mech.citation else mech.title,
                 "mechanism_name": mech.name, "friction": friction, "rtol": DEFAULT_RTOL,
                 "states": {"n": states.n, "description": states.description},
                 "coordinates": [{"name": c.name, "unit": c.unit, "meaning": c.meaning} for c in mech.coordinates],
                 "check_variant": mech.check_variant}
    batches = {}
    opts = {o.name: o.default for o in mech.check_options().values()} | dict(options or {}) | {"studies": studies}
    figures: list[Path] = []
    with _progress(progress) as task:
        R = mech.reference_batch(params, states.x, states.xdot, states.xddot, friction=friction, ref=ref,
                                 progress=task("reference (Pinocchio)", states.n), backend=backend)
        terms, shares, diagnostics = [], [], []
        lowest, undefined, causes = {}, {}, {}
        for name in mech.variants:
            B = mech.evaluate(name, params, states.x, states.xdot, states.xddot, friction=friction)
            batches[name] = B
            res = compare_variant(B, R, mech.terms, params)
            terms += res["terms"]
            lowest[name], undefined[name], causes[name] = (res["lowest_differing"], res["lowest_undefined"],
                                                           res["root_causes"])
            shares += res["input_attribution"]
            diagnostics += B.diagnostics
        _annotate_terms(mech, terms, states)
        doc.update(terms=terms, lowest_differing=lowest, lowest_undefined=undefined, root_causes=causes,
                   input_attribution=shares, diagnostics=sorted(set(diagnostics)), claims=[])
        if out_dir is not None:
            extra = {"backend": backend} if "backend" in inspect.signature(mech.figures).parameters else {}
            figures = mech.figures(params, states, {"reference": R, **batches}, out_dir, **extra)
        doc["studies"] = []
        for study in mech.studies:
            ctx = CheckContext(mech=mech, params=params, states=states, reference=R, batches=batches, ref=ref,
                               friction=friction, backend=backend, samples=samples, random_n=random_n, seed=seed,
                               out_dir=out_dir, options=opts, task=task)
            result = study.run(ctx)
            doc.update(result.sections)
            doc["studies"].append({"name": study.name, "sections": list(result.sections)})
            figures += result.figures
    if out_dir is not None:
        doc["figure_captions"] = mech.figure_captions(figures)
    doc["parameters"] = mech.params_dict(params)
    doc["versions"] = versions()
    doc["reference_backend"] = backend
    return _finish(doc, t_start, figures, out_dir, json_path)


def run(params, *, samples: int = 500, random_n: int = 100, seed: int = 0, friction: bool = False,
        out_dir: Path | None = None, json_path: Path | None = None, progress: bool = False,
        studies: bool = True, grid_step: float = 0.05, backend: str = "compiled") -> dict:
    """The check of the registry's default mechanism (the paper's) through :func:`run_mechanism`;
    kept for the scripts written before the mechanism interface."""
    from compare.mechanisms import get

    return run_mechanism(get(None), params, samples=samples, random_n=random_n, seed=seed, friction=friction,
                         out_dir=out_dir, json_path=json_path, progress=progress, backend=backend, studies=studies,
                         options={"grid_step": grid_step})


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


_round = round_err  # its old name here


def print_mechanism_summary(mech, doc: dict, file=None, report: Path | None = None, also=(), width: int = 80) -> None:
    """Terminal summary of :func:`run_mechanism` in at most ``width`` (80) columns, one form
    for every mechanism: the verdict of each term and variant with its rounded relative
    error (tolerance stated), the counts, where each variant's errors start, the studies'
    lines, and last the path of the report."""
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
            return "[green]agrees[/] " + ("(trivial)" if t.get("reference_zero") else _round(rel or 0.0))
        if t["verdict"] == "differs":
            return "[red]differs[/] " + (_round(rel) if rel is not None else f"abs {_round(t['max_abs_err'])}")
        return "[yellow]undefined[/]"

    console.print(f"[bold]pkm-xval check[/] {mech.name}: {doc['states']['n']} states, friction "
                  f"{'on' if doc['friction'] else 'off'}, rtol {doc['rtol']:g}, {doc.get('elapsed_s', 0):.0f} s")
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, title="terms vs the reference (relative error)",
                  title_justify="left")
    table.add_column("term")
    for v in mech.variants:
        table.add_column(v)
    for term in mech.terms:
        table.add_row(term.name, *(cell(by.get((term.name, v))) for v in mech.variants))
    console.print(table)
    for v, s in doc["summary"].items():
        console.print(f"{v}: {s['agrees']} agree, {s['differs']} differ, {s['undefined']} undefined")
    for v, names in doc.get("lowest_differing", {}).items():
        if names:
            errs = ", ".join(f"{n} {_round(by[(n, v)]['max_rel_err'] or 0.0)}" for n in names)
            console.print(f"{v}: errors start in {errs} (lowest differing terms)")
    for study in mech.studies:
        for line in study.summary(doc):
            console.print(line)
    if also:
        console.print("also written: " + ", ".join(str(p) for p in also), overflow="fold")
    if report is not None:
        console.print(f"report: {report}", overflow="fold")


def print_summary(doc: dict, file=None, report: Path | None = None, also=(), width: int = 80) -> None:
    """:func:`print_mechanism_summary` of the document's mechanism (``mechanism_name``)."""
    from compare.mechanisms import get

    print_mechanism_summary(get(doc.get("mechanism_name")), doc, file=file, report=report, also=also, width=width)


def _study_options() -> dict:
    """Every study option of the installed mechanisms: name -> (option, mechanisms declaring it)."""
    from compare.mechanisms import available

    out: dict = {}
    for mech in available().values():
        for name, o in mech.check_options().items():
            out.setdefault(name, (o, []))[1].append(mech.name)
    return out


def build_check_parser(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--mechanism", default=None, metavar="NAME",
                   help="mechanism (default: the paper's; `pkm-xval mechanisms` lists them)")
    p.add_argument("--params", help="parameter TOML file (default: the mechanism's values)")
    p.add_argument("--out", default="report", help="report directory (report.md, report.html, figures)")
    p.add_argument("--json", help="also write the JSON document here")
    p.add_argument("--friction", action=argparse.BooleanOptionalAction, default=False,
                   help="joint friction in every model")
    # defaults None: a sampling option given with --terms (which brings its own states), or
    # a study option for a mechanism without that study, is refused, not ignored
    p.add_argument("--samples", type=int, default=None,
                   help=f"samples on the trajectory ({MIN_SAMPLES}..{MAX_STATES}, default {CHECK_DEFAULTS['samples']})")
    p.add_argument("--random", type=int, default=None,
                   help=f"random workspace states added (0..{MAX_STATES}, default {CHECK_DEFAULTS['random']})")
    p.add_argument("--seed", type=int, default=None, help="seed of the random states (>= 0, default 0)")
    for name, (o, mechs) in _study_options().items():
        p.add_argument(o.flag, dest=name, type=float, default=None,
                       help=f"{o.help}, {o.unit} ({o.lo:g}..{o.hi:g}, default {o.default:g}; {', '.join(mechs)})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_backend_option(p)
    from compare.commands.own_terms import add_terms_options

    return add_terms_options(p)


def run_check(args) -> int:
    from urdf.errors import ParameterError

    studies = _study_options()
    given = [f"--{k.replace('_', '-')}" for k in (*CHECK_DEFAULTS, *studies) if getattr(args, k, None) is not None]
    if any(getattr(args, k, None) is not None for k in ("terms", "states", "name")):  # the user's own values
        from compare.commands.own_terms import run_terms_check

        if given:
            raise ParameterError(f"{given[0]} does not apply to check --terms: the states are those of the "
                                 "terms file (or of --states)")
        return run_terms_check(args)
    from compare.mechanisms import get

    mech = get(args.mechanism)
    own = mech.check_options()
    options = {}
    for name, (o, mechs) in studies.items():
        value = getattr(args, name, None)
        if value is None:
            continue
        if name not in own:
            raise ParameterError(f"{o.flag}: check --mechanism {mech.name} has no {o.scope} (declared by "
                                 f"{', '.join(mechs)}); its states are --samples on the trajectory and --random")
        if not o.lo <= value <= o.hi:
            raise ParameterError(f"{o.flag} = {value:g} {o.unit}: must lie in [{o.lo:g}, {o.hi:g}]")
        options[name] = value
    for k, v in CHECK_DEFAULTS.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if not MIN_SAMPLES <= args.samples <= MAX_STATES:
        raise ParameterError(f"--samples = {args.samples}: must be in {MIN_SAMPLES}..{MAX_STATES}")
    if not 0 <= args.random <= MAX_STATES:
        raise ParameterError(f"--random = {args.random}: must be in 0..{MAX_STATES}")
    if args.seed < 0:
        raise ParameterError(f"--seed = {args.seed}: must be >= 0")
    from compare.report import check_report_targets

    # before the run: a report or figure file of the same name that pkm-xval did not write is kept
    check_report_targets(Path(args.out), Path(args.json) if args.json else None, mech.check_files())
    backend = backend_of(args)
    params = mech.load_params(args.params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        doc = run_mechanism(mech, params, samples=args.samples, random_n=args.random, seed=args.seed,
                            friction=args.friction, out_dir=Path(args.out),
                            json_path=Path(args.json) if args.json else None,
                            progress=not args.no_progress and sys.stderr.isatty(), backend=backend, options=options)
    print_mechanism_summary(mech, doc, report=Path(args.out) / "report.html",
                            also=[Path(args.out) / "report.md"] + ([Path(args.json)] if args.json else []))
    checked = doc["summary"].get(mech.check_variant, {}) if mech.check_variant else {}
    return 0 if checked.get("differs", 0) == 0 else 1
