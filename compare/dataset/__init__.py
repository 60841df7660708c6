"""``pkm-xval dataset``: reference datasets of any mechanism as Parquet files, one implementation.

Every row is one state of the mechanism (its task coordinates, their rates and
accelerations, SI) with the reference's value of each term the mechanism declares for
datasets (:attr:`Mechanism.dataset_terms`) and, on request, those of its explicit
variants. What differs between mechanisms is what they declare
(:class:`compare.mechanisms.base.Mechanism`): coordinates, terms, variants, samplings
(:mod:`compare.mechanisms.sampling`; e.g. a grid of workspace planes), a faster reference.

Modules, in the order of a run:

- :mod:`compare.dataset.command`: the parser and ``run_dataset`` (``dataset_main``);
- :mod:`compare.dataset.plan`: the configuration validated from the arguments;
- :mod:`compare.dataset.columns`: the column rule, schema and conventions;
- :mod:`compare.dataset.chunk`: the rows of one chunk;
- :mod:`compare.dataset.executors`: this process, worker processes, Dask;
- :mod:`compare.dataset.run`: the driver (work directory, lock, resume);
- :mod:`compare.dataset.storage`: work directory, parts, lock;
- :mod:`compare.dataset.final`: the final file and its metadata;
- :mod:`compare.dataset.checksum`, :mod:`compare.dataset.verify`: the checksum, ``--verify``.

Columns, metadata, checksum: ``docs/datasets.md``.
"""

from __future__ import annotations

from compare.dataset.checksum import (
    CHECKSUM_ALGORITHM,
    FORMAT,
    canonical_json,
    content_checksum,
    read_metadata,
)
from compare.dataset.chunk import compute_chunk, params_from_dict
from compare.dataset.columns import SCHEMA_VERSION, column_docs, column_names
from compare.dataset.command import (
    _ArgumentError,
    _error,
    _Parser,
    _unexpected,
    build_dataset_parser,
    dataset_main,
    run_dataset,
)
from compare.dataset.plan import DatasetConfig, check_out, config_from_args
from compare.dataset.run import generate
from compare.dataset.storage import _lock, _make_work_dir, work_dir
from compare.dataset.verify import verify_file
from compare.dataset_errors import DatasetError, EmptyDatasetError
from compare.mechanisms.sampling import MAX_SAMPLE_INDICES

__all__ = [
    "CHECKSUM_ALGORITHM", "FORMAT", "MAX_SAMPLE_INDICES", "SCHEMA_VERSION", "DatasetConfig", "DatasetError",
    "EmptyDatasetError", "_ArgumentError", "_Parser", "_error", "_lock", "_make_work_dir", "_unexpected",
    "build_dataset_parser", "canonical_json", "check_out", "column_docs", "column_names", "compute_chunk",
    "config_from_args", "content_checksum", "dataset_main", "generate", "params_from_dict", "read_metadata",
    "run_dataset", "verify_file", "work_dir",
]
