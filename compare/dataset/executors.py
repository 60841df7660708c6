"""Where the chunks run: in this process, in local worker processes (spawned; each writes its
own part files) or on a Dask cluster (trusted: its results are unpickled)."""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from compare.dataset import chunk as _chunk
from compare.dataset.chunk import compute_chunk
from compare.dataset.storage import _write_part
from compare.dataset_errors import DatasetError


def _serial(jobs: list[dict]) -> Iterator[dict]:
    for job in jobs:
        yield compute_chunk(job)


def _compute_and_write(job: dict[str, Any]) -> dict[str, Any]:
    """A worker process's job: compute the chunk and write its part file into the (locked)
    work directory itself, so that Parquet encoding runs in parallel and only the chunk's
    counts travel back to the driver."""
    import pyarrow as pa

    from urdf.validate import remember_summaries

    remember_summaries(job.get("urdf_summaries", {}))  # validated by the driver
    res = compute_chunk(job)
    schema = pa.ipc.read_schema(pa.py_buffer(job["part_schema"]))
    _write_part(Path(job["part_dir"]), res, schema, (job["chunk"], job["start"], job["stop"]))
    return {k: res[k] for k in ("chunk", "rows", "skipped", "candidates")} | {"written": True}


def _init_worker(job: dict[str, Any] | None = None) -> None:
    """What a worker process can do while the driver validates the description: its
    imports, the mechanism, and a trajectory's states (one per process)."""
    warnings.simplefilter("ignore")
    import pinmodel.compiled  # noqa: F401 - Pinocchio and the compiled core

    if job is None:
        return
    mech = _chunk._mechanism(job)
    sampling = _chunk.sampling_of(mech, job["sampling"]["mode"])
    if sampling.timed:
        with contextlib.suppress(Exception):  # only a head start: the chunk reports any error
            params = _chunk.params_from_dict(mech, json.loads(job["params_json"]))
            sampling.states(mech, params, int(job["sampling"]["samples"]))


def _warm_up() -> None:
    """A no-op job: submitting one per worker starts the processes (and their imports)."""


def _validated_description(job: dict[str, Any]) -> dict:
    """The driver validates the mechanism's URDF once (yourdfpy; about a second, mostly its
    import) while the workers start; the workers adopt the summary
    (:func:`urdf.validate.remember_summaries`) instead of importing yourdfpy each."""
    from urdf.validate import known_summaries, summarize_urdf

    mech = _chunk._mechanism(job)
    params = _chunk.params_from_dict(mech, json.loads(job["params_json"]))  # checked (and warned) at the start
    summarize_urdf(mech.description(params)[0])
    return known_summaries()


_BLAS_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def _single_threaded_blas():
    """Spawned workers inherit os.environ: one BLAS thread each (the matrices are 12 x 12;
    spinning BLAS threads of several workers would oversubscribe the cores). Variables the
    user has set are left alone."""
    added = [k for k in _BLAS_ENV if k not in os.environ]
    for k in added:
        os.environ[k] = "1"
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def _processes(jobs: list[dict], workers: int) -> Iterator[dict]:
    import multiprocessing as mp

    ctx = mp.get_context("spawn")  # no fork of a process that may hold threads (progress bar, dask)
    with _single_threaded_blas(), ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                                       initargs=(jobs[0] if jobs else None,)) as ex:
        pending = set()
        it = iter(jobs)
        try:
            for _ in range(workers):  # spawn the processes now: their start-up overlaps the validation
                ex.submit(_warm_up)
            summaries = _validated_description(jobs[0]) if jobs else {}
            for job in jobs:
                job["urdf_summaries"] = summaries
            for job in it:
                pending.add(ex.submit(_compute_and_write, job))
                if len(pending) >= 2 * workers:
                    break
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                    nxt = next(it, None)
                    if nxt is not None:
                        pending.add(ex.submit(_compute_and_write, nxt))
        except BrokenProcessPool as exc:
            raise DatasetError(
                f"--workers {workers}: a worker process died ({exc or 'BrokenProcessPool'}); the finished "
                "chunks are kept: run the same command again to resume (with fewer --workers or a smaller "
                "--chunk-size if memory ran out)") from exc
        finally:
            for fut in pending:
                fut.cancel()


def _connect(address):
    """A distributed.Client for ``address`` (returned as is if it already is a client)."""
    if hasattr(address, "submit"):
        return address
    try:
        from distributed import Client
    except ImportError as exc:
        raise DatasetError(f"--scheduler needs dask.distributed ({exc})") from exc
    try:
        return Client(address, timeout="10s")
    except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ValueError, TypeError (ucx://, tls://)
        hint = " (tls:// needs a TLS security configuration of dask)" if str(address).startswith("tls://") else ""
        raise DatasetError(f"--scheduler {address!r}: cannot connect ({type(exc).__name__}: {exc}){hint}") from exc


def _wait_for_workers(client, timeout: float) -> None:
    """Return when the cluster has a worker; DatasetError after ``timeout`` s without one."""
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError) as exc:
        raise DatasetError(f"--scheduler {client.scheduler.address!r}: no worker joined within {timeout:g} s "
                           "(--worker-timeout); start workers (dask worker ADDRESS) and run the same command "
                           "again") from exc


def _dask(jobs: list[dict], client, worker_timeout: float = 60.0) -> Iterator[dict]:
    """Run the chunks on a Dask cluster; at most 2 tasks per worker thread in flight. Without
    a worker for ``worker_timeout`` s (at the start or after all workers left): DatasetError."""
    from distributed import wait as dask_wait

    if not jobs:
        return
    _wait_for_workers(client, worker_timeout)
    n_threads = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))
    head, rest = jobs[: 2 * n_threads], iter(jobs[2 * n_threads:])
    pending = {client.submit(compute_chunk, j, pure=False) for j in head}
    try:
        while pending:
            try:
                done, pending = dask_wait(pending, timeout=min(5.0, worker_timeout), return_when="FIRST_COMPLETED")
            except TimeoutError:
                if not client.scheduler_info()["workers"]:
                    _wait_for_workers(client, worker_timeout)  # the workers left: wait for new ones, or fail
                continue
            for fut in done:
                res = fut.result()
                fut.release()
                yield res
                nxt = next(rest, None)
                if nxt is not None:
                    pending.add(client.submit(compute_chunk, nxt, pure=False))
    finally:
        for fut in pending:
            fut.cancel()
