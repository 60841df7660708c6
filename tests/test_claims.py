"""Claims: each verdict rule flips on synthetic data built to satisfy or violate it."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from compare.mechanisms.pkm_3ups_up.claims import CLAIM_IDS, Claim, evaluate_claims, sinusoid_r2, spearman
from compare.mechanisms.pkm_3ups_up.studies import Grid, Line, Studies
from compare.models import Batch

IDS = {"lambda_in_0_1", "mean_mci_0405", "mirror_L2_L3", "x_trend", "y_trend", "z_trend",
       "force_vs_length", "mci_vs_force"}
W = 0.4 * math.pi


# ------------------------------------------------------------------ synthetic data
def good_mci(r):
    """MCI satisfying every spatial claim: MCI_1 rises with x, flat and even in y; MCI_2 falls with
    x, rises with y; MCI_3(x, y) = MCI_2(x, -y); all grow with z; mean about 0.405."""
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    base = 0.405 + 0.02 * (z - 1.3)
    m1 = base + 0.02 * x + 0.001 * y**2
    m2 = base - 0.01 * x + 0.02 * y
    m3 = base - 0.01 * x - 0.02 * y
    return np.column_stack([m1, m2, m3])


def _batch(model, r, mci, extra=None, defined=None):
    mci = np.asarray(mci, float)
    vals = {"MCI": mci, "lam": np.exp(mci) - 1.0}
    vals.update(extra or {})
    z = np.zeros_like(r)
    return Batch(model, r, z, z, vals, dict(defined or {}))


def _grid(z, step=0.1, half=5):
    s = np.arange(-half, half + 1) * step
    X, Y = np.meshgrid(s, s)
    valid = X**2 + Y**2 <= (half * step) ** 2 + 1e-12  # a disc, symmetric about both axes
    idx = np.argwhere(valid)
    r = np.column_stack([s[idx[:, 1]], s[idx[:, 0]], np.full(len(idx), z)])
    return Grid(z, step, s, s, valid, r, idx)


def _line(axis, step=0.05, half=8):
    s = np.arange(-half, half + 1) * step
    r = np.zeros((s.size, 3))
    r[:, 0 if axis == "x" else 1] = s
    r[:, 2] = 1.3
    return Line(axis, 1.3, s, r)


def synthetic(mci_fn=good_mci, force_sign=-1.0, mci_force_sign=-1.0, models=("reference",),
              f_undefined=()):
    """A Studies object whose data satisfy every claim (with the default arguments)."""
    n = 200
    t = np.arange(n) * (5.0 / n)
    r = np.column_stack([0.3 * np.cos(W * t), 0.3 * np.sin(W * t), np.full(n, 1.3)])
    ph = np.array([0.0, 2.0, 4.0])
    L = 1.35 + 0.08 * np.cos(W * t[:, None] + ph)
    Ld = -0.08 * W * np.sin(W * t[:, None] + ph)
    Ldd = -0.08 * W**2 * np.cos(W * t[:, None] + ph)
    F = 500.0 + force_sign * 3000.0 * (L - 1.35)  # force_sign -1: opposite to L, in step with Lddot
    mci_c = 0.4 + mci_force_sign * 1e-5 * (F - 500.0)  # mci_force_sign -1: opposite to F
    circle, planes, pb, lines, lb = {}, {}, {}, {}, {}
    for m in models:
        extra = {"F": F, "L": L, "Ldot": Ld, "Lddot": Ldd}
        dfn = {"F": np.zeros(n, bool)} if m in f_undefined else None
        circle[m] = _batch(m, r, mci_c, extra, dfn)
    for z in (1.2, 1.3, 1.4):
        g = _grid(z)
        planes[z] = g
        pb[z] = {m: _batch(m, g.r, mci_fn(g.r)) for m in models}
    for ax in ("x", "y"):
        ln = _line(ax)
        lines[ax] = ln
        lb[ax] = {m: _batch(m, ln.r, mci_fn(ln.r)) for m in models}
    return Studies(params=None, models=tuple(models), friction=False, t=t, circle_r=r, circle_v=0 * r,
                   circle_a=0 * r, circle=circle, planes=planes, plane_batches=pb, lines=lines,
                   line_batches=lb, grid_step=0.1, line_step=0.05)


def verdicts(S, model="reference"):
    return {c.id: c.holds for c in evaluate_claims(S) if c.model == model}


# ------------------------------------------------------------------ tests
def test_claim_ids_exact():
    assert set(CLAIM_IDS) == IDS and len(CLAIM_IDS) == 8
    cl = evaluate_claims(synthetic(models=("reference", "exact")))
    assert {c.id for c in cl} == IDS
    assert len(cl) == 16 and {c.model for c in cl} == {"reference", "exact"}


def test_all_hold_on_consistent_data():
    v = verdicts(synthetic())
    assert v == dict.fromkeys(IDS, True)


def test_lambda_above_one_flips():
    def bad(r):
        m = good_mci(r)
        m[0, 0] = math.log(2.0) + 0.01  # lambda_1 = 1.01 at one point
        return m

    v = verdicts(synthetic(mci_fn=bad))
    assert v["lambda_in_0_1"] is False


def test_mean_away_from_0405_flips():
    v = verdicts(synthetic(mci_fn=lambda r: good_mci(r) - 0.2))
    assert v["mean_mci_0405"] is False
    assert v["lambda_in_0_1"] is True and v["x_trend"] is True  # shape unchanged


def test_mean_with_one_outlying_point_flips():
    def bad(r):
        m = good_mci(r)
        m[len(m) // 2] += 0.2  # the mean barely moves, the map leaves 0.405 +- 0.05
        return m

    v = verdicts(synthetic(mci_fn=bad))
    assert v["mean_mci_0405"] is False


def test_mirror_flips():
    def bad(r):
        m = good_mci(r)
        m[:, 2] += 0.01 * r[:, 0] ** 2 + 0.001  # MCI_3 no longer the mirror image of MCI_2
        return m

    v = verdicts(synthetic(mci_fn=bad))
    assert v["mirror_L2_L3"] is False


def test_x_trend_flips_when_not_monotone():
    def bad(r):
        m = good_mci(r)
        m[:, 0] += 0.05 * r[:, 0] ** 2  # U-shaped along X: falls then rises
        return m

    v = verdicts(synthetic(mci_fn=bad))
    assert v["x_trend"] is False
    assert v["mirror_L2_L3"] is True


def test_y_trend_flips_when_mci1_not_flat():
    def bad(r):
        m = good_mci(r)
        m[:, 0] += 0.2 * r[:, 1] ** 2  # symmetric but varies by > 5 %
        return m

    v = verdicts(synthetic(mci_fn=bad))
    assert v["y_trend"] is False and v["x_trend"] is True


def test_y_trend_flips_when_mci1_asymmetric():
    def bad(r):
        m = good_mci(r)
        m[:, 0] += 1e-3 * r[:, 1]  # small, odd in y
        return m

    assert verdicts(synthetic(mci_fn=bad))["y_trend"] is False


def test_z_trend_flips():
    def bad(r):
        m = good_mci(r)
        return m - 0.04 * (r[:, 2:3] - 1.3)  # now falls with Z

    assert verdicts(synthetic(mci_fn=bad))["z_trend"] is False


def test_force_claims_flip_with_sign():
    v = verdicts(synthetic(force_sign=+1.0))  # F in step with L, against Lddot
    assert v["force_vs_length"] is False


def test_force_not_sinusoidal_flips():
    S = synthetic()
    b = S.circle["reference"]
    F = b["F"].copy()
    F[:, 1] = 500.0 + 300.0 * np.sign(np.cos(2 * W * S.t))  # square wave at twice the frequency
    vals = dict(b.values, F=F)
    S2 = dataclasses.replace(S, circle={"reference": dataclasses.replace(b, values=vals)})
    c = [x for x in evaluate_claims(S2) if x.id == "force_vs_length"][0]
    assert c.holds is False and c.data["sine_R2"][1] < 0.95


def test_mci_vs_force_flips():
    v = verdicts(synthetic(mci_force_sign=+1.0))
    assert v["mci_vs_force"] is False and v["force_vs_length"] is True


def test_undefined_force_gives_none():
    S = synthetic(models=("reference", "published"), f_undefined=("published",))
    cl = {(c.id, c.model): c for c in evaluate_claims(S)}
    for cid in ("force_vs_length", "mci_vs_force"):
        assert cl[(cid, "published")].holds is None
        assert "undefined" in cl[(cid, "published")].note
        assert cl[(cid, "reference")].holds is True
    assert cl[("lambda_in_0_1", "published")].holds is True


def test_to_dict_is_json():
    cl = evaluate_claims(synthetic())
    d = [c.to_dict() for c in cl]
    s = json.dumps(d)
    assert all(set(x) >= {"id", "claim", "holds", "measured", "note", "model"} for x in d)
    assert "mean_mci_0405" in s
    assert isinstance(cl[0], Claim)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cl[0].holds = False


def test_statistics_helpers():
    x = np.linspace(0, 1, 50)
    assert spearman(x, np.exp(5 * x)) == pytest.approx(1.0)
    assert spearman(x, -(x**3)) == pytest.approx(-1.0)
    # a symmetric sample: its mirrored pairs are ties, whether exact or off by rounding
    y = np.linspace(-1, 1, 21)
    even = 5.0 + y**2
    rounded = even * (1 + 2.2e-16 * np.sign(y))
    assert spearman(y, rounded) == spearman(y, even) == pytest.approx(0.0, abs=1e-15)
    assert spearman(y, even + 1e-9 * y) > 0.0  # a real (if small) trend is not a tie
    t = np.linspace(0, 5, 200, endpoint=False)
    assert sinusoid_r2(t, 2 + 3 * np.sin(W * t + 0.4), W) == pytest.approx(1.0)
    assert sinusoid_r2(t, np.sin(3 * W * t), W) < 0.05


def test_real_studies_claims(params, ref):
    """On a coarse real study: every id for every model; the published F claims are undefined."""
    from compare.mechanisms.pkm_3ups_up.studies import run_studies

    S = run_studies(params, ref, n_circle=60, grid_step=0.25, line_step=0.1)
    cl = evaluate_claims(S)
    assert {c.id for c in cl} == IDS and len(cl) == 24
    by = {(c.id, c.model): c for c in cl}
    assert by[("force_vs_length", "published")].holds is None
    assert by[("mci_vs_force", "published")].holds is None
    assert by[("lambda_in_0_1", "reference")].holds is True
    for cid in IDS:  # the exact model is the reference in closed form: same verdicts
        assert by[(cid, "exact")].holds == by[(cid, "reference")].holds, cid


# ------------------------------------------------------------------ one rule at a time
def _with_circle(S, **arrays):
    b = S.circle["reference"]
    return dataclasses.replace(S, circle={"reference": dataclasses.replace(b, values=dict(b.values, **arrays))})


def _claim(S, cid):
    return next(c for c in evaluate_claims(S) if c.id == cid and c.model == "reference")


def _quadrature(S):
    """Per leg a sinusoid in quadrature with L_i - mean: uncorrelated with L_i (and with
    anything in phase with it) over the whole period."""
    ph = np.array([0.0, 2.0, 4.0])
    return np.sin(W * S.t[:, None] + ph)


def test_force_claim_fails_when_only_the_acceleration_correlation_is_wrong():
    """corr(F_i, L_i) = -1 as claimed, but Lddot_i replaced by a signal in quadrature:
    corr(F_i, Lddot_i) = 0 < +0.7, so the claim fails on that rule alone."""
    S = synthetic()
    S2 = _with_circle(S, Lddot=_quadrature(S))
    c = _claim(S2, "force_vs_length")
    assert c.data["corr_F_L"] == pytest.approx([-1.0] * 3, abs=1e-12)
    assert np.abs(c.data["corr_F_Lddot"]).max() < 1e-9
    assert min(c.data["sine_R2"]) > 0.999
    assert c.holds is False
    # and the mirror case: the acceleration rule alone fails with the opposite correlation
    Ldd = S.circle["reference"]["Lddot"]
    c = _claim(_with_circle(S, Lddot=-Ldd), "force_vs_length")
    assert c.data["corr_F_Lddot"] == pytest.approx([-1.0] * 3, abs=1e-12) and c.holds is False


def test_force_claim_fails_when_only_the_length_correlation_is_wrong():
    """corr(F_i, Lddot_i) = +1 as claimed, but L_i replaced by a quadrature signal:
    corr(F_i, L_i) = 0 > -0.7, so the claim fails on that rule alone; with L_i in step
    with F_i (corr = +1) it fails too."""
    S = synthetic()
    c = _claim(_with_circle(S, L=1.35 + 0.08 * _quadrature(S)), "force_vs_length")
    assert c.data["corr_F_Lddot"] == pytest.approx([1.0] * 3, abs=1e-12)
    assert np.abs(c.data["corr_F_L"]).max() < 1e-9
    assert c.holds is False
    L = S.circle["reference"]["L"]
    c = _claim(_with_circle(S, L=2 * 1.35 - L), "force_vs_length")
    assert c.data["corr_F_L"] == pytest.approx([1.0] * 3, abs=1e-12) and c.holds is False


def test_force_claim_thresholds_are_0_7():
    """Correlations of -0.75 / +0.75 hold, -0.65 / +0.65 do not: F_i built as a mix of
    the in-phase and the quadrature signal with the wanted correlation."""
    S = synthetic()
    b = S.circle["reference"]
    dL = b["L"] - 1.35
    u = -dL / dL.std(axis=0)  # corr(u, L) = -1, corr(u, Lddot) = +1
    w = _quadrature(S) / _quadrature(S).std(axis=0)
    for rho, holds in ((0.75, True), (0.65, False)):
        F = 500.0 + 100.0 * (rho * u + math.sqrt(1 - rho**2) * w)
        c = _claim(_with_circle(S, F=F), "force_vs_length")
        assert c.data["corr_F_L"] == pytest.approx([-rho] * 3, abs=1e-9)
        assert c.data["corr_F_Lddot"] == pytest.approx([rho] * 3, abs=1e-9)
        assert c.holds is holds


def test_mci_force_claim_fails_when_uncorrelated():
    """MCI in quadrature with F: corr = 0, not <= -0.7, so the claim fails (a flipped
    threshold sign would accept it); at corr = -0.75 it holds."""
    S = synthetic()
    F = S.circle["reference"]["F"]
    q = _quadrature(S)
    c = _claim(_with_circle(S, MCI=0.4 + 1e-3 * q), "mci_vs_force")
    assert np.abs(c.data["corr_MCI_F"]).max() < 1e-9 and c.holds is False
    dF = (F - F.mean(axis=0)) / F.std(axis=0)
    w = q / q.std(axis=0)
    c = _claim(_with_circle(S, MCI=0.4 + 1e-3 * (-0.75 * dF + math.sqrt(1 - 0.75**2) * w)), "mci_vs_force")
    assert c.data["corr_MCI_F"] == pytest.approx([-0.75] * 3, abs=1e-9) and c.holds is True


def test_mirror_tolerance_is_1e_6():
    """MCI_3 off the mirror image of MCI_2 by 1e-7 holds, by 1e-5 fails."""
    for off, holds in ((1e-7, True), (1e-5, False)):
        def shifted(r, off=off):
            m = good_mci(r)
            m[:, 2] += off * (r[:, 0] > 0)
            return m

        c = _claim(synthetic(mci_fn=shifted), "mirror_L2_L3")
        assert c.holds is holds
        assert c.data["max_abs_diff"] == pytest.approx(off, rel=1e-6)


# ------------------------------------------------------------------ verdicts at half and twice the threshold
def _rule_at(monkeypatch, S, cid, factor):
    """The claim's own rule, run with its module tolerances scaled by ``factor`` (the
    distance from the ideal: 1 - |corr|, 1 - R^2, the band half-width, ...)."""
    from compare.mechanisms.pkm_3ups_up import claims as C

    with monkeypatch.context() as mp:
        mp.setattr(C, "LAMBDA_TOL", C.LAMBDA_TOL * factor)
        mp.setattr(C, "MEAN_TOL", C.MEAN_TOL * factor)
        mp.setattr(C, "MIRROR_TOL", C.MIRROR_TOL * factor)
        mp.setattr(C, "SYMMETRY_TOL", C.SYMMETRY_TOL * factor)
        mp.setattr(C, "FLAT_REL_TOL", C.FLAT_REL_TOL * factor)
        mp.setattr(C, "CORR_THRESHOLD", 1 - (1 - C.CORR_THRESHOLD) * factor)
        mp.setattr(C, "SINE_R2_MIN", 1 - (1 - C.SINE_R2_MIN) * factor)
        return C._RULES[cid](S, "reference").holds


def _near_threshold_cases():
    """Studies whose numbers sit between half and twice a threshold, so that the scaled
    verdicts differ from the default one: mean map 0.405 + 0.04 (inside 0.05, outside
    0.025), MCI_1 with a relative range of 7 % (outside 5 %, inside 10 %), correlations
    of -0.8 (inside 0.7, outside 0.85)."""
    def off_mean(r):
        return good_mci(r) + 0.03

    def bumpy(r):
        m = good_mci(r)
        m[:, 0] = 0.405 + 0.014 * (r[:, 1] / 0.4) ** 2  # symmetric in y, range / mean about 3.5-7 %
        return m

    S = synthetic()
    dL = S.circle["reference"]["L"] - 1.35
    u = -dL / dL.std(axis=0)
    w = _quadrature(S) / _quadrature(S).std(axis=0)
    F = 500.0 + 100.0 * (0.8 * u + math.sqrt(1 - 0.8**2) * w)
    return [synthetic(mci_fn=off_mean), synthetic(mci_fn=bumpy), _with_circle(S, F=F), synthetic()]


def test_threshold_verdicts_follow_the_rule(monkeypatch):
    from compare.mechanisms.pkm_3ups_up.thresholds import THRESHOLDS, at_scale, with_thresholds

    changed = set()
    for S in _near_threshold_cases():
        for c in map(with_thresholds, evaluate_claims(S, conventions=False)):
            if c.model != "reference":
                continue
            if c.id not in THRESHOLDS:
                assert "thresholds" not in c.data  # strict monotonicity: no tolerance to scale
                continue
            tv = c.data["thresholds"]
            assert at_scale(c.id, c.data, 1.0) is c.holds
            for key, f in (("half", 0.5), ("twice", 2.0)):
                assert tv[key] is _rule_at(monkeypatch, S, c.id, f), (c.id, key)
                if tv[key] is not c.holds:
                    changed.add(c.id)
    # the cases were built to move these verdicts: the scaled rules are really exercised
    assert {"mean_mci_0405", "y_trend", "force_vs_length"} <= changed


def test_threshold_verdicts_of_an_untestable_claim_are_none():
    from compare.mechanisms.pkm_3ups_up.thresholds import with_thresholds

    S = synthetic(f_undefined=("reference",))
    c = with_thresholds(next(c for c in evaluate_claims(S, conventions=False) if c.id == "force_vs_length"))
    assert c.holds is None
    assert c.data["thresholds"]["half"] is None and c.data["thresholds"]["twice"] is None


def test_the_terminal_says_a_flip_under_every_pulling_reading_is_the_sign_of_F():
    from compare.mechanisms.pkm_3ups_up.study import _claim_alternatives

    def claim(*alts):
        return {"holds": False, "data": {"conventions": [{"convention": c, "holds": h} for c, h in alts]}}

    both = claim(("F_i > 0 pulling (opposite sign)", True), ("F_i > 0 pulling, gravity flipped", True),
                 ("gravity flipped", False))
    assert _claim_alternatives(both) == "sign of F: holds with F_i > 0 pulling (all 2 readings)"
    partly = claim(("F_i > 0 pulling (opposite sign)", True), ("F_i > 0 pulling, gravity flipped", False),
                   ("u_axis radial", True))
    assert _claim_alternatives(partly) == "holds with F_i > 0 pulling (opposite sign) (+1 more)"
    assert _claim_alternatives(claim(("u_axis radial", False))) == ""
