"""The final file of a run: streamed from the part files while later chunks compute, then its
metadata (parameters, conventions, run, versions, stats, checksum, schema version) and the
rename into place."""

from __future__ import annotations

import contextlib
import json
import os
from typing import Any

import numpy as np

from compare.dataset.checksum import (
    CHECKSUM_ALGORITHM,
    CHECKSUM_DEFINITION,
    CHECKSUM_METADATA_KEYS,
    FORMAT,
    _Checksum,
    _units,
)
from compare.dataset.columns import SCHEMA_VERSION, conventions
from compare.dataset.plan import versions
from compare.dataset.storage import _fsync_dir, _part_path
from compare.dataset_errors import DatasetError, EmptyDatasetError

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

    def __init__(self, cfg, wd, schema):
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


def _file_metadata(cfg) -> dict[str, Any]:
    mech = cfg.mech()
    meta: dict[str, Any] = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "parameters": cfg.params_dict(),
        "conventions": conventions(mech, cfg.sampler(), cfg.sampling),
        "run": {"mechanism": mech.name, "friction": cfg.friction, "sampling": cfg.sampling,
                "models": list(cfg.models), "chunk_size": cfg.chunk_size, "reference_backend": cfg.backend},
        "versions": versions(),
    }
    return json.loads(json.dumps(meta))  # exactly what a reader of the file gets back


def _assemble(cfg, stream: _FinalStream, chunk_meta: list[dict]) -> dict[str, Any]:
    """Complete the final file streamed by ``stream``: stats, checksum, rename into place.
    EmptyDatasetError (and no file) if no sample lies in the workspace."""
    chunks = cfg.chunks()
    sampler, plan, n_indices = cfg.sampler(), cfg.sampling, cfg.n_indices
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
        hints = sampler.empty_hint(cfg.mech(), cfg.params, plan)
        raise EmptyDatasetError(f"no sample lies in the workspace: all {n_indices} sample indices were skipped "
                                f"({why}); nothing written to {str(cfg.out)!r}{hints}")
    stats = {"rows": n_rows, "sample_indices": n_indices, "skipped": dict(sorted(skipped.items())),
             "candidates": candidates, "chunks": len(chunks), **sampler.stats(plan)}
    meta["stats"] = stats
    meta["checksum"] = {"algorithm": CHECKSUM_ALGORITHM, "value": stream.ck.hexdigest(),
                        "definition": CHECKSUM_DEFINITION, "covers": ["rows", "column names and units"]
                        + [f"pkm_xval:{k}" for k in CHECKSUM_METADATA_KEYS],
                        "verify": "python -m compare.dataset --verify FILE"}
    stream.finish(meta)
    return meta


