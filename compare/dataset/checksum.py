"""The content checksum of a dataset file and its verification (``pkm-xval dataset --verify``):
the format names, the checksum definition, reading the file metadata back."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from compare.dataset_errors import DatasetError

FORMAT = "pkm-xval-dataset/1"
CHECKSUM_ALGORITHM = "sha256-columns-v2"
CHECKSUM_METADATA_KEYS = ("parameters", "run", "conventions")  # metadata covered by the checksum
_CANONICAL_NAN = np.frombuffer(np.array([0x7FF8000000000000], dtype="<u8").tobytes(), dtype="<f8")[0]


def _hash_values(h, col) -> None:
    """Feed one Arrow column chunk (in row order) into hash object h."""
    import pyarrow as pa

    if pa.types.is_integer(col.type):
        h.update(np.asarray(col.to_numpy(zero_copy_only=False), dtype="<i8").tobytes())
        return
    a = np.array(col.to_numpy(zero_copy_only=False), dtype="<f8")  # nulls -> NaN
    a[np.isnan(a)] = _CANONICAL_NAN
    h.update(a.tobytes())


def canonical_json(value: Any) -> bytes:
    """The canonical JSON of a metadata value, as hashed by the checksum."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode("ascii")


CHECKSUM_DEFINITION = (
    "rows in file order (sample ascending); per column, d_c = sha256 of its values as little-endian "
    "int64 (sample) or float64 (all others; null and every NaN encoded as 0x7FF8000000000000); per "
    "metadata key k in (parameters, run, conventions), m_k = sha256 of canonical_json(value of "
    "pkm_xval:k) = json.dumps(value, sort_keys=True, separators=(',', ':'), ensure_ascii=True) as ASCII "
    "(a missing key hashes as null); checksum = hex sha256 over, for each column in file order, "
    "utf8(name) + 0x00 + utf8(unit field metadata, empty if missing) + 0x00 + d_c (32 bytes), then for "
    "each k in that order, utf8('pkm_xval:' + k) + 0x00 + m_k (32 bytes)")


class _Checksum:
    """Streaming :data:`CHECKSUM_DEFINITION` (:data:`CHECKSUM_ALGORITHM`).

    ``units``: unit of each column (same order as ``names``); ``metadata``: the pkm-xval
    metadata values (keys without prefix); only :data:`CHECKSUM_METADATA_KEYS` are used.
    """

    def __init__(self, names: list[str], units: list[str], metadata: dict[str, Any]):
        self.names = list(names)
        self.units = list(units)
        self.meta = {k: metadata.get(k) for k in CHECKSUM_METADATA_KEYS}
        self.h = {n: hashlib.sha256() for n in self.names}

    def update(self, table) -> None:
        for n in self.names:
            col = table.column(n)
            for chunk in col.chunks:
                _hash_values(self.h[n], chunk)

    def hexdigest(self) -> str:
        total = hashlib.sha256()
        for n, u in zip(self.names, self.units, strict=True):
            total.update(n.encode("utf-8") + b"\0" + u.encode("utf-8") + b"\0" + self.h[n].digest())
        for k in CHECKSUM_METADATA_KEYS:
            total.update(f"pkm_xval:{k}".encode() + b"\0" + hashlib.sha256(canonical_json(self.meta[k])).digest())
        return total.hexdigest()


def _units(schema) -> list[str]:
    return [((f.metadata or {}).get(b"unit") or b"").decode("utf-8", "replace") for f in schema]


def content_checksum(tables: Iterable, schema, metadata: dict[str, Any]) -> str:
    """Checksum (:data:`CHECKSUM_ALGORITHM`) of the rows of ``tables`` (in order) with the
    column names and units of ``schema`` and the pkm-xval ``metadata`` (keys without prefix)."""
    c = _Checksum(schema.names, _units(schema), metadata)
    for t in tables:
        c.update(t)
    return c.hexdigest()


def _pkm_metadata(md: dict | None, path: str) -> dict[str, Any]:
    out = {}
    for k, v in (md or {}).items():
        try:
            k = k.decode("utf-8")
        except UnicodeDecodeError:
            continue  # not one of ours
        if k.startswith("pkm_xval:"):
            try:
                out[k[len("pkm_xval:"):]] = json.loads(v.decode("utf-8"))
            except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError
                raise DatasetError(f"{path!r}: metadata {k} is not valid JSON ({exc}); the file was damaged "
                                   "or edited") from exc
    return out


def _read_schema(path: str | Path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_schema(path)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise DatasetError(f"cannot read Parquet file {str(path)!r}: {exc}") from exc


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The pkm-xval metadata of a dataset file (keys without the ``pkm_xval:`` prefix)."""
    return _pkm_metadata(_read_schema(path).metadata, str(path))


def verify_file(path: str | Path) -> tuple[bool, str, str]:
    """Recompute the checksum of ``path`` (streaming, by row group) and compare it with the
    stored one; also checks that ``sample`` strictly increases. Returns (ok, stored, computed).
    DatasetError if the file is not a readable pkm-xval dataset or uses another algorithm."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = str(path)
    schema = _read_schema(path)
    md = _pkm_metadata(schema.metadata, p)
    if "sample" not in schema.names:
        raise DatasetError(f"--verify {p!r}: no 'sample' column; not a pkm-xval dataset file")
    ck = md.get("checksum")
    stored = ck.get("value", "") if isinstance(ck, dict) else ""
    stored = stored if isinstance(stored, str) else ""
    algorithm = ck.get("algorithm") if isinstance(ck, dict) else None
    if ck is not None and algorithm != CHECKSUM_ALGORITHM:
        raise DatasetError(f"--verify {p!r}: checksum algorithm {algorithm!r} is not {CHECKSUM_ALGORITHM!r}, "
                           "the only one this version verifies")
    c = _Checksum(schema.names, _units(schema), md)
    last = -1
    monotone = True
    try:
        pf = pq.ParquetFile(path)
        for rg in range(pf.num_row_groups):
            t = pf.read_row_group(rg)
            s = t.column("sample").to_numpy(zero_copy_only=False)
            if len(s):
                monotone &= bool(s[0] > last and np.all(np.diff(s) > 0))
                last = s[-1]
            c.update(t)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise DatasetError(f"--verify {p!r}: cannot read the rows ({type(exc).__name__}: {exc})") from exc
    computed = c.hexdigest()
    return (computed == stored and monotone), stored, computed

