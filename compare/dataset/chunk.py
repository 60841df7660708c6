"""The rows of one chunk: the mechanism's sampling gives the states, its reference the
dataset terms (:meth:`Mechanism.dataset_reference`), its variants the models' columns.

A job (a dictionary, pickled to workers and Dask) names the mechanism (``mechanism``,
``robot``: the options :func:`compare.mechanisms.from_files.inputs.mechanism_from_options`
rebuilds it from), the parameters (``params_json``), the plan of the sampling
(``sampling``), ``friction``, ``models``, ``backend`` and the chunk (``chunk``, ``start``,
``stop``). States the reference cannot evaluate, or whose reference outputs are not all
finite (reason ``NonFiniteReference``), are skipped (indexed samplings) or redrawn, and
counted by reason.
"""

from __future__ import annotations

import json
import threading
import warnings
from typing import Any

import numpy as np

from compare.dataset.columns import dataset_terms, term_shapes
from compare.dataset_errors import DatasetError
from compare.naming import entry_names
from urdf.errors import PkmXvalError

NON_FINITE = "NonFiniteReference"  # skip reason: the reference returned NaN or inf
MAX_REJECT_FACTOR = 200  # redrawn samplings: give up after this many candidates per requested row (+1000)

_LOCAL = threading.local()


def _mechanism(job: dict[str, Any]):
    from compare.mechanisms.from_files.inputs import mechanism_from_options

    key = (job.get("mechanism"), json.dumps(job.get("robot", [])))
    cached = getattr(_LOCAL, "mech", None)
    if cached is None or cached[0] != key:
        _LOCAL.mech = (key, mechanism_from_options(job.get("mechanism"), tuple(map(tuple, job.get("robot", ())))))
    return _LOCAL.mech[1]


