"""The content checksum of a dataset file: the format name, the checksum definitions (one per
algorithm, so that files of an earlier version still verify), reading the metadata back.
Verification: :mod:`compare.dataset.verify`."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from compare.dataset_errors import DatasetError

FORMAT = "pkm-xval-dataset/1"
CHECKSUM_ALGORITHM = "sha256-columns-v3"
CHECKSUM_METADATA_KEYS = ("schema_version", "parameters", "run", "conventions")  # metadata covered by it
#: metadata keys each algorithm covers: v2 (files before the schema version, 2026-12-22) lacks schema_version
ALGORITHM_KEYS = {"sha256-columns-v2": ("parameters", "run", "conventions"),
                  "sha256-columns-v3": CHECKSUM_METADATA_KEYS}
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
    "metadata key k in (schema_version, parameters, run, conventions), m_k = sha256 of canonical_json(value of "
    "pkm_xval:k) = json.dumps(value, sort_keys=True, separators=(',', ':'), ensure_ascii=True) as ASCII "
    "(a missing key hashes as null); checksum = hex sha256 over, for each column in file order, "
    "utf8(name) + 0x00 + utf8(unit field metadata, empty if missing) + 0x00 + d_c (32 bytes), then for "
    "each k in that order, utf8('pkm_xval:' + k) + 0x00 + m_k (32 bytes)")


class _Checksum:
    """Streaming :data:`CHECKSUM_DEFINITION` (:data:`CHECKSUM_ALGORITHM`, or ``algorithm``).

    ``units``: unit of each column (same order as ``names``); ``metadata``: the pkm-xval
    metadata values (keys without prefix); only the keys of the algorithm
    (:data:`ALGORITHM_KEYS`) are used. The columns are whatever the file holds: the
    definition does not depend on how they are named.
    """

    def __init__(self, names: list[str], units: list[str], metadata: dict[str, Any],
                 algorithm: str = CHECKSUM_ALGORITHM):
        self.names = list(names)
        self.units = list(units)
        self.keys = ALGORITHM_KEYS[algorithm]
        self.meta = {k: metadata.get(k) for k in self.keys}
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
        for k in self.keys:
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
