"""Batches of task states: the one validation the explicit models, the reference and the
comparisons share.

A batch is an (N, width) float array, one task state per row, in SI (m, rad, and their
rates: m/s, rad/s, m/s^2, rad/s^2). Errors name the array, the shape or the first
non-finite entry, and the rule.
"""

from __future__ import annotations

import numpy as np

from urdf.errors import InputShapeError

__all__ = ["as_batch", "as_state_batches"]


def as_batch(name: str, x, width: int, n: int | None = None, coords: str = "",
             allow_empty: bool = False) -> np.ndarray:
    """``x`` as a float array of shape (N, width).

    Parameters
    ----------
    name : the array's name in the error messages.
    width : task coordinates per state.
    n : the required N (None: any).
    coords : what the columns are, for the shape message (e.g. ``"(x, y, z, roll, pitch, yaw)"``).
    allow_empty : accept N = 0 (by default a batch has at least one state).

    Raises
    ------
    InputShapeError
        Not numeric, not two-dimensional with ``width`` columns (a single state is shape
        (1, width)), N below the minimum or not ``n``, or an entry not finite.
    """
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputShapeError(f"{name}: not a numeric array ({exc})") from exc
    n_min = 0 if allow_empty else 1
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] < n_min:
        what = f" {coords}" if coords else ""
        raise InputShapeError(f"{name}: shape {arr.shape} is not (N, {width}){what} with N >= {n_min}; "
                              f"pass a single state as shape (1, {width})")
    if n is not None and arr.shape[0] != n:
        raise InputShapeError(f"{name}: shape {arr.shape} has N = {arr.shape[0]} states, expected N = {n}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputShapeError(f"{name}: entry [{bad[0]}, {bad[1]}] = {float(arr[bad[0], bad[1]])!r} is not finite")
    return arr


def as_state_batches(x, xdot, xddot, width: int, names: tuple[str, str, str] = ("x", "xdot", "xddot"),
                     coords: str = "", allow_empty: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions and their first and second rates as (N, width) batches of one N (zeros
    for a rate given as None); see :func:`as_batch`."""
    X = as_batch(names[0], x, width, coords=coords, allow_empty=allow_empty)
    rates = [np.zeros_like(X) if v is None else as_batch(name, v, width, X.shape[0], coords, allow_empty)
             for name, v in zip(names[1:], (xdot, xddot), strict=True)]
    return X, rates[0], rates[1]
