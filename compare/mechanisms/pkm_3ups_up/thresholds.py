"""How each claim's verdict depends on its threshold: the verdict at half and at twice it.

Every claim rule of :mod:`compare.mechanisms.pkm_3ups_up.claims` with a tolerance is
re-decided here from the numbers the claim keeps in its ``data`` (no re-evaluation of
the models), with that tolerance scaled by 1/2 and by 2. What is scaled is the allowed
*distance from the ideal*, so that both scalings stay meaningful:

- ``lambda_in_0_1``: the tolerance 1e-12 on [0, 1] and [0, ln 2];
- ``mean_mci_0405``: the half-width 0.05 of the band 0.405 +- 0.05;
- ``mirror_L2_L3``: the largest allowed |MCI_2(x, y) - MCI_3(x, -y)|, 1e-6;
- ``y_trend``: the symmetry tolerance 1e-6 and the flatness (max - min)/mean <= 5 %
  together (the monotonicity of MCI_2, MCI_3 has no tolerance);
- ``force_vs_length``: 1 - |corr| <= 0.3 (|corr| >= 0.7) and 1 - R^2 <= 0.05
  (R^2 >= 0.95) together: at half |corr| >= 0.85, R^2 >= 0.975; at twice |corr| >= 0.4,
  R^2 >= 0.9;
- ``mci_vs_force``: 1 - |corr| <= 0.3, as above.

``x_trend`` and ``z_trend`` are strict monotonicity rules without a tolerance, and get
none. A claim the model cannot evaluate (``holds`` None) gets None at every scale.
tests/test_claims.py checks each re-decided verdict against the rule itself run with
its module constant scaled.
"""

from __future__ import annotations

import math

from compare.mechanisms.pkm_3ups_up import claims as C

__all__ = ["FACTORS", "THRESHOLDS", "at_scale", "threshold_verdicts", "with_thresholds"]

FACTORS = (0.5, 2.0)


def _lambda(d, f):
    tol = C.LAMBDA_TOL * f
    ok = d["lambda_min"] >= -tol and d["lambda_max"] <= 1 + tol
    if d.get("MCI_min") is not None:
        ok = ok and d["MCI_min"] >= -tol and d["MCI_max"] <= math.log(2) + tol
    return ok


def _mean(d, f):
    tol = C.MEAN_TOL * f
    return d["map_min"] >= C.MEAN_TARGET - tol and d["map_max"] <= C.MEAN_TARGET + tol


def _mirror(d, f):
    return d["max_abs_diff"] <= C.MIRROR_TOL * f


def _y(d, f):
    sym, flat = d["mci1_asymmetry"], d["mci1_relative_range"]
    return (sym is not None and sym <= C.SYMMETRY_TOL * f and flat is not None and flat <= C.FLAT_REL_TOL * f
            and all(d["monotone_23"]))


def _corr_min(f):
    """The smallest |corr| accepted when the distance 1 - |corr| allowed is scaled by f."""
    return 1.0 - (1.0 - C.CORR_THRESHOLD) * f


def _force(d, f):
    c, r2 = _corr_min(f), 1.0 - (1.0 - C.SINE_R2_MIN) * f
    return all(a <= -c and b >= c and r >= r2 for a, b, r in zip(d["corr_F_L"], d["corr_F_Lddot"], d["sine_R2"],
                                                                  strict=True))


def _mci_force(d, f):
    return all(x <= -_corr_min(f) for x in d["corr_MCI_F"])


#: claim id -> (what is scaled, in words; its value at the rule; the verdict at a scale)
THRESHOLDS = {
    "lambda_in_0_1": ("tolerance on [0, 1] and [0, ln 2]", lambda: f"{C.LAMBDA_TOL:g}", _lambda),
    "mean_mci_0405": ("half-width of the band around 0.405", lambda: f"{C.MEAN_TOL:g}", _mean),
    "mirror_L2_L3": ("largest |MCI_2(x, y) - MCI_3(x, -y)|", lambda: f"{C.MIRROR_TOL:g}", _mirror),
    "y_trend": ("asymmetry and relative range of MCI_1",
                lambda: f"{C.SYMMETRY_TOL:g} and {C.FLAT_REL_TOL:g}", _y),
    "force_vs_length": ("1 - |corr| and 1 - R^2",
                        lambda: f"{1 - C.CORR_THRESHOLD:.2g} and {1 - C.SINE_R2_MIN:.2g}", _force),
    "mci_vs_force": ("1 - |corr|", lambda: f"{1 - C.CORR_THRESHOLD:.2g}", _mci_force),
}


def at_scale(cid: str, data: dict, factor: float) -> bool | None:
    """The verdict of claim ``cid`` from its ``data`` with its tolerance scaled by ``factor``;
    None for a claim without a tolerance or without the numbers (not evaluated)."""
    if cid not in THRESHOLDS:
        return None
    try:
        return bool(THRESHOLDS[cid][2](data, factor))
    except (KeyError, TypeError):
        return None


def threshold_verdicts(cid: str, holds: bool | None, data: dict) -> dict | None:
    """JSON-ready ``{"scaled", "value", "half", "twice"}`` for claim ``cid``, or None when
    its rule has no tolerance; ``half``/``twice`` are None when the claim is not testable."""
    if cid not in THRESHOLDS:
        return None
    what, value, _ = THRESHOLDS[cid]
    ok = holds is not None
    return {"scaled": what, "value": value(), "half": at_scale(cid, data, 0.5) if ok else None,
            "twice": at_scale(cid, data, 2.0) if ok else None}


def with_thresholds(claim):
    """``claim`` (a :class:`~compare.mechanisms.pkm_3ups_up.claims.Claim`) with
    ``data["thresholds"]`` when its rule has a tolerance; unchanged otherwise."""
    import dataclasses

    tv = threshold_verdicts(claim.id, claim.holds, claim.data)
    return claim if tv is None else dataclasses.replace(claim, data={**claim.data, "thresholds": tv})
