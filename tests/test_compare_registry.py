"""Comparison engine: verdicts, error definition, and injected faults caught term by term."""

import copy

import numpy as np
import pytest

from compare.check import random_states
from compare.models import Batch, evaluate_batch, reference_batch
from compare.registry import TERM_BY_NAME, TERMS, compare_batches, compare_term
from compare.studies import circle_states


@pytest.fixture(scope="module")
def batches(params, ref):
    _, rc, vc, ac = circle_states(40)
    rr, vr, ar = random_states(params, 4, seed=3)
    sel = slice(0, 40, 10)
    r, v, a = np.vstack([rc[sel], rr]), np.vstack([vc[sel], vr]), np.vstack([ac[sel], ar])
    R = reference_batch(ref, r, v, a)
    X = evaluate_batch("exact", params, r, v, a)
    return R, X


def _with(batch: Batch, key: str, value: np.ndarray) -> Batch:
    b = copy.copy(batch)
    b.values = dict(batch.values)
    b.values[key] = value
    return b


def test_exact_variant_agrees_in_every_term(batches):
    R, X = batches
    res = compare_batches(X, R)
    bad = [(t.term, t.max_rel_err) for t in res if t.verdict != "agrees"]
    assert not bad


FAULTS = {
    "perturb 1e-6": lambda x: x * (1 + 1e-6),
    "flip sign": lambda x: -x,
    # a matrix term A B written as (A B)^T = B^T A^T; a vector term with its legs swapped
    "swap factor order": lambda x: np.swapaxes(x, -1, -2) if x.ndim >= 3 else x[:, ::-1],
}


def _swap_products(params, X):
    """Real factor-order swaps of the two symmetric-looking products of Eqs. 32 and 27."""
    from explicit.exact import evaluate_exact

    x = evaluate_exact(params, X.r_A, X.v_A, X.vdot_A)
    Jinv = np.linalg.inv(x.J)
    JinvT = np.swapaxes(Jinv, 1, 2)
    return {"M_CI": Jinv @ x.M_red @ JinvT,  # J^-1 M J^-T instead of J^-T M J^-1
            "A": x.M_red @ JinvT}  # M_red J^-T instead of J^-T M_red


@pytest.mark.parametrize("fault", sorted(FAULTS))
@pytest.mark.parametrize("term", ["J", "J_wi", "J_Cui", "M_i", "C_i", "G_i", "tau_i", "F_a", "M", "tau", "M_CI"])
def test_an_injected_fault_flags_exactly_that_term(batches, params, term, fault):
    R, X = batches
    key = TERM_BY_NAME[term].key
    if fault == "swap factor order" and key in ("M_CI", "A"):
        wrong = _swap_products(params, X)[key]
    else:
        wrong = FAULTS[fault](X[key])
    bad = _with(X, key, wrong)
    flagged = [t.term for t in compare_batches(bad, R) if t.verdict != "agrees"]
    assert flagged == [term]


def test_error_is_normalised_by_the_largest_reference_value():
    r = np.zeros((3, 3))
    ref = Batch("reference", r, r, r, {"F": np.array([[1e-12, 0, 0], [100.0, 0, 0], [50.0, 0, 0]])})
    var = Batch("exact", r, r, r, {"F": np.array([[1e-6, 0, 0], [100.0, 0, 0], [50.0, 0, 0]])})
    t = compare_term(TERM_BY_NAME["tau"], var, ref)
    # a pointwise relative error would be 1e6 at state 0; the defined one is 1e-6/100
    assert t.max_rel_err == pytest.approx(1e-8)
    assert t.peak_state == 0 and t.verdict == "differs"


def test_undefined_terms_say_why():
    r = np.zeros((2, 3))
    ref = Batch("reference", r, r, r, {"F": np.ones((2, 3))})
    var = Batch("published", r, r, r, {"F": np.full((2, 3), np.nan)}, {"F": np.zeros(2, bool)},
                ["S (Eq. 27): numerical rank [2] of 3"])
    t = compare_term(TERM_BY_NAME["tau"], var, ref)
    assert t.verdict == "undefined" and "rank" in t.note


def test_registry_has_the_required_term_names():
    required = {"J", "J_w", "J_wi", "J_Cri", "J_Cui", "J_Cr4", "M_i", "C_i", "G_i", "tau_i", "F_a", "S", "M",
                "tau", "M_CI", "MCI"}
    assert required <= {t.name for t in TERMS}
