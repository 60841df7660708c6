"""``pkm-xval sensitivity``: the parser and the run, one for every mechanism.

The generic options (:data:`GENERIC_OPTIONS`) apply to every mechanism; the options a
mechanism declares (:class:`compare.mechanisms.sensitivity.SensitivityOption`, e.g. the
paper's grid plane and pose) are added to the parser for the installed mechanisms that
declare them, and refused in one line, naming the mechanism and the options it has, for
any other. Everything is checked before any work; the table goes to ``--out`` (never
over an existing file) or stdout (at a terminal: the table of
:func:`compare.sensitivity.output.print_table`), and ``--plot`` writes the tornado plot.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from compare.dataset import _ArgumentError, _error, _Parser, _unexpected
from compare.inputs import mechanism_metres_hint, nonfinite_keys, overflow_error, quiet_numerics
from compare.models import add_backend_option
from compare.sensitivity.output import format_table, print_table, tornado_plot
from compare.sensitivity.parameters import SensitivityError, parameter_names
from compare.sensitivity.table import check_rel_steps, sensitivity_table
from compare.terminal import plural, progress_bar, say
from urdf.errors import PkmXvalError, PoseError
from urdf.files import refuse_existing, write_new

_PROG = "pkm-xval sensitivity"
MAX_SAMPLES = 1_000_000  # trajectory samples: each is solved and evaluated about 4 times per parameter
GENERIC_OPTIONS = ("--params", "--only", "--circle-samples", "--rel-steps", "--step-tol", "--check", "--format",
                   "--out", "--plot", "--top", "--quiet", "--backend")


def _declared() -> dict[str, tuple[object, list[str]]]:
    """flag -> (the option as first declared, the installed mechanisms declaring it); and
    ``--friction`` for those whose declaration allows it."""
    from compare.mechanisms import available

    out: dict[str, tuple[object, list[str]]] = {}
    for m in available().values():
        s = m.sensitivity_setup()
        for o in s.options:
            out.setdefault(o.flag, (o, []))[1].append(m.name)
        if s.friction:
            out.setdefault("--friction", (None, []))[1].append(m.name)
    return out


def build_sensitivity_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``sensitivity`` options to ``parser``: the generic ones and those the installed
    mechanisms declare."""
    parser.description = (parser.description or "") + (
        "Normalised sensitivities S = (dy/dp)(p/y) of peak driving forces along a trajectory, the mean MCI over "
        "a set of states, and F and M_CI at a state, to every declared parameter of a mechanism.")
    parser.add_argument("--mechanism", default=None, metavar="NAME",
                        help="mechanism (default: the registry's default; `pkm-xval mechanisms` lists them)")
    from compare.mechanisms.from_files.inputs import add_robot_option

    add_robot_option(parser)  # --robot PATH: every link's inertial parameters and the armature
    parser.add_argument("--params", metavar="TOML", help="mechanism parameter file (default: its defaults)")
    parser.add_argument("--circle-samples", type=int, default=100,
                        help="samples of the trajectory for peak |F| (default 100)")
    parser.add_argument("--only", metavar="LIST",
                        help="comma list of parameters (default: all the mechanism declares; an unknown name is "
                        "refused with the list)")
    parser.add_argument("--rel-steps", type=float, nargs=2, metavar=("H1", "H2"), default=[1e-3, 1e-4],
                        help="relative difference steps, H1 > H2 (default 1e-3 1e-4)")
    parser.add_argument("--step-tol", type=float, default=1e-3, help="flag threshold of the step check (default 1e-3)")
    parser.add_argument("--check", action="store_true",
                        help="also differentiate inertial parameters by central differences and compare")
    parser.add_argument("--format", choices=("md", "csv", "json"), default=None,
                        help="table format (default: from --out suffix, else md)")
    parser.add_argument("--out", metavar="FILE", help="write the table here (default, or -: stdout)")
    parser.add_argument("--plot", metavar="PNG", help="write a tornado plot (PNG)")
    parser.add_argument("--top", type=int, default=10, help="parameters per tornado panel (default 10)")
    parser.add_argument("--quiet", action="store_true", help="no progress messages")
    add_backend_option(parser)
    # None: not given, so that a mechanism that does not declare an option refuses it
    declared = parser.add_argument_group("options a mechanism declares (Mechanism.sensitivity_setup)")
    for flag, (o, who) in _declared().items():
        only = f"{', '.join(who)} only"
        if o is None:
            declared.add_argument(flag, action=argparse.BooleanOptionalAction, default=None,
                                help=f"friction on (then every parameter by differences; default off; {only})")
            continue
        default = o.default if isinstance(o.default, str) else f"{o.default:g} {o.unit}"
        declared.add_argument(flag, type=float, default=None, dest=o.name, nargs=None if o.nargs == 1 else o.nargs,
                            metavar=o.metavar, help=f"{o.help}, {o.unit} (default {default}; {only})")
    return parser


