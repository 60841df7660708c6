"""The one workspace and conditioning rule (urdf/workspace.py) at its boundaries, to the last bit.

Limits: lo - LIMIT_TOL and hi + LIMIT_TOL are inside, the next double beyond them is
outside, NaN is outside. Cones: the admissible cosine of a cone of max_angle is
cos(max_angle + LIMIT_TOL), and a cone of pi or more admits every angle (cos = -1).
Singularity: a 1-norm condition number of SINGULAR_COND or more, inf or NaN is singular,
the next double below it is not. cond1 is ||A||_1 ||A^-1||_1 (numpy's 1-norm condition
number, on matrices whose 1- and infinity-norms differ).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from urdf.workspace import LIMIT_TOL, SINGULAR_COND, cond1, cond1_of, cone_cos_min, is_singular, outside, within

LO, HI = 0.25, 0.75  # m


@pytest.mark.parametrize("edge, inward, outward", [
    (LO - LIMIT_TOL, +np.inf, -np.inf), (HI + LIMIT_TOL, -np.inf, +np.inf)])
def test_limits_are_inclusive_to_the_last_bit_of_the_tolerance(edge, inward, outward):
    assert within(edge, LO, HI) and not outside(edge, LO, HI)
    assert within(np.nextafter(edge, inward), LO, HI)
    assert not within(np.nextafter(edge, outward), LO, HI) and outside(np.nextafter(edge, outward), LO, HI)


def test_limits_elementwise_and_nan_outside():
    v = np.array([LO, HI, 0.5, LO - 2 * LIMIT_TOL, HI + 2 * LIMIT_TOL, np.nan])
    assert within(v, LO, HI).tolist() == [True, True, True, False, False, False]
    assert outside(v, LO, HI).tolist() == [False, False, False, True, True, True]


@pytest.mark.parametrize("max_angle", [0.0, 0.3, 1.2, math.pi / 2, 3.0])
def test_cone_cosine_below_pi(max_angle):
    assert cone_cos_min(max_angle) == math.cos(max_angle + LIMIT_TOL)


@pytest.mark.parametrize("max_angle", [math.pi, math.pi - LIMIT_TOL / 2, 3.5, 2 * math.pi, 7.0])
def test_a_cone_of_pi_or_more_admits_every_angle(max_angle):
    """cos is not monotonic beyond pi: without the clamp a cone of 3.5 rad would admit only
    angles up to 2 pi - 3.5 = 2.78 rad."""
    assert cone_cos_min(max_angle) == -1.0


def test_singularity_rule_at_its_threshold():
    c = np.array([SINGULAR_COND, np.nextafter(SINGULAR_COND, 0.0), np.inf, np.nan, 1.0, 2 * SINGULAR_COND])
    assert is_singular(c).tolist() == [True, False, True, True, False, True]


def test_cond1_is_the_one_norm_condition_number():
    """On a matrix whose column sums and row sums differ (||A||_1 = 7, ||A||_inf = 9)."""
    A = np.array([[1.0, 2.0, 6.0], [0.0, 3.0, 0.5], [0.5, 0.0, 0.5]])
    assert np.abs(A).sum(axis=0).max() == 7.0 and np.abs(A).sum(axis=1).max() == 9.0
    Ainv = np.linalg.inv(A)
    want = np.linalg.cond(A, 1)
    assert cond1(A, Ainv) == pytest.approx(want, rel=1e-14)
    assert cond1(np.stack([A, A.T]), np.stack([Ainv, Ainv.T])) == pytest.approx([want, np.linalg.cond(A.T, 1)],
                                                                               rel=1e-14)
    assert cond1_of(A) == pytest.approx(want, rel=1e-14)
    assert cond1(A, np.full((3, 3), np.nan)) == np.inf and cond1_of(np.zeros((3, 3))) == np.inf
