"""A generated description file equals its committed copy: text exactly, numbers to rounding.

The committed files were written on one machine; a regeneration on another computes the
same closed forms with other rounding (numpy's kernels differ with and without AVX-512),
e.g. ``1.2e-16`` where ``9.0e-17`` stands for an angle that is 0 by symmetry. So every
character outside the numbers must be equal, and each number equal to ``ATOL`` plus
``RTOL`` of its size; anything else (a changed name, value, unit or layout) fails.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

#: numbers (SI: m, rad, kg, kg m^2, N m s/rad) equal to rounding of their size
RTOL = 1e-13
ATOL = 1e-14

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _split(text: str) -> tuple[list[str], list[float]]:
    return _NUMBER.split(text), [float(x) for x in _NUMBER.findall(text)]


def differences(new: str, committed: str) -> list[str]:
    """What differs between two description texts beyond rounding (empty if nothing)."""
    (tn, xn), (tc, xc) = _split(new), _split(committed)
    if tn != tc:
        at = next((i for i, (a, b) in enumerate(zip(tn, tc, strict=False)) if a != b), min(len(tn), len(tc)))
        return [f"text differs at piece {at}: {tn[at:at + 1]!r} vs {tc[at:at + 1]!r}"]
    return [f"number {i}: {a!r} vs {b!r}" for i, (a, b) in enumerate(zip(xn, xc, strict=True))
            if not math.isclose(a, b, rel_tol=RTOL, abs_tol=ATOL)]


def assert_same_description(new: Path, committed: Path) -> None:
    """``new`` is ``committed`` to rounding (see the module's docstring)."""
    diff = differences(new.read_text(encoding="utf-8"), committed.read_text(encoding="utf-8"))
    assert not diff, f"{new.name}: {diff[:5]}"


def assert_same_spec(loaded, made) -> None:
    """A closure spec read from a committed file is ``made`` to rounding of its home."""
    import dataclasses

    assert loaded.home.keys() == made.home.keys()
    bad = {k: (loaded.home[k], v) for k, v in made.home.items()
           if not math.isclose(loaded.home[k], v, rel_tol=RTOL, abs_tol=ATOL)}
    assert not bad, bad
    assert dataclasses.replace(loaded, home=made.home) == made
