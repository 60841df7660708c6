"""``pkm-xval dataset``: the parser (the sampling options the installed mechanisms declare) and
the run (one line on stderr and exit 2 for any error, never a traceback)."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from compare.dataset.checksum import CHECKSUM_ALGORITHM, read_metadata
from compare.dataset.plan import DEFAULT_CHUNK, config_from_args, declared
from compare.dataset.run import generate
from compare.dataset.storage import work_dir
from compare.dataset.verify import verify_file
from compare.dataset_errors import DatasetError
from compare.mechanisms.sampling import GENERIC_SAMPLINGS
from compare.models import add_backend_option
from compare.terminal import plural, say
from urdf.errors import PkmXvalError, did_you_mean
from urdf.files import missing_or_irregular


class _ArgumentError(Exception):
    pass


#: what argparse must read as a (negative) number, not as an option: -1, -.5, -4.6e-17, -1E+3, -inf, -nan
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors, and negative numbers in any notation taken as values
    (argparse's own pattern misses -4.6e-17, which then reads as an unknown option)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):  # one-line message instead of usage + exit
        # argparse names the choices but not the one meant: add the closest (every choice
        # option of every command, the subcommand itself included)
        m = _INVALID_CHOICE.fullmatch(message)
        if m:
            message += did_you_mean(m["value"], [c.strip().strip("'") for c in m["choices"].split(",")])
        raise _ArgumentError(message)


_INVALID_CHOICE = re.compile(r"argument [^:]+: invalid choice: '(?P<value>[^']*)' \(choose from (?P<choices>.*)\)")


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from exc


def build_dataset_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``dataset`` options to ``parser`` (a top-level parser or a subcommand's). The
    sampling options are those the installed mechanisms' samplings declare, each with the
    mechanisms that take it."""
    parser.description = (parser.description or "") + (
        "Reference datasets (Parquet) of a mechanism: its trajectory, random states, or a sampling "
        "the mechanism declares; see docs/datasets.md.")
    parser.add_argument("--mechanism", default=None, metavar="NAME",
                        help="mechanism (default: the registry's; `pkm-xval mechanisms` lists them); "
                        "columns from its declared coordinates and terms")
    from compare.mechanisms.from_files.inputs import add_robot_option

    add_robot_option(parser)
    modes, options = declared()
    g = parser.add_argument_group("sampling (choose one)")
    generic = {s.mode: s.mode_option for s in GENERIC_SAMPLINGS}
    for mode, (o, mechs) in modes.items():
        o = generic.get(mode, o)  # a mode every mechanism has: its generic help
        g.add_argument(o.flag, dest=mode, default=None, **{**o.kwargs, "help": _declared_help(o, mechs, modes)
                                                           + _trajectory_names(mode)})
    for dest, (o, mechs) in options.items():
        g.add_argument(o.flag, dest=dest, default=None, **{**o.kwargs, "help": _declared_help(o, mechs, modes)})
    g.add_argument("--seed", type=_int, default=0, help="random seed (default 0; where the rows are random)")
    m = parser.add_argument_group("models and output")
    m.add_argument("--params", metavar="TOML", help="mechanism parameter file (default: the mechanism's values)")
    m.add_argument("--models", metavar="LIST", default="",
                   help="also evaluate explicit variants of the mechanism, comma list (`pkm-xval mechanisms`)")
    m.add_argument("--friction", action=argparse.BooleanOptionalAction, default=False,
                   help="joint friction in every model (default off)")
    m.add_argument("--out", metavar="FILE", help="output Parquet file")
    m.add_argument("--verify", metavar="FILE", help="only recompute and check the checksum of FILE")
    x = parser.add_argument_group("execution")
    x.add_argument("--chunk-size", type=_int, default=DEFAULT_CHUNK,
                   help=f"samples per chunk / part file (default {DEFAULT_CHUNK}); "
                        "part of the resume identity")
    x.add_argument("--workers", type=_int, default=1, help="local worker processes (default 1)")
    x.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the chunks on this Dask distributed scheduler (trusted code execution: results "
                        "are unpickled; connect only to your own)")
    x.add_argument("--worker-timeout", type=float, default=60.0, metavar="S",
                   help="--scheduler: give up after S seconds without a worker (default 60)")
    x.add_argument("--quiet", action="store_true", help="no progress bar and no messages")
    x.add_argument("--no-progress", action="store_true", help="no progress bar (the messages and the "
                   "closing 'wrote ...' line stay, as with check --no-progress)")
    add_backend_option(x)
    return parser


