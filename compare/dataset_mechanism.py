"""``pkm-xval dataset --mechanism NAME`` for a mechanism other than the paper's.

The execution machinery of :mod:`compare.dataset` (chunks, part files, lock, resume,
workers, Dask, checksum, verify) is shared; what differs is declared by the mechanism:

- columns: ``sample``, ``t`` (trajectory), the task coordinates ``c`` with ``c_dot``,
  ``c_ddot`` (SI), then per model (``ref``, then each of ``--models``, the mechanism's
  variants) the terms of :attr:`Mechanism.dataset_terms` flattened by the naming rule
  of ``docs/own-terms.md``: ``<model>_<term>_<i>_<j>...`` (1-based, C order), in the
  term's SI unit;
- sampling: ``--trajectory default`` (the mechanism's trajectory, ``--samples`` points)
  or ``--random N`` (the mechanism's random workspace states, seeded per chunk:
  ``SeedSequence(seed, spawn_key=(chunk,))``); a grid is not generic.

States the reference cannot evaluate (outside the workspace, singular) are skipped and
counted, as for the paper's mechanism; a variant's undefined values are null.
"""

from __future__ import annotations

import inspect
import json
import math
from typing import Any

import numpy as np

from compare.dataset_errors import check_models_once
from urdf.errors import PkmXvalError, PoseError


def _cols(info_name: str, shape: tuple[int, ...]) -> list[str]:
    if not shape:
        return [info_name]
    idx = np.indices(shape).reshape(len(shape), -1).T + 1
    return [info_name + "_" + "_".join(str(i) for i in row) for row in idx]


def term_shapes(mech) -> dict[str, tuple[int, ...]]:
    """Per-state shape of each dataset term (from one reference state on the trajectory)."""
    p = mech.default_params()
    st = mech.trajectory(2, p)
    b = mech.reference_batch(p, st.x[:1], st.xdot[:1], st.xddot[:1])
    by = {t.name: t for t in mech.terms}
    return {n: tuple(b[by[n].key].shape[1:]) for n in mech.dataset_terms}


def column_docs(mech, trajectory: bool, models=()) -> list[tuple[str, str, str]]:
    """(name, unit, description) of every column, file order."""
    cols = [("sample", "1", "sample index (trajectory instant or random draw); unique")]
    if trajectory:
        cols.append(("t", "s", f"time on the {mech.name} trajectory"))
    for c in mech.coordinates:
        cols.append((c.name, c.unit, c.meaning))
    for c in mech.coordinates:
        cols.append((f"{c.name}_dot", c.rate_units()[0], f"rate of {c.name}"))
    for c in mech.coordinates:
        cols.append((f"{c.name}_ddot", c.rate_units()[1], f"acceleration of {c.name}"))
    by = {t.name: t for t in mech.terms}
    shapes = term_shapes(mech)
    for prefix in ("ref", *models):
        who = "reference (Pinocchio loop-closure model)" if prefix == "ref" else f"explicit variant {prefix}"
        for n in mech.dataset_terms:
            t = by[n]
            cols += [(f"{prefix}_{c}", t.unit or "1", f"{t.meaning}, {who}") for c in _cols(n, shapes[n])]
    return cols


def conventions(mech) -> dict[str, Any]:
    return {
        "mechanism": f"{mech.name}: {mech.title}",
        "state": "task coordinates " + ", ".join(f"{c.name} [{c.unit}] ({c.meaning})" for c in mech.coordinates)
                 + "; *_dot, *_ddot their time derivatives",
        "columns": "<model>_<term>_<i>_<j>...: term entries, 1-based indices in C order (docs/own-terms.md)",
        "null": "undefined output of a variant; reference outputs are never null",
        "skipping": "states the reference cannot evaluate (workspace, assembly, singular) or whose outputs are "
                    "not all finite are omitted (gaps in `sample`; counted in stats.skipped)",
        "random": "per chunk c: the mechanism's random workspace states with seed "
                  "SeedSequence(seed, spawn_key=(c,)).generate_state(1)[0]",
    }


def _chunk_seed(seed: int, chunk: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=(chunk,)).generate_state(1)[0])


