"""The one workspace and conditioning rule that every model applies (numpy only).

The reference (``pinmodel``) and the explicit models (``explicit``) compute the limited
quantities of Eq. (34) by different routes (Newton on the loop closures vs closed-form
inverse kinematics), so on the boundary their values differ by rounding (~1e-15). Both
therefore compare with the same inclusive limits widened by :data:`LIMIT_TOL`:

    lo - LIMIT_TOL <= value <= hi + LIMIT_TOL        (lengths in m, angles in rad)

A pose is singular when the 1-norm condition number of the actuator Jacobian J
(Ldot = J v_A, 3 x 3, the same matrix in every model) reaches :data:`SINGULAR_COND`.
Other matrices a model inverts internally (the reference's closed-loop Jacobian
[J_c; J_t], the explicit model's assembly matrix S) mix units and are conditioned
differently from J; they are only guarded against numerical non-invertibility
(:data:`NUMERIC_COND`), so that they never decide before J does.
"""

from __future__ import annotations

import math

import numpy as np

LIMIT_TOL = 1e-9  # m or rad: a limit of Eq. (34) holds if violated by at most this
SINGULAR_COND = 1e9  # 1-norm condition number of J at or above which a pose is singular
NUMERIC_COND = 1e12  # other inverted matrices: beyond this the inverse has too few correct digits

__all__ = ["LIMIT_TOL", "NUMERIC_COND", "SINGULAR_COND", "check_actuator_jacobian", "cond1", "cond1_of",
           "cone_cos_min", "is_singular", "outside", "within"]


def within(value, lo: float, hi: float):
    """True where ``lo - LIMIT_TOL <= value <= hi + LIMIT_TOL`` (elementwise for arrays)."""
    return (np.asarray(value) >= lo - LIMIT_TOL) & (np.asarray(value) <= hi + LIMIT_TOL)


def outside(value, lo: float, hi: float):
    """Negation of :func:`within`; NaN counts as outside."""
    return ~within(value, lo, hi)


def cone_cos_min(max_angle: float) -> float:
    """Smallest admissible cosine of a cone angle limited to ``max_angle`` rad (tolerance included)."""
    return math.cos(min(math.pi, max_angle + LIMIT_TOL))


def cond1(A: np.ndarray, Ainv: np.ndarray) -> np.ndarray:
    """1-norm condition number ||A||_1 ||A^-1||_1 of matrices (..., n, n) from the inverse
    computed anyway (no SVD); inf where the inverse is not finite."""
    with np.errstate(invalid="ignore", over="ignore"):
        c = np.abs(A).sum(axis=-2).max(axis=-1) * np.abs(Ainv).sum(axis=-2).max(axis=-1)
    return np.where(np.isfinite(c), c, np.inf)


def cond1_of(A: np.ndarray) -> np.ndarray:
    """1-norm condition number of matrices (..., n, n); inf where singular."""
    with np.errstate(all="ignore"):
        c = np.linalg.cond(np.asarray(A, dtype=float), 1)
    return np.where(np.isfinite(c), c, np.inf)


def check_actuator_jacobian(J: np.ndarray, r_A: np.ndarray, cond=None) -> None:
    """Raise :class:`~urdf.errors.SingularPoseError` at the first state whose actuator
    Jacobian J (N, 3, 3) is singular by the rule of this module (``cond``: its 1-norm
    condition numbers, if computed already)."""
    from urdf.errors import SingularPoseError

    cond = cond1_of(J) if cond is None else np.asarray(cond)
    bad = is_singular(cond)
    if np.any(bad):
        s = int(np.flatnonzero(bad)[0])
        raise SingularPoseError(
            f"state {s}: actuator Jacobian J has condition number {float(cond[s]):.3g} (singular at "
            f"{SINGULAR_COND:g} and above); r_A = {np.asarray(r_A)[s].tolist()} m")


def is_singular(cond) -> np.ndarray:
    """True where a condition number of J means a singular pose (``not cond < SINGULAR_COND``)."""
    return ~(np.asarray(cond) < SINGULAR_COND)
