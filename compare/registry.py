"""Term registry and comparison engine.

Each explicit term is paired with the reference quantity of the same physical
meaning (docs/mechanism.md section 7). For every term and variant the engine reports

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

    ``unit``: SI unit of the term's entries (so of its absolute error). ``depends``:
    names of the terms this one is computed from (the root-cause analysis of
    :mod:`compare.rootcause` walks them). ``cause``: the known cause of the printed
    model's disagreement in this term itself (empty when it only inherits one), as
    measured in ``docs/findings.md``. ``periods``: per entry of the per-state value (C order),
    the period of an angle (2 pi for a revolute joint's coordinate, 0 for none); the error of
    such an entry is taken modulo its period, so the same pose written as -pi/2 or 3 pi/2
    agrees. Empty: no entry is periodic.
    """

    name: str
    key: str
    meaning: str
    eq: str
    rtol: float = DEFAULT_RTOL
    unit: str = ""
    depends: tuple[str, ...] = ()
    cause: str = ""
    ref: Callable[[Any], Any] | None = None
    formula: Callable[[dict, Any], Any] | None = None
    periods: tuple[float, ...] = ()


_ZERO_SPIN = "zero-spin assumption of Eq. 4"
_RANK2 = "S = [P_i e_i] has rank 2: Eq. 27 cannot be solved"
TERMS: tuple[Term, ...] = (
    Term("L", "L", "leg lengths l_i, m", "Eq. 2", unit="m"),
    Term("J", "J", "Ldot = J v_A (rows J_i)", "Eqs. 3, 5", unit="m/s per m/s", depends=("L", "J_w")),
    Term("Jdot_v", "Jdot_v", "Jdot v_A: leg accelerations at vdot_A = 0, m/s^2", "Eq. 6", unit="m/s^2",
         depends=("J", "J_w", "Jdot_w_v", "J_wi")),
    Term("J_w", "J_w", "platform angular velocity omega_m = J_w v_A", "Eq. 4", unit="rad/s per m/s",
         cause=_ZERO_SPIN + ": omega_m = e4 x v_A / l4 drops the spin alphadot sin(beta) about e4 that "
         "the UP universal joint imposes"),
    Term("Jdot_w_v", "Jdot_w_v", "platform angular acceleration at vdot_A = 0", "Eq. 6", unit="rad/s^2",
         depends=("J_w",)),
    Term("J_wi", "J_wi", "leg angular velocity omega_i = J_wi v_A", "Eq. 4", unit="rad/s per m/s",
         depends=("L", "J_w"),
         cause=_ZERO_SPIN + " for the legs: e_i^T omega_i = 0, but a universal joint spins leg i about e_i "
         "unless its far axis is normal to e_i"),
    Term("Jdot_wi_v", "Jdot_wi_v", "leg angular acceleration at vdot_A = 0", "Eq. 6", unit="rad/s^2",
         depends=("J_wi", "Jdot_w_v", "J")),
    Term("J_Cri", "J_Cri", "rod centroid velocity Jacobian", "Eq. 5", unit="m/s per m/s", depends=("J", "J_wi")),
    Term("Jdot_Cri_v", "Jdot_Cri_v", "rod centroid acceleration at vdot_A = 0", "Eq. 6", unit="m/s^2",
         depends=("J_Cri", "Jdot_v", "Jdot_wi_v", "J_wi")),
    Term("J_Cui", "J_Cui", "cylinder centroid velocity Jacobian", "Eq. 5", unit="m/s per m/s",
         depends=("J_wi",),
         cause="printed sign: the cylinder centroid moves with -l_u2 e_i_cross J_wi v_A (relative error 2 "
         "= a negation)"),
    Term("Jdot_Cui_v", "Jdot_Cui_v", "cylinder centroid acceleration at vdot_A = 0", "Eq. 6", unit="m/s^2",
         depends=("J_Cui", "Jdot_wi_v")),
    Term("J_Cr4", "J_Cr4", "UP-leg centroid velocity Jacobian", "Eq. 5", unit="m/s per m/s",
         cause="printed sign of the normal part: the UP-leg centroid moves with +(1 - (l_m + l_c1)/l4)"
         "(E3 - e4 e4^T)"),
    Term("Jdot_Cr4_v", "Jdot_Cr4_v", "UP-leg centroid acceleration at vdot_A = 0", "Eq. 6", unit="m/s^2",
         depends=("J_Cr4",)),
    Term("M_i", "M_i", "d tau_i / d vdot_A per leg (nut force, no screw inertia), kg", "Eqs. 22-24", unit="kg",
         depends=("J", "J_wi"),
         cause="tensor order: I_i e_i_cross J_wi (Eq. 23) where Eq. 21 gives e_i_cross I_i J_wi"),
    Term("C_i", "C_i", "C_i v_A: tau_i at vdot_A = 0 without gravity and friction, N", "Eqs. 22-24", unit="N",
         depends=("J", "J_wi", "Jdot_v", "Jdot_wi_v"),
         cause="sign of the (1/l_i){...} group: opposite in C_i to M_i, so the normal part of C_i v_A "
         "is negated"),
    Term("G_i", "G_i", "tau_i at rest (gravity part), N", "Eqs. 22-24", unit="N", depends=("L",),
         cause="the cylinder's gravity term carries the printed sign of J_Cui"),
    # the friction magnitudes come from the reactions F_a, F_b, F_n (a fixed point): not declared,
    # so that the graph stays acyclic and an error in a reaction is not blamed on friction
    Term("tau_fi", "tau_fi", "friction part of tau_i, N", "Eqs. 24, 28-30", unit="N", depends=("J", "J_wi")),
    Term("tau_i", "tau_i", "tau_i = F_i e_i - F_ai, F_i the nut force, N", "Eq. 24", unit="N",
         depends=("M_i", "C_i", "G_i", "tau_fi")),
    Term("F_a", "F_a", "force of leg i on the platform at A_i, N", "Eqs. 22-24", unit="N",
         depends=("tau_i", "tau")),
    Term("F_a_normal", "F_a_normal", "part of F_ai normal to e_i, N", "Eq. 23", unit="N", depends=("tau_i",)),
    Term("F_b", "F_b", "force of the base on leg i through its U joint, N", "Eqs. 16-21", unit="N",
         depends=("F_a", "J_Cri", "Jdot_Cri_v", "J_Cui", "Jdot_Cui_v")),
    Term("F_n", "F_n", "rod-cylinder force normal to e_i (F^n_ci), N", "Eqs. 16-21, 30", unit="N",
         depends=("F_a", "J_Cri", "Jdot_Cri_v")),
    Term("M", "A", "canonical tau = A vdot_A + b: A = S^-1 M vs J^-T M_red, kg", "Eqs. 26-27", unit="kg",
         depends=("J", "M_i", "J_w", "J_Cr4"), cause=_RANK2 + " (A = S^-1 M does not exist)"),
    Term("S", "b", "canonical bias b = S^-1 (C v + G + tau_f + E) vs F - A vdot_A, N", "Eq. 27", unit="N",
         depends=("C_i", "G_i", "tau_fi", "J", "Jdot_v", "J_w", "Jdot_w_v", "J_Cr4", "Jdot_Cr4_v"),
         cause=_RANK2 + " (b = S^-1 (...) does not exist)"),
    Term("tau", "F", "driving forces F_1..F_3, N", "Eq. 27", unit="N", depends=("M", "S")),
    Term("M_CI", "M_CI", "joint-space inertia J^-T M J^-1, kg", "Eq. 32", unit="kg",
         depends=("J", "M_i", "J_w", "J_Cr4"),
         cause="Eq. 32 applies J^-T ... J^-1 to the moment-like M of Eq. 25 (rank 2, kg m), not to a "
         "task-space inertia"),
    Term("lambda", "lam", "coupling ratios lambda_i", "Eq. 33", unit="1", depends=("M_CI",)),
    Term("MCI", "MCI", "coupling indices ln(1 + lambda_i)", "Eq. 33", unit="1", depends=("lambda",)),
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
    reference_zero: bool = False  # the reference term is identically zero: agreement is trivial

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
    d = (x[mask] - y[mask]).reshape(mask.sum(), -1)
    if term.periods:  # angles: the error modulo the period (the same pose)
        per = np.asarray(term.periods, float)
        wrap = per > 0
        d[:, wrap] -= per[wrap] * np.round(d[:, wrap] / per[wrap])
    diff = np.abs(d).max(axis=1)
    scale = float(np.abs(y[mask]).max())
    k = int(np.argmax(diff))
    peak = int(np.flatnonzero(mask)[k]) if states is None else int(states[np.flatnonzero(mask)[k]])
    abs_err = float(diff[k])
    note = "" if mask.all() else f"{PARTIAL}{int(mask.sum())} of {len(mask)} states (undefined elsewhere)"
    if scale == 0.0:
        ok = abs_err <= ZERO_ATOL
        rel = None
        note = (note + "; " if note else "") + f"reference is identically zero: absolute tolerance {ZERO_ATOL:g}"
    else:
        rel = abs_err / scale
        ok = rel <= term.rtol
    verdict = "agrees" if ok else "differs"
    if not ok:
        unit = f" {term.unit}" if term.unit and term.unit != "1" else ""
        size = f"max abs error {abs_err:.3g}{unit}" + ("" if rel is None else f" ({rel:.3g} relative)")
        note = size + ("; " + note if note else "")
    return TermResult(term.name, name, verdict, abs_err, rel, peak, term.rtol, note, scale == 0.0)


#: how a term's note begins when the term was compared at part of its states
PARTIAL = "compared at "


def partial_note(term: dict) -> str:
    """``"compared at k of N states"`` of a term (a :class:`TermResult`'s dict) undefined at
    some of its states, else ``""``: the part of its note :func:`compare_term` wrote."""
    for part in str(term.get("note") or "").split("; "):
        if part.startswith(PARTIAL):
            return part.split(" (", 1)[0]
    return ""


def compare_batches(variant: Batch, ref: Batch, terms: tuple[Term, ...] = TERMS) -> list[TermResult]:
    """Every registered term of ``variant`` against ``ref`` (same states)."""
    if variant.r_A.shape != ref.r_A.shape or not np.allclose(variant.r_A, ref.r_A, rtol=0, atol=1e-15):
        raise ValueError("variant and reference batches are not evaluated at the same states")
    return [compare_term(t, variant, ref) for t in terms]
