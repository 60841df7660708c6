"""Term registry and comparison engine.

Each explicit term is paired with the reference quantity of the same physical
meaning (spec section 7). For every term and variant the engine reports

    max_abs_err = max over states of max |term - ref|
    max_rel_err = max_abs_err / (max over states of max |ref|)

(one definition for all terms, so a term that is near zero somewhere is not
inflated), the state where the error peaks, and a verdict: ``agrees`` (within the
term's tolerance), ``differs`` (with the size), or ``undefined`` (not computable,
with the reason). Only states where the variant defines the term are compared.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from compare.models import Batch

DEFAULT_RTOL = 1e-9
"""Relative tolerance of ``agrees``: the exact variant must reach it in every term."""
ZERO_ATOL = 1e-9
"""Absolute tolerance used instead when the reference term is identically zero."""


@dataclass(frozen=True)
class Term:
    """A comparable term: name in reports, key in :class:`Batch`, meaning, paper Eq.

    ``units``: SI units of the term's entries (of its absolute error).
    ``depends``: names of the terms it is computed from in the hand derivation (for
    root causes: a differing term whose inputs all agree is where an error enters).
    ``ref``: for mechanisms evaluated by the generic reference, a callable
    :class:`pinmodel.terms.StateTerms` -> the term's value at one state.
    ``formula``: the term as a batched function of its inputs and the parameters,
    ``formula({input key: (N, ...) array over depends}, params) -> (N, ...) array``; lets
    :func:`compare.engine.attribute_inputs` repair one input at a time.
    """

    name: str
    key: str
    meaning: str
    eq: str
    rtol: float = DEFAULT_RTOL
    units: str = ""
    depends: tuple[str, ...] = ()
    ref: Callable[[Any], Any] | None = None
    formula: Callable[[dict, Any], Any] | None = None


# what Eqs. 22-24 are written in (the printed M_i, C_i use J and J_wi, not the centroid Jacobians)
_LEG_KIN = ("J", "J_wi")
_LEG_DRIFT = ("Jdot_v", "Jdot_wi_v")
TERMS: tuple[Term, ...] = (
    Term("L", "L", "leg lengths l_i, m", "Eq. 2", units="m"),
    Term("J", "J", "Ldot = J v_A (rows J_i)", "Eqs. 3, 5", units="1", depends=("L", "J_w")),
    Term("Jdot_v", "Jdot_v", "Jdot v_A: leg accelerations at vdot_A = 0, m/s^2", "Eq. 6", units="m/s^2",
         depends=("J", "Jdot_w_v")),
    Term("J_w", "J_w", "platform angular velocity omega_m = J_w v_A", "Eq. 4", units="rad/m"),
    Term("Jdot_w_v", "Jdot_w_v", "platform angular acceleration at vdot_A = 0", "Eq. 6", units="rad/s^2",
         depends=("J_w",)),
    Term("J_wi", "J_wi", "leg angular velocity omega_i = J_wi v_A", "Eq. 4", units="rad/m",
         depends=("J_w", "L")),
    Term("Jdot_wi_v", "Jdot_wi_v", "leg angular acceleration at vdot_A = 0", "Eq. 6", units="rad/s^2",
         depends=("J_wi", "J", "Jdot_w_v")),
    Term("J_Cri", "J_Cri", "rod centroid velocity Jacobian", "Eq. 5", units="1", depends=("J", "J_wi", "L")),
    Term("Jdot_Cri_v", "Jdot_Cri_v", "rod centroid acceleration at vdot_A = 0", "Eq. 6", units="m/s^2",
         depends=("J_Cri", "Jdot_wi_v", "Jdot_v")),
    Term("J_Cui", "J_Cui", "cylinder centroid velocity Jacobian", "Eq. 5", units="1", depends=("J_wi",)),
    Term("Jdot_Cui_v", "Jdot_Cui_v", "cylinder centroid acceleration at vdot_A = 0", "Eq. 6", units="m/s^2",
         depends=("J_Cui", "Jdot_wi_v")),
    Term("J_Cr4", "J_Cr4", "UP-leg centroid velocity Jacobian", "Eq. 5", units="1"),
    Term("Jdot_Cr4_v", "Jdot_Cr4_v", "UP-leg centroid acceleration at vdot_A = 0", "Eq. 6", units="m/s^2",
         depends=("J_Cr4", "Jdot_w_v")),
    Term("M_i", "M_i", "d tau_i / d vdot_A per leg (nut force, no screw inertia), kg", "Eqs. 22-24", units="kg",
         depends=_LEG_KIN),
    Term("C_i", "C_i", "C_i v_A: tau_i at vdot_A = 0 without gravity and friction, N", "Eqs. 22-24", units="N",
         depends=_LEG_KIN + _LEG_DRIFT),
    Term("G_i", "G_i", "tau_i at rest (gravity part), N", "Eqs. 22-24", units="N", depends=("L",)),
    # friction magnitudes come from the reactions (a fixed point): not declared, the graph stays acyclic
    Term("tau_fi", "tau_fi", "friction part of tau_i, N", "Eqs. 24, 28-30", units="N", depends=("J_wi", "J")),
    Term("tau_i", "tau_i", "tau_i = F_i e_i - F_ai, F_i the nut force, N", "Eq. 24", units="N",
         depends=("M_i", "C_i", "G_i", "tau_fi")),
    Term("F_a", "F_a", "force of leg i on the platform at A_i, N", "Eqs. 22-24", units="N",
         depends=("tau_i", "tau")),
    Term("F_a_normal", "F_a_normal", "part of F_ai normal to e_i, N", "Eq. 23", units="N", depends=("tau_i",)),
    Term("F_b", "F_b", "force of the base on leg i through its U joint, N", "Eqs. 16-21", units="N",
         depends=("F_a", "J_Cri", "J_Cui", "Jdot_Cri_v", "Jdot_Cui_v")),
    Term("F_n", "F_n", "rod-cylinder force normal to e_i (F^n_ci), N", "Eqs. 16-21, 30", units="N",
         depends=("F_a", "J_Cri", "J_wi", "Jdot_Cri_v", "Jdot_wi_v")),
    Term("M", "A", "canonical tau = A vdot_A + b: A = S^-1 M vs J^-T M_red, kg", "Eqs. 26-27", units="kg",
         depends=("M_i", "J", "J_w", "J_Cr4")),
    Term("S", "b", "canonical bias b = S^-1 (C v + G + tau_f + E) vs F - A vdot_A, N", "Eq. 27", units="N",
         depends=("C_i", "G_i", "tau_fi", "J", "Jdot_v", "J_w", "Jdot_w_v", "J_Cr4", "Jdot_Cr4_v")),
    Term("tau", "F", "driving forces F_1..F_3, N", "Eq. 27", units="N", depends=("M", "S")),
    Term("M_CI", "M_CI", "joint-space inertia J^-T M J^-1, kg", "Eq. 32", units="kg", depends=("M", "J")),
    Term("lambda", "lam", "coupling ratios lambda_i", "Eq. 33", units="1", depends=("M_CI",)),
    Term("MCI", "MCI", "coupling indices ln(1 + lambda_i)", "Eq. 33", units="1", depends=("lambda",)),
)
TERM_BY_NAME = {t.name: t for t in TERMS}


@dataclass(frozen=True)
class TermResult:
    """Verdict of one term of one variant against the reference."""

    term: str
    variant: str
    verdict: str  # "agrees" | "differs" | "undefined"
    max_abs_err: float | None
    max_rel_err: float | None
    peak_state: int | None
    rtol: float
    note: str

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def agrees(self) -> bool:
        return self.verdict == "agrees"


def compare_term(term: Term, variant: Batch, ref: Batch, *, states: np.ndarray | None = None) -> TermResult:
    """Compare one term; see the module docstring for the error definition."""
    name = variant.model
    if term.key not in variant.values or term.key not in ref.values:
        return TermResult(term.name, name, "undefined", None, None, None, term.rtol,
                          f"{term.key!r} is not produced by the {name} or the reference model")
    x, y = np.asarray(variant[term.key], float), np.asarray(ref[term.key], float)
    mask = variant.mask(term.key) & ref.mask(term.key)
    if x.shape != y.shape:
        return TermResult(term.name, name, "undefined", None, None, None, term.rtol,
                          f"shape {x.shape} does not match the reference's {y.shape}")
    finite = np.all(np.isfinite(x.reshape(len(x), -1)), axis=1)
    mask = mask & finite
    if not mask.any():
        why = "; ".join(d for d in variant.diagnostics if term.key.split("_")[0] in d) or "; ".join(
            variant.diagnostics[:1]) or "no state where the variant defines it"
        return TermResult(term.name, name, "undefined", None, None, None, term.rtol,
                          f"not computable at any of {len(x)} states: {why}")
    diff = np.abs(x[mask] - y[mask]).reshape(mask.sum(), -1).max(axis=1)
    scale = float(np.abs(y[mask]).max())
    k = int(np.argmax(diff))
    peak = int(np.flatnonzero(mask)[k]) if states is None else int(states[np.flatnonzero(mask)[k]])
    abs_err = float(diff[k])
    note = "" if mask.all() else f"compared at {int(mask.sum())} of {len(mask)} states (undefined elsewhere)"
    if scale == 0.0:
        ok = abs_err <= ZERO_ATOL
        rel = None
        note = (note + "; " if note else "") + f"reference is identically zero: absolute tolerance {ZERO_ATOL:g}"
    else:
        rel = abs_err / scale
        ok = rel <= term.rtol
    verdict = "agrees" if ok else "differs"
    if not ok:
        size = f"max abs error {abs_err:.3g} at state {peak}" + ("" if rel is None else f" ({rel:.3g} relative)")
        note = size + ("; " + note if note else "")
    return TermResult(term.name, name, verdict, abs_err, rel, peak, term.rtol, note)


def compare_batches(variant: Batch, ref: Batch, terms: tuple[Term, ...] = TERMS) -> list[TermResult]:
    """Every registered term of ``variant`` against ``ref`` (same states)."""
    if variant.r_A.shape != ref.r_A.shape or not np.allclose(variant.r_A, ref.r_A, rtol=0, atol=1e-15):
        raise ValueError("variant and reference batches are not evaluated at the same states")
    return [compare_term(t, variant, ref) for t in terms]