def params_from_dict(mech, d: dict[str, Any]):
    """The mechanism's parameters from their dictionary (``Mechanism.params_dict``), warnings
    silenced: they were given (and warned about) when the run started."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return type(mech.default_params())(**d)


def _reference(job: dict[str, Any]):
    """(mechanism, parameters, reference) of a job: one reference per worker (process or
    thread), rebuilt only if the mechanism or the parameters change."""
    mech = _mechanism(job)
    key = (id(mech), job["params_json"])
    cached = getattr(_LOCAL, "ref", None)
    if cached is None or cached[0] != key:
        params = params_from_dict(mech, json.loads(job["params_json"]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _LOCAL.ref = (key, mech, params, mech.reference(params))
    return _LOCAL.ref[1:]


def sampling_of(mech, mode: str):
    for s in mech.dataset_samplings():
        if s.mode == mode:
            return s
    raise DatasetError(f"{mech.name} declares no {mode} sampling")


def _count(into: dict[str, int], reasons: list[str], accept: np.ndarray, upto: int) -> None:
    """Add to ``into`` the reason of each candidate before ``upto`` that was not accepted."""
    for j in np.flatnonzero(~accept[:upto]):
        into[reasons[j]] = into.get(reasons[j], 0) + 1


def compute_chunk(job: dict[str, Any]) -> dict[str, Any]:
    """Rows of one chunk: {"chunk", "columns": {name: ndarray}, "rows", "skipped": {reason: n},
    "candidates"}."""
    mech, params, ref = _reference(job)
    plan = job["sampling"]
    sampling = sampling_of(mech, plan["mode"])
    chunk, start, stop = job["chunk"], job["start"], job["stop"]
    friction, backend = bool(job["friction"]), job.get("backend", "compiled")
    terms = dataset_terms(mech)

    def evaluate(x, xd, xdd, path):
        vals, ok, errors = mech.dataset_reference(params, x, xd, xdd, ref=ref, friction=friction, backend=backend,
                                                  path=path)
        n = len(x)
        accept = np.asarray(ok, bool).copy()
        for t in terms:
            if t.key in vals:
                accept &= np.isfinite(np.asarray(vals[t.key], float).reshape(n, -1)).all(axis=1)
        reasons = [errors[j] if not ok[j] else NON_FINITE for j in range(n)]
        return vals, accept, reasons

    skipped: dict[str, int] = {}
    if sampling.redraw:
        samples, x, xd, xdd, vals, tried = _redrawn(mech, params, sampling, plan, evaluate, chunk, start, stop,
                                                    skipped)
        t = None
    else:
        b = sampling.block(mech, params, plan, chunk, start, stop, ref)
        vals, accept, reasons = evaluate(b.x, b.xdot, b.xddot, sampling.path)
        _count(skipped, reasons, accept, len(b.x))
        keep = np.flatnonzero(accept)
        samples, x, xd, xdd = b.index[keep], b.x[keep], b.xdot[keep], b.xddot[keep]
        vals = {k: np.asarray(v, float)[keep] for k, v in vals.items()}
        t = b.t[keep] if b.t is not None else None
        tried = stop - start
    n = len(samples)
    cols: dict[str, np.ndarray] = {"sample": np.asarray(samples, dtype=np.int64)}
    if sampling.timed:
        cols["t"] = np.asarray(t, float)
    for j, c in enumerate(mech.coordinates):
        cols[c.name], cols[c.rate_column], cols[c.accel_column] = x[:, j], xd[:, j], xdd[:, j]
    shapes = {}
    for term in terms:
        v = vals.get(term.key)
        shapes[term.key] = tuple(np.shape(v)[1:]) if v is not None else term_shapes(mech, params)[term.key]
    _put(cols, "ref", terms, shapes, {k: np.asarray(v, float).reshape(n, *shapes[k]) for k, v in vals.items()}, n)
    for name in job["models"]:
        _put(cols, name, terms, shapes, _evaluate_model(mech, name, params, x, xd, xdd, friction, chunk, samples,
                                                        terms, shapes), n)
    return {"chunk": chunk, "columns": cols, "rows": n, "skipped": skipped, "candidates": tried}


def _put(cols: dict, prefix: str, terms, shapes: dict, vals: dict, n: int) -> None:
    for term in terms:
        names = entry_names(term.name, shapes[term.key])
        v = vals.get(term.key)
        flat = np.full((n, len(names)), np.nan) if v is None else np.asarray(v, float).reshape(n, len(names))
        for j, name in enumerate(names):
            cols[f"{prefix}_{name}"] = flat[:, j]


def _redrawn(mech, params, sampling, plan, evaluate, chunk: int, start: int, stop: int, skipped: dict):
    """A redrawn sampling's chunk: blocks of candidates until stop - start are accepted.

    The give-up rule is checked before each candidate as if they were evaluated one by one:
    more than MAX_REJECT_FACTOR per requested row (+1000) tried, or 2000 tried and none
    accepted. Returns (samples, x, xdot, xddot, term values, candidates tried)."""
    want = stop - start
    limit = MAX_REJECT_FACTOR * want + 1000
    rng = sampling.rng(plan, chunk)
    tried = accepted = 0
    parts: list[tuple] = []
    while accepted < want:
        x, xd, xdd = sampling.draw(mech, params, plan, rng, min(max(64, 3 * (want - accepted)), 20000))
        vals, accept, reasons = evaluate(x, xd, xdd, False)
        n = len(x)
        before = np.concatenate([[0], np.cumsum(accept)[:-1]])  # accepted candidates before candidate i
        hit = np.flatnonzero(accept & (before == want - accepted - 1))
        end = int(hit[0]) + 1 if len(hit) else n
        k = tried + np.arange(1, end + 1)
        bad = np.flatnonzero((k > limit) | ((k > 2000) & (accepted + before[:end] == 0)))
        if len(bad):
            i = int(bad[0])
            so_far = dict(skipped)  # the rejections of the candidates before the give-up
            _count(so_far, reasons, accept, i)
            raise sampling.give_up(mech, params, plan, chunk, accepted + int(before[i]), want, tried + i, so_far)
        tried += end
        _count(skipped, reasons, accept, end)
        take = np.flatnonzero(accept[:end])
        parts.append((x[take], xd[take], xdd[take], {key: np.asarray(v, float)[take] for key, v in vals.items()}))
        accepted += len(take)
    x, xd, xdd = (np.concatenate([p[j] for p in parts]) for j in range(3))
    vals = {key: np.concatenate([p[3][key] for p in parts]) for key in parts[0][3]}
    return start + np.arange(want), x, xd, xdd, vals, tried


# ------------------------------------------------------------------ explicit variants
def _model_failure(name: str, chunk: int, samples, exc: Exception) -> DatasetError:
    where = f"sample {samples[0]}" if len(samples) == 1 else f"chunk {chunk}"
    return DatasetError(f"--models {name}: the explicit model failed at {where} with "
                        f"{type(exc).__name__}: {exc} (not a pose error of the model: a bug to report)")


def _batch_values(name: str, b, n: int, terms, shapes: dict) -> dict[str, np.ndarray]:
    """The dataset terms of one variant's :class:`compare.models.Batch`, NaN (null) where its mask
    is False or the variant has no such term. An unexpected shape is a DatasetError, never
    silently null."""
    out = {}
    for term in terms:
        key, shape = term.key, shapes[term.key]
        if key not in b.values:
            continue
        try:
            val = np.array(b[key], dtype=float)
            mask = np.asarray(b.mask(key))
        except (KeyError, TypeError, ValueError) as exc:
            raise DatasetError(f"--models {name}: output {key} not numeric ({type(exc).__name__}: {exc})") from exc
        if val.shape != (n, *shape):
            raise DatasetError(f"--models {name}: output {key} has shape {val.shape}; "
                               f"expected {(n, *shape)} (one {shape} value per state)")
        if mask.shape != (n,) or mask.dtype != bool:
            raise DatasetError(f"--models {name}: mask of {key} has shape {mask.shape} and dtype {mask.dtype}; "
                               f"expected ({n},) bool")
        val[~mask] = np.nan
        out[key] = val
    return out


def _evaluate_model(mech, name: str, params, x, xd, xdd, friction: bool, chunk: int, samples, terms,
                    shapes) -> dict[str, np.ndarray]:
    """One variant over the accepted states of a chunk. A pkm-xval error of the batch (e.g. a
    pose the variant rejects) is retried state by state and only the failing states stay
    null; any other exception is a DatasetError."""
    n = len(x)
    if n == 0:
        return {}
    try:
        return _batch_values(name, mech.evaluate(name, params, x, xd, xdd, friction=friction), n, terms, shapes)
    except DatasetError:
        raise
    except PkmXvalError:
        pass  # one state failed the whole batch: evaluate state by state, failures stay null
    except Exception as exc:  # noqa: BLE001 - reported as one line with the model and chunk
        raise _model_failure(name, chunk, samples, exc) from exc
    out = {t.key: np.full((n, *shapes[t.key]), np.nan) for t in terms}
    for k in range(n):
        try:
            one = _batch_values(name, mech.evaluate(name, params, x[k:k + 1], xd[k:k + 1], xdd[k:k + 1],
                                                    friction=friction), 1, terms, shapes)
        except DatasetError:
            raise
        except PkmXvalError:
            continue
        except Exception as exc:  # noqa: BLE001
            raise _model_failure(name, chunk, samples[k:k + 1], exc) from exc
        for key, v in one.items():
            out[key][k] = v[0]
    return out
