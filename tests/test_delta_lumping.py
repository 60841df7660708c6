"""The lumping study: its shortcuts and its claims checked by routes of their own.

- the sweep's shortcut (lumped torques affine in the split) against the lumped model
  evaluated at each split;
- a synthetic case with a known answer: rods of two point masses (s0 of the mass at
  the elbow) make the study find best split s0 with no error left, against the reference;
- both causes repaired is the exact model (error at rounding, against the reference);
- the best split does not depend on the platform's mass (the error does not), and
  the RMS-best split is the least-squares one;
- the pick-and-place cycle: its stated lengths, rest at the corners, analytic rates.
"""

import numpy as np
import pytest

from compare.mechanisms.delta import MECHANISM as delta
from compare.mechanisms.delta.cycle import CYCLE, cycle_at, cycle_states
from compare.mechanisms.delta.lumping import SPLITS, causes, lumping_study
from explicit.delta import evaluate_lumped


@pytest.fixture(scope="module")
def setup():
    p = delta.default_params()
    ref = delta.reference(p)
    st = delta.check_states(p, 80, 30, 0, ref)
    R = delta.reference_batch(p, st.x, st.xdot, st.xddot, ref=ref)
    return p, st, R["F"]


def _reference_tau(st):
    return lambda q: delta.reference_batch(q, st.x, st.xdot, st.xddot)["F"]


def test_lumped_torques_are_affine_in_the_split(setup):
    p, st, _ = setup
    t0, t1 = (evaluate_lumped(p, st.x, st.xdot, st.xddot, split=s)["tau"] for s in (0.0, 1.0))
    for s in (0.2, 2 / 3, 0.9):
        direct = evaluate_lumped(p, st.x, st.xdot, st.xddot, split=s)["tau"]
        assert t0 + s * (t1 - t0) == pytest.approx(direct, rel=1e-12, abs=1e-12 * np.abs(direct).max())


def test_two_point_mass_rods_the_study_finds_their_split_and_no_error(setup):
    p, st, _ = setup
    s0, L, m = 0.3, p.forearm_length, p.m_rod
    q = p.replace(rod_com=(1 - s0) * L, I_rod=m * s0 * (1 - s0) * L ** 2)
    tau_q = _reference_tau(st)(q)
    study = lumping_study(q, st, tau_q, _reference_tau(st))
    for r in study["sets"].values():
        assert r["best_for_max"]["split"] == pytest.approx(s0, abs=1e-9)
        assert r["best_for_rms"]["split"] == pytest.approx(s0, abs=1e-9)
        assert r["best_for_max"]["max_rel"] < 1e-10
        assert r["at_default"]["max_rel"] > 1e-3  # 2/3 is wrong for these rods


def test_both_causes_repaired_is_the_exact_model(setup):
    p, st, tau_ref = setup
    c = causes(p, st.x, st.xdot, st.xddot, tau_ref)
    assert c["both_repaired"]["max_rel"] < 1e-11
    assert c["lumped"]["max_rel"] > 1e-3
    for name in ("mass_split_repaired", "rod_inertia_repaired"):
        assert c[name]["max_rel"] > 1e-4  # neither cause alone is the whole error


def test_best_split_independent_of_platform_mass_and_rms_is_least_squares(setup):
    p, st, tau_ref = setup
    study = lumping_study(p, st, tau_ref, _reference_tau(st))
    rows = study["mass_ratios"]
    assert len(rows) >= 3
    for name in study["sets"]:
        best = {row["sets"][name]["best_for_max"]["split"] for row in rows}
        assert len(best) == 1  # the error tau_lumped - tau_ref does not contain m_platform
        abs_err = [row["sets"][name]["at_default"]["max_abs"] for row in rows]
        assert np.ptp(abs_err) < 1e-9 * max(abs_err)
        rel = [row["sets"][name]["at_default"]["max_rel"] for row in rows]
        assert rel == sorted(rel)  # lighter platforms, larger share of the torque
    on = np.isfinite(st.t)
    t0, t1 = (evaluate_lumped(p, st.x[on], st.xdot[on], st.xddot[on], split=s)["tau"] for s in (0.0, 1.0))
    d0, dd = (t0 - tau_ref[on]).ravel(), (t1 - t0).ravel()
    s_ls = float(np.clip(-(d0 @ dd) / (dd @ dd), 0, 1))
    assert study["sets"]["cycle"]["best_for_rms"]["split"] == pytest.approx(s_ls, abs=SPLITS[1] / 2 + 1e-12)