def _trajectory_names(mode: str) -> str:
    """``; NAME: default, circle [3ups_up]``: the trajectory names and who declares them."""
    if mode != "trajectory":
        return ""
    from compare.mechanisms import available

    names: dict[str, list[str]] = {}
    for mech in available().values():
        for s in mech.dataset_samplings():
            for n in getattr(s, "names", ()):
                names.setdefault(n, []).append(mech.name)
    every = set(available())
    return "; NAME: " + ", ".join(n + ("" if set(m) >= every else f" [{', '.join(m)}]") for n, m in names.items())


def _declared_help(o, mechs: list[str], modes: dict) -> str:
    """The option's help and who declares it (unless every installed mechanism does)."""
    every = {n for _, (_, names) in modes.items() for n in names}
    who = "" if set(mechs) >= every else f" [{', '.join(mechs)}]"
    return o.kwargs.get("help", "") + who


def _error(msg, prog: str = "pkm-xval dataset") -> int:
    """Print ``prog: error: msg`` on stderr (one line; at a terminal, folded to its width);
    return exit status 2."""
    say(f"{prog}: error: {' '.join(str(msg).split())}", sys.stderr)
    return 2


def _unexpected(exc: BaseException, hint: str = "") -> str:
    return f"unexpected {type(exc).__name__}: {exc or '(no message)'}{hint}"


def run_dataset(args: argparse.Namespace) -> int:
    """Run ``pkm-xval dataset`` with parsed arguments; 0 on success, 1 on a checksum mismatch
    (--verify), 2 on any error (one line on stderr, never a traceback), 130 on Ctrl-C."""
    cfg = None

    def resume() -> str:
        # only while a work directory is left: a failed run that finished no chunk removes its own
        if cfg is None or not work_dir(cfg.out).is_dir():
            return ""
        return f"; finished chunks are kept in {str(work_dir(cfg.out))!r}: run the same command again to resume"

    try:
        if getattr(args, "verify", None):
            if not Path(args.verify).is_file():
                raise DatasetError(f"--verify {args.verify!r}: {missing_or_irregular(args.verify)}")
            ok, stored, computed = verify_file(args.verify)
            md = read_metadata(args.verify)
            ck = md.get("checksum") if isinstance(md.get("checksum"), dict) else {}
            algorithm = ck.get("algorithm", CHECKSUM_ALGORITHM)
            if ok:
                say(f"{args.verify}: checksum OK ({algorithm} {computed}; schema_version "
                    f"{md.get('schema_version', 1)})")
                return 0
            say(f"{args.verify}: checksum MISMATCH (stored {stored or 'none'}, computed {computed})", sys.stderr)
            return 1
        cfg = config_from_args(args)
        show = not (args.quiet or args.no_progress) and sys.stderr.isatty()
        meta = generate(cfg, workers=args.workers, scheduler=args.scheduler, progress=show,
                        worker_timeout=args.worker_timeout,
                        note=None if args.quiet else (lambda line: say(line, sys.stderr)))
        if not args.quiet:
            st = meta["stats"]
            skipped = ", ".join(f"{k} {v}" for k, v in st["skipped"].items()) or "none"
            say(f"wrote {cfg.out}: {plural(st['rows'], 'row')} ({plural(st['chunks'], 'chunk')}; "
                f"skipped/rejected: {skipped}); "
                f"checksum {meta['checksum']['value'][:16]}...")
        return 0
    except PkmXvalError as exc:
        return _error(exc)
    except OSError as exc:
        return _error(f"{exc.strerror or exc}: {exc.filename or ''}".strip(": "))
    except KeyboardInterrupt:
        say("pkm-xval dataset: interrupted; run the same command again to resume", sys.stderr)
        return 130
    except MemoryError:
        if resume():  # the chunk size is part of the resume identity: only fewer workers resume
            return _error(f"out of memory{resume()} with fewer --workers (a smaller --chunk-size needs the work "
                          "directory removed first)")
        return _error("out of memory: run again with a smaller --chunk-size or fewer --workers")
    except Exception as exc:  # noqa: BLE001 - never a traceback: one line, exit 2
        return _error(_unexpected(exc, resume()))


def dataset_main(argv: list[str] | None = None) -> int:
    """Entry point of ``pkm-xval dataset`` (own parser); returns the exit code."""
    parser = build_dataset_parser(_Parser(prog="pkm-xval dataset"))
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        return _error(exc)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    from compare.inputs import quiet_numerics

    with quiet_numerics():
        return run_dataset(args)
