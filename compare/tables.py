"""Tables of named float columns with JSON metadata, in three file formats.

The exchange format of ``pkm-xval states`` and ``pkm-xval check --terms``: a table is
an ordered set of equally long 1-D columns of numbers (``float64``; integers such as
``state_id`` are exact in a double) plus a JSON object of metadata. The format
follows the file name's suffix:

``.csv``
    Comma-separated, one header line of column names, one line per row. The
    metadata is the first line, ``# pkm-xval: {json}`` (one line of compact JSON);
    MATLAB reads the file with ``readtable(f, 'CommentStyle', '#')``, Octave and other
    readers skip the comment line. On input, every leading line that starts with
    ``#`` is skipped and the metadata line is optional; missing values are ``NaN``
    or an empty field. Floats are written with 17 significant digits (shortest
    round-trip repr), so a write/read round trip is exact.
``.parquet``
    One ``float64`` column per name (``int64`` for integer columns); the metadata
    as JSON under the schema metadata key ``pkm-xval``, the unit of each column
    also in its field metadata (``unit``). Nulls read as NaN.
``.mat``
    MATLAB 5/7 file (scipy.io): one struct variable (default name ``states``) whose
    fields are the columns as N x 1 double vectors, plus the metadata as a char
    variable ``pkm_xval_metadata``. On input, either one struct variable (any name)
    or top-level column vectors (MATLAB ``save(f, '-struct', 'S')``); 1 x N row
    vectors are accepted. MATLAB v7.3 (HDF5) files and MATLAB ``table`` objects
    cannot be read by scipy: save a struct with ``-v7``.

Units: the metadata key ``units`` maps column names to unit strings; on Parquet the
field metadata ``unit`` is read too (the two must agree). Checking units against
what a column must hold is the caller's job (:func:`same_unit` helps).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from urdf.errors import PkmXvalError
from urdf.files import missing_or_irregular

FORMATS = (".csv", ".parquet", ".mat")
METADATA_KEY = "pkm-xval"
"""Key of the metadata: Parquet schema metadata key, CSV comment prefix ``# pkm-xval:``."""
MAT_METADATA_VAR = "pkm_xval_metadata"
"""Name of the char variable that holds the metadata JSON in a .mat file."""
CSV_PREFIX = f"# {METADATA_KEY}:"

__all__ = ["CSV_PREFIX", "FORMATS", "MAT_METADATA_VAR", "METADATA_KEY", "Table", "TableError",
           "read_table", "same_unit", "table_format", "write_table"]


class TableError(PkmXvalError, ValueError):
    """A table file cannot be read or written: bad format, shape, value or metadata."""


@dataclass(frozen=True)
class Table:
    """Columns (name -> (N,) float64, file order), metadata and per-column units of one file."""

    path: Path
    columns: dict[str, np.ndarray]
    metadata: dict = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of rows."""
        return len(next(iter(self.columns.values()))) if self.columns else 0

    @property
    def names(self) -> list[str]:
        return list(self.columns)


def table_format(path: str | Path) -> str:
    """The format of ``path`` from its suffix (one of :data:`FORMATS`)."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise TableError(f"{str(path)!r}: unknown file type {suffix or '(no suffix)'!r}; "
                         f"use one of {', '.join(FORMATS)}")
    return suffix


# ------------------------------------------------------------------ units
_DIMENSIONLESS = {"", "1", "-", "none", "dimensionless", "rad/rad", "m/m", "(m/s)/(m/s)"}
_SYNONYMS = {"rad/m": "1/m", "rad/s^2": "1/s^2", "rad/s": "1/s", "kgm/s^2": "N", "newton": "N",
             "kilogram": "kg", "metre": "m", "meter": "m"}


def _norm_unit(u: str) -> str:
    if " per " in str(u):  # "m/s per m/s" (a velocity Jacobian): numerator over denominator
        a, b = (_norm_unit(x) for x in str(u).split(" per ", 1))
        if a == b:
            return "1"
        if a.endswith("/s") and b.endswith("/s"):  # rates over rates: the time cancels
            a, b = a[:-2], b[:-2]
        return _norm_unit(f"{a}/{b}") if "/" not in b else f"{a}/({b})"
    s = str(u).strip().replace(" ", "").replace("**", "^").replace("·", "*").replace("⋅", "*")
    s = re.sub(r"(?<=[a-zA-Z])(\d)$", r"^\1", s)  # "m/s2" -> "m/s^2"
    s = s.replace("*", "")
    if s.lower() in _DIMENSIONLESS:
        return "1"
    return _SYNONYMS.get(s, s)


def same_unit(a: str, b: str) -> bool:
    """True if unit strings ``a`` and ``b`` name the same SI unit.

    Spaces, ``**`` vs ``^``, ``m/s2`` vs ``m/s^2`` and the spellings of a pure number
    (``1``, ``-``, empty, ``dimensionless``) are ignored; radians count as 1
    (``rad/m`` = ``1/m``). Prefixes are not converted: ``mm`` is not ``m``.
    """
    return _norm_unit(a) == _norm_unit(b)


