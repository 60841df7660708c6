"""Writing output files: each one created new, never over a file that is already there.

pkm-xval never deletes or overwrites a file it did not create. The commands that write
named files (``urdf --out DIR``, ``sensitivity --out FILE --plot FILE``, ``python -m
urdf.cassie --out DIR``) check every target before writing any, then write each to a
temporary name and link it into place: the link fails if the target appeared meanwhile,
and an interrupted run leaves no half-written file under the target's name.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable
from pathlib import Path

from urdf.errors import PkmXvalError


class OutputExistsError(PkmXvalError, FileExistsError):
    """An output file already exists; pkm-xval does not overwrite it."""


def _exists_error(path: Path, option: str) -> OutputExistsError:
    return OutputExistsError(f"{option} {str(path)!r} exists (never overwritten): remove it or choose another {option}")


def refuse_existing(paths: Iterable[str | Path], option: str = "--out") -> None:
    """Raise :class:`OutputExistsError` (naming the file and the option) if any path exists
    (a dangling symbolic link counts: writing through it would create a file elsewhere)."""
    for p in paths:
        p = Path(p)
        if p.exists() or p.is_symlink():
            raise _exists_error(p, option)


def write_new(path: str | Path, data: str | bytes, option: str = "--out") -> Path:
    """Create ``path`` with ``data`` (str: UTF-8); :class:`OutputExistsError` if it exists."""
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "xb") as fh:
        fh.write(raw)
    try:
        os.link(tmp, path)  # atomic, and fails if the target exists
    except FileExistsError:
        raise _exists_error(path, option) from None
    except OSError:  # a file system without hard links: exclusive create of the target itself
        try:
            with open(path, "xb") as fh:
                fh.write(raw)
        except FileExistsError:
            raise _exists_error(path, option) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
    return path


def write_new_files(targets: Iterable[tuple[str | Path, str | bytes]], option: str = "--out") -> list[Path]:
    """Write several new files, all or none refused: every target is checked first."""
    targets = [(Path(p), d) for p, d in targets]
    refuse_existing([p for p, _ in targets], option)
    return [write_new(p, d, option) for p, d in targets]
