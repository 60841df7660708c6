"""The joint-space inertia and its coupling indices, for every mechanism's explicit models
(numpy only, batched over leading axes).

[Guo2022] Eq. 32: M_CI = J^-T M_red J^-1, the inertia seen by the actuators (J maps task
rates to actuator rates). Eq. 33: lambda_j = sum_{k != j} |M_CI(j, k)| / (2 |M_CI(j, j)|),
the coupling ratio of actuator j, and MCI_j = ln(1 + lambda_j). The paper defines them for
its 3UPS/UP; the Stewart platform's and the Delta robot's models apply the same indices
to their six and three actuators. The published variant keeps its own transcription (as
printed, ``explicit.pkm_3ups_up.published``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["coupling", "joint_space_terms"]


def coupling(M_CI: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lambda, MCI) of Eq. 33 from M_CI (..., n, n): the coupling ratios and ln(1 + lambda)."""
    A = np.abs(M_CI)
    diag = np.diagonal(A, axis1=-2, axis2=-1)
    lam = (A.sum(axis=-1) - diag) / (2.0 * diag)
    return lam, np.log1p(lam)


def joint_space_terms(J: np.ndarray, M_red: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M_CI, lambda, MCI): Eq. 32 M_CI = J^-T M_red J^-1 (symmetrised against rounding) and
    Eq. 33, batched (..., n, n)."""
    Jinv = np.linalg.inv(J)
    M_CI = np.swapaxes(Jinv, -1, -2) @ M_red @ Jinv
    M_CI = 0.5 * (M_CI + np.swapaxes(M_CI, -1, -2))
    return (M_CI, *coupling(M_CI))