def compute_chunk(job: dict[str, Any]) -> dict[str, Any]:
    """Rows of one chunk (the job of :func:`compare.dataset.compute_chunk` plus ``mechanism``)."""
    from compare.mechanisms import get

    mech = get(job["mechanism"])
    params = type(mech.default_params())(**json.loads(job["params_json"]))
    s = job["sampling"]
    start, stop, chunk = job["start"], job["stop"], job["chunk"]
    if s["mode"] == "trajectory":
        st = mech.trajectory(s["samples"], params)
        idx = np.arange(start, stop)
        x, xd, xdd, t = st.x[idx], st.xdot[idx], st.xddot[idx], st.t[idx]
    else:
        st = mech.random_states(params, stop - start, _chunk_seed(s["seed"], chunk))
        idx = np.arange(start, stop)
        x, xd, xdd, t = st.x, st.xdot, st.xddot, None
    by = {tt.name: tt for tt in mech.terms}
    keep, rows, skipped = [], [], {}
    ref = mech.reference(params)
    # the dataset terms need no per-leg split: skip it where the mechanism's reference offers that
    extra = {"decompose": False} if "decompose" in inspect.signature(mech.reference_batch).parameters else {}
    extra["backend"] = job.get("backend", "compiled")
    # the whole chunk in one batch; a batch with a rejected state is halved until the
    # rejected states stand alone (they are skipped, not fatal): O(bad log n) batches
    pieces: list[tuple[int, Any]] = []

    def evaluate(lo: int, hi: int) -> None:
        try:
            pieces.append((lo, mech.reference_batch(params, x[lo:hi], xd[lo:hi], xdd[lo:hi], ref=ref, **extra)))
        except PoseError as exc:
            if hi - lo == 1:
                skipped[type(exc).__name__] = skipped.get(type(exc).__name__, 0) + 1
                return
            evaluate(lo, (lo + hi) // 2)
            evaluate((lo + hi) // 2, hi)

    if len(x):
        evaluate(0, len(x))
    rows_of = [(lo + i, b, i) for lo, b in pieces for i in range(b.n)]  # (state, its batch, row in it)
    for k, batch, i in rows_of:
        vals = [np.asarray(batch[by[n].key][i], float) for n in mech.dataset_terms]
        if not all(np.all(np.isfinite(v)) for v in vals):
            skipped["NonFiniteReference"] = skipped.get("NonFiniteReference", 0) + 1
            continue
        keep.append(k)
        rows.append(vals)
    keep_a = np.array(keep, dtype=int)
    cols: dict[str, np.ndarray] = {"sample": idx[keep_a].astype(np.int64)}
    if t is not None:
        cols["t"] = t[keep_a]
    for j, c in enumerate(mech.coordinates):
        cols[c.name], cols[f"{c.name}_dot"], cols[f"{c.name}_ddot"] = x[keep_a, j], xd[keep_a, j], xdd[keep_a, j]
    for i, n in enumerate(mech.dataset_terms):
        arr = np.array([r[i] for r in rows], float).reshape(len(keep), -1)
        for j, name in enumerate(_cols(n, np.shape(rows[0][i]) if rows else term_shapes(mech)[n])):
            cols[f"ref_{name}"] = arr[:, j] if len(keep) else np.zeros(0)
    for model in job["models"]:
        if len(keep):
            try:
                b = mech.evaluate(model, params, x[keep_a], xd[keep_a], xdd[keep_a], friction=job["friction"])
            except PkmXvalError as exc:
                raise PkmXvalError(f"--models {model}: the explicit variant failed at chunk {chunk}: {exc}") from exc
        for n in mech.dataset_terms:
            key = by[n].key
            shape = term_shapes(mech)[n]
            names = _cols(n, shape)
            if not len(keep) or key not in b.values:
                for name in names:
                    cols[f"{model}_{name}"] = np.full(len(keep), np.nan)
                continue
            vals = np.asarray(b[key], float).reshape(len(keep), -1).copy()
            vals[~np.asarray(b.mask(key), bool)] = np.nan
            for j, name in enumerate(names):
                cols[f"{model}_{name}"] = vals[:, j]
    return {"chunk": chunk, "columns": cols, "rows": len(keep), "skipped": skipped, "candidates": stop - start}


def validate(args, mech) -> dict[str, Any]:
    """The sampling of ``dataset --mechanism`` (DatasetError-compatible messages via PkmXvalError)."""
    if getattr(args, "grid", False):
        raise PkmXvalError(f"--grid: {mech.name} declares no grid; use --trajectory default or --random N")
    if args.trajectory is not None and args.trajectory not in ("default", mech.name):
        raise PkmXvalError(f"--trajectory {args.trajectory!r}: {mech.name} has one trajectory, 'default'")
    for opt in ("box", "planes", "z_step", "v_range", "a_range"):
        if getattr(args, opt, None) is not None:
            raise PkmXvalError(f"--{opt.replace('_', '-')}: applies to the 3ups_up mechanism only (the "
                               f"{mech.name} states come from its own trajectory and workspace sampler)")
    models = tuple(m.strip() for m in (args.models or "").split(",") if m.strip())
    for m in models:
        if m not in mech.variants:
            raise PkmXvalError(f"--models: unknown variant {m!r} of {mech.name}; "
                               f"choose from {', '.join(mech.variants)}")
    check_models_once(models, args.models)
    if not math.isfinite(float(args.seed)) or args.seed < 0:
        raise PkmXvalError(f"--seed {args.seed}: must be >= 0")
    return {"models": models}
