"""``pkm-xval dataset``: reference datasets of the 3UPS/UP manipulator as Parquet files.

Every row is one state (r_A, v_A, vdot_A) of the platform point A in the base frame
{B} (SI units) with the exact reference outputs of :class:`pinmodel.ReferenceModel`
(leg kinematics, driving forces, joint-space inertia M_CI, coupling index MCI and
the joint reaction forces) and, on request, the same outputs of the explicit models
(``explicit.pkm_3ups_up.exact``, ``explicit.pkm_3ups_up.published``, through
:func:`compare.mechanisms.pkm_3ups_up.models.evaluate_batch`).
Column list, units, metadata and the checksum definition: ``docs/datasets.md`` (and
:data:`COLUMN_DOCS`).

Sampling (exactly one of):

- ``--trajectory circle``: Eq. (31), X = 0.3 cos(0.4 pi t), Y = 0.3 sin(0.4 pi t),
  Z = 1.3 m, ``--samples N`` instants t_k = 5 k / N s (k = 0..N-1, one period, 5 s
  excluded), v and a analytic (:func:`compare.mechanisms.pkm_3ups_up.studies.circle_states`).
- ``--grid``: points of the planes ``--planes`` (default Z = 1.3 m) or of the 3-D box
  (``--z-step``), X/Y (and Z) from ``--box`` with spacing ``--step``; poses that
  violate Eq. (34) (or cannot be assembled) are skipped. v = a = 0 unless
  ``--v-range``/``--a-range`` are given (then uniform random, seeded).
- ``--random N``: N poses uniform in ``--box``, rejected (and redrawn) outside the
  workspace, v and a uniform per component in ``--v-range``/``--a-range``.

Execution: samples are cut into chunks of ``--chunk-size`` consecutive sample
indices. Each finished chunk is written to its own part file in the work directory
``<out>.work`` (temporary name, fsync, atomic rename); when every chunk is done the
parts are streamed into ``<out>`` (again temp + rename) and the work directory is
removed. A run that is killed resumes from the finished parts when started again
with the same arguments (a different argument set is refused); a run that fails before
finishing a chunk removes the work directory it created (nothing to resume, and its
manifest would refuse the corrected command). A run first takes the
lock ``<out>.work/lock`` (O_CREAT | O_EXCL; a dead process's lock is taken over) and
only then deletes temporary files, and only those of dead processes. Chunks run in this
process, in ``--workers`` local processes (each builds its own ReferenceModel once)
or on a Dask cluster (``--scheduler``). The output does not depend on how it was
run: random draws are seeded per chunk (``SeedSequence(seed, spawn_key=(chunk,))``).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib
import json
import math
import os
import re
import stat
import sys
import threading
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import numpy as np

from compare.dataset.checksum import (  # noqa: F401 - the names of the package (compare.dataset.X)
    _CANONICAL_NAN,
    CHECKSUM_ALGORITHM,
    CHECKSUM_DEFINITION,
    CHECKSUM_METADATA_KEYS,
    FORMAT,
    _Checksum,
    _hash_values,
    _pkm_metadata,
    _read_schema,
    _units,
    canonical_json,
    content_checksum,
    read_metadata,
    verify_file,
)
from compare.dataset.columns import (  # noqa: F401
    _XYZ,
    COLUMN_DOCS,
    KNOWN_MODELS,
    LEG_IDX,
    _input_columns,
    _output_columns,
    _schema,
    column_docs,
    column_names,
)
from compare.dataset.storage import (  # noqa: F401
    _OUR_TMP,
    _OURS,
    WORK_FORMAT,
    WORK_MARKER,
    _atomic_write_bytes,
    _check_manifest,
    _clear_work_dir,
    _fsync_dir,
    _has_finished_part,
    _is_our_work_dir,
    _lock,
    _make_work_dir,
    _part_ok,
    _part_path,
    _pid_alive,
    _read_lock,
    _remove_dead_temps,
    _remove_stale_lock,
    _table,
    _write_part,
    work_dir,
)
from compare.dataset_errors import DatasetError, EmptyDatasetError, check_models_once
from compare.mechanisms.pkm_3ups_up.hints import metres_hint, plane_hint
from compare.mechanisms.pkm_3ups_up.models import evaluate_batch
from compare.mechanisms.pkm_3ups_up.studies import CIRCLE_Z, circle_states
from compare.models import add_backend_option
from compare.terminal import plural, say
from urdf.errors import PkmXvalError, PoseError, did_you_mean
from urdf.files import missing_or_irregular
from urdf.pkm_3ups_up.params import MechanismParams, default_params, load_params

DEFAULT_CHUNK = 2000
MAX_SAMPLE_INDICES = 50_000_000  # grid points / random rows of one file
MAX_TRAJECTORY_SAMPLES = 1_000_000  # circle instants (each process holds all of them: 80 bytes each)
DEFAULT_BOX = (-1.0, 1.0, -1.0, 1.0, 0.9, 1.8)  # m: encloses the whole workspace of the default
DEFAULT_STEP = 0.02  # m
DEFAULT_V_RANGE = (-0.5, 0.5)  # m/s, per component (random sampling)
DEFAULT_A_RANGE = (-2.0, 2.0)  # m/s^2, per component (random sampling)
# Bounds of --box / --v-range / --a-range: far beyond anything the 3UPS/UP can reach or
# move at (legs of about 2 m; a box typed in millimetres still passes, and then gets the
# metres hint of the reach check), yet small enough that box widths, sampled values and
# the products of the dynamics (v^2 m, a m l) stay many decades away from float64 overflow.
BOX_LIMIT = 1e4  # m, every box coordinate
V_LIMIT = 1e3  # m/s, every velocity component
A_LIMIT = 1e6  # m/s^2, every acceleration component
MAX_REJECT_FACTOR = 200  # random: give up after this many candidates per requested row (+1000)

__all__ = [
    "CHECKSUM_ALGORITHM", "COLUMN_DOCS", "DatasetError", "FORMAT", "Sampling", "build_dataset_parser",
    "canonical_json", "circle", "column_names", "compute_chunk", "config_from_args", "content_checksum",
    "dataset_main", "generate", "read_metadata", "run_dataset", "verify_file",
]


# =============================================================== sampling
@dataclasses.dataclass(frozen=True)
class Sampling:
    """What to sample. ``mode`` is "trajectory", "grid" or "random"; SI units."""

    mode: str
    samples: int | None = None  # trajectory
    trajectory: str | None = None
    planes: tuple | None = None  # grid: Z planes (m), or None with z_step
    box: tuple = DEFAULT_BOX
    step: float = DEFAULT_STEP
    z_step: float | None = None
    n_random: int | None = None
    seed: int = 0
    v_range: tuple | None = None
    a_range: tuple | None = None

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}

    def describe(self) -> dict[str, Any]:
        """The fields that determine the rows of this mode (file metadata and resume identity);
        the seed of a grid only with a velocity or acceleration range."""
        keep = {"trajectory": ("mode", "trajectory", "samples"),
                "grid": ("mode", "planes", "box", "step", "z_step", "v_range", "a_range"),
                "random": ("mode", "n_random", "box", "seed", "v_range", "a_range")}[self.mode]
        if self.mode == "grid" and (self.v_range is not None or self.a_range is not None):
            keep += ("seed",)
        return {k: v for k, v in self.to_dict().items() if k in keep}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Sampling:
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})

    # ---------------------------------------------------------- grid (arithmetic, nothing allocated)
    @staticmethod
    def _axis_len(lo: float, hi: float, step: float, option: str, axis: str) -> int:
        q = (hi - lo) / step
        if not (math.isfinite(q) and q < MAX_SAMPLE_INDICES):
            raise DatasetError(f"--grid: {option} {step:g} gives more than {MAX_SAMPLE_INDICES} points along "
                               f"{axis} ({lo:g}..{hi:g} m); increase {option}")
        return int(math.floor(q + 1e-9)) + 1

    def grid_shape(self) -> tuple[int, int, int]:
        """(nz, ny, nx) of the grid; sample = (iz * ny + iy) * nx + ix."""
        x0, x1, y0, y1, z0, z1 = self.box
        nx = self._axis_len(x0, x1, self.step, "--step", "X")
        ny = self._axis_len(y0, y1, self.step, "--step", "Y")
        nz = len(self.planes) if self.planes is not None else self._axis_len(z0, z1, self.z_step, "--z-step", "Z")
        return nz, ny, nx

    def grid_point(self, k: int) -> np.ndarray:
        """r_A of grid sample k: X = XMIN + ix DX, Y = YMIN + iy DX, Z = plane iz or ZMIN + iz DZ."""
        _, ny, nx = self.grid_shape()
        iz, rem = divmod(k, nx * ny)
        iy, ix = divmod(rem, nx)
        z = self.planes[iz] if self.planes is not None else self.box[4] + self.z_step * iz
        return np.array([self.box[0] + self.step * ix, self.box[2] + self.step * iy, z], dtype=float)

    @property
    def n_indices(self) -> int:
        """Number of sample indices (grid: every grid point, inside the workspace or not)."""
        if self.mode == "trajectory":
            return int(self.samples)
        if self.mode == "random":
            return int(self.n_random)
        nz, ny, nx = self.grid_shape()
        return nz * ny * nx


def circle(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (31) at t_k = 5 k / n s, k = 0..n-1: (t, r, v, a) of
    :func:`compare.mechanisms.pkm_3ups_up.studies.circle_states`.

    circle_states needs n >= 2; for n = 1 the only instant is t_0 = 0, which is the first
    sample of every n, so it is taken from circle_states(2) (no second copy of Eq. 31).
    """
    if n >= 2:
        return circle_states(n)
    if n == 1:
        t, r, v, a = circle_states(2)
        return t[:1], r[:1], v[:1], a[:1]
    raise DatasetError(f"--samples {n}: must be >= 1")


