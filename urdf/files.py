"""Reading input files safely, and writing output files never over a file that pkm-xval
did not write.

Every description or parameter file a user names is read by :func:`read_text_file`: a
regular file of bounded size, UTF-8; a FIFO, a device or /dev/zero is refused by name
without reading it (reading would block or fill the memory).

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
import stat
from collections.abc import Iterable
from pathlib import Path

from urdf.errors import PkmXvalError

MAX_DESCRIPTION_BYTES = 64 << 20  # URDF, SDF and closure files: text, a few MB at most


def read_text_file(path: str | Path, what: str, error: type[PkmXvalError], max_bytes: int,
                   hint: str = "") -> str:
    """The UTF-8 text of the regular file ``path`` of at most ``max_bytes`` bytes.

    Raises ``error`` with ``what`` (e.g. "parameter file '/x.toml'") and ``hint`` (what to
    give instead) if the file cannot be opened, is not a regular file (a directory, a FIFO
    or a device: refused without reading, so that a FIFO cannot block and /dev/zero cannot
    fill the memory), is larger, or is not UTF-8.
    """
    tail = f": {hint}" if hint else ""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO must not block the open
    except OSError as exc:
        raise error(f"cannot read {what}: {exc.strerror}") from exc
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                    else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "not a file")
            raise error(f"{what} is {kind}, not a regular file{tail}")
        chunks, size = [], 0
        while size <= max_bytes:
            b = os.read(fd, 1 << 16)
            if not b:
                break
            chunks.append(b)
            size += len(b)
    except OSError as exc:
        raise error(f"cannot read {what}: {exc.strerror}") from exc
    finally:
        os.close(fd)
    if size > max_bytes:
        raise error(f"{what} is larger than {max_bytes} bytes{tail}")
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} is not UTF-8 text (byte {exc.start} = {exc.object[exc.start]:#04x}){tail}") from exc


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


def missing_or_irregular(path: str | Path) -> str:
    """Why an input path that is not a regular file cannot be read: "no such file", or "not a
    regular file" (a directory, a FIFO or a device, which are never opened)."""
    return "not a regular file" if Path(path).exists() else "no such file"


def require_directory(path: str | Path, option: str = "--out") -> None:
    """:class:`OutputExistsError` if ``path`` exists and is not a directory (an output
    directory is created when missing; a file of that name is not ours to replace)."""
    p = Path(path)
    if (p.exists() or p.is_symlink()) and not p.is_dir():
        raise OutputExistsError(f"{option} {str(p)!r} exists and is not a directory: give a directory "
                                f"(created if missing)")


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
