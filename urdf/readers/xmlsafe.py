"""XML and YAML from strangers: parsed without entity expansion, sizes bounded.

Robot description files come from CAD exporters and other people's repositories. XML
is parsed by defusedxml (no DTD entities, no external references: a "billion laughs"
file is refused, not expanded); YAML by ``yaml.safe_load`` (no Python objects). Every
file is read through :func:`urdf.files.read_text_file` (a regular file of at most
:data:`urdf.files.MAX_DESCRIPTION_BYTES`, UTF-8). Errors are one line naming the file.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import defusedxml
import defusedxml.ElementTree as DET
import yaml

from urdf.errors import DescriptionError
from urdf.files import MAX_DESCRIPTION_BYTES, read_text_file

MAX_ELEMENTS = 200_000  # a robot has hundreds of elements; more is not a robot file


def read_text(path: str | Path, what: str) -> str:
    """UTF-8 text of ``path`` (``what`` names it in errors, e.g. "URDF")."""
    return read_text_file(path, f"{what} {str(path)!r}", DescriptionError, MAX_DESCRIPTION_BYTES)


def parse_xml(text: str, source: str) -> ET.Element:
    """Root element of XML ``text``; :class:`DescriptionError` naming ``source`` if it is
    not well-formed, declares entities, or has more than :data:`MAX_ELEMENTS` elements."""
    try:
        root = DET.fromstring(text)
    except defusedxml.DefusedXmlException as exc:
        raise DescriptionError(f"{source}: XML refused: {type(exc).__name__} (entity declarations and "
                               "external references are not read)") from exc
    except ET.ParseError as exc:
        raise DescriptionError(f"{source}: not well-formed XML: {exc}") from exc
    n = sum(1 for _ in root.iter())
    if n > MAX_ELEMENTS:
        raise DescriptionError(f"{source}: {n} XML elements, more than {MAX_ELEMENTS}")
    return root


def load_xml(path: str | Path, what: str) -> ET.Element:
    """Read and parse an XML file (see :func:`parse_xml`)."""
    return parse_xml(read_text(path, what), Path(path).name)


def load_yaml(path: str | Path, what: str) -> Any:
    """``yaml.safe_load`` of a file; :class:`DescriptionError` naming it if malformed."""
    text = read_text(path, what)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise DescriptionError(f"{Path(path).name}: malformed YAML{where}: {problem}") from exc


def floats(text: str | None, n: int, source: str, where: str) -> list[float]:
    """``n`` finite numbers from a whitespace-separated attribute."""
    parts = (text or "").split()
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != n or not all(v == v and abs(v) != float("inf") for v in vals):
        raise DescriptionError(f"{source}: {where} = {text!r} must be {n} finite numbers")
    return vals