def _circle_cached(n: int):
    """circle(n), computed once per process (or thread) and trajectory length."""
    cached = getattr(_LOCAL, "circle", None)
    if cached is None or cached[0] != n:
        _LOCAL.circle = (n, circle(n))
    return _LOCAL.circle[1]


def _rng(seed: int, chunk: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(chunk,)))


def _candidates(s: Sampling, chunk: int, start: int, stop: int) -> Iterator[tuple]:
    """(sample, r, v, a) candidates of one chunk, in order. Random: an endless stream whose
    sample index is None (the chunk loop numbers the accepted rows)."""
    if s.mode == "trajectory":
        _, r, v, a = _circle_cached(s.samples)
        for k in range(start, stop):
            yield k, r[k], v[k], a[k]
        return
    if s.mode == "grid":
        rng = _rng(s.seed, chunk) if (s.v_range is not None or s.a_range is not None) else None
        for k in range(start, stop):
            v, a = np.zeros(3), np.zeros(3)
            if rng is not None:  # one draw of 6 numbers per grid point, inside or outside the workspace
                u = rng.random(6)
                if s.v_range is not None:
                    v = s.v_range[0] + (s.v_range[1] - s.v_range[0]) * u[:3]
                if s.a_range is not None:
                    a = s.a_range[0] + (s.a_range[1] - s.a_range[0]) * u[3:]
            yield k, s.grid_point(k), v, a
        return
    # random: candidate j draws 9 uniforms (position, velocity, acceleration)
    rng = _rng(s.seed, chunk)
    lo = np.array(s.box[0::2], dtype=float)
    hi = np.array(s.box[1::2], dtype=float)
    vr, ar = s.v_range or DEFAULT_V_RANGE, s.a_range or DEFAULT_A_RANGE
    while True:
        u = rng.random(9)
        yield (None, lo + (hi - lo) * u[:3], vr[0] + (vr[1] - vr[0]) * u[3:6],
               ar[0] + (ar[1] - ar[0]) * u[6:])


# =============================================================== outputs of one model
#: (column group, Batch key / reference attribute, per-state shape)
_GROUPS = (("F", "F", (3,)), ("Mci", "M_CI", (3, 3)), ("MCI", "MCI", (3,)),
           ("Fa", "F_a", (3, 3)), ("Fb", "F_b", (3, 3)), ("Fn", "F_n", (3, 3)))


def _check_model(name: str) -> None:
    """Clear error before any work for an unknown or unimportable explicit model."""
    if name not in KNOWN_MODELS:
        raise DatasetError(f"--models: unknown model {name!r}; choose from {', '.join(KNOWN_MODELS)}")
    try:
        importlib.import_module(f"explicit.pkm_3ups_up.{name}")
    except Exception as exc:  # noqa: BLE001 - ImportError or an error raised while importing it
        raise DatasetError(f"--models {name}: explicit/pkm_3ups_up/{name}.py cannot be imported "
                           f"({type(exc).__name__}: {exc})") from exc


def _batch_groups(name: str, b, n: int) -> dict[str, np.ndarray]:
    """Output groups of one :class:`compare.models.Batch`, NaN (null) where ``b.mask`` is False.
    A missing key or an unexpected shape is a DatasetError, never silently null."""
    out = {}
    for group, key, shape in _GROUPS:
        try:
            val = np.array(b[key], dtype=float)
            mask = np.asarray(b.mask(key))
        except (KeyError, TypeError, ValueError) as exc:
            raise DatasetError(f"--models {name}: output {key} missing or not numeric "
                               f"({type(exc).__name__}: {exc})") from exc
        if val.shape != (n,) + shape:
            raise DatasetError(f"--models {name}: output {key} has shape {val.shape}; "
                               f"expected {(n,) + shape} (one {shape} value per state)")
        if mask.shape != (n,) or mask.dtype != bool:
            raise DatasetError(f"--models {name}: mask of {key} has shape {mask.shape} and dtype {mask.dtype}; "
                               f"expected ({n},) bool")
        val[~mask] = np.nan
        out[group] = val
    return out


def _model_failure(name: str, chunk: int, samples, exc: Exception) -> DatasetError:
    where = f"sample {samples[0]}" if len(samples) == 1 else f"chunk {chunk}"
    return DatasetError(f"--models {name}: the explicit model failed at {where} with "
                        f"{type(exc).__name__}: {exc} (not a pose error of the model: a bug to report)")


def _evaluate_model(name: str, params, r, v, a, friction: bool, chunk: int, samples) -> dict[str, np.ndarray]:
    """One explicit model over the accepted states of a chunk (compare.mechanisms.pkm_3ups_up.models.evaluate_batch).
    A pkm-xval error of the batch (e.g. a pose the model rejects) is retried state by state
    and only the failing states stay null; any other exception is a DatasetError."""
    n = r.shape[0]
    groups = {g: np.full((n,) + shape, np.nan) for g, _, shape in _GROUPS}
    if n == 0:
        return groups
    try:
        return _batch_groups(name, evaluate_batch(name, params, r, v, a, friction=friction), n)
    except DatasetError:
        raise
    except PkmXvalError:
        pass  # one state failed the whole batch: evaluate state by state, failures stay null
    except Exception as exc:  # noqa: BLE001 - reported as one line with the model and chunk
        raise _model_failure(name, chunk, samples, exc) from exc
    for k in range(n):
        try:
            one = _batch_groups(name, evaluate_batch(name, params, r[k:k + 1], v[k:k + 1], a[k:k + 1],
                                                     friction=friction), 1)
        except DatasetError:
            raise
        except PkmXvalError:
            continue
        except Exception as exc:  # noqa: BLE001
            raise _model_failure(name, chunk, samples[k:k + 1], exc) from exc
        for g in groups:
            groups[g][k] = one[g][0]
    return groups


