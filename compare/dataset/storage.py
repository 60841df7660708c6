"""The files of a dataset run: the work directory beside the output (marker, manifest, part
files written atomically, the lock of one writer, removal of dead temporaries)."""

from __future__ import annotations

import contextlib
import json
import os
import re
import socket
import time
from pathlib import Path
from typing import Any

import numpy as np

from compare.dataset.checksum import FORMAT
from compare.dataset_errors import DatasetError


def work_dir(out: Path) -> Path:
    """Work directory of a run writing ``out``: ``<out>.work`` next to it."""
    return out.with_name(out.name + ".work")


def _part_path(wd: Path, chunk: int) -> Path:
    return wd / f"part-{chunk:06d}.parquet"


def _fsync_dir(d: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(d, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _table(cols: dict[str, np.ndarray], schema):
    import pyarrow as pa

    arrays = []
    for f in schema:
        a = cols[f.name]
        if f.name == "sample":
            arrays.append(pa.array(a, type=pa.int64()))
        else:
            a = np.asarray(a, dtype=float)
            arrays.append(pa.array(a, type=pa.float64(), mask=~np.isfinite(a)))
    return pa.Table.from_arrays(arrays, schema=schema)


def _write_part(wd: Path, result: dict[str, Any], schema, chunk_info: tuple[int, int, int]) -> None:
    import pyarrow.parquet as pq

    chunk, start, stop = chunk_info
    meta = {"chunk": chunk, "start": start, "stop": stop, "rows": result["rows"],
            "skipped": result["skipped"], "candidates": result["candidates"]}
    table = _table(result["columns"], schema).replace_schema_metadata(
        {"pkm_xval:chunk": json.dumps(meta, sort_keys=True)})
    path = _part_path(wd, chunk)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        # temporary: no compression; no dictionary, which doubles never repeat enough for
        # and whose fallback made writing 3x slower
        pq.write_table(table, f, compression="none", use_dictionary=False)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(wd)


def _part_ok(path: Path, schema, chunk_info) -> dict[str, Any] | None:
    """Chunk metadata of a finished part file, or None if it is unusable (then redone)."""
    import pyarrow.parquet as pq

    try:
        sch = pq.read_schema(path)
        meta = json.loads(sch.metadata[b"pkm_xval:chunk"].decode())
        nrows = pq.read_metadata(path).num_rows
    except Exception:  # noqa: BLE001 - any unreadable part is recomputed
        return None
    if (sch.remove_metadata() != schema.remove_metadata() or meta.get("rows") != nrows
            or [meta.get("chunk"), meta.get("start"), meta.get("stop")] != list(chunk_info)):
        return None
    return meta


def _pid_alive(pid: int) -> bool:
    """True if a process with this id exists on this host (os.kill(pid, 0))."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, owned by someone else
    except OverflowError:
        return False
    return True


def _read_lock(lock: Path) -> tuple[bytes, dict | None]:
    """(raw bytes, parsed {"pid", "host"} or None if empty/garbled); FileNotFoundError if gone.
    A lock is created empty and written right away: garbled content is re-read for up to 1 s."""
    raw = b""
    for _ in range(20):
        raw = lock.read_bytes()
        try:
            info = json.loads(raw.decode("utf-8"))
        except ValueError:
            time.sleep(0.05)
            continue
        if isinstance(info, dict) and isinstance(info.get("pid"), int) and isinstance(info.get("host"), str):
            return raw, info
        break
    return raw, None


def _remove_stale_lock(lock: Path, me: dict[str, Any]) -> None:
    """Remove ``lock`` if its process is gone; DatasetError if it belongs to a live run (or to
    another host, whose processes cannot be checked). Returns also when the lock vanished."""
    try:
        raw, other = _read_lock(lock)
    except FileNotFoundError:
        return
    if other is not None:
        if other["host"] != me["host"]:
            raise DatasetError(f"work directory {str(lock.parent)!r} is locked by process {other['pid']} on host "
                               f"{other['host']!r}; wait for it, or delete {str(lock)!r} if no such run is active")
        if _pid_alive(other["pid"]):
            raise DatasetError(f"work directory {str(lock.parent)!r} is in use by process {other['pid']}; wait "
                               f"for it, or delete {str(lock)!r} if no such run is active")
    # stale (dead process, or garbled for 1 s): move it aside atomically, and make sure what was
    # moved is the stale lock and not the fresh one of a process that took it over meanwhile
    aside = lock.with_name(f"{lock.name}.stale-{os.getpid()}")
    try:
        os.rename(lock, aside)
    except FileNotFoundError:
        return
    try:
        if aside.read_bytes() != raw:
            with contextlib.suppress(OSError):
                os.link(aside, lock)  # give it back (fails if yet another run holds a lock now)
            raise DatasetError(f"work directory {str(lock.parent)!r} was just locked by another run; "
                               "wait for it and try again")
    finally:
        with contextlib.suppress(OSError):
            aside.unlink()


@contextlib.contextmanager
def _lock(wd: Path):
    """Exclusive use of a work directory: ``lock`` created atomically (O_CREAT | O_EXCL) with
    {"pid", "host"}; a lock of a dead process of this host is taken over."""
    lock = wd / "lock"
    me = {"pid": os.getpid(), "host": socket.gethostname()}
    for _ in range(10):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            _remove_stale_lock(lock, me)
            continue
        try:
            os.write(fd, json.dumps(me).encode())
            os.fsync(fd)
        finally:
            os.close(fd)
        break
    else:
        raise DatasetError(f"cannot take the lock {str(lock)!r}: other runs keep taking it")
    try:
        yield
    finally:
        with contextlib.suppress(OSError, ValueError):
            if json.loads(lock.read_text()) == me:
                lock.unlink()


WORK_MARKER = "pkm-xval-work.json"  # written into a work directory right after creating it
WORK_FORMAT = "pkm-xval-dataset-work/1"


def _is_our_work_dir(wd: Path) -> bool:
    """A work directory is ours if it holds our marker (or, from older versions, our manifest)."""
    for name, key in ((WORK_MARKER, WORK_FORMAT), ("manifest.json", FORMAT)):
        try:
            if json.loads((wd / name).read_text(encoding="utf-8")).get("format") == key:
                return True
        except (OSError, ValueError, AttributeError):
            continue
    return False


def _make_work_dir(out: Path) -> tuple[Path, bool]:
    """The work directory of ``out``: created with our marker, or an existing one that carries
    it. A symbolic link, a file, or a directory without the marker is refused (never emptied).
    Returns (directory, whether this call created it: only then may a failed run remove it)."""
    wd = work_dir(out)
    try:
        wd.mkdir()
    except FileExistsError:
        if wd.is_symlink():
            raise DatasetError(f"work directory {str(wd)!r} is a symbolic link; refusing to use it (remove the "
                               "link)") from None
        if not wd.is_dir():
            raise DatasetError(f"{str(wd)!r} exists and is not a directory; remove it") from None
        if not _is_our_work_dir(wd):
            raise DatasetError(f"{str(wd)!r} exists and is not a pkm-xval work directory (no {WORK_MARKER}); "
                               "refusing to use it: remove or rename it") from None
        return wd, False
    except OSError as exc:
        raise DatasetError(f"cannot create work directory {str(wd)!r}: {exc.strerror}") from exc
    _atomic_write_bytes(wd / WORK_MARKER, json.dumps({"format": WORK_FORMAT, "out": out.name}).encode())
    return wd, True


def _has_finished_part(wd: Path) -> bool:
    """True if ``wd`` holds a finished part file (temporary ``*.tmp-PID`` names do not count)."""
    return any(_OURS.match(q.name) and q.name.startswith("part-") for q in wd.iterdir())


def _check_manifest(cfg, wd: Path) -> None:
    """Refuse a resume with different arguments; write the manifest of a new run (lock held)."""
    ident = json.loads(json.dumps(cfg.identity()))
    manifest = wd / "manifest.json"
    try:
        old = json.loads(manifest.read_text(encoding="utf-8"))
    except FileNotFoundError:
        old = None
    except (OSError, ValueError) as exc:
        raise DatasetError(f"unreadable resume manifest {str(manifest)!r} ({exc}); remove {str(wd)!r} "
                           "to start afresh") from exc
    if old is None:
        _atomic_write_bytes(manifest, json.dumps(ident, indent=1, sort_keys=True).encode())
        return
    if not isinstance(old, dict):
        old = {"manifest": old}
    if old != ident:
        diff = sorted(k for k in set(old) | set(ident) if old.get(k) != ident.get(k))
        raise DatasetError(
            f"cannot resume: {str(wd)!r} holds an interrupted run with different arguments "
            f"(differs in: {', '.join(diff)}); rerun with the same arguments, or remove {str(wd)!r}")


#: the names this tool writes into its work directory (anything else there is left alone)
_OURS = re.compile(r"^(part-\d{6}\.parquet|manifest\.json|" + re.escape(WORK_MARKER) + r")$")
_OUR_TMP = re.compile(r"^(part-\d{6}\.parquet|manifest\.json|final|" + re.escape(WORK_MARKER)
                      + r")\.tmp-(\d+)$")


def _remove_dead_temps(cfg, wd: Path) -> None:
    """Delete half-written parts / final files of killed runs (lock held): only our own
    temporary names in our work directory, of processes that are not alive (or this one,
    which has written nothing yet). Nothing outside the work directory is touched."""
    for path in wd.iterdir():
        m = _OUR_TMP.match(path.name)
        if m is None or path.is_symlink() or not path.is_file():
            continue
        pid = int(m.group(2))
        if pid == os.getpid() or not _pid_alive(pid):
            with contextlib.suppress(OSError):
                path.unlink()


def _clear_work_dir(wd: Path) -> None:
    """Remove the files of a finished run, the marker last (lock held): only names this tool
    writes; anything else (a user's file) stays, and then so does the directory."""
    for path in sorted(wd.iterdir(), key=lambda q: q.name == WORK_MARKER):
        if (_OURS.match(path.name) or _OUR_TMP.match(path.name)) and not path.is_symlink() and path.is_file():
            with contextlib.suppress(OSError):
                path.unlink()