# ------------------------------------------------------------------ write
def _check_columns(columns: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    n = None
    for name, col in columns.items():
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or len(name) > 63:
            raise TableError(f"column name {name!r}: must be a letter then letters, digits or '_' "
                             "(at most 63 characters, a valid MATLAB identifier)")
        arr = np.asarray(col)
        if arr.ndim != 1:
            raise TableError(f"column {name!r}: expected a 1-D array, got shape {arr.shape}")
        if n is None:
            n = len(arr)
        elif len(arr) != n:
            raise TableError(f"column {name!r} has {len(arr)} rows, the first column has {n}")
        out[name] = arr
    return out


def _is_int(arr: np.ndarray) -> bool:
    return arr.dtype.kind in "iub"


def _fmt_float(x: float) -> str:
    if math.isnan(x):
        return "NaN"  # MATLAB and Octave spellings
    if math.isinf(x):
        return "Inf" if x > 0 else "-Inf"
    return repr(float(x))


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_table(path: str | Path, columns: Mapping[str, np.ndarray], metadata: Mapping | None = None,
                units: Mapping[str, str] | None = None, *, struct_name: str = "states") -> Path:
    """Write ``columns`` (name -> (N,) numbers) with ``metadata`` to ``path`` (format by suffix).

    ``units`` (column -> unit) is stored as ``metadata["units"]`` (and as Parquet field
    metadata). ``struct_name`` names the struct variable of a .mat file. The file is
    written to a temporary name next to ``path`` and renamed, so a reader never sees a
    half-written file.
    """
    path = Path(path)
    fmt = table_format(path)
    cols = _check_columns(columns)
    meta = dict(metadata or {})
    if units:
        meta["units"] = {k: str(v) for k, v in units.items()}
    meta_json = json.dumps(meta, separators=(",", ":"), allow_nan=False)
    if fmt == ".csv":
        def write(tmp: Path) -> None:
            buf = io.StringIO()
            buf.write(f"{CSV_PREFIX} {meta_json}\n")
            buf.write(",".join(cols) + "\n")
            conv = [(lambda x: str(int(x))) if _is_int(c) else (lambda x: _fmt_float(float(x))) for c in cols.values()]
            for row in zip(*cols.values(), strict=True):
                buf.write(",".join(f(x) for f, x in zip(conv, row, strict=True)) + "\n")
            tmp.write_text(buf.getvalue(), encoding="utf-8")
    elif fmt == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        fields, arrays = [], []
        for name, c in cols.items():
            typ = pa.int64() if _is_int(c) else pa.float64()
            fmeta = {"unit": str(units[name])} if units and name in units else None
            fields.append(pa.field(name, typ, metadata=fmeta))
            arrays.append(pa.array(c.astype(np.int64 if _is_int(c) else np.float64), type=typ))
        schema = pa.schema(fields, metadata={METADATA_KEY: meta_json})

        def write(tmp: Path) -> None:
            pq.write_table(pa.Table.from_arrays(arrays, schema=schema), tmp)
    else:
        from scipy.io import savemat

        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", struct_name):
            raise TableError(f"struct name {struct_name!r}: not a valid MATLAB identifier")
        struct = {name: np.asarray(c, dtype=float).reshape(-1, 1) for name, c in cols.items()}

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as f:
                savemat(f, {struct_name: struct, MAT_METADATA_VAR: meta_json}, oned_as="column")
    _atomic_write(path, write)
    return path


# ------------------------------------------------------------------ read
def _metadata_from_json(text: str, path: Path, where: str) -> dict:
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TableError(f"{path}: the metadata {where} is not valid JSON ({exc.msg} at character {exc.pos})"
                         ) from exc
    if not isinstance(meta, dict):
        raise TableError(f"{path}: the metadata {where} must be a JSON object, got {type(meta).__name__}")
    return meta


def _read_csv(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    try:
        text = path.read_text(encoding="utf-8-sig")  # -sig: a spreadsheet's byte-order mark
    except UnicodeDecodeError as exc:
        raise TableError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from exc
    lines = text.splitlines()
    meta: dict = {}
    k = 0
    while k < len(lines) and (lines[k].startswith("#") or not lines[k].strip()):
        if lines[k].startswith(CSV_PREFIX):
            meta = _metadata_from_json(lines[k][len(CSV_PREFIX):], path, f"on line {k + 1}")
        k += 1
    if k == len(lines):
        raise TableError(f"{path}: no header line (the file has no column names)")
    rows = list(csv.reader(lines[k:]))
    header = [h.strip() for h in rows[0]]
    for j, h in enumerate(header):
        if not h:
            raise TableError(f"{path}: column {j + 1} of the header (line {k + 1}) has no name")
    body = []
    for i, r in enumerate(rows[1:], start=k + 2):
        if not any(c.strip() for c in r):
            continue
        if len(r) != len(header):
            raise TableError(f"{path}: line {i} has {len(r)} fields, the header has {len(header)}")
        body.append((i, r))
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        if name in cols:
            raise TableError(f"{path}: column {name!r} appears twice in the header")
        raw = [r[j].strip() or "nan" for _, r in body]
        try:
            cols[name] = np.array(raw, dtype=float)
        except ValueError:
            for (i, r), s in zip(body, raw, strict=True):
                try:
                    float(s)
                except ValueError:
                    raise TableError(f"{path}: column {name!r}, line {i}: {r[j].strip()!r} is not a number"
                                     ) from None
            raise
    return cols, meta


def _read_parquet(path: Path) -> tuple[dict[str, np.ndarray], dict, dict[str, str]]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        t = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise TableError(f"{path}: not a readable Parquet file ({exc})") from exc
    md = t.schema.metadata or {}
    raw = md.get(METADATA_KEY.encode())
    meta = _metadata_from_json(raw.decode("utf-8", "replace"), path, f"(schema key {METADATA_KEY!r})") \
        if raw is not None else {}
    cols: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for f, col in zip(t.schema, t.columns, strict=True):
        if f.name in cols:
            raise TableError(f"{path}: column {f.name!r} appears twice")
        if not (pa.types.is_integer(f.type) or pa.types.is_floating(f.type) or pa.types.is_boolean(f.type)):
            what = "a list per row (wrong shape: one number per row expected)" if pa.types.is_list(f.type) \
                or pa.types.is_fixed_size_list(f.type) else f"of type {f.type}"
            raise TableError(f"{path}: column {f.name!r} is {what}; columns must be numbers")
        cols[f.name] = col.cast(pa.float64()).to_numpy(zero_copy_only=False).astype(float)
        if f.metadata and b"unit" in f.metadata:
            units[f.name] = f.metadata[b"unit"].decode("utf-8", "replace")
    return cols, meta, units


def _read_mat(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError

    try:
        data = loadmat(path, simplify_cells=True)
    except NotImplementedError as exc:  # scipy's answer to HDF5-based v7.3 files
        raise TableError(f"{path}: MATLAB v7.3 (HDF5) files cannot be read; save with "
                         "save(FILE, '-struct', 'S', '-v7')") from exc
    except (MatReadError, ValueError, TypeError, OSError) as exc:
        raise TableError(f"{path}: not a readable MATLAB .mat file ({exc})") from exc
    variables = {k: v for k, v in data.items() if not k.startswith("__")}
    meta: dict = {}
    if MAT_METADATA_VAR in variables:
        text = variables.pop(MAT_METADATA_VAR)
        if not isinstance(text, str):
            raise TableError(f"{path}: variable {MAT_METADATA_VAR!r} must be a char array (JSON text)")
        meta = _metadata_from_json(text, path, f"(variable {MAT_METADATA_VAR!r})")
    if len(variables) == 1 and isinstance(next(iter(variables.values())), dict):
        variables = next(iter(variables.values()))
    cols: dict[str, np.ndarray] = {}
    hint = ("; save a struct of column vectors: S = table2struct(T, 'ToScalar', true); "
            "save(FILE, '-struct', 'S')")
    for name, val in variables.items():
        if isinstance(val, dict):
            raise TableError(f"{path}: variable {name!r} is a struct next to other variables; give either one "
                             "struct of column vectors or only column vectors")
        arr = np.asarray(val)
        if arr.dtype.kind not in "biuf":
            raise TableError(f"{path}: variable {name!r} is not numeric (numpy dtype {arr.dtype})" + hint)
        arr = np.atleast_1d(arr)
        if arr.ndim != 1:
            raise TableError(f"{path}: variable {name!r} has shape {arr.shape}; expected an N x 1 column vector")
        cols[name] = arr.astype(float)
    return cols, meta


def read_table(path: str | Path) -> Table:
    """Read a table written by :func:`write_table` or by the user's own code (format by suffix).

    Raises
    ------
    TableError
        Unknown suffix, missing or unreadable file, non-numeric or non-1-D column,
        columns of different lengths, malformed metadata, conflicting units.
    """
    path = Path(path)
    fmt = table_format(path)
    if not path.is_file():  # a FIFO or a device is not read (it could block or never end)
        raise TableError(f"{str(path)!r}: {missing_or_irregular(path)}")
    units: dict[str, str] = {}
    try:
        if fmt == ".csv":
            cols, meta = _read_csv(path)
        elif fmt == ".parquet":
            cols, meta, units = _read_parquet(path)
        else:
            cols, meta = _read_mat(path)
    except OSError as exc:
        raise TableError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    if not cols:
        raise TableError(f"{path}: no columns")
    lengths = {name: len(c) for name, c in cols.items()}
    first = next(iter(lengths))
    for name, n in lengths.items():
        if n != lengths[first]:
            raise TableError(f"{path}: column {name!r} has {n} rows, column {first!r} has {lengths[first]}")
    meta_units = meta.get("units", {})
    if not isinstance(meta_units, dict):
        raise TableError(f"{path}: metadata 'units' must be an object mapping column names to units")
    for name, u in meta_units.items():
        if name in units and not same_unit(units[name], str(u)):
            raise TableError(f"{path}: column {name!r} has unit {units[name]!r} in its field metadata but "
                             f"{u!r} in the metadata 'units'")
        units.setdefault(name, str(u))
    return Table(path, cols, meta, units)
