"""Command-line interface: ``pkm-xval {check,inverse,urdf,dataset,sensitivity}``.

Every subcommand returns an exit code; errors of the input (bad parameters,
unreachable poses, malformed files) print one line to stderr and return 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Sequence

from compare.check import build_check_parser, run_check
from compare.dataset import _ArgumentError, _Parser, build_dataset_parser, run_dataset
from compare.inputs import quiet_numerics
from compare.models import BACKENDS, add_backend_option, backend_of
from compare.sensitivity import build_sensitivity_parser, run_sensitivity
from compare.terminal import say
from urdf.errors import PkmXvalError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
_COMMANDS = ("check", "inverse", "urdf", "dataset", "sensitivity", "mechanisms", "states", "describe")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _mechanism(args):
    from compare.mechanisms.from_files.inputs import mechanism_of

    return mechanism_of(args)


def _add_mechanism(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mechanism", default=None, metavar="NAME",
                   help="mechanism (default: the paper's; `pkm-xval mechanisms` lists them)")
    from compare.mechanisms.from_files.inputs import add_robot_option

    add_robot_option(p)


# ------------------------------------------------------------------ mechanisms
def _cmd_mechanisms(args) -> int:
    from compare.mechanisms import available, broken

    mechs = available()
    if args.robot is not None and args.terms is None:
        args.terms = ""  # a robot's listing is its terms
    if args.terms is not None:
        from compare.mechanisms.from_files.inputs import mechanism_of
        from compare.own_terms import describe_columns

        args.mechanism = args.terms or None  # `--terms --robot PATH`: the robot's
        m = mechanism_of(args)
        d = m.describe()
        if args.json:
            print(json.dumps(d["terms"]))
            return EXIT_OK
        say(describe_columns(m.terms_spec()))
        return EXIT_OK
    if args.json:
        print(json.dumps({"mechanisms": [m.describe() for m in mechs.values()], "broken": broken()}))
        return EXIT_OK
    for m in mechs.values():
        coords = ", ".join(f"{c.name} [{c.unit}]" for c in m.coordinates)
        say(f"{m.name}: {m.title}")
        if m.citation:
            say(f"  citation:    {m.citation}")
        say(f"  coordinates: {coords}")
        say(f"  variants:    {', '.join(m.variants) or '-'}")
        say(f"  terms:       {', '.join(t.name for t in m.terms)}")
    for name, why in broken().items():
        say(f"{name}: cannot be loaded ({why})")
    return EXIT_OK


_backend = backend_of  # its old name (the check of every command's --backend)


# ------------------------------------------------------------------ urdf
def _cmd_urdf(args) -> int:
    from urdf.files import require_directory

    mech = _mechanism(args)
    require_directory(args.out)
    paths = mech.write_description(mech.load_params(args.params), args.out)
    for p in paths:
        print(p)
    return EXIT_OK


# ------------------------------------------------------------------ inverse
def _cmd_inverse(args) -> int:
    from compare.commands.inverse import run_inverse

    return run_inverse(args, _mechanism(args))


# ------------------------------------------------------------------ parser
def _version() -> str:
    """The installed distribution's version (``pyproject.toml``), or "unknown" when the
    packages run from a source tree that was never installed."""
    from importlib import metadata

    try:
        return metadata.version("pkm-xval")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The ``pkm-xval`` argument parser (testable without running anything)."""
    # _Parser raises instead of printing the usage text: main() prints one line
    parser = _Parser(
        prog="pkm-xval",
        description="Cross-validate explicit dynamic models of the 3UPS/UP parallel manipulator "
        "against an exact Pinocchio loop-closure reference.",
    )
    parser.add_argument("--version", action="version", version=f"pkm-xval {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("mechanisms", help="list the installed mechanisms (coordinates, variants, terms)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--terms", metavar="NAME", nargs="?", const="",
                   help="list the terms of mechanism NAME (name, units, meaning, Eq.); with --robot PATH: the robot's")
    from compare.mechanisms.from_files.inputs import add_robot_option

    add_robot_option(p)
    p.set_defaults(func=_cmd_mechanisms)

    p = sub.add_parser("urdf", help="write the URDF of the open tree and its loop-closure file")
    _add_mechanism(p)
    p.add_argument("--params", help="parameter TOML file (default: the paper's values)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0],
                   help="accepted by every command; urdf evaluates no model, so it has no effect here")
    p.set_defaults(func=_cmd_urdf)

    p = sub.add_parser("inverse", help="inverse dynamics of one state (SI in and out)")
    _add_mechanism(p)
    p.add_argument("--pose", nargs="+", type=float, required=True, metavar="X",
                   help="task coordinates (3UPS/UP: platform position r_A = X Y Z in {B}, m; "
                   "other mechanisms: `pkm-xval mechanisms`)")
    p.add_argument("--velocity", nargs="+", type=float, default=None, metavar="V",
                   help="their rates (3UPS/UP: v_A in {B}, m/s; default 0)")
    p.add_argument("--acceleration", nargs="+", type=float, default=None, metavar="A",
                   help="their accelerations (3UPS/UP: m/s^2; default 0)")
    p.add_argument("--friction", action=argparse.BooleanOptionalAction, default=False,
                   help="joint friction (Eqs. 28-30)")
    p.add_argument("--model", default="reference",
                   help="reference or one of the mechanism's explicit variants (3UPS/UP: exact, published)")
    p.add_argument("--params", help="parameter TOML file (default: the paper's values)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_backend_option(p)
    p.set_defaults(func=_cmd_inverse)

    p = sub.add_parser("check", help="term-by-term cross-check and report (the main job)")
    build_check_parser(p)
    p.set_defaults(func=run_check)
    p = sub.add_parser("dataset", help="generate a reference dataset (Parquet)")
    build_dataset_parser(p)
    p.set_defaults(func=run_dataset)
    p = sub.add_parser("sensitivity", help="normalised parameter sensitivities")
    build_sensitivity_parser(p)
    p.set_defaults(func=run_sensitivity)
    from compare.commands.own_terms import build_states_parser, run_states

    p = sub.add_parser("states", help="write states to evaluate your own model on (docs/own-terms.md)")
    build_states_parser(p)
    p.set_defaults(func=run_states)
    from compare.commands.describe import build_describe_parser, run_describe

    p = sub.add_parser("describe", help="what a robot's own files describe (docs/robots-from-files.md)")
    build_describe_parser(p)
    p.set_defaults(func=run_describe)
    return parser


EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a reader that stopped early


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush of a closed pipe
    raises nothing more."""
    import os

    with contextlib.suppress(OSError, ValueError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _rich_broken_pipe_raises() -> None:
    """rich exits with status 1 when stdout's reader goes away (Console.on_broken_pipe), which
    for ``check`` would read as "a term differs"; make it raise BrokenPipeError instead."""
    from rich.console import Console

    def on_broken_pipe(self) -> None:
        if not self.quiet:
            raise BrokenPipeError

    Console.on_broken_pipe = on_broken_pipe


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pkm-xval`` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        words = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")]
        cmd = f" {words[0]}" if words and words[0] in _COMMANDS else ""
        say(f"pkm-xval{cmd}: error: {exc} (see pkm-xval{cmd} --help)", sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version exit 0
        return int(exc.code or 0)
    _rich_broken_pipe_raises()
    try:
        with quiet_numerics():
            return int(args.func(args))
    except BrokenPipeError:  # `pkm-xval check ... | head`: not a verdict (1 means "differs")
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except PkmXvalError as exc:
        say(f"pkm-xval {args.command}: error: {_one_line(exc)}", sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"pkm-xval {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        say(f"pkm-xval {args.command}: error: {_one_line(exc)}", sys.stderr)
        return EXIT_USAGE
    except Exception as exc:  # noqa: BLE001 - a defect of ours: one line, not a traceback
        say(f"pkm-xval {args.command}: internal error: {type(exc).__name__}: {_one_line(exc)} "
            "(a bug in pkm-xval; please report it with the command line)", sys.stderr)
        return EXIT_FAIL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