def _given(args: argparse.Namespace) -> dict[str, object]:
    """flag -> value of the declared options given on the command line."""
    out = {flag: getattr(args, o.name, None) for flag, (o, _) in _declared().items() if o is not None}
    out = {k: v for k, v in out.items() if v is not None}
    if getattr(args, "friction", None):
        out["--friction"] = True
    return out


def declared_values(args: argparse.Namespace, mech, setup) -> dict[str, object]:
    """The values of the options ``mech`` declares (None where not given), each checked; an
    option it does not declare is refused naming the mechanism and the options it has."""
    mine = {o.flag for o in setup.options} | ({"--friction"} if setup.friction else set())
    for flag in _given(args):
        if flag not in mine:
            who = _declared().get(flag, (None, []))[1]
            only = ", ".join(who) or "no installed mechanism"
            raise SensitivityError(
                f"sensitivity --mechanism {mech.name} does not support {flag} (only {only} "
                f"do{'es' if len(who) == 1 else ''}); it supports " + ", ".join(GENERIC_OPTIONS + tuple(sorted(mine))))
    values = {}
    for o in setup.options:
        v = getattr(args, o.name, None)
        if v is not None:
            vs = [v] if o.nargs == 1 else list(v)
            if not all(math.isfinite(x) for x in vs):
                raise SensitivityError(f"{o.flag}: components must be finite" if o.nargs > 1
                                       else f"{o.flag} {v}: must be finite")
            if o.positive and not all(x > 0 for x in vs):
                raise SensitivityError(f"{o.flag} {v}: must be > 0")
        values[o.name] = v
    return values


def _names(only: str | None) -> tuple[str, ...] | None:
    """The --only list (None: all), refusing an empty list and a name listed twice."""
    if only is None:
        return None
    names = tuple(n.strip() for n in only.split(",") if n.strip())
    if not names:
        raise SensitivityError(f"--only {only!r}: no parameter named")
    twice = [n for i, n in enumerate(names) if n in names[:i]]
    if twice:
        raise SensitivityError(f"--only {only!r}: {twice[0]} is listed twice")
    return names


def _format(args: argparse.Namespace) -> str:
    if args.format is not None:
        return args.format
    suffix = Path(args.out).suffix.lower().lstrip(".") if args.out else ""
    return {"csv": "csv", "json": "json"}.get(suffix, "md")


def _check_targets(args: argparse.Namespace) -> None:
    """--out and --plot: an existing directory, no existing file (never overwritten), two
    different files, a plot format the figure can be written in."""
    plot = getattr(args, "plot", None)
    for target, option in ((args.out, "--out"), (plot, "--plot")):
        if target is None:
            continue
        if not str(target).strip():
            raise SensitivityError(f"{option} {target!r}: empty file name")
        parent = Path(target).resolve().parent
        if not parent.is_dir():
            raise SensitivityError(f"{target!r}: directory {str(parent)!r} does not exist")
        refuse_existing([target], option)
    if plot is not None:
        if args.out is not None and Path(args.out).resolve() == Path(plot).resolve():
            raise SensitivityError(f"--out and --plot name the same file {plot!r}")
        from matplotlib.backend_bases import FigureCanvasBase  # what savefig writes

        suffix = Path(plot).suffix.lstrip(".").lower() or "png"
        formats = sorted(FigureCanvasBase.get_supported_filetypes())
        if suffix not in formats:
            raise SensitivityError(f"--plot {plot!r}: format {suffix!r} not supported; "
                                   f"use a name ending in one of {', '.join('.' + f for f in formats)}")


def check_point_state(mech, params, st, friction: bool, backend: str) -> None:
    """A point state that is an input (``st.point_options``) through the reference once: a
    state outside the workspace (with the metres hint) or an overflow is bad input before
    any differentiation."""
    if st.point_options is None:
        return
    p = st.point
    x_opt, v_opt, a_opt = st.point_options

    def at(v, a):
        b = mech.inverse("reference", params, p.x, [v], [a], friction=friction, backend=backend)
        return {k: np.asarray(val, dtype=float).tolist() for k, val in b.values.items()}

    try:
        out = at(p.xdot[0].tolist(), p.xddot[0].tolist())
    except PoseError as exc:
        raise PoseError(f"{x_opt} {' '.join(f'{x:g}' for x in p.x[0])}: {exc}"
                        + mechanism_metres_hint(mech, params, p.x[0])) from exc
    bad = nonfinite_keys(out)
    if bad:
        raise overflow_error(at, p.xdot[0].tolist(), p.xddot[0].tolist(), bad, names=(v_opt, a_opt))


