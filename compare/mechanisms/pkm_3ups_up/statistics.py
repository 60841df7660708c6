"""Statistics of the claims' rules (:mod:`compare.mechanisms.pkm_3ups_up.claims`): Pearson's
correlation, Spearman's rank correlation (ties, equal
to rounding, at their mean rank) and the R^2 of a sinusoid fit at a known frequency.

Written out here because the project depends on numpy only (no scipy); the test compares
them with closed forms on samples with known answers.
"""

from __future__ import annotations

import numpy as np

__all__ = ["pearson", "sinusoid_r2", "spearman"]


#: values this close (relative to the sample's largest magnitude) are one value: a rank
#: order decided by rounding would differ between machines (MCI_1 on the line x = 0 is
#: symmetric in y to 2e-16, and its pairs are ties)
TIE_RTOL = 1e-12


def _ranks(x: np.ndarray) -> np.ndarray:
    """Average ranks; ties (equal to ``TIE_RTOL`` of the largest magnitude) share their mean rank."""
    x = np.asarray(x, float)
    order = np.argsort(x, kind="mergesort")
    r = np.empty(x.size)
    r[order] = np.arange(x.size, dtype=float)
    xs = x[order]
    tol = TIE_RTOL * float(np.max(np.abs(x))) if x.size else 0.0
    i = 0
    while i < x.size:
        j = i
        while j + 1 < x.size and xs[j + 1] - xs[j] <= tol:
            j += 1
        if j > i:
            r[order[i:j + 1]] = 0.5 * (i + j)
        i = j + 1
    return r


def pearson(a, b) -> float:
    """Pearson correlation of two samples (NaN below 3 points or if either is constant)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.size < 3:
        return float("nan")
    sa, sb = a.std(), b.std()
    if sa == 0 or sb == 0:
        return float("nan")
    return float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))


def spearman(x, y) -> float:
    """Spearman rank correlation of two samples (NaN if either is constant)."""
    return pearson(_ranks(x), _ranks(y))


def sinusoid_r2(t, y, omega: float) -> float:
    """R^2 of the least-squares fit y ~ c0 + c1 cos(omega t) + c2 sin(omega t)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    A = np.column_stack([np.ones_like(t), np.cos(omega * t), np.sin(omega * t)])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    tot = np.sum((y - y.mean()) ** 2)
    if tot == 0:
        return float("nan")
    return float(1.0 - np.sum(res**2) / tot)
