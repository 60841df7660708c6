"""Provenance of a result: the installed versions of the packages it depends on.

Engine level (no mechanism, no command): every document (``check``, ``check --terms``)
records the same ``versions`` block.
"""

from __future__ import annotations

import importlib.metadata
import sys

PACKAGES = ("pkm-xval", "pin", "numpy", "yourdfpy", "example-robot-data", "matplotlib", "pyarrow", "rich")


def version(name: str) -> str:
    """Installed version of distribution ``name``, or ``"not installed"``."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def versions() -> dict[str, str]:
    """Installed versions of the packages a result depends on (:data:`PACKAGES`) and Python's."""
    return {"python": sys.version.split()[0], **{name: version(name) for name in PACKAGES}}
