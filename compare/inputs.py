"""Input checks shared by the subcommands (no subcommand logic here).

- :func:`quiet_numerics`: numpy's floating-point warnings off while a command runs. Results
  are checked for finiteness instead (:func:`overflow_error`), and a non-finite one is bad
  input reported in one line, never a screenful of RuntimeWarnings on stderr.
- :func:`mechanism_metres_hint`: papers write millimetres, pkm-xval reads metres (SI); a state
  that misses the mechanism's workspace but would hit it with its lengths divided by 1000 gets
  a hint (the paper's plane hint: ``compare.mechanisms.pkm_3ups_up.hints``).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from urdf.errors import NonFiniteResultError, PkmXvalError

MM_PER_M = 1000.0


@contextlib.contextmanager
def quiet_numerics() -> Iterator[None]:
    """No numpy floating-point warnings (overflow, invalid) inside: callers check results."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def _fmt(v: Sequence[float]) -> str:
    return " ".join(f"{x:g}" for x in v)


def mechanism_metres_hint(mech, params, x) -> str:
    """``"; inputs are in metres (SI): did you mean ...?"`` when the state ``x`` misses the
    mechanism's workspace but reaches it with its length coordinates (unit m) divided by 1000
    (a state typed in millimetres); likewise ``radians`` with its angle coordinates (unit rad)
    of magnitude over 2 pi taken as degrees, or both; else, if the mechanism declares a
    random-state box whose centre assembles, where that box is (a pose given as an offset
    from home); else ``""``."""
    x = np.asarray(x, dtype=float)
    units = [c.unit for c in mech.coordinates]
    if x.shape != (len(units),) or not np.all(np.isfinite(x)):
        return ""
    lengths = np.array([u == "m" for u in units])
    angles = np.array([u == "rad" for u in units]) & (np.abs(x) > 2 * np.pi)
    mm = np.where(lengths, x / MM_PER_M, x)
    deg = np.where(angles, np.radians(x), x)
    tries = [(lengths.any(), mm, "metres"), (angles.any(), deg, "radians"),
             (lengths.any() and angles.any(), np.where(angles, np.radians(x), mm), "metres and radians")]
    try:
        if bool(mech.in_workspace(params, x[None])[0]):
            return ""
        for ok, scaled, what in tries:
            if ok and bool(mech.in_workspace(params, scaled[None])[0]):
                return f"; inputs are in {what} (SI): did you mean {_fmt(scaled)}?"
        return _absolute_hint(mech, params, x)
    except Exception:  # noqa: BLE001 - a hint never replaces the error it decorates
        return ""


def _absolute_hint(mech, params, x) -> str:
    """Where the workspace is, for a pose far from it: the centre of the random-state box
    (a robot's home; a pose read as an offset from home lands here). None for a pose
    inside that box (its error is about the pose, not about where poses are)."""
    try:
        lo, hi, _, _ = mech.random_box(params)
    except PkmXvalError:
        return ""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if np.all((x >= lo) & (x <= hi)):
        return ""
    scale = max(float(np.abs(np.concatenate([lo, hi])).max()), 1.0)
    centre = (lo + hi) / 2
    centre = np.where(np.abs(centre) < 1e-12 * scale, 0.0, centre)  # a home at 0 up to rounding: 0
    if not bool(mech.in_workspace(params, centre[None])[0]):
        return ""
    return (f"; the pose is absolute (not from home): {mech.name}'s random states lie in "
            f"{_fmt(lo)} .. {_fmt(hi)}, around {_fmt(centre)}")


def nonfinite_keys(out: dict) -> list[str]:
    """Keys of a result dictionary whose defined (not None) numeric values are not all finite."""
    bad = []
    for k, v in out.items():
        if k in ("model", "diagnostics") or v is None:
            continue
        vals = [x for x in (v if isinstance(v, list) else [v]) if x is not None]
        try:
            if vals and not np.all(np.isfinite(np.asarray(vals, dtype=float))):
                bad.append(k)
        except (TypeError, ValueError):
            bad.append(k)
    return bad


def overflow_error(evaluate: Callable[[list, list], dict], velocity, acceleration, bad: list[str], *,
                   names: tuple[str, str] = ("--velocity", "--acceleration"),
                   units: tuple[str, str] = ("m/s", "m/s^2"), where: str = "",
                   nonfinite: Callable[[dict], list] | None = None) -> NonFiniteResultError:
    """The error for results ``bad`` that are not finite, naming the input that causes it:
    ``evaluate(v, a)`` is retried with the velocity, then the acceleration, set to zero.
    ``units``: of the velocity and acceleration as printed; ``where``: a prefix naming the
    state of a batch; ``nonfinite(result)``: its non-finite keys (default
    :func:`nonfinite_keys`)."""
    zero = [0.0] * len(velocity)
    keys = nonfinite or nonfinite_keys

    def finite(v, a) -> bool:
        try:
            return not keys(evaluate(v, a))
        except PkmXvalError:  # a retry that fails otherwise does not clear the input it zeroed
            return False

    v_txt, a_txt = f"{names[0]} {_fmt(velocity)} {units[0]}", f"{names[1]} {_fmt(acceleration)} {units[1]}"
    if finite(zero, acceleration):
        who = v_txt
    elif finite(velocity, zero):
        who = a_txt
    elif finite(zero, zero):
        who = f"{v_txt} with {a_txt}"
    else:
        who = "the parameters (masses, inertias, gravity)"
    return NonFiniteResultError(f"{where}{who}: the results overflow ({', '.join(bad)} not finite in double "
                                "precision); give smaller values")
