"""The columns of a dataset file, derived from what the mechanism declares, by one rule.

In file order (``docs/datasets.md``):

- ``sample`` (int64, unique, increasing), ``t`` (timed samplings: a trajectory);
- the task coordinates ``c`` (:attr:`Mechanism.coordinates`), then their rates and
  accelerations under the names the coordinates declare (``Coordinate.rate_column``,
  ``accel_column``: ``c_dot``, ``c_ddot`` unless declared; the paper's ``vx``, ``ax``, the
  names of its states files too);
- for ``ref`` (the reference), then each of ``--models`` (the mechanism's variants), every
  entry of each term of :attr:`Mechanism.dataset_terms`: ``<model>_<term>_<i>_<j>...``
  (1-based indices in C order; a scalar term has none: the naming rule of
  ``docs/own-terms.md``), in the term's SI unit (:attr:`Mechanism.variant_units` where a
  variant's value has another).

Each field carries its ``unit`` and ``description`` as Arrow field metadata.
"""

from __future__ import annotations

import threading
from typing import Any

from compare.dataset_errors import DatasetError
from compare.naming import entry_names

SCHEMA_VERSION = 2  # 1: the files before 2026-12-22 (the paper's mechanism had column names of its own)
REFERENCE = "reference (Pinocchio loop-closure model)"
_SHAPES = threading.local()


def dataset_terms(mech) -> list:
    """The :class:`compare.registry.Term` of each of ``mech.dataset_terms``, in order."""
    by = {t.name: t for t in (*mech.terms, *mech.dataset_only_terms)}
    missing = [n for n in mech.dataset_terms if n not in by]
    if missing:
        raise DatasetError(f"{mech.name}: dataset_terms {missing} are not declared terms")
    return [by[n] for n in mech.dataset_terms]


def term_shapes(mech, params=None) -> dict[str, tuple[int, ...]]:
    """Per-state shape of each dataset term (term key -> shape): :meth:`Mechanism.dataset_shapes`,
    once per process and mechanism."""
    cache = getattr(_SHAPES, "cache", None)
    if cache is None:
        cache = _SHAPES.cache = {}
    key = (id(mech), mech.name)
    if key not in cache:
        shapes = mech.dataset_shapes(params if params is not None else mech.default_params())
        cache[key] = {t.key: tuple(shapes[t.name]) for t in dataset_terms(mech)}
    return cache[key]


def column_docs(mech, timed: bool, models=(), params=None) -> list[tuple[str, str, str]]:
    """(name, unit, description) of every column, file order."""
    cols = [("sample", "1", "sample index (trajectory instant, grid point or random draw); unique")]
    if timed:
        cols.append(("t", "s", f"time on the {mech.name} trajectory"))
    for c in mech.coordinates:
        cols.append((c.name, c.unit, c.meaning))
    for c in mech.coordinates:
        cols.append((c.rate_column, c.rate_units()[0], f"rate of {c.name}"))
    for c in mech.coordinates:
        cols.append((c.accel_column, c.rate_units()[1], f"acceleration of {c.name}"))
    shapes = term_shapes(mech, params)
    for prefix in ("ref", *models):
        who = REFERENCE if prefix == "ref" else f"explicit variant {prefix}"
        for t in dataset_terms(mech):
            unit = mech.variant_units.get((prefix, t.name), t.unit or "1")
            eq = f" ({t.eq})" if t.eq else ""
            cols += [(f"{prefix}_{c}", unit, f"{t.meaning}{eq}, {who}") for c in entry_names(t.name, shapes[t.key])]
    return cols


def column_names(mech, timed: bool, models=(), params=None) -> list[str]:
    return [c[0] for c in column_docs(mech, timed, models, params)]


def schema(mech, timed: bool, models=(), params=None):
    """The Arrow schema: ``sample`` int64, every other column float64 (null: undefined)."""
    import pyarrow as pa

    fields = []
    for name, unit, desc in column_docs(mech, timed, models, params):
        typ = pa.int64() if name == "sample" else pa.float64()
        fields.append(pa.field(name, typ, nullable=name != "sample", metadata={"unit": unit, "description": desc}))
    return pa.schema(fields)


def conventions(mech, sampling, plan: dict[str, Any]) -> dict[str, str]:
    """The file's ``conventions``: the column rule, nulls, skipping, the sampling, and the
    mechanism's own conventions (:attr:`Mechanism.conventions`, by topic)."""
    out = {
        "mechanism": f"{mech.name}: {mech.title}",
        "state": "task coordinates " + ", ".join(f"{c.name} [{c.unit}] ({c.meaning})" for c in mech.coordinates)
                 + "; *_dot, *_ddot their time derivatives",
        "columns": "<model>_<term>_<i>_<j>...: term entries, 1-based indices in C order (docs/own-terms.md); "
                   "model ref = the reference",
        "null": "undefined output of a variant; reference outputs are never null",
        "skipping": "states the reference cannot evaluate (workspace, assembly, singular, friction fixed point) "
                    "or whose outputs are not all finite are omitted (gaps in `sample`) or, for a redrawn "
                    "sampling, redrawn; counted by reason in stats.skipped",
        "sampling": sampling.convention(plan),
    }
    for c in mech.conventions:
        out.setdefault(c.topic, c.text)
    return out
