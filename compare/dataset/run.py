"""The driver of a run: work directory, lock, resume from the finished parts, the executor,
the final file streamed as parts complete (``docs/datasets.md``, "Scale and safety")."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any

from compare.dataset import executors
from compare.dataset.columns import schema as dataset_schema
from compare.dataset.final import _assemble, _FinalStream
from compare.dataset.plan import DatasetConfig
from compare.dataset.storage import (
    _check_manifest,
    _clear_work_dir,
    _has_finished_part,
    _lock,
    _make_work_dir,
    _part_ok,
    _part_path,
    _remove_dead_temps,
    _write_part,
)
from compare.dataset_errors import EmptyDatasetError, check_models_once
from compare.terminal import plural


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
    schema = dataset_schema(cfg.mech(), cfg.timed, cfg.models, cfg.params)
    check_models_once(cfg.models, ",".join(cfg.models))  # a DatasetConfig built without config_from_args
    client = executors._connect(scheduler) if scheduler is not None else None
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
    common = cfg.job()
    jobs = [{**common, "chunk": c, "start": s, "stop": e} for c, s, e in todo]
    by_chunk = {c: (c, s, e) for c, s, e in chunks}
    if client is not None:
        results = executors._dask(jobs, client, worker_timeout)
    elif workers > 1 and len(jobs) > 1:
        part_schema = schema.serialize().to_pybytes()
        for job in jobs:
            job.update(part_dir=str(wd), part_schema=part_schema)
        results = executors._processes(jobs, min(workers, len(jobs)))
    else:
        results = executors._serial(jobs)
    total_rows = cfg.n_indices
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
