"""Writing output files: never over a file that pkm-xval did not write.

pkm-xval never deletes or overwrites a file it did not create. The commands that write
named files (``urdf --out DIR``, ``sensitivity --out FILE --plot FILE``, ``python -m
urdf.cassie --out DIR``) check every target before writing any, then write each to a
temporary name and link it into place: the link fails if the target appeared meanwhile,
and an interrupted run leaves no half-written file under the target's name.

``check --out DIR`` rewrites its report and figures on every run (:func:`replace_own`): an
existing file is replaced only if pkm-xval wrote it (:func:`is_ours`, by the file's own
start: the Markdown report's title, the HTML report's head, the PNG text chunk of
:data:`PNG_METADATA`; the JSON document lists pkm-xval among its ``versions``).
"""

from __future__ import annotations

import contextlib
import json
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


#: matplotlib ``savefig(metadata=...)`` of every figure pkm-xval writes (a PNG text chunk
#: near the start of the file): what :func:`is_ours` recognises
PNG_METADATA = {"Software": "pkm-xval"}
# what the files pkm-xval writes begin with (compare/report.py, PNG_METADATA)
_STARTS = {".md": (b"# pkm-xval ",), ".html": (b"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
                                              b"<title>pkm-xval report</title>",), ".png": (b"\x89PNG\r\n\x1a\n",)}
_PNG_TEXT = b"tEXtSoftware\x00pkm-xval"


def is_ours(path: str | Path) -> bool:
    """True if ``path`` is a regular file that pkm-xval wrote (see the module docstring)."""
    path = Path(path)
    if path.is_symlink() or not path.is_file():
        return False
    try:
        if path.suffix.lower() == ".json":
            doc = json.loads(path.read_text(encoding="utf-8"))
            return isinstance(doc, dict) and isinstance(doc.get("versions"), dict) and "pkm-xval" in doc["versions"]
        starts = _STARTS.get(path.suffix.lower())
        if starts is None:
            return False
        with open(path, "rb") as fh:
            head = fh.read(4096)
        return head.startswith(starts) and (path.suffix.lower() != ".png" or _PNG_TEXT in head)
    except (OSError, ValueError):
        return False


def refuse_foreign(paths: Iterable[str | Path], option: str = "--out") -> None:
    """:class:`OutputExistsError` if any path exists and is not pkm-xval's own."""
    for p in paths:
        p = Path(p)
        if (p.exists() or p.is_symlink()) and not is_ours(p):
            raise OutputExistsError(f"{option} {str(p)!r} exists and was not written by pkm-xval (never "
                                    f"overwritten): remove it or choose another {option}")


def replace_own(path: str | Path, data: str | bytes, option: str = "--out") -> Path:
    """Write ``path`` (str: UTF-8), replacing an earlier file only if pkm-xval wrote it
    (:func:`refuse_foreign`); atomic: a temporary file renamed into place."""
    path = Path(path)
    refuse_foreign([path], option)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "xb") as fh:
            fh.write(raw)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
    return path
