"""The naming rule of a term's entries in every table pkm-xval writes or reads (states and terms
files, datasets): one rule, written once.

A term ``NAME`` of per-state shape ``s`` is flattened into the columns ``NAME_i_j_k`` with one
1-based index per axis of ``s``, in C order (the last index runs fastest); a scalar term is
the single column ``NAME``. Example: ``M_CI`` of shape (3, 3) is ``M_CI_1_1, M_CI_1_2, ...,
M_CI_3_3`` (row, column). On input (states and terms files) the compact spelling without
separators between the indices (``M_CI_12``) is accepted as well when every axis has at most
9 entries (:func:`compact_names`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["compact_names", "entry_names"]


def entry_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """``NAME_i_j_k`` for every entry of an array of ``shape``: 1-based indices, C order."""
    if not shape:
        return [name]
    return [name + "".join(f"_{i + 1}" for i in idx) for idx in np.ndindex(*shape)]


def compact_names(name: str, shape: tuple[int, ...]) -> list[str] | None:
    """``NAME_ijk`` (no separators between the indices), or None where it would be ambiguous
    (fewer than two axes, or an axis of more than 9 entries)."""
    if len(shape) < 2 or max(shape) > 9:
        return None
    return [f"{name}_" + "".join(str(i + 1) for i in idx) for idx in np.ndindex(*shape)]
