"""The lumping study: how wrong is Codourey's lumped-mass model of the Delta robot, and why.

At the states of ``check`` (the pick-and-place cycle of :mod:`compare.mechanisms.delta.cycle`
and random workspace states), against the reference's shoulder torques tau_ref:

- the lumped model's torque error at the default split (2/3 of each rod's mass at the
  elbow), max |dtau| and RMS, absolute (N*m) and relative to the reference's
  (max |tau_ref|, RMS of tau_ref) on each set of states;
- the error as a function of the split ratio s in [0, 1] (grid 0.001): the lumped
  torques are affine in s, tau(s) = tau(0) + s (tau(1) - tau(0)); the best s for the
  maximum and for the RMS error and what remains at it;
- the same for forearm-to-platform mass ratios 6 m_rod / m_platform in
  :data:`MASS_RATIOS` (the platform's mass changed, the rods kept): the reference is
  evaluated again at each;
- the same for rods with a fraction f of their mass in their end fittings
  (:data:`END_FRACTIONS`): what does move the best split;
- the error split between its two causes, by repairing one at a time (the term
  attribution of ``check``, applied to the model's two parts): the **mass split**
  (repaired: the rods' point masses replaced by each rod's mass at its centroid,
  moving rigidly, the exact model's translational rod terms) and the **neglected rod
  inertia** (repaired: the exact model's rotational rod terms I_rod J_perp^T J_perp
  added). Both repaired is the exact model. A share is 1 - err(repaired) / err(lumped);
  the shares overlap (they need not add to 1): two point masses at distance L_B carry
  a moment m s (1 - s) L_B^2 of their own, so the mass split partly stands in for the
  neglected inertia.

Repairs use the exact explicit model's rod terms, which agree with the reference to
1e-9 in every term (``check``'s exact variant), the errors are always measured
against the reference.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from explicit.delta import DEFAULT_SPLIT, evaluate_exact, evaluate_lumped, kinematics
from explicit.delta.exact import rod_terms, torques

__all__ = ["END_FRACTIONS", "MASS_RATIOS", "SPLITS", "lumping_study"]

SPLITS = np.linspace(0.0, 1.0, 1001)
MASS_RATIOS = (0.1, 0.4, 1.0, 2.0)  # 6 m_rod / m_platform; the default design has 0.4
#: fraction f of each rod's mass in its two end fittings (ball cups, half at each end), the rest
#: a uniform tube: rod_com = L_B / 2, I_rod = m L_B^2 (f / 4 + (1 - f) / 12); f = 1 is a dumbbell
END_FRACTIONS = (0.0, 0.25, 0.5, 1.0)


def _errors(tau, ref) -> dict:
    d = tau - ref
    return {"max_abs": float(np.abs(d).max()), "max_rel": float(np.abs(d).max() / np.abs(ref).max()),
            "rms_abs": float(np.sqrt(np.mean(d * d))), "rms_rel": float(np.sqrt(np.mean(d * d) / np.mean(ref * ref)))}


def _sweep(t0, t1, ref) -> tuple[np.ndarray, np.ndarray]:
    """Relative max and RMS error of tau(s) over :data:`SPLITS`, (len(SPLITS),) each."""
    d0, dd = (t0 - ref).reshape(-1), (t1 - t0).reshape(-1)
    mx, rms = np.empty(len(SPLITS)), np.empty(len(SPLITS))
    scale, rscale = np.abs(ref).max(), np.sqrt(np.mean(ref * ref))
    for k, s in enumerate(SPLITS):
        e = d0 + s * dd
        mx[k] = np.abs(e).max() / scale
        rms[k] = np.sqrt(np.mean(e * e)) / rscale
    return mx, rms


def _set_summary(p, x, xd, xdd, ref) -> dict:
    t0 = evaluate_lumped(p, x, xd, xdd, split=0.0)["tau"]
    t1 = evaluate_lumped(p, x, xd, xdd, split=1.0)["tau"]
    mx, rms = _sweep(t0, t1, ref)
    kb, kr = int(np.argmin(mx)), int(np.argmin(rms))
    return {
        "n": int(len(x)), "tau_ref_max": float(np.abs(ref).max()), "tau_ref_rms": float(np.sqrt(np.mean(ref * ref))),
        "default_split": DEFAULT_SPLIT, "at_default": _errors(t0 + DEFAULT_SPLIT * (t1 - t0), ref),
        "best_for_max": {"split": float(SPLITS[kb]), **_errors(t0 + SPLITS[kb] * (t1 - t0), ref)},
        "best_for_rms": {"split": float(SPLITS[kr]), **_errors(t0 + SPLITS[kr] * (t1 - t0), ref)},
        "sweep_max_rel": mx, "sweep_rms_rel": rms,
    }


def causes(p, x, xd, xdd, ref, split: float = DEFAULT_SPLIT) -> dict:
    """Errors of the lumped model at ``split`` with each cause repaired, and both (= exact)."""
    lumped = evaluate_lumped(p, x, xd, xdd, split=split)["tau"]
    bare = evaluate_exact(p.replace(m_rod=0.0, I_rod=0.0), x, xd, xdd)["tau"]  # arms, drives, platform
    k = kinematics(p, x, xd)
    trans = torques(k.J, *rod_terms(p, k, rotation=False), xdd)
    rot = torques(k.J, *rod_terms(p, k, translation=False), xdd)
    rows = {"lumped": lumped, "mass_split_repaired": bare + trans, "rod_inertia_repaired": lumped + rot,
            "both_repaired": bare + trans + rot}
    out = {name: _errors(tau, ref) for name, tau in rows.items()}
    for name in ("mass_split_repaired", "rod_inertia_repaired"):
        for m in ("max_abs", "rms_abs"):
            out[name][f"share_{m.split('_')[0]}"] = 1.0 - out[name][m] / out["lumped"][m]
    out["split"] = split
    return out


def lumping_study(p, states, tau_ref: np.ndarray, reference_tau: Callable[[object], np.ndarray]) -> dict:
    """The study (module docstring) at ``states`` (:class:`compare.mechanisms.base.States`;
    the cycle where ``t`` is finite, random states elsewhere). ``tau_ref`` (N, 3): the
    reference's torques for ``p``; ``reference_tau(q)`` those for other parameters ``q``
    at the same states. Plain JSON except the sweep arrays (numpy, (1001,) each)."""
    sets = {"cycle": np.isfinite(states.t), "random": ~np.isfinite(states.t)}
    sets = {k: v for k, v in sets.items() if v.any()}
    x, xd, xdd = states.x, states.xdot, states.xddot
    base_ratio = 6 * p.m_rod / p.m_platform
    out: dict = {"splits": SPLITS, "sets": {}, "causes": {}, "mass_ratios": []}
    for name, on in sets.items():
        out["sets"][name] = _set_summary(p, x[on], xd[on], xdd[on], tau_ref[on])
        out["causes"][name] = causes(p, x[on], xd[on], xdd[on], tau_ref[on])
    for ratio in MASS_RATIOS:
        q = p if np.isclose(ratio, base_ratio, rtol=1e-12) else p.replace(m_platform=6 * p.m_rod / ratio)
        ref = tau_ref if q is p else np.asarray(reference_tau(q))
        row = {"ratio": ratio, "m_platform": q.m_platform, "sets": {}}
        for name, on in sets.items():
            row["sets"][name] = _set_summary(q, x[on], xd[on], xdd[on], ref[on])
        out["mass_ratios"].append(row)
    out["default_ratio"] = base_ratio
    out["end_fractions"] = []
    for f in END_FRACTIONS:
        L, m = p.forearm_length, p.m_rod
        q = p.replace(rod_com=L / 2, I_rod=m * L * L * (f / 4 + (1 - f) / 12))
        ref = np.asarray(reference_tau(q))
        row = {"end_fraction": f, "I_rod": q.I_rod, "sets": {}}
        for name, on in sets.items():
            row["sets"][name] = _set_summary(q, x[on], xd[on], xdd[on], ref[on])
        out["end_fractions"].append(row)
    return out


def summary_lines(study: dict) -> list[str]:
    """The study's numbers as short lines (terminal summary, docs/delta.md)."""
    lines = []
    for name, r in study["sets"].items():
        d, bm, br = r["at_default"], r["best_for_max"], r["best_for_rms"]
        lines.append(f"{name} ({r['n']} states): split 2/3 max {100 * d['max_rel']:.3g} % "
                     f"({d['max_abs']:.3g} N*m), RMS {100 * d['rms_rel']:.3g} %; best for max s = {bm['split']:.3f} "
                     f"({100 * bm['max_rel']:.3g} %), for RMS s = {br['split']:.3f} ({100 * br['rms_rel']:.3g} %)")
    for row in study["mass_ratios"]:
        parts = [f"{n} s = {r['best_for_max']['split']:.3f} / {100 * r['best_for_max']['max_rel']:.3g} %"
                 for n, r in row["sets"].items()]
        lines.append(f"mass ratio {row['ratio']:g}: best for max " + ", ".join(parts))
    for row in study["end_fractions"]:
        parts = [f"{n} s = {r['best_for_max']['split']:.3f} / {100 * r['best_for_max']['max_rel']:.3g} %"
                 for n, r in row["sets"].items()]
        lines.append(f"rod end fraction {row['end_fraction']:g}: best for max " + ", ".join(parts))
    for name, c in study["causes"].items():
        lines.append(f"{name} causes (share of max error removed): mass split "
                     f"{100 * c['mass_split_repaired']['share_max']:.3g} %, rod inertia "
                     f"{100 * c['rod_inertia_repaired']['share_max']:.3g} %, both "
                     f"{100 * (1 - c['both_repaired']['max_abs'] / c['lumped']['max_abs']):.4g} %")
    return lines


def to_json(study: dict) -> dict:
    """The study with its arrays as lists (rounded to 6 significant digits: a figure's data)."""
    def plain(v):
        if isinstance(v, np.ndarray):
            return [float(f"{x:.6g}") for x in v.tolist()]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, list):
            return [plain(x) for x in v]
        return v

    return plain(study)
