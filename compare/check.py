"""``pkm-xval check``: the term-by-term cross-check, the paper's claims, the report.

Exit code 0 when the check ran and the exact variant agrees with the reference in
every term (the published variant's disagreements are findings, not failures);
1 when the exact variant disagrees somewhere (the tool's own consistency broke);
2 on bad input.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from compare.models import add_backend_option, evaluate_batch, reference_batch
from compare.registry import DEFAULT_RTOL, TERMS, compare_batches
from compare.studies import circle_states

MECHANISM = "3UPS/UP parallel manipulator (Guo, Cheng, Pang, MMT 167 (2022) 104509)"
PACKAGES = ("pkm-xval", "pin", "numpy", "yourdfpy", "example-robot-data", "matplotlib", "pyarrow", "rich")


def versions() -> dict[str, str]:
    """Installed versions of the packages a result depends on."""
    out = {"python": sys.version.split()[0]}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def random_states(params, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random poses inside the workspace (Eq. 34) with velocities up to 0.5 m/s and
    accelerations up to 2 m/s^2 per component: states with vertical motion, which the
    planar circle never exercises."""
    from explicit.geometry import pose
    from urdf.errors import PoseError, WorkspaceError

    rng = np.random.default_rng(seed)
    keep = []
    for _ in range(50):  # bounded: a mechanism whose workspace misses the box must not hang
        cand = rng.uniform([-0.35, -0.35, 1.1], [0.35, 0.35, 1.55], size=(4 * n, 3))
        for c in cand:
            try:
                pose(params, c[None])
            except PoseError:
                continue
            keep.append(c)
            if len(keep) == n:
                break
        if len(keep) == n:
            break
    else:
        raise WorkspaceError("random states", "workspace points found in the box X, Y in [-0.35, 0.35] m, "
                             "Z in [1.1, 1.55] m", len(keep), (n, n))
    r = np.array(keep)
    return r, rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-2.0, 2.0, (n, 3))


@contextmanager
def _progress(enabled: bool):
    if not enabled:
        yield lambda *a, **k: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    # rich >= 14 has no `stream` argument: the console says where the bar goes
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), transient=False, console=Console(file=sys.stderr)) as prog:
        def task(description: str, total: int):
            tid = prog.add_task(description, total=total)
            return lambda k=1: prog.advance(tid, k)

        yield task


def run(params, *, samples: int = 500, random_n: int = 100, seed: int = 0, friction: bool = False,
        out_dir: Path | None = None, json_path: Path | None = None, progress: bool = False,
        studies: bool = True, grid_step: float = 0.05, backend: str = "compiled") -> dict:
    """Run the whole check and return the JSON document (see the README's schema);
    ``backend``: the reference's (:func:`compare.models.reference_batch`)."""
    from compare.attribution import ablations, attribute_forces, attribute_mci
    from pinmodel import ReferenceModel

    t_start = time.perf_counter()
    ref = ReferenceModel.from_params(params)
    _, rc, vc, ac = circle_states(samples)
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
        doc["terms"] = terms
        doc["diagnostics"] = sorted(set(diagnostics))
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
        figures: list[Path] = []
        doc["claims"] = []
        if studies:
            from compare.claims import evaluate_claims
            from compare.studies import run_studies, study_size

            total = study_size(params, n_circle=samples, grid_step=grid_step)
            st = run_studies(params, ref, n_circle=samples, friction=friction, grid_step=grid_step,
                             progress=task("studies (circle, lines, planes)", total), backend=backend)
            doc["claims"] = [c.to_dict() for c in evaluate_claims(st)]
            if out_dir is not None:
                from compare.figures import make_figures

                figures = make_figures(st, out_dir)
    doc["parameters"] = params.to_dict()
    doc["versions"] = versions()
    doc["reference_backend"] = backend
    summary = {}
    for t in doc["terms"]:
        s = summary.setdefault(t["variant"], {"agrees": 0, "differs": 0, "undefined": 0})
        s[t["verdict"]] += 1
    doc["summary"] = summary
    doc["elapsed_s"] = round(time.perf_counter() - t_start, 2)
    if out_dir is not None or json_path is not None:
        from compare.report import write_reports

        write_reports(doc, out_dir if out_dir is not None else json_path.parent, figures, json_path)
    return doc


