"""Exception hierarchy shared by every package of pkm-xval.

It lives in ``urdf`` because ``urdf`` is the root of the data flow: ``pinmodel``,
``explicit`` and ``compare`` all import from it, never the other way round.
Every message names the offending value and the valid range or rule.
"""

from __future__ import annotations

import difflib
import re


class PkmXvalError(Exception):
    """Base class of all errors raised on purpose by pkm-xval."""


class ParameterError(PkmXvalError, ValueError):
    """A mechanism parameter is missing, non-finite, or breaks a physical rule."""


class DescriptionError(PkmXvalError, ValueError):
    """A URDF or loop-closure file is malformed or inconsistent."""


class PoseError(PkmXvalError, ValueError):
    """A requested state cannot be evaluated."""


class WorkspaceError(PoseError):
    """The pose violates a workspace limit (stroke, joint angle) of Eq. (34).

    Attributes
    ----------
    element : str
        The leg or joint whose limit is violated (e.g. ``"L2"``).
    limit : str
        Name of the violated limit (e.g. ``"stroke"``).
    value : float
        The offending value, SI units.
    valid : tuple[float, float]
        The admissible closed interval, SI units.
    """

    def __init__(self, element: str, limit: str, value: float, valid: tuple[float, float], unit: str = ""):
        self.element = element
        self.limit = limit
        self.value = float(value)
        self.valid = (float(valid[0]), float(valid[1]))
        # the unit, given or as the limit's label ends ("stroke l_i [m]", "angle (rad)"), goes
        # beside the value and the range, where a reader looks for it
        match = re.fullmatch(r"(.*?)\s*[\[(]([^\[\]()]+)[\])]", limit)
        if not unit and match:
            limit, unit = match.group(1), match.group(2)
        self.unit = unit
        u = f" {unit}" if unit else ""
        super().__init__(
            f"{element}: {limit} = {self.value:.6g}{u} outside the valid range "
            f"[{self.valid[0]:.6g}, {self.valid[1]:.6g}]{u}"
        )


class AssemblyError(PoseError):
    """The loop closures cannot be satisfied at the requested pose."""


class SingularPoseError(PoseError):
    """The pose is (numerically) singular: a Jacobian that must be inverted is not."""


class InputShapeError(PkmXvalError, ValueError):
    """An array argument has the wrong shape or non-finite entries."""


class NonFiniteResultError(PoseError):
    """A result overflowed (inf or NaN) at inputs too large for double precision."""


def did_you_mean(value: str, choices) -> str:
    """``"; did you mean 'X'?"`` for the choice closest to a mistyped ``value`` (difflib, the
    same cutoff for every option of every command), or ``""`` when none is close."""
    close = difflib.get_close_matches(str(value), [str(c) for c in choices], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""
