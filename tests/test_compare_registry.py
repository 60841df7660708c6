"""Comparison engine: verdicts, error definition, and injected faults caught term by term."""

import copy
import dataclasses

import numpy as np
import pytest

from compare.mechanisms.pkm_3ups_up.models import evaluate_batch, reference_batch
from compare.mechanisms.pkm_3ups_up.states import random_states
from compare.mechanisms.pkm_3ups_up.studies import circle_states
from compare.models import Batch
from compare.registry import TERM_BY_NAME, TERMS, compare_batches, compare_term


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
    from explicit.pkm_3ups_up.exact import evaluate_exact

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
                ["S (Eq. 27): numerical rank 2 of 3"])
    t = compare_term(TERM_BY_NAME["tau"], var, ref)
    assert t.verdict == "undefined" and "rank" in t.note


def test_registry_has_the_required_term_names():
    required = {"J", "J_w", "J_wi", "J_Cri", "J_Cui", "J_Cr4", "M_i", "C_i", "G_i", "tau_i", "F_a", "S", "M",
                "tau", "M_CI", "MCI"}
    assert required <= {t.name for t in TERMS}


# ------------------------------------------------------------------ the verdict rule on synthetic batches
def _pair(ref_values, var_values, key="F"):
    r = np.zeros((len(ref_values), 3))
    return (Batch("exact", r, r, r, {key: np.asarray(var_values, float)}),
            Batch("reference", r, r, r, {key: np.asarray(ref_values, float)}))


def test_verdict_is_relative_large_reference_small_absolute_error():
    """|ref| ~ 1e6 with an absolute error of 1e-4: relative error 1e-10 < rtol 1e-9, so
    the term agrees although the absolute error is far above 1e-9."""
    ref = np.array([[1e6, -3e5, 2e5], [7e5, 1e6, -1e6]])
    var = ref + np.array([[1e-4, 0, 0], [0, -1e-4, 0]])
    t = compare_term(TERM_BY_NAME["tau"], *_pair(ref, var))
    assert t.verdict == "agrees"
    assert t.max_abs_err == pytest.approx(1e-4, rel=1e-6)
    assert t.max_rel_err == pytest.approx(1e-10, rel=1e-6)


def test_verdict_is_relative_tiny_reference_large_relative_error():
    """|ref| ~ 1e-12 with a relative error of 1e-3: the absolute error (1e-15) is tiny
    but the term differs, and the note gives the relative size."""
    ref = np.array([[1e-12, 0.5e-12, 0.0], [-1e-12, 0.0, 0.2e-12]])
    var = ref * (1 + 1e-3)
    t = compare_term(TERM_BY_NAME["tau"], *_pair(ref, var))
    assert t.verdict == "differs"
    assert t.max_rel_err == pytest.approx(1e-3, rel=1e-9)
    assert "relative" in t.note


def test_verdict_threshold_is_rtol_inclusive():
    """Relative error exactly at the tolerance agrees; just above it differs (powers of
    two make the errors exact: 2^-30 < 1e-9 < 2^-29)."""
    assert 2.0**-30 < TERM_BY_NAME["tau"].rtol < 2.0**-29
    for err, verdict in ((2.0**-30, "agrees"), (2.0**-29, "differs")):
        t = compare_term(TERM_BY_NAME["tau"], *_pair([[1.0, 0.5, 0.25]], [[1.0 + err, 0.5, 0.25]]))
        assert t.max_rel_err == err and t.verdict == verdict
    # rtol is the term's own: a looser term accepts the same error
    loose = dataclasses.replace(TERM_BY_NAME["tau"], rtol=2.0**-29)
    t = compare_term(loose, *_pair([[1.0, 0.5, 0.25]], [[1.0 + 2.0**-29, 0.5, 0.25]]))
    assert t.verdict == "agrees"


def test_relative_error_is_scaled_by_the_reference_not_the_variant():
    """A variant twice the reference: error = |ref|, so the relative error is 1 (not 1/2)."""
    t = compare_term(TERM_BY_NAME["tau"], *_pair([[3.0, -1.0, 2.0]], [[6.0, -2.0, 4.0]]))
    assert t.max_abs_err == 3.0 and t.max_rel_err == 1.0 and t.verdict == "differs"


def test_identically_zero_reference_uses_the_absolute_tolerance():
    """A reference that is zero everywhere (no scale): agrees within ZERO_ATOL = 1e-9
    absolute, differs beyond, and the note says so."""
    from compare.registry import ZERO_ATOL

    assert ZERO_ATOL == 1e-9
    zero = np.zeros((2, 3))
    ok = compare_term(TERM_BY_NAME["tau_fi"], *_pair(zero, zero + 0.5e-9, key="tau_fi"))
    bad = compare_term(TERM_BY_NAME["tau_fi"], *_pair(zero, zero + 1e-6, key="tau_fi"))
    assert ok.verdict == "agrees" and ok.max_rel_err is None and "identically zero" in ok.note
    assert bad.verdict == "differs" and bad.max_abs_err == pytest.approx(1e-6)


def test_only_states_defined_in_both_are_compared():
    """Undefined states of the variant are left out of the error and of the scale."""
    r = np.zeros((3, 3))
    ref = Batch("reference", r, r, r, {"F": np.array([[1.0, 0, 0], [1.0, 0, 0], [1e3, 0, 0]])})
    var = Batch("published", r, r, r, {"F": np.array([[1.0, 0, 0], [1.5, 0, 0], [np.nan, 0, 0]])},
                {"F": np.array([True, True, False])})
    t = compare_term(TERM_BY_NAME["tau"], var, ref)
    assert t.max_rel_err == pytest.approx(0.5) and t.peak_state == 1
    assert "compared at 2 of 3 states" in t.note


def test_a_periodic_entry_is_compared_modulo_its_period():
    """An angle written one turn away is the same pose; any other offset is still an error,
    and an entry without a period is compared as it is."""
    from compare.registry import Term

    x = np.zeros((2, 2))

    def batch(model, q):
        return Batch(model, x, x, x, {"q": np.asarray(q, float)})

    ref = batch("reference", [[0.5, 0.2], [-3.0, 0.4]])
    term = Term("q", "q", "joint coordinates", "-", unit="rad or m", periods=(2 * np.pi, 0.0))
    turned = batch("mine", ref["q"] + [[2 * np.pi, 0.0], [-4 * np.pi, 0.0]])
    r = compare_term(term, turned, ref)
    assert r.verdict == "agrees" and r.max_abs_err < 1e-14
    off = batch("mine", ref["q"] + [[2 * np.pi + 1e-3, 0.0], [0.0, 0.0]])
    assert compare_term(term, off, ref).max_abs_err == pytest.approx(1e-3, rel=1e-9)
    not_angle = batch("mine", ref["q"] + [[0.0, 2 * np.pi], [0.0, 0.0]])
    assert compare_term(term, not_angle, ref).max_abs_err == pytest.approx(2 * np.pi)


def test_a_former_name_of_a_mechanism_finds_it():
    # files written by earlier versions carry "3ups-up", and the advice of a file read
    # by another mechanism names it: `--mechanism 3ups-up` must then work
    import compare.mechanisms as mechanisms

    assert mechanisms.get("3ups-up") is mechanisms.get("3ups_up")
    with pytest.raises(mechanisms.MechanismError, match="did you mean '3ups_up'"):
        mechanisms.get("3ups_uq")