def print_summary(doc: dict, file=sys.stdout) -> None:
    """Terminal summary: verdict per term and variant, then the claims."""
    from rich.console import Console
    from rich.table import Table

    console = Console(file=file, width=160)
    names = [t.name for t in TERMS]
    by = {(t["term"], t["variant"]): t for t in doc["terms"]}
    table = Table(title=f"Terms vs the reference ({doc['states']['n']} states, rtol {doc['rtol']:g})")
    table.add_column("term")
    for v in ("exact", "published"):
        table.add_column(v)
    for name in names:
        cells = []
        for v in ("exact", "published"):
            t = by.get((name, v))
            if t is None:
                cells.append("-")
            elif t["verdict"] == "agrees":
                cells.append(f"[green]agrees[/] ({t['max_rel_err'] if t['max_rel_err'] is not None else 0:.1e})")
            elif t["verdict"] == "differs":
                rel = t["max_rel_err"]
                cells.append(f"[red]differs[/] {rel:.2e}" if rel is not None else f"[red]differs[/] abs "
                             f"{t['max_abs_err']:.2e}")
            else:
                cells.append("[yellow]undefined[/]")
        table.add_row(name, *cells)
    console.print(table)
    if doc["claims"]:
        ct = Table(title="Claims of the paper")
        for col in ("id", "model", "holds", "measured"):
            ct.add_column(col)
        for c in doc["claims"]:
            h = {True: "[green]holds[/]", False: "[red]fails[/]", None: "[yellow]n/a[/]"}[c["holds"]]
            ct.add_row(c["id"], str(c.get("model", "reference")), h, str(c["measured"]))
        console.print(ct)
    for v, s in doc["summary"].items():
        console.print(f"{v}: {s['agrees']} agree, {s['differs']} differ, {s['undefined']} undefined")


def build_check_parser(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--params", help="parameter TOML file (default: the paper's values)")
    p.add_argument("--out", default="report", help="report directory (report.md, report.html, figures)")
    p.add_argument("--json", help="also write the JSON document here")
    p.add_argument("--friction", action=argparse.BooleanOptionalAction, default=False,
                   help="joint friction (Eqs. 28-30) in every model")
    p.add_argument("--samples", type=int, default=500, help="samples on the Eq. 31 circle (>= 10)")
    p.add_argument("--random", type=int, default=100, help="random workspace states added (>= 0)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--grid-step", type=float, default=0.05,
                   help="grid step of the workspace planes Z = 1.2, 1.3, 1.4 m, m (0.005..0.2)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_backend_option(p)
    return p


def run_check(args) -> int:
    from compare.cli import _backend, _load_params
    from urdf.errors import ParameterError

    if args.samples < 10:
        raise ParameterError(f"--samples = {args.samples}: must be >= 10")
    if args.random < 0:
        raise ParameterError(f"--random = {args.random}: must be >= 0")
    if not 0.005 <= args.grid_step <= 0.2:
        raise ParameterError(f"--grid-step = {args.grid_step} m: must lie in [0.005, 0.2]")
    backend = _backend(args)
    params = _load_params(args.params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        doc = run(params, samples=args.samples, random_n=args.random, seed=args.seed, friction=args.friction,
                  out_dir=Path(args.out), json_path=Path(args.json) if args.json else None,
                  progress=not args.no_progress and sys.stderr.isatty(), grid_step=args.grid_step,
                  backend=backend)
    print_summary(doc)
    print(f"report: {Path(args.out) / 'report.md'}, {Path(args.out) / 'report.html'}"
          + (f", {args.json}" if args.json else ""))
    exact = doc["summary"].get("exact", {})
    return 0 if exact.get("differs", 0) == 0 else 1
