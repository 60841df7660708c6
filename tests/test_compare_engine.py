"""Input attribution of the generic engine (compare/engine.py) on synthetic batches with known answers.

Terms a, b (inputs) and y = a + b, z = b (z declares a as an input it does not use):
the variant gets a wrong by a known amount and b right, so y differs, z agrees, and the
attribution has exactly one row, (y, a), whose errors and share follow by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.engine import attribute_inputs, compare_variant
from compare.models import Batch
from compare.registry import Term, compare_batches

TERMS = (Term("a", "a", "", ""), Term("b", "b", "", ""),
         Term("y", "y", "", "", depends=("a", "b"), formula=lambda v, _: v["a"] + v["b"]),
         Term("z", "z", "", "", depends=("a", "b"), formula=lambda v, _: v["b"] + 0.0 * v["a"]))


def _batches():
    x = np.zeros((2, 1))
    a, b = np.array([1.0, 3.0]), np.array([1.0, 1.0])
    ref = Batch("reference", x, x, x, {"a": a, "b": b, "y": a + b, "z": b})
    a_var = a + np.array([0.2, -0.2])  # a wrong by 0.2 at both states
    var = Batch("v", x, x, x, {"a": a_var, "b": b.copy(), "y": a_var + b, "z": b.copy()})
    return var, ref


def test_attribution_lists_only_inputs_that_differ_of_outputs_that_differ():
    var, ref = _batches()
    results = compare_batches(var, ref, TERMS)
    verdicts = {r.term: r.verdict for r in results}
    assert verdicts == {"a": "differs", "b": "agrees", "y": "differs", "z": "agrees"}
    rows = attribute_inputs(var, ref, results, TERMS)
    assert [(r.output, r.input) for r in rows] == [("y", "a")]


def test_attribution_errors_are_relative_to_the_reference_and_the_share_is_what_the_repair_removes():
    """y_ref = (2, 4), y_var = (2.2, 3.8): error 0.2 / max|y_ref| = 0.2 / 4 = 0.05 (not 0.2 /
    4.2 of the variant's scale); the repaired a makes y exact: error 0, share 1."""
    var, ref = _batches()
    (row,) = attribute_inputs(var, ref, compare_batches(var, ref, TERMS), TERMS)
    assert row.err_before == pytest.approx(0.05, rel=1e-12)
    assert row.err_after == 0.0
    assert row.share == 1.0
    doc = compare_variant(var, ref, TERMS)
    assert doc["input_attribution"] == [{"variant": "v", "output": "y", "input": "a", "err_before": row.err_before,
                                         "err_after": 0.0, "share": 1.0}]
    assert doc["lowest_differing"] == ["a"]


def test_a_partial_repair_has_a_partial_share():
    """y = a + b with a off by 0.3 and b off by 0.1 (same sign): repairing a leaves 0.1 of 0.4
    (share 3/4), repairing b leaves 0.3 (share 1/4); y's share of b is not 1 - share of a by
    construction: each repair is its own evaluation."""
    x = np.zeros((3, 1))
    one = np.ones(3)
    ref = Batch("reference", x, x, x, {"a": one, "b": one, "y": 2 * one, "z": one})
    var = Batch("v", x, x, x, {"a": 1.3 * one, "b": 1.1 * one, "y": 2.4 * one, "z": 1.1 * one})
    rows = attribute_inputs(var, ref, compare_batches(var, ref, TERMS), TERMS)
    shares = {(r.output, r.input): r.share for r in rows}
    assert shares[("y", "a")] == pytest.approx(0.75, rel=1e-12)
    assert shares[("y", "b")] == pytest.approx(0.25, rel=1e-12)
    # z = b differs through b alone: a differs too, but repairing it changes nothing (share 0)
    assert shares[("z", "b")] == 1.0 and shares[("z", "a")] == 0.0
