"""urdf.states: the batch validation shared by the explicit models, the reference and
the comparisons. Every rule is broken once; the message names the array and the rule."""

from __future__ import annotations

import numpy as np
import pytest

from urdf.errors import InputShapeError
from urdf.states import as_batch, as_state_batches


def test_a_valid_batch_is_returned_as_floats():
    x = as_batch("x", [[1, 2, 3]], 3)
    assert x.dtype == float and x.shape == (1, 3)
    np.testing.assert_array_equal(x, [[1.0, 2.0, 3.0]])


@pytest.mark.parametrize(("x", "kw", "words"), [
    (np.zeros(3), {}, ["x: shape (3,) is not (N, 3)", "(1, 3)"]),
    (np.zeros((2, 4)), {}, ["x: shape (2, 4) is not (N, 3)"]),
    (np.zeros((0, 3)), {}, ["N >= 1"]),
    (np.zeros((2, 3)), {"n": 3}, ["has N = 2 states, expected N = 3"]),
    ([["a", 1, 2]], {}, ["x: not a numeric array"]),
    (np.array([[0.0, 1.0, 2.0], [0.0, np.inf, 1.0]]), {}, ["x: entry [1, 1] = inf is not finite"]),
    (np.zeros((1, 6)), {"width": 6, "coords": "(x, y, z, roll, pitch, yaw)", "n": 2},
     ["has N = 1 states, expected N = 2"]),
    (np.zeros((1, 5)), {"width": 6, "coords": "(x, y, z, roll, pitch, yaw)"},
     ["is not (N, 6) (x, y, z, roll, pitch, yaw)"]),
])
def test_each_rule_raises_naming_the_array(x, kw, words):
    kw = {"width": 3, **kw}
    with pytest.raises(InputShapeError) as e:
        as_batch("x", x, **kw)
    for w in words:
        assert w in str(e.value)


def test_empty_batches_only_where_allowed():
    assert as_batch("x", np.zeros((0, 3)), 3, allow_empty=True).shape == (0, 3)
    X, V, A = as_state_batches(np.zeros((0, 3)), None, None, 3, allow_empty=True)
    assert X.shape == V.shape == A.shape == (0, 3)
    with pytest.raises(InputShapeError):
        as_state_batches(np.zeros((0, 3)), None, None, 3)


def test_rates_default_to_zero_and_must_match_the_positions():
    x = np.arange(6.0).reshape(2, 3)
    X, V, A = as_state_batches(x, None, np.ones((2, 3)), 3, names=("r_A", "v_A", "vdot_A"))
    np.testing.assert_array_equal(X, x)
    np.testing.assert_array_equal(V, np.zeros((2, 3)))
    np.testing.assert_array_equal(A, np.ones((2, 3)))
    with pytest.raises(InputShapeError, match=r"v_A: shape \(3, 3\) has N = 3 states, expected N = 2"):
        as_state_batches(x, np.zeros((3, 3)), None, 3, names=("r_A", "v_A", "vdot_A"))
    with pytest.raises(InputShapeError, match=r"vdot_A: entry \[0, 2\] = nan is not finite"):
        as_state_batches(x, None, [[0, 0, np.nan], [0, 0, 0]], 3, names=("r_A", "v_A", "vdot_A"))
