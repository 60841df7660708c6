"""The paper's claims (docs/mechanism.md section 6), each tested on every model of a :class:`Studies`.

:func:`evaluate_claims` returns one :class:`Claim` per (claim id, model). A claim that
needs a term the model cannot evaluate (the published driving forces: S has rank 2)
gets ``holds = None`` and a note. Every verdict rule and tolerance is fixed here,
before looking at any result, and is printed in the claim's ``note``:

- ``lambda_in_0_1``: every defined lambda_i in [0, 1] and MCI_i in [0, ln 2]
  (circle, planes and lines), to 1e-12.
- ``mean_mci_0405``: the mean map (MCI_1 + MCI_2 + MCI_3)/3 on Z = 1.3 m "stays around
  0.405": *every* grid point within 0.405 +- 0.05 (so the plane mean is too).
- ``mirror_L2_L3``: max |MCI_2(x, y) - MCI_3(x, -y)| over the three planes <= 1e-6.
- ``x_trend``: along +X (y = 0, Z = 1.3 m) MCI_1 strictly increasing and MCI_2, MCI_3
  strictly decreasing at every step of the line (Spearman rho reported as well).
- ``y_trend``: along +Y (x = 0): MCI_1 symmetric (max |MCI_1(y) - MCI_1(-y)| <= 1e-6)
  and nearly constant ((max - min)/mean <= 5 %), MCI_2 strictly increasing, MCI_3
  strictly decreasing.
- ``z_trend``: on the lattice points common to Z = 1.2, 1.3, 1.4 m the plane mean of
  every MCI_i strictly increases with Z (the per-point fraction is reported).
- ``force_vs_length``: on the circle, for every leg corr(F_i, L_i) <= -0.7,
  corr(F_i, Lddot_i) >= +0.7 and a one-harmonic sinusoid (period 5 s) explains
  R^2 >= 0.95 of the variance of F_i.
- ``mci_vs_force``: on the circle corr(MCI_i, F_i) <= -0.7 for every leg.

Sign convention of F (project-wide): F_i > 0 pushes the rod out along e_i (from B_i
towards A_i). Correlation verdicts depend on it; the note gives the flipped reading.

Conventions the paper leaves open (docs/mechanism.md section 3): besides the verdict
under the project's defaults, each claim of the physically exact models (reference,
exact) carries ``data["conventions"]``: its verdict under every other reasonable
reading that can change it -- the opposite sign of F and the other gravity directions
(force claims), radial U-joint axes (MCI claims), and the trend claims restricted to
the span of the circle, |s| <= 0.3 m. These alternatives are evaluated with the exact
explicit model (numpy), which agrees with the reference term by term to round-off.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np

from compare.document import json_ready
from compare.mechanisms.pkm_3ups_up.statistics import pearson, sinusoid_r2, spearman
from compare.models import Batch
from urdf.errors import PkmXvalError

__all__ = ["CLAIM_IDS", "CLAIM_TEXT", "Claim", "evaluate_claims", "spearman", "sinusoid_r2"]

CLAIM_TEXT = {
    "lambda_in_0_1": "lambda_i always lies in [0, 1], so MCI_i = ln(lambda_i + 1) lies in [0, ln 2]",
    "mean_mci_0405": "the mean MCI on the plane Z = 1300 mm stays around 0.405",
    "mirror_L2_L3": "MCI of L2 and L3 mirror each other about the X axis",
    "x_trend": "along +X, MCI_1 rises while MCI_2 and MCI_3 fall",
    "y_trend": "along Y, MCI_1 is symmetric and nearly constant, MCI_2 rises and MCI_3 falls with Y",
    "z_trend": "MCI grows with Z",
    "force_vs_length": "driving forces are sinusoidal, opposite in trend to leg length and in step "
                       "with leg acceleration",
    "mci_vs_force": "MCI on the path runs opposite to the driving force",
}
CLAIM_IDS = tuple(CLAIM_TEXT)

LAMBDA_TOL = 1e-12
MEAN_TARGET, MEAN_TOL = 0.405, 0.05
MIRROR_TOL = 1e-6
SYMMETRY_TOL = 1e-6
FLAT_REL_TOL = 0.05
CORR_THRESHOLD = 0.7
SINE_R2_MIN = 0.95
CENTRAL_HALF = 0.3  # m: the circle's radius; trends are also reported on |s| <= this


@dataclass(frozen=True)
class Claim:
    """One claim on one model.

    ``id`` (one of :data:`CLAIM_IDS`), ``claim`` (the paper's statement), ``holds``
    (True / False, None if the model cannot evaluate it), ``measured`` (the number(s)
    behind the verdict: float or short string), ``note`` (rule, tolerance, caveats),
    ``model``, ``data`` (dict of the numbers, JSON-able).
    """

    id: str
    claim: str
    holds: bool | None
    measured: str | float | None
    note: str
    model: str
    data: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["data"] = json_ready(d["data"])
        if isinstance(d["measured"], (np.floating, np.integer)):
            d["measured"] = float(d["measured"])
        if d["holds"] is not None:
            d["holds"] = bool(d["holds"])
        return d


def _f(x, nd=4) -> str:
    return "nan" if x is None or not np.isfinite(x) else f"{x:.{nd}g}"


def _legs(vals) -> str:
    return "[" + ", ".join(_f(v, 3) for v in vals) + "]"


# ------------------------------------------------------------------ helpers
def _defined(batch, key):
    """(values, mask) of a batch key, or (None, None) if absent."""
    if batch is None or key not in batch.values:
        return None, None
    return np.asarray(batch[key]), np.asarray(batch.mask(key), bool)


def _undefined(cid, model, why):
    return Claim(cid, CLAIM_TEXT[cid], None, "undefined", why, model)


def _lattice_keys(grid):
    ij = np.rint(grid.r[:, :2] / grid.step).astype(int)
    return {(int(i), int(j)): k for k, (i, j) in enumerate(ij)}


# ------------------------------------------------------------------ claims
def _c_lambda(S, model):
    cid = "lambda_in_0_1"
    lams, mcis = [], []
    sources = [S.circle.get(model)]
    sources += [S.plane_batches[z].get(model) for z in S.plane_batches]
    sources += [S.line_batches[a].get(model) for a in S.line_batches]
    for b in sources:
        lam, m = _defined(b, "lam")
        mci, mm = _defined(b, "MCI")
        if lam is not None:
            lams.append(lam[m])
        if mci is not None:
            mcis.append(mci[mm])
    lam = np.concatenate(lams) if lams else np.zeros((0, 3))
    mci = np.concatenate(mcis) if mcis else np.zeros((0, 3))
    if lam.size == 0:
        return _undefined(cid, model, "lambda undefined at every study point")
    lo, hi = float(lam.min()), float(lam.max())
    mlo, mhi = (float(mci.min()), float(mci.max())) if mci.size else (float("nan"),) * 2
    holds = (lo >= -LAMBDA_TOL) and (hi <= 1 + LAMBDA_TOL)
    if mci.size:
        holds = holds and mlo >= -LAMBDA_TOL and mhi <= math.log(2) + LAMBDA_TOL
    n = lam.shape[0]
    return Claim(cid, CLAIM_TEXT[cid], bool(holds),
                 f"lambda in [{_f(lo)}, {_f(hi)}], MCI in [{_f(mlo)}, {_f(mhi)}] ({n} states)",
                 f"rule: all lambda_i in [0, 1] and MCI_i in [0, ln 2 = {math.log(2):.4f}] (tol "
                 f"{LAMBDA_TOL:g}) over circle, planes and lines", model,
                 {"lambda_min": lo, "lambda_max": hi, "MCI_min": mlo, "MCI_max": mhi, "n": n})


def _c_mean(S, model):
    cid = "mean_mci_0405"
    b = S.plane_batch(1.3, model) if model in S.models else None
    mci, m = _defined(b, "MCI")
    if mci is None or not m.any():
        return _undefined(cid, model, "MCI undefined on the plane Z = 1.3 m")
    mean_map = mci[m].mean(axis=1)
    mean = float(mean_map.mean())
    lo, hi = float(mean_map.min()), float(mean_map.max())
    holds = bool(lo >= MEAN_TARGET - MEAN_TOL and hi <= MEAN_TARGET + MEAN_TOL)
    per_leg = mci[m].mean(axis=0)
    return Claim(cid, CLAIM_TEXT[cid], holds, mean,
                 f"rule: every point of the mean map (MCI_1+MCI_2+MCI_3)/3 on Z = 1.3 m within "
                 f"{MEAN_TARGET} +- {MEAN_TOL}; measured = plane mean; map range [{_f(lo)}, {_f(hi)}]; "
                 f"per-leg plane means {_legs(per_leg)} ({int(m.sum())} grid points, step {S.grid_step} m)",
                 model, {"mean": mean, "map_min": lo, "map_max": hi, "per_leg_mean": per_leg,
                         "n": int(m.sum())})


def _c_mirror(S, model):
    cid = "mirror_L2_L3"
    worst, npairs = 0.0, 0
    for z, g in S.planes.items():
        b = S.plane_batches[z].get(model)
        mci, m = _defined(b, "MCI")
        if mci is None:
            continue
        keys = _lattice_keys(g)
        a_idx, b_idx = [], []
        for (i, j), k in keys.items():
            k2 = keys.get((i, -j))
            if k2 is not None and m[k] and m[k2]:
                a_idx.append(k)
                b_idx.append(k2)
        if a_idx:
            d = np.abs(mci[a_idx, 1] - mci[b_idx, 2])
            worst = max(worst, float(d.max()))
            npairs += len(a_idx)
    if npairs == 0:
        return _undefined(cid, model, "no mirrored pair of defined grid points")
    note = (f"rule: max over the planes of |MCI_2(x, y) - MCI_3(x, -y)| <= {MIRROR_TOL:g} ({npairs} "
            "pairs). M_CI does not depend on gravity, so the gravity direction cannot break the "
            "symmetry; the geometry is mirror symmetric about the XZ plane (b2 <-> b3, a02 <-> a03) "
            f"and the U-joint axis convention (here {getattr(S.params, 'u_axis', '?')!r}) maps onto "
            "itself up to an axis sign")
    extra = _mirror_other_convention(S) if model == "exact" else None
    if extra is not None:
        note += f"; exact model with u_axis={extra[0]!r}: max difference {_f(extra[1], 3)}"
    return Claim(cid, CLAIM_TEXT[cid], bool(worst <= MIRROR_TOL), worst, note, model,
                 {"max_abs_diff": worst, "pairs": npairs})


def _mirror_other_convention(S):
    """Mirror check of the exact model under the other U-joint axis convention (cheap)."""
    if S.params is None:
        return None
    try:
        import warnings

        from compare.mechanisms.pkm_3ups_up.models import exact_batch

        p = S.params
        other = "radial" if p.u_axis == "tangential" else "tangential"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            q = p.replace(u_axis=other)
        g = S.plane(1.3)
        keys = _lattice_keys(g)
        pairs = [(k, keys[(i, -j)]) for (i, j), k in keys.items() if (i, -j) in keys]
        mci = exact_batch(q, g.r)["MCI"]
        ia, ib = np.array(pairs).T
        return other, float(np.max(np.abs(mci[ia, 1] - mci[ib, 2])))
    except PkmXvalError:  # a diagnostic only
        return None


def _monotone(y, sign):
    d = np.diff(np.asarray(y, float))
    return bool(d.size > 0 and np.all(sign * d > 0)), float(np.mean(sign * d > 0)) if d.size else float("nan")


def _trend(S, model, axis, signs):
    """Per leg: (strictly monotone in direction sign, fraction of correct steps, spearman,
    monotone on the central segment |s| <= CENTRAL_HALF)."""
    ln = S.lines[axis]
    b = S.line_batches[axis].get(model)
    mci, m = _defined(b, "MCI")
    if mci is None or not m.any():
        return None
    s, mci = ln.s[m], mci[m]
    central = np.abs(s) <= CENTRAL_HALF + 1e-12
    out = []
    for i, sg in enumerate(signs):
        if sg == 0:
            out.append(None)
            continue
        mono, frac = _monotone(mci[:, i], sg)
        cmono, _ = _monotone(mci[central, i], sg)
        out.append((mono, frac, spearman(s, mci[:, i]), cmono))
    return s, mci, out


def _c_x(S, model):
    cid = "x_trend"
    r = _trend(S, model, "x", (+1, -1, -1))
    if r is None:
        return _undefined(cid, model, "MCI undefined on the X line")
    s, _, legs = r
    holds = all(x[0] for x in legs)
    rho = [x[2] for x in legs]
    frac = [x[1] for x in legs]
    central = [x[3] for x in legs]
    return Claim(cid, CLAIM_TEXT[cid], bool(holds),
                 f"Spearman rho(x, MCI_i) = {_legs(rho)}; steps with the claimed sign {_legs(frac)}",
                 f"rule: MCI_1 strictly rising and MCI_2, MCI_3 strictly falling at every step of the "
                 f"line y = 0, Z = 1.3 m, x in [{_f(s.min(), 3)}, {_f(s.max(), 3)}] m (step "
                 f"{S.line_step} m, the workspace segment through the origin); on the central segment "
                 f"|x| <= {CENTRAL_HALF} m monotone as claimed: {central}", model,
                 {"spearman": rho, "fraction_claimed_sign": frac, "monotone": [x[0] for x in legs],
                  "monotone_central": central, "s_min": float(s.min()), "s_max": float(s.max())})


def _c_y(S, model):
    cid = "y_trend"
    r = _trend(S, model, "y", (0, +1, -1))
    if r is None:
        return _undefined(cid, model, "MCI undefined on the Y line")
    s, mci, legs = r
    ij = np.rint(s / S.line_step).astype(int)
    pos = {int(k): n for n, k in enumerate(ij)}
    pairs = [(n, pos[-k]) for k, n in pos.items() if k > 0 and -k in pos]
    sym = float(max((abs(mci[a, 0] - mci[b, 0]) for a, b in pairs), default=float("nan")))
    m1 = mci[:, 0]
    flat = float((m1.max() - m1.min()) / abs(m1.mean())) if m1.mean() != 0 else float("inf")
    rho1 = spearman(s, m1)
    ok2, ok3 = legs[1][0], legs[2][0]
    holds = bool(np.isfinite(sym) and sym <= SYMMETRY_TOL and flat <= FLAT_REL_TOL and ok2 and ok3)
    rho = [legs[1][2], legs[2][2]]
    return Claim(cid, CLAIM_TEXT[cid], holds,
                 f"MCI_1 asymmetry {_f(sym, 3)}, relative range {_f(flat, 3)}; Spearman rho(y, MCI_2/3) = "
                 f"{_legs(rho)}; steps with the claimed sign {_legs([legs[1][1], legs[2][1]])}",
                 f"rule: on x = 0, Z = 1.3 m, y in [{_f(s.min(), 3)}, {_f(s.max(), 3)}] m: "
                 f"max |MCI_1(y) - MCI_1(-y)| <= {SYMMETRY_TOL:g}, (max - min)/mean of MCI_1 <= "
                 f"{FLAT_REL_TOL:g}, MCI_2 strictly rising and MCI_3 strictly falling at every step; "
                 f"MCI_1 range [{_f(m1.min())}, {_f(m1.max())}]; on |y| <= {CENTRAL_HALF} m MCI_2/MCI_3 "
                 f"monotone as claimed: {[legs[1][3], legs[2][3]]}", model,
                 {"mci1_asymmetry": sym, "mci1_relative_range": flat, "mci1_spearman": rho1,
                  "spearman_23": rho, "monotone_23": [ok2, ok3],
                  "monotone_central_23": [legs[1][3], legs[2][3]]})


def _c_z(S, model):
    cid = "z_trend"
    zs = sorted(S.planes)
    maps = []
    for z in zs:
        b = S.plane_batches[z].get(model)
        mci, m = _defined(b, "MCI")
        if mci is None:
            return _undefined(cid, model, f"MCI undefined on Z = {z} m")
        keys = _lattice_keys(S.planes[z])
        maps.append({k: mci[n] for k, n in keys.items() if m[n]})
    if len(zs) < 2:
        return _undefined(cid, model, "fewer than two planes")
    common = sorted(set.intersection(*(set(d) for d in maps)))
    if not common:
        return _undefined(cid, model, "no lattice point common to the planes")
    arr = np.array([[d[k] for k in common] for d in maps])  # (nz, npts, 3)
    means = arr.mean(axis=1)  # (nz, 3)
    rising = bool(np.all(np.diff(means, axis=0) > 0))
    per_point = float(np.mean(np.all(np.diff(arr, axis=0) > 0, axis=(0, 2))))
    per_leg = np.mean(np.all(np.diff(arr, axis=0) > 0, axis=0), axis=0)
    rel = (means[-1] - means[0]) / np.abs(means[len(zs) // 2])
    txt = "; ".join(f"Z={z}: [" + ", ".join(f"{v:.5f}" for v in means[k]) + "]" for k, z in enumerate(zs))
    return Claim(cid, CLAIM_TEXT[cid], rising, f"plane means of MCI_1..3 {txt}",
                 f"rule: on the {len(common)} lattice points common to Z = {zs} m, the plane mean of "
                 f"every MCI_i strictly increases with Z; points where all three MCI_i rise at every "
                 f"Z step: {per_point:.1%} (per leg {_legs(per_leg)}); relative change of the plane "
                 f"means from Z = {zs[0]} to {zs[-1]} m: {_legs(rel)}", model,
                 {"z": zs, "means": means, "fraction_points_rising": per_point,
                  "fraction_points_rising_per_leg": per_leg, "relative_change": rel,
                  "n_common": len(common)})


def _circle_arrays(S, model, keys):
    b = S.circle.get(model)
    if b is None:
        return None, "model not run on the circle"
    out = {}
    m = np.ones(b.n, bool)
    for k in keys:
        v, mk = _defined(b, k)
        if v is None:
            return None, f"{k} not available"
        out[k] = v
        m &= mk
    if not m.any():
        return None, None
    return {k: v[m] for k, v in out.items()} | {"t": S.t[m], "n": int(m.sum()), "mask": m}, None


def _f_undefined_note(S, model):
    b = S.circle.get(model)
    n = 0 if b is None else int(b.n - b.mask("F").sum())
    return (f"driving force F undefined at {n} of {len(S.t)} circle states: the printed S = [P_i e_i] "
            "has rank 2, so Eq. 27 cannot be solved for the driving forces (the model's own diagnostics "
            "are in this claim's data.diagnostics)")


def _f_undefined(S, cid, model, why):
    if why:
        return _undefined(cid, model, why)
    b = S.circle.get(model)
    c = _undefined(cid, model, _f_undefined_note(S, model))
    return dataclasses.replace(c, data={"diagnostics": list(dict.fromkeys(b.diagnostics)) if b else []})


def _dynamic_part(S, F, mask):
    """F minus its static (rest) value at the circle states ``mask``, from the exact model."""
    from compare.mechanisms.pkm_3ups_up.models import exact_batch

    try:
        return F - exact_batch(S.params, S.circle_r[mask])["F"]
    except PkmXvalError:  # a diagnostic only: a pose the exact model rejects drops it
        return None


def _c_force(S, model):
    cid = "force_vs_length"
    arrs, why = _circle_arrays(S, model, ("F", "L", "Lddot"))
    if arrs is None:
        return _f_undefined(S, cid, model, why)
    from compare.mechanisms.pkm_3ups_up.studies import CIRCLE_OMEGA

    F, L, Ldd, t = arrs["F"], arrs["L"], arrs["Lddot"], arrs["t"]
    cFL = [pearson(F[:, i], L[:, i]) for i in range(3)]
    cFA = [pearson(F[:, i], Ldd[:, i]) for i in range(3)]
    r2 = [sinusoid_r2(t, F[:, i], CIRCLE_OMEGA) for i in range(3)]
    ok = [cFL[i] <= -CORR_THRESHOLD and cFA[i] >= CORR_THRESHOLD and r2[i] >= SINE_R2_MIN for i in range(3)]
    holds = all(ok)
    rng = ", ".join(f"L{i + 1} {F[:, i].min():.0f}..{F[:, i].max():.0f}" for i in range(3))
    note = (f"rule: per leg corr(F_i, L_i) <= -{CORR_THRESHOLD}, corr(F_i, Lddot_i) >= +{CORR_THRESHOLD}, "
            f"sinusoid (period 5 s) R^2 >= {SINE_R2_MIN}; F range {rng} N; friction "
            f"{'on' if S.friction else 'off'}; sign: F_i > 0 pushes the rod out along e_i")
    if not holds and all(r >= SINE_R2_MIN for r in r2) and all(c >= CORR_THRESHOLD for c in cFL) \
            and all(c <= -CORR_THRESHOLD for c in cFA):
        note += "; with the opposite sign convention (F_i > 0 pulling) the correlation rule would hold"
    dyn = _dynamic_part(S, F, arrs["mask"]) if S.params is not None else None
    data = {"corr_F_L": cFL, "corr_F_Lddot": cFA, "sine_R2": r2, "n": arrs["n"]}
    if dyn is not None:
        stat = F - dyn
        cdyn = [pearson(dyn[:, i], Ldd[:, i]) for i in range(3)]
        cstat = [pearson(stat[:, i], L[:, i]) for i in range(3)]
        p_dyn = [float(np.ptp(dyn[:, i])) for i in range(3)]
        p_stat = [float(np.ptp(stat[:, i])) for i in range(3)]
        data.update({"corr_Fdyn_Lddot": cdyn, "corr_Fstatic_L": cstat, "ptp_Fdyn": p_dyn,
                     "ptp_Fstatic": p_stat})
        note += (f"; split (exact model at rest): static part F(rest) peak-to-peak {_legs(p_stat)} N, "
                 f"corr with L_i {_legs(cstat)}; dynamic part F - F(rest) peak-to-peak {_legs(p_dyn)} N, "
                 f"corr with Lddot_i {_legs(cdyn)}: the static part, set by the gravity direction "
                 "(a convention, docs/mechanism.md section 3), decides the verdict")
    return Claim(cid, CLAIM_TEXT[cid], bool(holds),
                 f"corr(F_i, L_i) = {_legs(cFL)}; corr(F_i, Lddot_i) = {_legs(cFA)}; sine R^2 = {_legs(r2)}",
                 note, model, data)


def _c_mci_force(S, model):
    cid = "mci_vs_force"
    arrs, why = _circle_arrays(S, model, ("F", "MCI"))
    if arrs is None:
        return _f_undefined(S, cid, model, why)
    F, M = arrs["F"], arrs["MCI"]
    c = [pearson(M[:, i], F[:, i]) for i in range(3)]
    holds = all(x <= -CORR_THRESHOLD for x in c)
    note = (f"rule: per leg corr(MCI_i, F_i) <= -{CORR_THRESHOLD} on the circle; sign: F_i > 0 pushes "
            "the rod out along e_i")
    if not holds and all(x >= CORR_THRESHOLD for x in c):
        note += "; with the opposite sign convention of F the rule would hold"
    arrs_l, _ = _circle_arrays(S, model, ("F", "MCI", "L"))
    if arrs_l is not None:
        cl = [pearson(arrs_l["MCI"][:, i], arrs_l["L"][:, i]) for i in range(3)]
        note += f"; corr(MCI_i, L_i) = {_legs(cl)}"
    return Claim(cid, CLAIM_TEXT[cid], bool(holds), f"corr(MCI_i, F_i) = {_legs(c)}", note, model,
                 {"corr_MCI_F": c, "n": arrs["n"]})


_RULES = {
    "lambda_in_0_1": _c_lambda, "mean_mci_0405": _c_mean, "mirror_L2_L3": _c_mirror, "x_trend": _c_x,
    "y_trend": _c_y, "z_trend": _c_z, "force_vs_length": _c_force, "mci_vs_force": _c_mci_force,
}


# ------------------------------------------------------------------ conventions
F_SIGN_CLAIMS = ("force_vs_length", "mci_vs_force")
U_AXIS_CLAIMS = ("lambda_in_0_1", "mean_mci_0405", "mirror_L2_L3", "x_trend", "y_trend", "z_trend",
                 "mci_vs_force")
RANGE_CLAIMS = ("x_trend", "y_trend")
EXACT_MODELS = ("reference", "exact")  # physically exact: alternatives computed with the exact model


def _flip_F(S, model):
    """``S`` with the driving forces of ``model`` on the circle negated (F_i > 0 pulls)."""
    b = S.circle[model]
    nb = Batch(b.model, b.r_A, b.v_A, b.vdot_A, {**b.values, "F": -np.asarray(b["F"])}, b.defined,
               b.diagnostics)
    return dataclasses.replace(S, circle={**S.circle, model: nb})


def _central(S):
    """``S`` with the lines of Fig. 9 cut to the span of the circle, |s| <= CENTRAL_HALF."""
    lines, lb = {}, {}
    for ax, ln in S.lines.items():
        keep = np.abs(ln.s) <= CENTRAL_HALF + 1e-12
        lines[ax] = ln.restrict(keep)
        lb[ax] = {m: b.take(np.flatnonzero(keep)) for m, b in S.line_batches[ax].items()}
    return dataclasses.replace(S, lines=lines, line_batches=lb)


def _gravity_alternatives(g):
    """The other readings of the paper's "base tilted 30 deg about Y": the tilt the other way
    (X component of g negated) and a level base (g along +-Z); labels name the vector."""
    g = np.asarray(g, float)
    mag = float(np.linalg.norm(g))
    out = []
    for label, alt in (("base tilted the other way", np.array([-g[0], g[1], g[2]])),
                       ("level base", np.array([0.0, 0.0, math.copysign(mag, g[2] if g[2] else 1.0)]))):
        if not np.allclose(alt, g) and all(not np.allclose(alt, a) for _, a in out):
            out.append((label, alt))
    return out


def _vec(g) -> str:
    return "(" + ", ".join(f"{x + 0.0:.3g}" for x in g) + ") m/s^2"


def _exact_circle(S, params):
    from compare.mechanisms.pkm_3ups_up.models import exact_batch

    b = exact_batch(params, S.circle_r, S.circle_v, S.circle_a, friction=S.friction)
    return dataclasses.replace(S, params=params, models=("exact",), circle={"exact": b})


def _exact_studies(S, params):
    from compare.mechanisms.pkm_3ups_up.studies import run_studies

    return run_studies(params, None, n_circle=len(S.t), grid_step=S.grid_step, line_step=S.line_step,
                       friction=S.friction, models=("exact",))


class _Alternatives:
    """Studies under the other conventions, built once and only when a claim needs them."""

    def __init__(self, S):
        self.S = S
        self._cache = {}

    def _get(self, key, build):
        if key not in self._cache:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    self._cache[key] = build()
            except PkmXvalError:  # a convention whose workspace or parameters fail: no alternative
                self._cache[key] = None
        return self._cache[key]

    def gravity(self):
        p = self.S.params
        return [(f"gravity {_vec(g)} ({label})",
                 self._get(("g", tuple(g)), lambda g=g: _exact_circle(self.S, p.replace(gravity=tuple(g)))))
                for label, g in _gravity_alternatives(p.g)]

    def radial(self):
        p = self.S.params
        other = "radial" if p.u_axis == "tangential" else "tangential"
        return f"U-joint far axes {other}", self._get(("u", other), lambda: _exact_studies(
            self.S, p.replace(u_axis=other)))

    def central(self):
        return self._get(("central",), lambda: _central(self.S))


def _alt(label, claim):
    return {"convention": label, "holds": claim.holds, "measured": claim.measured}


def _alternatives(A: _Alternatives, cid: str, model: str, claim: Claim) -> list[dict]:
    """Verdicts of claim ``cid`` under the conventions other than the defaults."""
    S, rule, out = A.S, _RULES[cid], []
    sign = "F_i > 0 pulling (opposite sign)"
    if cid in RANGE_CLAIMS:
        C = A.central()
        out.append(_alt(f"only |s| <= {CENTRAL_HALF} m (the span of the circle)", rule(C, model)))
    if model not in EXACT_MODELS or S.params is None:
        if cid in F_SIGN_CLAIMS and model in EXACT_MODELS and claim.holds is not None:
            out.append(_alt(sign, rule(_flip_F(S, model), model)))
        return out
    m = "exact"  # alternatives of the physically exact models come from the exact explicit model
    if cid in F_SIGN_CLAIMS and claim.holds is not None:
        out.append(_alt(sign, rule(_flip_F(S, model), model)))
        for label, G in A.gravity():
            if G is not None:
                out.append(_alt(label, rule(G, m)))
                out.append(_alt(f"{label}, {sign}", rule(_flip_F(G, m), m)))
    if cid in U_AXIS_CLAIMS:
        label, U = A.radial()
        if U is not None:
            out.append(_alt(label, rule(U, m)))
            if cid in F_SIGN_CLAIMS and claim.holds is not None:
                out.append(_alt(f"{label}, {sign}", rule(_flip_F(U, m), m)))
    return out


def evaluate_claims(studies, *, conventions: bool = True) -> list[Claim]:
    """Every claim of :data:`CLAIM_IDS` on every model of ``studies`` (claim-major order).

    With ``conventions``, each claim's ``data["conventions"]`` lists its verdict under the
    other conventions (module docstring); the default one is the claim's own verdict.
    The verdicts at half and twice each tolerance are added by
    :func:`compare.mechanisms.pkm_3ups_up.thresholds.with_thresholds`.
    """

    out = []
    A = _Alternatives(studies)
    for cid in CLAIM_IDS:
        for model in studies.models:
            try:
                c = _RULES[cid](studies, model)
            except KeyError as exc:
                out.append(_undefined(cid, model, f"missing study data: {exc}"))
                continue
            if conventions:
                alts = _alternatives(A, cid, model, c)
                if alts:
                    c = dataclasses.replace(c, data={**c.data, "conventions": alts})
            out.append(c)
    return out