# =============================================================== chunk computation
_LOCAL = threading.local()


def params_from_dict(d: dict[str, Any]) -> MechanismParams:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return MechanismParams(**d)


def _reference(params_json: str):
    """One ReferenceModel per worker (process or thread), rebuilt only if the parameters change."""
    cached = getattr(_LOCAL, "ref", None)
    if cached is None or cached[0] != params_json:
        from pinmodel import ReferenceModel

        params = params_from_dict(json.loads(params_json))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _LOCAL.ref = (params_json, ReferenceModel.from_params(params), params)
    return _LOCAL.ref[1], _LOCAL.ref[2]


NON_FINITE = "NonFiniteReference"  # skip reason: the reference returned NaN or inf


def compute_chunk(job: dict[str, Any]) -> dict[str, Any]:
    """Rows of one chunk. ``job``: params_json, sampling (dict), friction, models, chunk,
    start, stop. Returns {"chunk", "columns": {name: ndarray}, "rows", "skipped": {reason: n}}.

    Poses that raise a PoseError (Eq. 34, assembly, singular), whose friction fixed point
    diverges or whose reference outputs are not all finite (reason ``NonFiniteReference``)
    are skipped (trajectory, grid) or redrawn (random) and counted.
    """
    from pinmodel.dynamics import FrictionDivergedError

    if job.get("mechanism", "3ups_up") != "3ups_up":
        from compare.dataset_mechanism import compute_chunk as generic_chunk

        return generic_chunk(job)
    s = Sampling.from_dict(job["sampling"])
    ref, params = _reference(job["params_json"])
    friction, chunk, start, stop = bool(job["friction"]), job["chunk"], job["start"], job["stop"]
    want = stop - start
    keys = ("r", "v", "a", "L", "Ld", "Ldd") + tuple(g for g, _, _ in _GROUPS)
    rows: dict[str, list] = {k: [] for k in keys}
    samples: list[int] = []
    skipped: dict[str, int] = {}
    prev_q = None
    tried = 0
    limit = MAX_REJECT_FACTOR * want + 1000
    compiled = job.get("backend", "compiled") == "compiled"
    if compiled:  # the whole chunk through the C++ core: the same rows, skips and candidate count
        tried = _compiled_rows(ref, s, friction, chunk, start, stop, limit, rows, samples, skipped)
    for k, r, v, a in (() if compiled else _candidates(s, chunk, start, stop)):
        if s.mode == "random":
            if len(samples) == want:
                break
            tried += 1
            if tried > limit or (tried > 2000 and not samples):
                raise _too_few_accepted(s, params, chunk, len(samples), want, tried - 1, skipped)
            k = start + len(samples)
        try:
            st = ref.state(r, v, a, q_guess=prev_q)
            out = ref.inverse_dynamics(st, friction=friction)
            red = ref.reduced(st)
        except (PoseError, FrictionDivergedError) as exc:
            key = type(exc).__name__
            skipped[key] = skipped.get(key, 0) + 1
            continue
        vals = {"r": r, "v": v, "a": a, "L": st.L, "Ld": st.Ldot, "Ldd": st.Lddot, "F": out.F,
                "Mci": red.M_CI, "MCI": red.MCI, "Fa": out.F_a, "Fb": out.F_b, "Fn": out.F_n}
        vals = {key: np.array(val, dtype=float) for key, val in vals.items()}
        if not all(np.all(np.isfinite(x)) for x in vals.values()):
            skipped[NON_FINITE] = skipped.get(NON_FINITE, 0) + 1  # never a null reference value
            continue
        if s.mode != "random":
            prev_q = st.q  # warm start along the path / grid row
        samples.append(k)
        for key in keys:
            rows[key].append(vals[key])
    n = len(samples)

    def arr(key, shape):
        return np.array(rows[key], dtype=float).reshape((n,) + shape)

    cols: dict[str, np.ndarray] = {"sample": np.array(samples, dtype=np.int64)}
    if s.mode == "trajectory":
        cols["t"] = _circle_cached(s.samples)[0][cols["sample"]]
    r_, v_, a_ = arr("r", (3,)), arr("v", (3,)), arr("a", (3,))
    for j, ax in enumerate(_XYZ):
        cols[ax], cols[f"v{ax}"], cols[f"a{ax}"] = r_[:, j], v_[:, j], a_[:, j]
    for key, suffix in (("L", ""), ("Ld", "_dot"), ("Ldd", "_ddot")):
        x = arr(key, (3,))
        for i in range(3):
            cols[f"l{i + 1}{suffix}"] = x[:, i]
    groups = {"ref": {g: arr(g, shape) for g, _, shape in _GROUPS}}
    for name in job["models"]:
        groups[name] = _evaluate_model(name, params, r_, v_, a_, friction, chunk, cols["sample"])
    for prefix, g in groups.items():
        for i in range(3):
            cols[f"{prefix}_F{i + 1}"] = g["F"][:, i]
            cols[f"{prefix}_MCI{i + 1}"] = g["MCI"][:, i]
            for c in range(3):
                cols[f"{prefix}_Mci_{i + 1}{c + 1}"] = g["Mci"][:, i, c]
            for key in ("Fa", "Fb", "Fn"):
                for c, ax in enumerate(_XYZ):
                    cols[f"{prefix}_{key}{i + 1}_{ax}"] = g[key][:, i, c]
    return {"chunk": chunk, "columns": cols, "rows": n, "skipped": skipped,
            "candidates": tried if s.mode == "random" else want}


def _too_few_accepted(s: Sampling, params, chunk: int, accepted: int, want: int, tried: int,
                      skipped: dict[str, int]) -> DatasetError:
    """The give-up error of random sampling, naming the rejection reasons and their likely
    cause: the box when poses miss the workspace, the ranges when the outputs overflow."""
    why = ", ".join(f"{k} {v}" for k, v in sorted(skipped.items())) or "none"
    top = max(skipped, key=skipped.get) if skipped else ""
    if top == NON_FINITE:
        cause = (f"the reference outputs are not finite for these states (--v-range {s.v_range[0]:g} "
                 f"{s.v_range[1]:g}, --a-range {s.a_range[0]:g} {s.a_range[1]:g})")
    elif top == "FrictionDivergedError":
        cause = (f"the friction fixed point diverges for these states (--v-range {s.v_range[0]:g} "
                 f"{s.v_range[1]:g}, --a-range {s.a_range[0]:g} {s.a_range[1]:g}, --friction)")
    else:
        cause = (f"--box {list(s.box)} hardly intersects the workspace of Eq. (34)"
                 + metres_hint(params, np.reshape(s.box, (3, 2)).mean(axis=1)))
    return DatasetError(f"random sampling: only {accepted} of {want} poses of chunk {chunk} accepted after "
                        f"{tried} candidates (rejected: {why}); {cause}")


def _count_rejections(into: dict[str, int], names, ok: np.ndarray, accept: np.ndarray, upto: int) -> None:
    """Add to ``into`` the reason of each candidate before ``upto`` that was not accepted: its
    error's name, or NON_FINITE for a state that evaluated to a non-finite output."""
    for j in np.flatnonzero(~accept[:upto]):
        key = names[j] if not ok[j] else NON_FINITE
        into[key] = into.get(key, 0) + 1


