"""The generic check of any mechanism: verdicts, root causes, input attribution.

For a :class:`~compare.mechanisms.Mechanism` and N states, every variant's terms are
compared with the reference (:func:`compare.registry.compare_batches`, one error
definition for all terms). With the terms' declared dependencies (``Term.depends``):

- the *lowest differing* terms of a variant are those that differ while every term
  they depend on agrees (:mod:`compare.rootcause`, the one rule of ``check`` and
  ``check --terms``): that is where an error enters the derivation; everything
  downstream of them inherits it;
- for every differing term with a declared ``formula`` (its value as a function of the
  terms it depends on), the formula is re-evaluated with one differing input at a time
  replaced by the reference's value: the share of the output error that input explains,
  ``1 - err(with the input repaired) / err(as the variant has it)``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from compare import rootcause
from compare.models import Batch
from compare.registry import Term, TermResult, compare_batches


def _verdicts_and_graph(results: list[TermResult], terms: tuple[Term, ...]):
    verdicts: dict[str, str | None] = {r.term: r.verdict for r in results}
    for t in terms:
        verdicts.setdefault(t.name, None)  # declared, not compared
    declared = set(verdicts)
    depends = {t.name: tuple(d for d in t.depends if d in declared) for t in terms}
    return verdicts, depends


def lowest_differing(results: list[TermResult], terms: tuple[Term, ...]) -> list[str]:
    """Names of the lowest differing terms of one variant (:mod:`compare.rootcause`, the
    declared graph; a dependency on an undeclared name is ignored)."""
    return rootcause.lowest_differing(*_verdicts_and_graph(results, terms))


def root_causes(results: list[TermResult], terms: tuple[Term, ...]) -> dict:
    """One variant's root causes, JSON-ready: ``lowest_differing``, ``lowest_undefined``
    (names) and ``terms`` (compared term -> :class:`compare.rootcause.RootCause` dict)."""
    verdicts, depends = _verdicts_and_graph(results, terms)
    return {"lowest_differing": rootcause.lowest_differing(verdicts, depends),
            "lowest_undefined": rootcause.lowest_undefined(verdicts, depends),
            "terms": {k: rc.to_dict() for k, rc in rootcause.analyse(verdicts, depends).items()}}


@dataclass(frozen=True)
class InputShare:
    """How much of ``output``'s error goes away when ``input`` takes the reference value."""

    variant: str
    output: str
    input: str
    err_before: float
    err_after: float

    @property
    def share(self) -> float:
        """Fraction of the output error removed (1: all of it; negative: repairing it alone makes
        the output worse, the errors compensated)."""
        return 1.0 - self.err_after / self.err_before if self.err_before > 0 else 0.0

    def to_dict(self) -> dict:
        return {**asdict(self), "share": self.share}


def _rel_err(x: np.ndarray, y: np.ndarray) -> float:
    scale = float(np.abs(y).max())
    err = float(np.abs(x - y).max())
    return err / scale if scale > 0 else err


def attribute_inputs(variant: Batch, ref: Batch, results: list[TermResult], terms: tuple[Term, ...],
                     params=None) -> list[InputShare]:
    """Generic attribution (see the module docstring), over the states where every value is defined."""
    differs = {r.term for r in results if r.verdict == "differs"}
    by_name = {t.name: t for t in terms}
    out = []
    for r in results:
        t = by_name.get(r.term)
        if r.verdict != "differs" or t is None or t.formula is None:
            continue
        inputs = [d for d in t.depends if d in by_name and by_name[d].key in variant.values]
        if len(inputs) < len(t.depends) or not (set(inputs) & differs):
            continue
        mask = variant.mask(t.key) & ref.mask(t.key)
        for d in inputs:
            mask = mask & variant.mask(by_name[d].key)
        if not mask.any():
            continue
        own = {by_name[d].key: variant[by_name[d].key][mask] for d in inputs}
        y = ref[t.key][mask]
        before = _rel_err(np.asarray(t.formula(own, params)), y)
        for d in inputs:
            if d not in differs:
                continue
            repaired = dict(own)
            repaired[by_name[d].key] = ref[by_name[d].key][mask]
            after = _rel_err(np.asarray(t.formula(repaired, params)), y)
            out.append(InputShare(variant.model, t.name, d, before, after))
    return out


def compare_variant(variant: Batch, ref: Batch, terms: tuple[Term, ...], params=None) -> dict:
    """Verdicts, root causes (lowest differing and undefined terms, per term) and input
    attribution of one variant (JSON-ready)."""
    results = compare_batches(variant, ref, terms)
    causes = root_causes(results, terms)
    return {
        "terms": [r.to_dict() for r in results],
        "lowest_differing": causes["lowest_differing"],
        "lowest_undefined": causes["lowest_undefined"],
        "root_causes": causes["terms"],
        "input_attribution": [a.to_dict() for a in attribute_inputs(variant, ref, results, terms, params)],
    }