def test_end_fittings_move_the_best_split_towards_one_half(setup):
    p, st, tau_ref = setup
    study = lumping_study(p, st, tau_ref, _reference_tau(st))
    rows = study["end_fractions"]
    assert rows[-1]["end_fraction"] == 1.0
    for name in study["sets"]:
        best = [abs(r["sets"][name]["best_for_max"]["split"] - 0.5) for r in rows]
        assert best == sorted(best, reverse=True) and best[-1] < 1e-9  # dumbbell of two halves: s = 1/2 exact


def test_the_pick_and_place_cycle():
    p = delta.default_params()
    t, x, xd, xdd = cycle_states(p, 2000)
    assert CYCLE.period == pytest.approx(0.5)
    assert np.ptp(x[:, 0]) == pytest.approx(0.305, abs=1e-6) and np.ptp(x[:, 2]) == pytest.approx(0.025, abs=1e-6)
    corners = np.cumsum([0, 0.05, 0.15, 0.05, 0.05, 0.15])
    xc, vc, ac = cycle_at(p, corners)
    assert np.abs(vc).max() < 1e-12 and np.abs(ac).max() < 1e-9
    # analytic rates against central differences of the positions
    h = 1e-6
    tt = np.array([0.02, 0.1, 0.27, 0.41])
    (xp, vp, _), (xm, vm, _), (_, v0, a0) = cycle_at(p, tt + h), cycle_at(p, tt - h), cycle_at(p, tt)
    assert (xp - xm) / (2 * h) == pytest.approx(v0, abs=1e-6)
    assert (vp - vm) / (2 * h) == pytest.approx(a0, abs=1e-4)


def test_the_report_carries_the_lumping_studys_numbers(tmp_path):
    """The generic report of check --mechanism delta has a section of the lumping study whose
    numbers are the JSON section's (each a pointer into ``lumping``), not only its caption."""
    from compare.document import _Doc
    from compare.mechanisms.delta.study import LumpingStudy
    from compare.report import markdown

    sets = {"cycle": {"n": 5, "at_default": {"max_rel": 0.0123, "rms_rel": 0.0045},
                      "best_for_max": {"split": 0.655, "max_rel": 0.0111},
                      "best_for_rms": {"split": 0.664, "rms_rel": 0.0044}}}
    lump = {"sets": sets, "cycle": "5 samples",
            "mass_ratios": [{"ratio": r, "sets": {"cycle": {"best_for_max": {"split": 0.655, "max_rel": 0.001 * r}}}}
                            for r in (0.1, 1.0, 2.0)],
            "end_fractions": [],
            "causes": {"cycle": {"mass_split_repaired": {"share_max": -2.63},
                                 "rod_inertia_repaired": {"share_max": 0.5},
                                 "both_repaired": {"max_abs": 7.4e-13}}}}
    blocks = LumpingStudy().report_blocks(_Doc({"lumping": lump}))
    text = str(blocks)
    assert blocks[0][0] == "h" and "Lumping study" in blocks[0][2]
    for ptr in ("/lumping/sets/cycle/at_default/max_rel", "/lumping/sets/cycle/best_for_rms/split",
                "/lumping/mass_ratios/2/sets/cycle/best_for_max/max_rel",
                "/lumping/causes/cycle/both_repaired/max_abs"):
        assert ptr in text, ptr
    assert LumpingStudy().report_blocks(_Doc({})) == []
    assert callable(markdown)