def _random_block(s: Sampling, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The next n random candidates of :func:`_candidates` at once (the same uniforms in
    the same order, the same arithmetic)."""
    lo = np.array(s.box[0::2], dtype=float)
    hi = np.array(s.box[1::2], dtype=float)
    vr, ar = s.v_range or DEFAULT_V_RANGE, s.a_range or DEFAULT_A_RANGE
    u = rng.random((n, 9))
    return (lo + (hi - lo) * u[:, :3], vr[0] + (vr[1] - vr[0]) * u[:, 3:6],
            ar[0] + (ar[1] - ar[0]) * u[:, 6:])


def _compiled_rows(ref, s: Sampling, friction: bool, chunk: int, start: int, stop: int, limit: int,
                   rows: dict, samples: list, skipped: dict) -> int:
    """compute_chunk's candidate loop by the compiled core, a block of candidates per
    call. Newton starts: from the previous accepted row along trajectories and grid rows,
    as the per-state loop; random states from the nearest solved state of the block
    instead of the home configuration (the same rows to rounding, half the iterations).
    The same rows, skip counts, candidate count and errors as the loop. Fills ``rows``
    (one array per key), ``samples`` and ``skipped``; returns the random candidates tried."""
    want = stop - start
    parts: dict[str, list] = {key: [] for key in rows}
    rng = _rng(s.seed, chunk) if s.mode == "random" else None
    tried = 0
    done = False
    while not done:
        if rng is not None:
            r, v, a = _random_block(s, rng, min(max(64, 3 * (want - len(samples))), 20000))
            idx = None
        else:
            block = list(_candidates(s, chunk, start, stop))
            if not block:
                break
            idx = np.array([c[0] for c in block], dtype=np.int64)
            r, v, a = (np.array([c[j] for c in block], dtype=float) for j in (1, 2, 3))
            done = True
        pk = ref.batch(r, v, a, friction=friction, kinematics=False, on_error="skip",
                       warm="auto" if rng is not None else "previous")
        vals = {"r": r, "v": v, "a": a, "L": pk["L"], "Ld": pk["Ldot"], "Ldd": pk["Lddot"], "F": pk["F"],
                "Mci": pk["M_CI"], "MCI": pk["MCI"], "Fa": pk["F_a"], "Fb": pk["F_b"], "Fn": pk["F_n"]}
        n = len(r)
        ok = pk.ok
        finite = np.all([np.isfinite(x.reshape(n, -1)).all(axis=1) for x in vals.values()], axis=0)
        accept = ok & finite
        before = np.concatenate([[0], np.cumsum(accept)[:-1]])  # accepted rows before candidate i
        names = pk.raw.error_names()

        end = n
        if rng is not None:
            need = want - len(samples)
            hit = np.flatnonzero(accept & (before == need - 1))
            end = int(hit[0]) + 1 if len(hit) else n
            # the loop's give-up rule, checked before each candidate is evaluated
            t = tried + np.arange(1, end + 1)
            bad = np.flatnonzero((t > limit) | ((t > 2000) & (len(samples) + before[:end] == 0)))
            if len(bad):
                i = int(bad[0])
                so_far = dict(skipped)  # the rejections of the candidates before the give-up
                _count_rejections(so_far, names, ok, accept, i)
                raise _too_few_accepted(s, ref.params, chunk, len(samples) + int(before[i]), want, tried + i,
                                        so_far)
            tried += end
            done = len(hit) > 0
        _count_rejections(skipped, names, ok, accept, end)
        take = np.flatnonzero(accept[:end])
        samples.extend((idx[take] if idx is not None else start + len(samples) + np.arange(len(take))).tolist())
        for key in rows:
            parts[key].append(vals[key][take])
    for key in rows:
        rows[key] = [np.concatenate(parts[key])] if parts[key] else []
    return tried


# =============================================================== configuration
@dataclasses.dataclass(frozen=True)
class DatasetConfig:
    """Everything that determines the content of a dataset file."""

    params: MechanismParams
    sampling: Sampling
    friction: bool
    models: tuple
    chunk_size: int
    out: Path
    mechanism: str = "3ups_up"  # another one: columns and sampling of compare.dataset_mechanism
    backend: str = "compiled"  # the reference's (rows agree to rounding, not bit for bit)
    robot: tuple = ()  # --robot PATH and its options (compare.mechanisms.from_files.inputs.robot_options)

    @property
    def generic(self) -> bool:
        return self.mechanism != "3ups_up" or bool(self.robot)

    def mech(self):
        from compare.mechanisms.from_files.inputs import mechanism_from_options

        return mechanism_from_options(None if self.robot else self.mechanism, self.robot)

    def column_names(self) -> list[str]:
        if self.generic:
            from compare.dataset_mechanism import column_docs as generic_docs

            return [c[0] for c in generic_docs(self.mech(), self.trajectory, self.models)]
        return column_names(self.trajectory, self.models)

    def params_dict(self) -> dict:
        return self.mech().params_dict(self.params) if self.generic else self.params.to_dict()

    @property
    def trajectory(self) -> bool:
        return self.sampling.mode == "trajectory"

    def chunks(self) -> list[tuple[int, int, int]]:
        n = self.sampling.n_indices
        return [(c, s, min(s + self.chunk_size, n)) for c, s in enumerate(range(0, n, self.chunk_size))]

    def identity(self) -> dict[str, Any]:
        """What determines the rows, which a resumed run must share with the interrupted one
        (the sampling fields of :meth:`Sampling.describe`: e.g. not the seed of a trajectory)."""
        ident = {"format": FORMAT, "parameters": self.params_dict(), "sampling": self.sampling.describe(),
                 "friction": self.friction, "models": list(self.models), "chunk_size": self.chunk_size,
                 "columns": self.column_names(), "versions": _versions(), "reference_backend": self.backend}
        if self.generic:
            ident["mechanism"] = self.mechanism
        if self.robot:  # the files and what was read from them
            from compare.mechanisms.from_files.inputs import description_digest

            ident["robot"] = {**dict(self.robot), "description_sha256": description_digest(self.mech())}
        return ident


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    import pinocchio
    import pyarrow

    try:
        own = version("pkm-xval")
    except PackageNotFoundError:
        own = "unknown"
    return {"pkm-xval": own, "pinocchio": pinocchio.__version__, "numpy": np.__version__,
            "pyarrow": pyarrow.__version__, "python": sys.version.split()[0]}


def _range_arg(name: str, v, limit: float, unit: str) -> tuple | None:
    """``(LO, HI)`` of a ``--v-range`` / ``--a-range``; DatasetError naming the value and the
    valid range if an end is not finite, lies outside [-limit, limit] or LO > HI."""
    if v is None:
        return None
    lo, hi = float(v[0]), float(v[1])
    for what, x in (("LO", lo), ("HI", hi)):
        if not -limit <= x <= limit:  # also NaN and inf
            raise DatasetError(f"{name} {lo:g} {hi:g}: {what} = {x:g} is outside the valid range "
                               f"[{-limit:g}, {limit:g}] {unit}")
    if lo > hi:
        raise DatasetError(f"{name} {lo:g} {hi:g}: need LO <= HI (each in [{-limit:g}, {limit:g}] {unit})")
    return (lo, hi)


def _box_arg(v) -> tuple:
    """The six ``--box`` values (default :data:`DEFAULT_BOX`); DatasetError naming the value
    and the valid range if one is not finite, lies outside [-BOX_LIMIT, BOX_LIMIT] or a
    minimum exceeds its maximum."""
    box = tuple(float(x) for x in (v if v is not None else DEFAULT_BOX))
    shown = " ".join(f"{x:g}" for x in box)
    names = ("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX")
    for what, x in zip(names, box, strict=True):
        if not -BOX_LIMIT <= x <= BOX_LIMIT:  # also NaN and inf
            raise DatasetError(f"--box {shown}: {what} = {x:g} is outside the valid range "
                               f"[{-BOX_LIMIT:g}, {BOX_LIMIT:g}] m")
    for i in range(3):
        if box[2 * i] > box[2 * i + 1]:
            raise DatasetError(f"--box {shown}: {names[2 * i]} = {box[2 * i]:g} > {names[2 * i + 1]} = "
                               f"{box[2 * i + 1]:g}; need XMIN <= XMAX, YMIN <= YMAX, ZMIN <= ZMAX")
    return box


def _generic_conventions(cfg: DatasetConfig) -> dict[str, Any]:
    from compare.dataset_mechanism import conventions

    return conventions(cfg.mech())


def _generic_config(args: argparse.Namespace, mech) -> DatasetConfig:
    """``--mechanism NAME`` (not the paper's): trajectory or random states of the mechanism."""
    from compare.dataset_mechanism import validate
    from pinmodel.compiled import check_backend

    try:
        models = validate(args, mech)["models"]
    except PkmXvalError as exc:
        raise DatasetError(str(exc)) from exc
    mode = "trajectory" if args.trajectory is not None else "random"
    samples = 1000 if args.samples is None else args.samples
    if mode == "trajectory" and not 2 <= samples <= MAX_TRAJECTORY_SAMPLES:
        raise DatasetError(f"--samples {samples}: must be in 2..{MAX_TRAJECTORY_SAMPLES}")
    if mode == "random" and not 1 <= args.random <= MAX_SAMPLE_INDICES:
        raise DatasetError(f"--random {args.random}: must be in 1..{MAX_SAMPLE_INDICES}")
    sampling = Sampling(mode=mode, samples=samples if mode == "trajectory" else None,
                        trajectory="default" if mode == "trajectory" else None, planes=None, box=(),
                        step=DEFAULT_STEP, z_step=None, n_random=args.random if mode == "random" else None,
                        seed=int(args.seed), v_range=None, a_range=None)
    out = Path(args.out)
    _check_out(out)
    from compare.mechanisms.from_files.inputs import robot_options

    return DatasetConfig(params=mech.load_params(args.params), sampling=sampling, friction=bool(args.friction),
                         models=models, chunk_size=int(args.chunk_size), out=out, mechanism=mech.name,
                         backend=check_backend(getattr(args, "backend", "compiled")), robot=robot_options(args))


def config_from_args(args: argparse.Namespace) -> DatasetConfig:
    """Validate parsed arguments (DatasetError / ParameterError with a clear message)."""
    from compare.mechanisms import DEFAULT
    from compare.mechanisms.from_files.inputs import mechanism_of

    mech = mechanism_of(args)  # --mechanism NAME or --robot PATH
    modes = [m for m, on in (("--trajectory", args.trajectory is not None), ("--grid", args.grid),
                             ("--random", args.random is not None)) if on]
    if len(modes) != 1:
        raise DatasetError("choose exactly one sampling: --trajectory circle, --grid or --random N"
                           + (f" (got {' and '.join(modes)})" if modes else ""))
    mode = modes[0].lstrip("-")
    if args.out is None:
        raise DatasetError("--out FILE is required")
    if mode != "trajectory" and args.samples is not None:
        raise DatasetError("--samples applies to --trajectory only (use --random N or --step)")
    if mode == "trajectory" and args.trajectory != "circle" and mech.name == DEFAULT:
        raise DatasetError(f"--trajectory {args.trajectory!r}: only 'circle' (Eq. 31) is available")
    if mode == "trajectory" and (args.v_range is not None or args.a_range is not None):
        raise DatasetError("--v-range/--a-range do not apply to --trajectory (v and a are analytic)")
    if mode != "grid" and (args.planes is not None or args.z_step is not None):
        raise DatasetError("--planes/--z-step apply to --grid only")
    if args.planes is not None and args.z_step is not None:
        raise DatasetError("--planes and --z-step exclude each other (planes, or the box's Z range)")
    samples = 1000 if args.samples is None else args.samples
    if mode == "trajectory" and not 1 <= samples <= MAX_TRAJECTORY_SAMPLES:
        raise DatasetError(f"--samples {samples}: must be in 1..{MAX_TRAJECTORY_SAMPLES}")
    if mode == "random" and not 1 <= args.random <= MAX_SAMPLE_INDICES:
        raise DatasetError(f"--random {args.random}: must be in 1..{MAX_SAMPLE_INDICES}")
    if args.chunk_size < 1:
        raise DatasetError(f"--chunk-size {args.chunk_size}: must be >= 1")
    if args.workers < 1:
        raise DatasetError(f"--workers {args.workers}: must be >= 1")
    wt = getattr(args, "worker_timeout", 60.0)
    if not (math.isfinite(wt) and wt > 0):
        raise DatasetError(f"--worker-timeout {wt:g}: must be > 0 (s)")
    if args.seed < 0:
        raise DatasetError(f"--seed {args.seed}: must be >= 0")
    if mech.name != DEFAULT:
        return _generic_config(args, mech)
    box = _box_arg(args.box)
    v_range = _range_arg("--v-range", args.v_range, V_LIMIT, "m/s")
    a_range = _range_arg("--a-range", args.a_range, A_LIMIT, "m/s^2")
    step = float(args.step)
    if not step > 0 or not math.isfinite(step):
        raise DatasetError(f"--step {args.step}: must be > 0 (m)")
    z_step = None if args.z_step is None else float(args.z_step)
    if z_step is not None and not (z_step > 0 and math.isfinite(z_step)):
        raise DatasetError(f"--z-step {args.z_step}: must be > 0 (m)")
    planes = None
    if mode == "grid":
        planes = None if z_step is not None else tuple(float(z) for z in (args.planes or [CIRCLE_Z]))
        if planes is not None and not all(math.isfinite(z) and z > 0 for z in planes):
            raise DatasetError(f"--planes {list(planes)}: Z values must be finite and > 0 (m)")
    models = tuple(m.strip() for m in (args.models or "").split(",") if m.strip())
    for m in models:
        _check_model(m)  # unknown or missing model: clear error before any work
    check_models_once(models, args.models)
    params = load_params(args.params) if args.params is not None else default_params()
    for z in planes or ():
        if z - params.a > params.l_max:  # every A_i is above z - a: no leg of length <= l_max reaches it
            raise DatasetError(f"--planes {z:g}: Z = {z:g} m is out of reach of the legs (l_max = {params.l_max:g} m)"
                               + plane_hint(params, z))
    if mode == "random" or (mode == "grid" and z_step is not None):
        if box[4] - params.a > params.l_max:
            raise DatasetError(f"--box {' '.join(f'{x:g}' for x in box)}: Z >= {box[4]:g} m is out of reach of the "
                               f"legs (l_max = {params.l_max:g} m)"
                               + metres_hint(params, np.reshape(box, (3, 2)).mean(axis=1)))
    sampling = Sampling(
        mode=mode, samples=samples if mode == "trajectory" else None,
        trajectory="circle" if mode == "trajectory" else None, planes=planes,
        box=box, step=step, z_step=z_step,
        n_random=args.random if mode == "random" else None, seed=int(args.seed),
        v_range=v_range or (DEFAULT_V_RANGE if mode == "random" else None),
        a_range=a_range or (DEFAULT_A_RANGE if mode == "random" else None),
    )
    if mode == "grid" and sampling.n_indices > MAX_SAMPLE_INDICES:  # counted, nothing allocated
        raise DatasetError(f"--grid: {sampling.n_indices} grid points, more than {MAX_SAMPLE_INDICES}; "
                           "increase --step (or --z-step)")
    out = Path(args.out)
    _check_out(out)
    from pinmodel.compiled import check_backend

    return DatasetConfig(params=params, sampling=sampling, friction=bool(args.friction), models=models,
                         chunk_size=int(args.chunk_size), out=out,
                         backend=check_backend(getattr(args, "backend", "compiled")))


def _is_our_dataset(path: Path) -> bool:
    """True if ``path`` is a Parquet file with pkm-xval dataset metadata (written by this tool)."""
    import pyarrow.parquet as pq

    try:
        md = pq.read_schema(path).metadata or {}
    except Exception:  # noqa: BLE001 - not Parquet, unreadable, truncated
        return False
    return md.get(b"pkm_xval:format", b"").strip(b'"').decode("utf-8", "replace").startswith("pkm-xval-dataset/")


def _check_out(out: Path) -> None:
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
        if not _is_our_dataset(out) and out.suffix.lower() == ".parquet":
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


def _conventions() -> dict[str, Any]:
    return {
        "frame": "every vector in the base frame {B} (origin B, Z normal to the static platform towards "
                 "the moving platform, X along the far axis of the UP universal joint), SI units",
        "state": "r_A, v_A, vdot_A of the platform centre A (columns x..az)",
        "F": "driving force of UPS leg i along its axis e_i (pointing from B_i to A_i), N",
        "Fa": "force of leg i on the moving platform at the spherical joint A_i",
        "Fb": "force of the base on leg i through its universal joint at B_i",
        "Fn": "force of the cylinder on the rod through the prismatic pair, part normal to e_i",
        "M_CI": "J^-T M_red J^-1 (Eq. 32 with the model's inertia); published: J^-T M J^-1 as printed",
        "MCI": "ln(1 + lambda_i), lambda_i = sum_{k != i} |M_CI(i,k)| / (2 |M_CI(i,i)|) (Eq. 33)",
        "null": "undefined output (e.g. published F where S is singular); reference outputs are never null",
        "skipping": "grid/trajectory poses that violate Eq. (34), cannot be assembled, are singular, "
                    "whose friction fixed point diverges or whose reference outputs are not all finite "
                    "are omitted (gaps in `sample`; counted by reason in stats.skipped); random poses "
                    "are redrawn",
        "random": "per chunk c: numpy Generator(PCG64(SeedSequence(seed, spawn_key=(c,)))); candidate "
                  "draws 9 uniforms: position in the box, velocity in v_range, acceleration in a_range",
        "spec": "docs/mechanism.md (gravity, U-joint axes and friction conventions)",
    }


SYNC_BYTES = 64 << 20  # the final file is synced to disk every 64 MB of streamed parts


class _FinalStream:
    """The final file, written while later chunks are still being computed.

    Each part file is streamed, as soon as it and every part before it are complete,
    into the final file (a temporary name in our work directory) and into the content
    checksum; ``sample`` is checked to increase strictly across the parts. The stats and
    the checksum are known only after the last row: :meth:`finish` adds them to the
    file's key-value metadata and replaces its stored Arrow schema (``ARROW:schema``,
    which ``pyarrow.parquet.read_schema`` reads) by the complete one, then renames the
    file into place. Until then nothing exists beside ``out``; :meth:`abort` removes the
    temporary file.
    """

    def __init__(self, cfg: DatasetConfig, wd: Path, schema):
        self.cfg, self.wd = cfg, wd
        self.schema = schema
        self.meta = _file_metadata(cfg)
        self.ck = _Checksum(schema.names, _units(schema), self.meta)
        self.order = [c for c, _, _ in cfg.chunks()]
        self.next = 0
        self.last = -1
        self.rows = 0
        self.tmp = wd / f"final.tmp-{os.getpid()}"  # in our work directory (same file system as out)
        self._f = self._w = None
        self._unsynced = 0  # bytes of parts written since the last fdatasync

    def advance(self, done: dict) -> None:
        """Stream the parts that are now complete in chunk order (``done``: chunk -> meta)."""
        import pyarrow.parquet as pq

        while self.next < len(self.order) and self.order[self.next] in done:
            c = self.order[self.next]
            t = pq.read_table(_part_path(self.wd, c), memory_map=True)  # uncompressed PLAIN: no copy
            smp = t.column("sample").to_numpy()
            if len(smp) and (smp[0] <= self.last or np.any(np.diff(smp) <= 0)):
                raise DatasetError(f"part {c}: sample indices not increasing "
                                   f"(corrupt work directory {str(self.wd)!r})")
            if len(smp):
                self.last = int(smp[-1])
            self.rows += t.num_rows
            self.ck.update(t)
            if t.num_rows:
                self._writer().write_table(t, row_group_size=max(self.cfg.chunk_size, 1))
                self._unsynced += t.nbytes
            self.next += 1
        if self._unsynced > SYNC_BYTES:
            # flush what is written while the workers compute: the fsync of finish() then
            # waits for the last part only, not for the whole file (hundreds of MB)
            self._f.flush()
            getattr(os, "fdatasync", os.fsync)(self._f.fileno())  # macOS has fsync only
            self._unsynced = 0

    def _writer(self):
        import pyarrow.parquet as pq

        if self._w is None:
            head = self.schema.with_metadata(_schema_metadata(self.meta))
            self._f = open(self.tmp, "wb")  # noqa: SIM115 - closed in finish/abort
            # no dictionary encoding: doubles never repeat enough for it, and its fallback
            # tripled the writing time
            self._w = pq.ParquetWriter(self._f, head, compression="zstd", use_dictionary=False)
        return self._w

    @property
    def complete(self) -> bool:
        return self.next == len(self.order)

    def finish(self, meta: dict[str, Any]) -> None:
        """Complete the metadata (``meta``: every key), close, fsync and rename to ``out``."""
        import base64

        w = self._writer()
        full = self.schema.with_metadata(_schema_metadata(meta))
        w.add_key_value_metadata({**_schema_metadata(meta),
                                  "ARROW:schema": base64.b64encode(full.serialize().to_pybytes()).decode()})
        w.close()
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()
        self._w = self._f = None
        os.replace(self.tmp, self.cfg.out)
        _fsync_dir(self.cfg.out.parent)

    def abort(self) -> None:
        with contextlib.suppress(Exception):
            if self._w is not None:
                self._w.close()
        with contextlib.suppress(Exception):
            if self._f is not None:
                self._f.close()
        self._w = self._f = None
        with contextlib.suppress(OSError):
            self.tmp.unlink()


def _schema_metadata(meta: dict[str, Any]) -> dict[str, str]:
    return {f"pkm_xval:{k}": json.dumps(v, sort_keys=True) for k, v in meta.items()}


def _file_metadata(cfg: DatasetConfig) -> dict[str, Any]:
    s = cfg.sampling
    meta: dict[str, Any] = {
        "format": FORMAT,
        "parameters": cfg.params_dict(),
        "conventions": _conventions() if not cfg.generic else _generic_conventions(cfg),
        "run": {"friction": cfg.friction, "sampling": s.describe(), "models": list(cfg.models),
                "chunk_size": cfg.chunk_size, "reference_backend": cfg.backend},
        "versions": _versions(),
    }
    return json.loads(json.dumps(meta))  # exactly what a reader of the file gets back


def _assemble(cfg: DatasetConfig, stream: _FinalStream, chunk_meta: list[dict]) -> dict[str, Any]:
    """Complete the final file streamed by ``stream``: stats, checksum, rename into place.
    EmptyDatasetError (and no file) if no sample lies in the workspace."""
    chunks = cfg.chunks()
    s = cfg.sampling
    if not stream.complete:
        raise DatasetError(f"internal: {len(chunks) - stream.next} parts were not streamed")
    meta, n_rows = dict(stream.meta), stream.rows
    skipped: dict[str, int] = {}
    candidates = 0
    for m in chunk_meta:
        candidates += m["candidates"]
        for k, v in m["skipped"].items():
            skipped[k] = skipped.get(k, 0) + v
    if n_rows == 0:
        stream.abort()
        why = ", ".join(f"{k} {v}" for k, v in sorted(skipped.items())) or "none"
        hints = "".join(plane_hint(cfg.params, z) for z in (s.planes or ()))[:200]
        raise EmptyDatasetError(f"no sample lies in the workspace: all {s.n_indices} sample indices were skipped "
                                f"({why}); nothing written to {str(cfg.out)!r}{hints}")
    stats = {"rows": n_rows, "sample_indices": s.n_indices, "skipped": dict(sorted(skipped.items())),
             "candidates": candidates, "chunks": len(chunks)}
    if s.mode == "grid":
        nz, ny, nx = s.grid_shape()
        stats["grid_shape"] = {"nz": nz, "ny": ny, "nx": nx, "index": "sample = (iz * ny + iy) * nx + ix"}
    meta["stats"] = stats
    meta["checksum"] = {"algorithm": CHECKSUM_ALGORITHM, "value": stream.ck.hexdigest(),
                        "definition": CHECKSUM_DEFINITION, "covers": ["rows", "column names and units"]
                        + [f"pkm_xval:{k}" for k in CHECKSUM_METADATA_KEYS],
                        "verify": "python -m compare.dataset --verify FILE"}
    stream.finish(meta)
    return meta


# =============================================================== executors
def _serial(jobs: list[dict]) -> Iterator[dict]:
    for job in jobs:
        yield compute_chunk(job)


def _compute_and_write(job: dict[str, Any]) -> dict[str, Any]:
    """A worker process's job: compute the chunk and write its part file into the (locked)
    work directory itself, so that Parquet encoding runs in parallel and only the chunk's
    counts travel back to the driver."""
    import pyarrow as pa

    from urdf.validate import remember_summaries

    remember_summaries(job.get("urdf_summaries", {}))  # validated by the driver
    res = compute_chunk(job)
    schema = pa.ipc.read_schema(pa.py_buffer(job["part_schema"]))
    _write_part(Path(job["part_dir"]), res, schema, (job["chunk"], job["start"], job["stop"]))
    return {k: res[k] for k in ("chunk", "rows", "skipped", "candidates")} | {"written": True}


def _init_worker(sampling: dict | None = None) -> None:
    """What a worker process can do while the driver validates the description: its
    imports and the paper's circle trajectory (one per process)."""
    warnings.simplefilter("ignore")
    import pinmodel.compiled  # noqa: F401 - Pinocchio and the compiled core
    import pinmodel.pkm_3ups_up  # noqa: F401

    if sampling is not None and sampling.get("mode") == "trajectory":
        _circle_cached(int(sampling["samples"]))


def _warm_up() -> None:
    """A no-op job: submitting one per worker starts the processes (and their imports)."""


def _validated_description(job: dict[str, Any]) -> dict:
    """The driver validates the mechanism's URDF once (yourdfpy; about a second, mostly its
    import) while the workers start; the workers adopt the summary
    (:func:`urdf.validate.remember_summaries`) instead of importing yourdfpy each."""
    from compare.mechanisms.from_files.inputs import mechanism_from_options
    from urdf.validate import known_summaries, summarize_urdf

    mech = mechanism_from_options(job.get("mechanism"), tuple(map(tuple, job.get("robot", ()))))
    with warnings.catch_warnings():  # the parameters were checked (and warned about) at the start
        warnings.simplefilter("ignore")
        params = type(mech.default_params())(**json.loads(job["params_json"]))
    summarize_urdf(mech.description(params)[0])
    return known_summaries()


_BLAS_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def _single_threaded_blas():
    """Spawned workers inherit os.environ: one BLAS thread each (the matrices are 12 x 12;
    spinning BLAS threads of several workers would oversubscribe the cores). Variables the
    user has set are left alone."""
    added = [k for k in _BLAS_ENV if k not in os.environ]
    for k in added:
        os.environ[k] = "1"
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def _processes(jobs: list[dict], workers: int) -> Iterator[dict]:
    import multiprocessing as mp

    ctx = mp.get_context("spawn")  # no fork of a process that may hold threads (progress bar, dask)
    paper = bool(jobs) and jobs[0].get("mechanism", "3ups_up") == "3ups_up"
    with _single_threaded_blas(), ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                                       initargs=(jobs[0]["sampling"] if paper else None,)) as ex:
        pending = set()
        it = iter(jobs)
        try:
            for _ in range(workers):  # spawn the processes now: their start-up overlaps the validation
                ex.submit(_warm_up)
            summaries = _validated_description(jobs[0]) if jobs else {}
            for job in jobs:
                job["urdf_summaries"] = summaries
            for job in it:
                pending.add(ex.submit(_compute_and_write, job))
                if len(pending) >= 2 * workers:
                    break
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                    nxt = next(it, None)
                    if nxt is not None:
                        pending.add(ex.submit(_compute_and_write, nxt))
        except BrokenProcessPool as exc:
            raise DatasetError(
                f"--workers {workers}: a worker process died ({exc or 'BrokenProcessPool'}); the finished "
                "chunks are kept: run the same command again to resume (with fewer --workers or a smaller "
                "--chunk-size if memory ran out)") from exc
        finally:
            for fut in pending:
                fut.cancel()


def _connect(address):
    """A distributed.Client for ``address`` (returned as is if it already is a client)."""
    if hasattr(address, "submit"):
        return address
    try:
        from distributed import Client
    except ImportError as exc:
        raise DatasetError(f"--scheduler needs dask.distributed ({exc})") from exc
    try:
        return Client(address, timeout="10s")
    except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ValueError, TypeError (ucx://, tls://)
        hint = " (tls:// needs a TLS security configuration of dask)" if str(address).startswith("tls://") else ""
        raise DatasetError(f"--scheduler {address!r}: cannot connect ({type(exc).__name__}: {exc}){hint}") from exc


def _wait_for_workers(client, timeout: float) -> None:
    """Return when the cluster has a worker; DatasetError after ``timeout`` s without one."""
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError) as exc:
        raise DatasetError(f"--scheduler {client.scheduler.address!r}: no worker joined within {timeout:g} s "
                           "(--worker-timeout); start workers (dask worker ADDRESS) and run the same command "
                           "again") from exc


def _dask(jobs: list[dict], client, worker_timeout: float = 60.0) -> Iterator[dict]:
    """Run the chunks on a Dask cluster; at most 2 tasks per worker thread in flight. Without
    a worker for ``worker_timeout`` s (at the start or after all workers left): DatasetError."""
    from distributed import wait as dask_wait

    if not jobs:
        return
    _wait_for_workers(client, worker_timeout)
    n_threads = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))
    head, rest = jobs[: 2 * n_threads], iter(jobs[2 * n_threads:])
    pending = {client.submit(compute_chunk, j, pure=False) for j in head}
    try:
        while pending:
            try:
                done, pending = dask_wait(pending, timeout=min(5.0, worker_timeout), return_when="FIRST_COMPLETED")
            except TimeoutError:
                if not client.scheduler_info()["workers"]:
                    _wait_for_workers(client, worker_timeout)  # the workers left: wait for new ones, or fail
                continue
            for fut in done:
                res = fut.result()
                fut.release()
                yield res
                nxt = next(rest, None)
                if nxt is not None:
                    pending.add(client.submit(compute_chunk, nxt, pure=False))
    finally:
        for fut in pending:
            fut.cancel()


