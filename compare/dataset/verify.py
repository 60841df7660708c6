"""``pkm-xval dataset --verify FILE``: recompute a file's checksum and compare it with the stored one.

Files of every checksum algorithm this version knows (:data:`compare.dataset.checksum.ALGORITHM_KEYS`)
verify, those written before the schema version (``sha256-columns-v2``) included: the
checksum is over the columns the file holds and its metadata, whatever the column names.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.dataset.checksum import ALGORITHM_KEYS, _Checksum, _pkm_metadata, _read_schema, _units
from compare.dataset_errors import DatasetError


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
    if ck is not None and algorithm not in ALGORITHM_KEYS:
        raise DatasetError(f"--verify {p!r}: checksum algorithm {algorithm!r} is not one this version verifies "
                           f"({', '.join(ALGORITHM_KEYS)})")
    c = _Checksum(schema.names, _units(schema), md, algorithm if algorithm in ALGORITHM_KEYS else
                  next(reversed(ALGORITHM_KEYS)))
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

