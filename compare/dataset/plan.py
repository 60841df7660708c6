"""The plan of a dataset run: the configuration validated from the arguments, before anything
is written.

The sampling options are those the installed mechanisms' samplings declare
(:meth:`Mechanism.dataset_samplings`, :mod:`compare.mechanisms.sampling`); an option is
accepted only by a sampling that declares it, and refused in one line naming the
mechanism and what it declares otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import stat
import sys
from pathlib import Path
from typing import Any

import numpy as np

from compare.dataset.checksum import FORMAT
from compare.dataset.chunk import sampling_of
from compare.dataset.columns import SCHEMA_VERSION, column_names, term_shapes
from compare.dataset_errors import DatasetError, check_models_once

DEFAULT_CHUNK = 2000


@dataclasses.dataclass(frozen=True)
class DatasetConfig:
    """Everything that determines the content of a dataset file."""

    params: Any
    sampling: dict  # the plan of the sampling (compare.mechanisms.sampling.Sampling.plan)
    friction: bool
    models: tuple
    chunk_size: int
    out: Path
    mechanism: str | None = None  # None: the registry's default (or the robot of ``robot``)
    backend: str = "compiled"  # the reference's (rows agree to rounding, not bit for bit)
    robot: tuple = ()  # --robot PATH and its options (compare.mechanisms.from_files.inputs.robot_options)

    def mech(self):
        """The mechanism (built once per configuration: a robot's files are read once)."""
        cached = self.__dict__.get("_mech")
        if cached is None:
            from compare.mechanisms.from_files.inputs import mechanism_from_options

            cached = mechanism_from_options(None if self.robot else self.mechanism, self.robot)
            object.__setattr__(self, "_mech", cached)  # frozen: a cache, not a field
        return cached

    def sampler(self):
        return sampling_of(self.mech(), self.sampling["mode"])

    @property
    def timed(self) -> bool:
        return self.sampler().timed

    def column_names(self) -> list[str]:
        return column_names(self.mech(), self.timed, self.models, self.params)

    def params_dict(self) -> dict:
        return self.mech().params_dict(self.params)

    @property
    def n_indices(self) -> int:
        return self.sampler().n_indices(self.sampling)

    def chunks(self) -> list[tuple[int, int, int]]:
        n = self.n_indices
        return [(c, s, min(s + self.chunk_size, n)) for c, s in enumerate(range(0, n, self.chunk_size))]

    def job(self) -> dict[str, Any]:
        """What every chunk's job shares (compare.dataset.chunk)."""
        import json

        return {"mechanism": self.mech().name if not self.robot else None, "robot": [list(o) for o in self.robot],
                "params_json": json.dumps(self.params_dict(), sort_keys=True), "sampling": dict(self.sampling),
                "friction": self.friction, "models": list(self.models), "backend": self.backend}

    def identity(self) -> dict[str, Any]:
        """What determines the rows, which a resumed run must share with the interrupted one
        (the sampling plan: e.g. not the seed of a trajectory)."""
        mech = self.mech()
        ident = {"format": FORMAT, "schema_version": SCHEMA_VERSION, "mechanism": mech.name,
                 "parameters": self.params_dict(), "sampling": self.sampling, "friction": self.friction,
                 "models": list(self.models), "chunk_size": self.chunk_size, "columns": self.column_names(),
                 "versions": versions(), "reference_backend": self.backend}
        if self.robot:  # the files and what was read from them
            from compare.mechanisms.from_files.inputs import description_digest

            ident["robot"] = {**dict(self.robot), "description_sha256": description_digest(mech)}
        return ident


def versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    import pinocchio
    import pyarrow

    try:
        own = version("pkm-xval")
    except PackageNotFoundError:
        own = "unknown"
    return {"pkm-xval": own, "pinocchio": pinocchio.__version__, "numpy": np.__version__,
            "pyarrow": pyarrow.__version__, "python": sys.version.split()[0]}


# ------------------------------------------------------------------ declared options
def declared() -> tuple[dict, dict]:
    """The samplings of the installed mechanisms: (mode -> (mode option, [mechanism names]),
    option dest -> (option, [mechanism names]))."""
    from compare.mechanisms import available

    modes: dict = {}
    options: dict = {}
    for mech in available().values():
        for s in mech.dataset_samplings():
            modes.setdefault(s.mode, (s.mode_option, []))[1].append(mech.name)
            for o in s.options:
                entry = options.setdefault(o.dest, (o, []))
                if mech.name not in entry[1]:
                    entry[1].append(mech.name)
    return modes, options


def _given(args, dest: str) -> bool:
    return getattr(args, dest, None) not in (None, False)


def _choose(mech, args):
    """The sampling the arguments select, its options checked against what it declares."""
    modes, options = declared()
    own = list(mech.dataset_samplings())
    usages = ", ".join(s.usage() for s in own)
    chosen = [m for m in modes if _given(args, m)]
    if len(chosen) != 1:
        got = f" (got {' and '.join(modes[m][0].flag for m in chosen)})" if chosen else ""
        raise DatasetError(f"choose exactly one sampling of {mech.name}: "
                           + ", ".join(s.usage().split(" [")[0] for s in own) + got)
    mode = chosen[0]
    sampling = next((s for s in own if s.mode == mode), None)
    if sampling is None:
        raise DatasetError(f"{modes[mode][0].flag}: {mech.name} declares no {mode} sampling; its samplings: {usages}")
    takes = {o.dest for o in sampling.options}
    for dest, (o, _) in options.items():
        if not _given(args, dest) or dest in takes:
            continue
        others = [s.mode_option.flag for s in own if dest in {x.dest for x in s.options}]
        if others:
            raise DatasetError(f"{o.flag}: applies to {', '.join(others)} of {mech.name}, not to "
                               f"{sampling.mode_option.flag}")
        raise DatasetError(f"{o.flag}: {mech.name} declares no {o.flag} (its samplings: {usages})")
    return sampling


def _check_models(mech, params, args) -> tuple[str, ...]:
    models = tuple(m.strip() for m in (args.models or "").split(",") if m.strip())
    for m in models:
        if m not in mech.variants:
            raise DatasetError(f"--models: unknown variant {m!r} of {mech.name}; choose from "
                               f"{', '.join(mech.variants) or 'none (it has no explicit variants)'}")
    check_models_once(models, args.models)
    for m in models:
        _probe_variant(mech, params, m)
    return models


def _probe_variant(mech, params, name: str) -> None:
    """An explicit variant that cannot be imported is a clear error before any work (its
    module named as a file); other errors show up, per state, in the chunks."""
    try:
        st = mech.trajectory(2, params)
        mech.evaluate(name, params, st.x[:1], st.xdot[:1], st.xddot[:1])
    except ImportError as exc:
        where = (exc.name or "").replace(".", "/") + ".py" if exc.name else "its module"
        raise DatasetError(f"--models {name}: {where} cannot be imported ({type(exc).__name__}: {exc})") from exc
    except Exception:  # noqa: BLE001, S110 - not an import problem: the chunks report it where it occurs
        pass


def config_from_args(args: argparse.Namespace) -> DatasetConfig:
    """Validate parsed arguments (DatasetError / ParameterError with a clear message)."""
    from compare.mechanisms.from_files.inputs import mechanism_of, robot_options
    from pinmodel.compiled import check_backend

    mech = mechanism_of(args)  # --mechanism NAME or --robot PATH
    sampling = _choose(mech, args)
    if args.out is None:
        raise DatasetError("--out FILE is required")
    if args.chunk_size < 1:
        raise DatasetError(f"--chunk-size {args.chunk_size}: must be >= 1")
    if args.workers < 1:
        raise DatasetError(f"--workers {args.workers}: must be >= 1")
    wt = getattr(args, "worker_timeout", 60.0)
    if not (math.isfinite(wt) and wt > 0):
        raise DatasetError(f"--worker-timeout {wt:g}: must be > 0 (s)")
    if args.seed < 0:
        raise DatasetError(f"--seed {args.seed}: must be >= 0")
    params = mech.load_params(args.params)
    try:
        plan = sampling.plan(mech, params, args)
    except DatasetError:
        raise
    except Exception as exc:
        from urdf.errors import PkmXvalError

        if isinstance(exc, PkmXvalError):
            raise DatasetError(str(exc)) from exc
        raise
    models = _check_models(mech, params, args)
    out = Path(args.out)
    check_out(out)
    term_shapes(mech, params)  # the reference at one state: a description it cannot evaluate fails here
    return DatasetConfig(params=params, sampling=plan, friction=bool(args.friction), models=models,
                         chunk_size=int(args.chunk_size), out=out, mechanism=None if args.robot else mech.name,
                         backend=check_backend(getattr(args, "backend", "compiled")), robot=robot_options(args))


# ------------------------------------------------------------------ the output file
def is_our_dataset(path: Path) -> bool:
    """True if ``path`` is a Parquet file with pkm-xval dataset metadata (written by this tool)."""
    import pyarrow.parquet as pq

    try:
        md = pq.read_schema(path).metadata or {}
    except Exception:  # noqa: BLE001 - not Parquet, unreadable, truncated
        return False
    return md.get(b"pkm_xval:format", b"").strip(b'"').decode("utf-8", "replace").startswith("pkm-xval-dataset/")


def check_out(out: Path) -> None:
    """Refuse an output that is not ours to replace: another suffix than .parquet, a symbolic
    link, a device, FIFO or directory, or a regular file that is not a pkm-xval dataset."""
    try:
        st = os.lstat(out)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise DatasetError(f"--out {str(out)!r}: {exc.strerror}") from exc
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise DatasetError(f"--out {str(out)!r} is a symbolic link; give the path of a regular file "
                               "(it would be replaced, not written through)")
        if stat.S_ISDIR(st.st_mode):
            raise DatasetError(f"--out {str(out)!r} is a directory; give a file name")
        if not stat.S_ISREG(st.st_mode):
            raise DatasetError(f"--out {str(out)!r} exists and is not a regular file (a device, FIFO or socket); "
                               "refusing to replace it")
        if not is_our_dataset(out) and out.suffix.lower() == ".parquet":
            raise DatasetError(f"--out {str(out)!r} exists and is not a pkm-xval dataset; refusing to overwrite "
                               "it: remove it or choose another name")
    if out.suffix.lower() != ".parquet":
        raise DatasetError(f"--out {str(out)!r}: datasets are written as Parquet only; give a name ending in "
                           ".parquet (convert afterwards, e.g. pyarrow.csv.write_csv(pyarrow.parquet.read_table(F), "
                           "'x.csv'))")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise DatasetError(f"--out {str(out)!r}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise DatasetError(f"--out {str(out)!r}: directory {str(parent)!r} is not writable")
    if out.exists() and not os.access(out, os.W_OK):
        raise DatasetError(f"--out {str(out)!r}: file exists and is not writable")
