"""The metres hints of the paper's mechanism (poses and workspace planes typed in millimetres).

The paper writes millimetres; pkm-xval reads metres (SI). A pose r_A (m, base frame {B})
that misses the Eq. (34) workspace but hits it divided by 1000 gets
``"; inputs are in metres (SI): did you mean X Y Z?"``; a plane Z = z likewise, tested at
X = Y = 0. The generic form for any mechanism is :func:`compare.inputs.mechanism_metres_hint`.
"""

from __future__ import annotations

import numpy as np

from compare.inputs import MM_PER_M
from urdf.pkm_3ups_up.params import MechanismParams

__all__ = ["metres_hint", "plane_hint"]


def _reaches(params: MechanismParams, r_A) -> bool:
    from compare.mechanisms.pkm_3ups_up.studies import in_workspace

    r = np.asarray(r_A, dtype=float).reshape(1, 3)
    return bool(np.all(np.isfinite(r)) and in_workspace(params, r)[0])


def metres_hint(params: MechanismParams, r_A) -> str:
    """The hint for a pose r_A (m, {B}) that misses Eq. (34) but not at r_A / 1000; else ``""``
    (the rule of :func:`compare.inputs.mechanism_metres_hint`, on the closed-form workspace)."""
    r = np.asarray(r_A, dtype=float).reshape(3)
    if not np.all(np.isfinite(r)) or _reaches(params, r) or not _reaches(params, r / MM_PER_M):
        return ""
    return "; inputs are in metres (SI): did you mean " + " ".join(f"{v:g}" for v in r / MM_PER_M) + "?"


def plane_hint(params: MechanismParams, z: float) -> str:
    """The hint of :func:`metres_hint` for a workspace plane Z = z m (tested at X = Y = 0)."""
    if _reaches(params, [0.0, 0.0, z]) or not _reaches(params, [0.0, 0.0, z / MM_PER_M]):
        return ""
    return f"; inputs are in metres (SI): did you mean {z / MM_PER_M:g}?"
