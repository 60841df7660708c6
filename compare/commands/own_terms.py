"""``pkm-xval check --terms`` and ``pkm-xval states``: the commands of the own-terms workflow.

The contract (the :class:`~compare.own_terms.TermsSpec` of a mechanism, the states and
terms files, the term-by-term check, the root causes) is :mod:`compare.own_terms`; this
module reads the arguments, runs it, writes the reports and prints the summary.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from compare.own_terms import (
    STATE_ID,
    OwnTermsError,
    TermsSpec,
    check_terms,
    lowest_differing,
    read_states,
    read_terms,
    resolve_params,
    write_states,
)
from compare.provenance import version as _version
from compare.provenance import versions
from compare.registry import DEFAULT_RTOL, partial_note
from compare.tables import FORMATS, table_format
from compare.terminal import progress_bar, round_err, say, say_command
from urdf.files import missing_or_irregular


def run_own_check(spec: TermsSpec, terms_path, *, states_path=None, name: str | None = None, params=None,
                  friction: bool = False, out_dir: Path | None = None, json_path: Path | None = None,
                  progress: bool = False, own=None) -> dict:
    """Read a terms file, evaluate the reference at its states, compare; the JSON document.

    The document has the keys of the built-in check's (``terms``, ``summary``, ...; the
    studies, claims and attributions empty), ``lowest_differing`` and ``root_causes`` (per
    variant, as ``check``'s: one rule, :mod:`compare.rootcause`) and ``source``.
    """
    t0 = time.perf_counter()
    states = read_states(states_path, spec) if states_path is not None else None
    # own: values already in memory (check --terms FILE.py:function, compare.commands.terms_function)
    own = own if own is not None else read_terms(terms_path, spec, states=states, name=name)
    sources = ([(states.path, states.metadata)] if states is not None else []) + [(own.path, own.metadata)]
    params = resolve_params(spec, params, sources)
    keys = tuple(spec.term(n).term.key for n in own.supplied)
    st = own.states
    with progress_bar(progress, "reference (Pinocchio)", st.n) as step:
        ref = spec.reference(params, st.q, st.qd, st.qdd, friction=friction, keys=keys, progress=step)
    results = check_terms(own, ref, spec)
    roots = lowest_differing(results, {t.name: t.depends for t in spec.terms})
    by_term = {c.term: c for c in roots}
    rows = []
    for r in results:  # the root cause also in the note, so that every report format shows it
        d = r.to_dict()
        info = spec.term(r.term)  # the registry's meaning and Eq., the declared unit: the report's columns
        d.update(meaning=info.term.meaning, eq=info.term.eq, unit=info.unit)
        at = np.flatnonzero(st.state_id == r.peak_state) if r.peak_state is not None else ()
        d["peak_x"] = [float(v) for v in st.q[at[0]]] if len(at) else None
        d["peak_t"] = None
        c = by_term.get(r.term)
        if c is not None:
            tag = "lowest differing term" if c.lowest else f"after {', '.join(c.explained_by)} (differs too)"
            d["note"] = f"{d['note']}; {tag}" if d["note"] else tag
        rows.append(d)
    ids = st.state_id
    where = f"{own.path}" + (f" (states of {states.path})" if states is not None else "")
    doc: dict = {
        "schema_version": 2,
        "mechanism": spec.mechanism, "mechanism_name": spec.name, "friction": friction, "rtol": DEFAULT_RTOL,
        "states": {"n": int(st.n), "description": f"{st.n} states of {where}, {STATE_ID} "
                   f"{int(ids.min())}..{int(ids.max())}; peak_state is the {STATE_ID}"},
        "variant": own.name,
        "coordinates": [{"name": c.name, "unit": c.unit, "meaning": c.meaning} for c in spec.coordinates],
        "source": {"terms": str(own.path), "states": None if states is None else str(states.path),
                   "supplied": list(own.supplied)},
        "terms": rows,
        "lowest_differing": {own.name: [c.term for c in roots if c.lowest]},
        "root_causes": {own.name: {c.term: c.to_dict() for c in roots}},
        "diagnostics": [], "attribution": [], "attribution_F": [], "ablations": [], "claims": [],
        "parameters": params.to_dict(), "versions": {**versions(), "scipy": _version("scipy")},
    }
    counts = {"agrees": 0, "differs": 0, "undefined": 0}
    for r in results:
        counts[r.verdict] += 1
    doc["summary"] = {own.name: counts}
    doc["elapsed_s"] = round(time.perf_counter() - t0, 2)
    if out_dir is not None or json_path is not None:
        from compare.report import write_reports

        write_reports(doc, out_dir if out_dir is not None else json_path.parent, [], json_path)
    return doc


def print_own_summary(doc: dict, file=None) -> None:
    """Terminal summary of a terms check in the form of ``check``'s (one table style, the
    tolerance stated, :func:`compare.terminal.round_err` numbers, 80 columns): verdict and
    relative error per supplied term, the worst state, the root causes."""
    from rich import box
    from rich.console import Console
    from rich.table import Table as RichTable

    console = Console(file=file if file is not None else sys.stdout, width=80, highlight=False)
    name = doc["variant"]
    roots = doc["root_causes"][name]
    console.print(f"[bold]pkm-xval check --terms[/] {name}: {doc['states']['n']} states, friction "
                  f"{'on' if doc['friction'] else 'off'}, rtol {doc['rtol']:g}")
    table = RichTable(box=box.SIMPLE_HEAD, pad_edge=False, title="terms vs the reference (relative error)",
                      title_justify="left")
    for col in ("term", name, "at state_id", "root cause"):
        table.add_column(col)
    for t in doc["terms"]:
        rel = t["max_rel_err"]
        if t["verdict"] == "undefined":
            cell = "[yellow]undefined[/]"
        else:
            size = round_err(rel) if rel is not None else f"abs {round_err(t['max_abs_err'])}"
            cell = ("[green]agrees[/] " if t["verdict"] == "agrees" else "[red]differs[/] ") + size
        c = roots.get(t["term"])
        cause = "" if c is None else ("[bold]lowest[/]" if c["lowest"] else "after " + ", ".join(c["explained_by"]))
        table.add_row(t["term"], cell, "-" if t["peak_state"] is None else str(t["peak_state"]), cause)
    console.print(table)
    lowest = doc["lowest_differing"][name]
    if lowest:
        console.print(f"lowest differing: {', '.join(lowest)} (no compared term they are computed from differs: "
                      "the error enters there; see docs/own-terms.md)")
    for term, c in roots.items():
        if c["verdict"] == "differs" and c["explained_by"] and c["unchecked"]:
            console.print(f"{term}: computed also from {', '.join(c['unchecked'])}, not supplied, so not ruled out "
                          f"as the cause (besides {', '.join(c['explained_by'])})")
    undefined = [t["term"] for t in doc["terms"] if t["verdict"] == "undefined"]
    if undefined:
        console.print(f"undefined (NaN in every column at every state): {', '.join(undefined)}")
    partly = [f"{t['term']} {n}" for t in doc["terms"] for n in [partial_note(t)] if n]
    if partly:
        console.print(f"compared at part of the states (NaN in the file at the others): {'; '.join(partly)}")
    s = doc["summary"][name]
    console.print(f"{name}: {s['agrees']} agree, {s['differs']} differ, {s['undefined']} undefined")


def add_terms_options(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """``check --terms FILE [--states FILE] [--name NAME]`` (the values of one's own model)."""
    g = p.add_argument_group("your own model's values (docs/own-terms.md)")
    g.add_argument("--terms", metavar="FILE", help="check the term values in FILE (.csv, .parquet, .mat) instead "
                   "of the built-in variants")
    g.add_argument("--states", metavar="FILE", help="the states file the values were computed on "
                   "(from pkm-xval states); rows are matched by state_id")
    g.add_argument("--name", metavar="NAME", help="variant name in the report (default: the terms file's stem)")
    return p


def _spec_and_loader(args, spec):
    from compare.mechanisms.from_files.inputs import mechanism_of

    mech = mechanism_of(args)
    return spec or mech.terms_spec(), mech.load_params


def run_terms_check(args, spec: TermsSpec | None = None) -> int:
    """``pkm-xval check --terms``: 0 every supplied term agrees, 1 some term differs, 2 bad input."""
    spec, _load_params = _spec_and_loader(args, spec)
    if args.terms is None:
        raise OwnTermsError("--states and --name apply to --terms FILE only (the check of your own values)")
    if args.states is not None and not Path(args.states).is_file():
        raise OwnTermsError(f"--states {args.states!r}: {missing_or_irregular(args.states)}")
    params = _load_params(args.params) if args.params is not None else None
    own = None
    from compare.commands.terms_function import is_python_target, own_terms_from_function

    if is_python_target(args.terms):  # FILE.py[:function]: the user's trusted Python code
        own = own_terms_from_function(args.terms, spec, args.states,
                                      params if params is not None else spec.default_params())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        doc = run_own_check(spec, args.terms, states_path=args.states, name=args.name, params=params, own=own,
                            friction=args.friction, out_dir=Path(args.out),
                            json_path=Path(args.json) if args.json else None,
                            progress=not args.no_progress and sys.stderr.isatty())
    print_own_summary(doc)
    say(f"report: {Path(args.out) / 'report.md'}, {Path(args.out) / 'report.html'}"
        + (f", {args.json}" if args.json else ""))
    return 1 if doc["summary"][doc["variant"]]["differs"] else 0


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from exc


def build_states_parser(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Options of ``pkm-xval states``."""
    p.description = ("Write the states at which to evaluate your own model (state_id, task coordinates, rates "
                     "and accelerations, SI; mechanism parameters in the metadata); see docs/own-terms.md.")
    p.add_argument("--mechanism", default=None, metavar="NAME",
                   help="mechanism (default: the paper's 3ups_up; `pkm-xval mechanisms` lists them)")
    from compare.mechanisms.from_files.inputs import add_robot_option

    add_robot_option(p)
    g = p.add_argument_group("sampling (choose one)")
    g.add_argument("--trajectory", metavar="NAME", help="trajectory: circle (3UPS/UP, Eq. 31, one 5 s period); "
                   "other mechanisms: default")
    g.add_argument("--grid", action="store_true", help="workspace grid on Z planes (Eq. 34), at rest")
    g.add_argument("--random", type=_int, metavar="N", help="N random workspace states with velocities and "
                   "accelerations")
    g.add_argument("--samples", type=_int, default=100, metavar="N", help="trajectory instants (default 100)")
    g.add_argument("--planes", type=float, nargs="+", metavar="Z", help="grid: Z planes, m (default 1.3)")
    g.add_argument("--step", type=float, default=0.05, metavar="DX", help="grid spacing in X and Y, m "
                   "(default 0.05)")
    g.add_argument("--seed", type=_int, default=0, help="random seed (default 0)")
    o = p.add_argument_group("output")
    o.add_argument("--params", metavar="TOML", help="mechanism parameter file (default: the paper's values)")
    o.add_argument("--out", metavar="FILE", required=True, help=f"output file ({', '.join(FORMATS)})")
    return p


def run_states(args, spec: TermsSpec | None = None) -> int:
    """``pkm-xval states``: write the states file; 0 on success, 2 on bad input."""
    spec, _load_params = _spec_and_loader(args, spec)
    modes = [m for m, on in (("trajectory", args.trajectory is not None), ("grid", args.grid),
                             ("random", args.random is not None)) if on]
    if len(modes) != 1:
        raise OwnTermsError("choose exactly one sampling: --trajectory circle, --grid or --random N"
                            + (f" (got {' and '.join('--' + m for m in modes)})" if modes else ""))
    mode = modes[0]
    table_format(args.out)
    params = _load_params(args.params)
    options = {"trajectory": {"trajectory": args.trajectory, "samples": args.samples},
               "grid": {"planes": tuple(args.planes) if args.planes else None, "step": args.step},
               "random": {"n": args.random, "seed": args.seed}}[mode]
    q, qd, qdd, description = spec.sample(params, mode, **options)
    sampling = {"mode": mode, **{k: (list(v) if isinstance(v, tuple) else v) for k, v in options.items()}}
    path = write_states(args.out, spec, params, q, qd, qdd, description=description, sampling=sampling)
    cols = [STATE_ID] + [n for n, _, _ in spec.state_columns]
    units = sorted({u for _, u, _ in spec.state_columns}, key=lambda u: (len(u), u))
    say(f"wrote {path}: {len(q)} states, {description}")
    say(f"columns: {', '.join(cols)} (SI: {', '.join(units)}); metadata: parameters, units, term columns")
    say("next: evaluate your terms at these states, then run")
    robot = getattr(args, "robot", None)
    src = f"--robot {robot} " if robot is not None else ""  # the robot options must come along
    for opt in ("closures", "task", "home"):
        if getattr(args, opt, None) is not None:
            src += f"--{opt} {getattr(args, opt)} "
    for opt in ("actuated", "fastened"):
        if getattr(args, opt, ""):
            src += f"--{opt} {getattr(args, opt)} "
    say_command(f"pkm-xval check {src}--terms YOURS{Path(path).suffix} --states {path}")
    return 0