# =============================================================== driver
def generate(cfg: DatasetConfig, *, workers: int = 1, scheduler=None, progress: bool = False,
             after_chunk: Callable[[int], None] | None = None, worker_timeout: float = 60.0,
             note: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Compute (or resume) the dataset of ``cfg`` and write ``cfg.out``; return its metadata.

    ``scheduler``: a Dask scheduler address or a ``distributed.Client`` (trusted: the results
    of its workers are unpickled); ``worker_timeout``: seconds to wait for a worker of it.
    ``after_chunk`` (tests): called with the number of chunks written in this run after each one.
    ``note``: called with one line for the user when the run resumes an interrupted one ("resumed:
    K of N chunks were already done"); not in the file's metadata, which a resumed run writes
    byte for byte as an uninterrupted one.
    """
    schema = _schema(cfg.trajectory, cfg.models, cfg.mech() if cfg.generic else None)
    check_models_once(cfg.models, ",".join(cfg.models))  # a DatasetConfig built without config_from_args
    client = _connect(scheduler) if scheduler is not None else None
    try:
        return _generate(cfg, schema, workers, client, progress, after_chunk, worker_timeout, note)
    finally:
        if client is not None and client is not scheduler:
            client.close()


def _generate(cfg, schema, workers, client, progress, after_chunk, worker_timeout=60.0, note=None) -> dict[str, Any]:
    wd, created = _make_work_dir(cfg.out)
    discard = False
    try:
        with _lock(wd):  # first: a refused run touches nothing of a live one
            try:
                meta = _generate_locked(cfg, wd, schema, workers, client, progress, after_chunk, worker_timeout,
                                        note)
            except Exception:
                # A directory this run created that holds no finished chunk has nothing to resume,
                # but its manifest would refuse the corrected command ("cannot resume"). Ctrl-C
                # (not an Exception) and runs with finished chunks keep it for the resume.
                with contextlib.suppress(OSError):  # the run's own error is the one to report
                    if created and not _has_finished_part(wd):
                        _clear_work_dir(wd)
                        discard = True
                raise
            _clear_work_dir(wd)
    finally:
        if discard:
            with contextlib.suppress(OSError):
                wd.rmdir()  # only if empty: a user's file keeps it
    with contextlib.suppress(OSError):
        wd.rmdir()  # unless another run has locked it again meanwhile
    if isinstance(meta, EmptyDatasetError):
        raise meta
    return meta


def _generate_locked(cfg, wd, schema, workers, client, progress, after_chunk, worker_timeout,
                     note=None) -> dict[str, Any]:
    """The body of :func:`_generate` with the lock of ``wd`` held: the metadata of the written
    file, or the EmptyDatasetError to raise once the work directory is cleared."""
    _check_manifest(cfg, wd)
    _remove_dead_temps(cfg, wd)
    chunks = cfg.chunks()
    metas: dict[int, dict] = {}
    todo = []
    for info in chunks:
        path = _part_path(wd, info[0])
        m = _part_ok(path, schema, info) if path.exists() else None
        if m is None:
            with contextlib.suppress(OSError):
                path.unlink()
            todo.append(info)
        else:
            metas[info[0]] = m
    if metas and note is not None:
        note(f"resumed: {len(metas)} of {plural(len(chunks), 'chunk')} were already done")
    params_json = json.dumps(cfg.params_dict(), sort_keys=True)
    jobs = [{"params_json": params_json, "sampling": cfg.sampling.to_dict(), "friction": cfg.friction,
             "models": list(cfg.models), "chunk": c, "start": s, "stop": e, "backend": cfg.backend}
            for c, s, e in todo]
    if cfg.generic:
        for job in jobs:
            job["mechanism"] = cfg.mechanism
            job["robot"] = [list(o) for o in cfg.robot]
    by_chunk = {c: (c, s, e) for c, s, e in chunks}
    if client is not None:
        results = _dask(jobs, client, worker_timeout)
    elif workers > 1 and len(jobs) > 1:
        part_schema = schema.serialize().to_pybytes()
        for job in jobs:
            job.update(part_dir=str(wd), part_schema=part_schema)
        results = _processes(jobs, min(workers, len(jobs)))
    else:
        results = _serial(jobs)
    total_rows = cfg.sampling.n_indices
    done_rows = sum(e - s for c, s, e in chunks if c in metas)
    stream = _FinalStream(cfg, wd, schema)
    try:
        stream.advance(metas)  # parts of an interrupted run first
        with _progress(progress, total_rows, done_rows) as advance:
            written = 0
            for res in results:
                info = by_chunk[res["chunk"]]
                if not res.get("written"):
                    _write_part(wd, res, schema, info)
                metas[info[0]] = {"skipped": res["skipped"], "candidates": res["candidates"]}
                written += 1
                advance(info[2] - info[1])
                stream.advance(metas)  # into the final file while later chunks compute
                if after_chunk is not None:
                    after_chunk(written)
        stream.advance(metas)
        try:
            meta = _assemble(cfg, stream, [metas[c] for c, _, _ in chunks])
        except EmptyDatasetError as exc:
            meta = exc  # nothing of value: every chunk is empty and a rerun finds the same
    finally:
        stream.abort()  # a no-op once finish() has renamed the file
        # stop the executor (cancel, wait for running chunks) before the caller looks at
        # or clears the work directory: no worker may write into it afterwards
        close = getattr(results, "close", None)
        if close is not None:
            close()
    return meta


@contextlib.contextmanager
def _progress(enabled: bool, total: int, done: int):
    if not enabled:
        yield lambda n: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=Console(stderr=True), transient=True) as p:
        task = p.add_task("samples", total=total, completed=done)
        yield lambda n: p.advance(task, n)


# =============================================================== CLI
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
    """Add the ``dataset`` options to ``parser`` (a top-level parser or a subcommand's)."""
    parser.description = (parser.description or "") + (
        "Reference datasets (Parquet) of the 3UPS/UP manipulator: circle trajectory (Eq. 31), "
        "workspace grid (Eq. 34) or random states; see docs/datasets.md.")
    parser.add_argument("--mechanism", default=None, metavar="NAME",
                        help="mechanism (default: the paper's 3ups_up; others: --trajectory default or --random N, "
                        "columns from its declared terms; docs/datasets.md)")
    from compare.mechanisms.from_files.inputs import add_robot_option

    add_robot_option(parser)
    g = parser.add_argument_group("sampling (choose one)")
    g.add_argument("--trajectory", metavar="NAME",
                   help="trajectory sampling; NAME: circle (Eq. 31, one 5 s period); other mechanisms: default")
    g.add_argument("--grid", action="store_true",
                   help="grid over workspace plane(s) or a box, Eq. 34 poses only")
    g.add_argument("--random", type=_int, metavar="N",
                   help="N random states in --box, rejected outside Eq. 34")
    g.add_argument("--samples", type=_int, metavar="N",
                   help="trajectory: instants t = 5 k / N s (default 1000)")
    g.add_argument("--planes", type=float, nargs="+", metavar="Z", help="grid: Z planes, m (default 1.3)")
    g.add_argument("--box", type=float, nargs=6, metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"),
                   help=f"grid/random region, m (default {' '.join(map(str, DEFAULT_BOX))})")
    g.add_argument("--step", type=float, default=DEFAULT_STEP, metavar="DX",
                   help=f"grid spacing in X and Y, m (default {DEFAULT_STEP})")
    g.add_argument("--z-step", type=float, metavar="DZ",
                   help="grid: 3-D grid over the box Z range with this spacing")
    g.add_argument("--v-range", type=float, nargs=2, metavar=("LO", "HI"),
                   help="velocity components uniform in [LO, HI] m/s (random default "
                        f"{DEFAULT_V_RANGE[0]} {DEFAULT_V_RANGE[1]}; grid default v = 0)")
    g.add_argument("--a-range", type=float, nargs=2, metavar=("LO", "HI"),
                   help="acceleration components uniform in [LO, HI] m/s^2 (random default "
                        f"{DEFAULT_A_RANGE[0]} {DEFAULT_A_RANGE[1]}; grid default a = 0)")
    g.add_argument("--seed", type=_int, default=0, help="random seed (default 0)")
    m = parser.add_argument_group("models and output")
    m.add_argument("--params", metavar="TOML", help="mechanism parameter file (default: the paper's values)")
    m.add_argument("--models", metavar="LIST", default="",
                   help="also evaluate explicit models, comma list of: " + ", ".join(KNOWN_MODELS))
    m.add_argument("--friction", action=argparse.BooleanOptionalAction, default=False,
                   help="joint friction (Eqs. 28-30) in every model (default off)")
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
    x.add_argument("--quiet", action="store_true", help="no progress bar")
    add_backend_option(x)
    return parser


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
            if ok:
                say(f"{args.verify}: checksum OK ({CHECKSUM_ALGORITHM} {computed})")
                return 0
            say(f"{args.verify}: checksum MISMATCH (stored {stored or 'none'}, computed {computed})", sys.stderr)
            return 1
        cfg = config_from_args(args)
        show = not args.quiet and sys.stderr.isatty()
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
