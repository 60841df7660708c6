"""Command-line interface: ``pkm-xval {check,inverse,urdf,dataset,sensitivity}``.

Every subcommand returns an exit code; errors of the input (bad parameters,
unreachable poses, malformed files) print one line to stderr and return 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from collections.abc import Sequence

import numpy as np

from compare.check import build_check_parser, run_check
from compare.dataset import _ArgumentError, _Parser, build_dataset_parser, run_dataset
from compare.models import BACKENDS, add_backend_option
from compare.sensitivity import build_sensitivity_parser, run_sensitivity
from urdf.errors import PkmXvalError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
_COMMANDS = ("check", "inverse", "urdf", "dataset", "sensitivity")


def _load_params(path: str | None):
    from urdf.params import default_params, load_params

    if path is None:
        return default_params()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_params(path)


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (float, np.floating)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


def _backend(args) -> str:
    """The --backend of a command, checked before any work (one-line error if unusable)."""
    from pinmodel.compiled import check_backend

    return check_backend(getattr(args, "backend", "compiled"))


# ------------------------------------------------------------------ urdf
def _cmd_urdf(args) -> int:
    from urdf.generate import write_description

    paths = write_description(_load_params(args.params), args.out)
    for p in paths:
        print(p)
    return EXIT_OK


# ------------------------------------------------------------------ inverse
def inverse_one(model: str, params, pose, velocity, acceleration, friction: bool,
                backend: str = "compiled") -> dict:
    """One state through one model; the same JSON keys for every model (SI units).

    Keys: ``model``, ``F`` [N] (null if undefined), ``Mci`` 3x3 [kg], ``MCI`` [3],
    ``L`` [m], ``Ldot`` [m/s], ``Lddot`` [m/s^2], ``F_a`` 3x3 [N] (force of leg i on
    the platform, {B}), ``diagnostics`` (list of strings).
    """
    from compare.models import inverse_outputs

    r, v, a = (np.asarray(x, float)[None] for x in (pose, velocity, acceleration))
    res = inverse_outputs(model, params, r, v, a, friction=friction, backend=backend)
    return {k: (v if k in ("model", "diagnostics") else v[0]) for k, v in res.items()}


def _cmd_inverse(args) -> int:
    params = _load_params(args.params)
    out = inverse_one(args.model, params, args.pose, args.velocity, args.acceleration, args.friction,
                      backend=_backend(args) if args.model == "reference" else args.backend)
    out = _jsonable(out)
    if args.json:
        print(json.dumps(out))
    else:
        F = out["F"]
        print(f"model: {out['model']}")
        print("L [m]:  " + "  ".join(f"{x:.6f}" for x in out["L"]))
        print("F [N]:  " + ("undefined" if F is None else "  ".join(f"{x:.3f}" for x in F)))
        print("MCI:    " + "  ".join("undefined" if x is None else f"{x:.4f}" for x in out["MCI"]))
        for d in out["diagnostics"]:
            print(f"note: {d}")
    return EXIT_OK


# ------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    """The ``pkm-xval`` argument parser (testable without running anything)."""
    # _Parser raises instead of printing the usage text: main() prints one line
    parser = _Parser(
        prog="pkm-xval",
        description="Cross-validate explicit dynamic models of the 3UPS/UP parallel manipulator "
        "against an exact Pinocchio loop-closure reference.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("urdf", help="write the URDF of the open tree and its loop-closure file")
    p.add_argument("--params", help="parameter TOML file (default: the paper's values)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0],
                   help="accepted by every command; urdf evaluates no model, so it has no effect here")
    p.set_defaults(func=_cmd_urdf)

    p = sub.add_parser("inverse", help="inverse dynamics of one state (SI in and out)")
    p.add_argument("--pose", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                   help="platform position r_A in {B}, m")
    p.add_argument("--velocity", nargs=3, type=float, default=[0.0, 0.0, 0.0], metavar=("VX", "VY", "VZ"),
                   help="platform velocity v_A in {B}, m/s")
    p.add_argument("--acceleration", nargs=3, type=float, default=[0.0, 0.0, 0.0],
                   metavar=("AX", "AY", "AZ"), help="platform acceleration in {B}, m/s^2")
    p.add_argument("--friction", action=argparse.BooleanOptionalAction, default=False,
                   help="joint friction (Eqs. 28-30)")
    p.add_argument("--model", choices=("reference", "exact", "published"), default="reference")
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pkm-xval`` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        words = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")]
        cmd = f" {words[0]}" if words and words[0] in _COMMANDS else ""
        print(f"pkm-xval{cmd}: error: {exc} (see pkm-xval{cmd} --help)", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version exit 0
        return int(exc.code or 0)
    try:
        return int(args.func(args))
    except PkmXvalError as exc:
        print(f"pkm-xval {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"pkm-xval {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"pkm-xval {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as exc:  # noqa: BLE001 - a defect of ours: one line, not a traceback
        print(f"pkm-xval {args.command}: internal error: {type(exc).__name__}: {exc} "
              "(a bug in pkm-xval; please report it with the command line)", file=sys.stderr)
        return EXIT_FAIL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