def _emit(args: argparse.Namespace, result: dict, fmt: str) -> None:
    """The table to ``--out`` (or stdout: at a terminal, without --format, a table that fits its
    width; elsewhere the ``fmt`` text), the ``--plot``, and the closing line on stderr."""
    text = format_table(result, fmt)
    written = write_new(args.out, text) if args.out else None
    if written is None:
        if fmt == "md" and args.format is None and sys.stdout.isatty():
            print_table(result)
        else:
            sys.stdout.write(text)
    if args.plot:
        try:
            tornado_plot(result, args.plot, top=args.top)
        except BaseException:  # interrupted or failed: no half of the run's output is left
            if written is not None:
                written.unlink(missing_ok=True)  # the file this run created a moment ago
            raise
    if not args.quiet:
        nflag = sum(r["flag"] for r in result["rows"])
        say(f"{len(result['rows'])} sensitivities of {result['mechanism']} in {result['seconds']:.1f} s; "
            f"{nflag} flagged (step tolerance {result['step_tol']:g})"
            + (f"; table {args.out}" if args.out else "") + (f"; plot {args.plot}" if args.plot else ""), sys.stderr)


def run_sensitivity(args: argparse.Namespace) -> int:
    """Run ``pkm-xval sensitivity`` with parsed arguments; 0 on success, 2 on an input error."""
    t0 = time.perf_counter()
    try:
        from compare.mechanisms.from_files.inputs import mechanism_of

        mech = mechanism_of(args)  # --mechanism NAME or --robot PATH
        if mech.idle_rate_columns:  # the routes solve [S^T J_c^T] [F; lambda] = tau: square only without idle DOFs
            cols = mech.idle_rate_columns
            idle = ", ".join(n for n, _, _ in cols)
            raise SensitivityError(f"{mech.name}: {plural(len(cols), 'idle DOF')} (rates {idle}); the "
                                   "sensitivity routes need every DOF driven or closed, so robots with idle DOFs "
                                   "are not supported yet (describe, inverse, states, check --terms and dataset "
                                   "are)")
        if args.out == "-":  # the usual name of standard output
            args.out = None
        _check_targets(args)  # before the minutes of computing
        if args.circle_samples < 1:
            raise SensitivityError(f"--circle-samples {args.circle_samples}: must be >= 1")
        if args.circle_samples > MAX_SAMPLES:
            raise SensitivityError(f"--circle-samples {args.circle_samples}: at most {MAX_SAMPLES}")
        if not (math.isfinite(args.step_tol) and args.step_tol > 0):
            raise SensitivityError(f"--step-tol {args.step_tol:g}: must be > 0")
        if args.top < 1:
            raise SensitivityError(f"--top {args.top}: must be >= 1")
        check_rel_steps(args.rel_steps)
        from pinmodel.compiled import check_backend

        backend = check_backend(args.backend)
        setup = mech.sensitivity_setup()
        values = declared_values(args, mech, setup)
        friction = bool(getattr(args, "friction", None))
        names = _names(args.only)
        params = mech.load_params(args.params)
        from compare.sensitivity.parameters import selected

        total = len(selected(mech, parameter_names(params, setup)[0], names))  # before any work
        fmt = _format(args)
        st = setup.states(mech, params, values, mech.dynamics(params), args.circle_samples, backend)
        check_point_state(mech, params, st, friction, backend)
        with progress_bar(not args.quiet and sys.stderr.isatty(), "parameters", total) as advance:
            result = sensitivity_table(mech, params, names=names, circle_samples=args.circle_samples,
                                       friction=friction, rel_steps=tuple(args.rel_steps), step_tol=args.step_tol,
                                       check=args.check, backend=backend, states=st,
                                       progress=None if advance is None else lambda _name: advance())
        result["seconds"] = time.perf_counter() - t0  # the declared states' computation included
        _emit(args, result, fmt)
        return 0
    except PkmXvalError as exc:
        return _error(exc, _PROG)
    except OSError as exc:
        return _error(f"{exc.strerror or exc}: {exc.filename or ''}".strip(": "), _PROG)
    except KeyboardInterrupt:
        print(f"{_PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - never a traceback: one line, exit 2
        return _error(_unexpected(exc), _PROG)


def sensitivity_main(argv: list[str] | None = None) -> int:
    """Entry point of ``pkm-xval sensitivity`` (own parser); returns the exit code."""
    parser = build_sensitivity_parser(_Parser(prog=_PROG))
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        return _error(exc, _PROG)
    except SystemExit as exc:
        return int(exc.code or 0)
    with quiet_numerics():
        return run_sensitivity(args)
