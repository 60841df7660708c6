"""The mechanism interface: discovery, listing, the paper's mechanism unchanged, a plugin.

The plugin is the worked example of docs/examples/fivebar, made visible to
``importlib.metadata`` exactly as ``pip install`` would (a ``.dist-info`` directory
with its ``entry_points.txt`` on ``sys.path``), so discovery goes through the real
entry-point machinery.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import compare.mechanisms as mechanisms
from compare.cli import main
from compare.engine import attribute_inputs, lowest_differing
from compare.registry import Term, TermResult
from tests.conftest import install_fake_distribution

GOLDEN = Path(__file__).with_name("data") / "golden_check_3ups_up.json"


# ------------------------------------------------------------------ discovery
def test_the_paper_mechanism_is_installed_and_default():
    assert mechanisms.get(None) is mechanisms.get("3ups_up")
    assert list(mechanisms.available())[0] == "3ups_up"


def test_unknown_name_suggests_the_closest(capsys):
    with pytest.raises(mechanisms.MechanismError, match="did you mean '3ups_up'"):
        mechanisms.get("3ups")
    assert main(["inverse", "--mechanism", "stewrat", "--pose", "0", "0", "1.3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not installed" in err[0]


def test_a_broken_plugin_is_reported_not_fatal(tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(install_fake_distribution(tmp_path, "broken_plugin", "broken = no_such_module:X")))
    mechanisms.refresh()
    try:
        assert "3ups_up" in mechanisms.available()
        with pytest.raises(mechanisms.MechanismError, match="cannot be loaded"):
            mechanisms.get("broken")
        assert main(["mechanisms"]) == 0
        assert "broken: cannot be loaded" in capsys.readouterr().out
    finally:
        mechanisms.refresh()


def test_mechanisms_json_lists_coordinates_variants_terms(fivebar_installed, capsys):
    assert main(["mechanisms", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    by = {m["name"]: m for m in doc["mechanisms"]}
    assert [c["name"] for c in by["3ups_up"]["coordinates"]] == ["x", "y", "z"]
    assert by["3ups_up"]["variants"] == ["exact", "published"]
    assert "M_CI" in [t["name"] for t in by["3ups_up"]["terms"]]
    assert [c["name"] for c in by["fivebar"]["coordinates"]] == ["x", "y"]
    assert by["fivebar"]["variants"] == ["exact", "sign_error"]


def test_every_declared_dependency_is_a_declared_term():
    for mech in mechanisms.available().values():
        names = {t.name for t in mech.terms}
        for t in mech.terms:
            assert set(t.depends) <= names, (mech.name, t.name, set(t.depends) - names)


# ------------------------------------------------------------------ the paper's outputs unchanged
def test_check_of_the_paper_is_unchanged_through_the_interface(tmp_path):
    """Golden: the JSON of `check --samples 60 --random 10 --grid-step 0.1` written before the
    interface existed. Verdicts and claim outcomes must match exactly, sizes of real differences
    to 1e-6 (round-off-level errors of agreeing terms depend on the backend, so only their
    verdict is pinned)."""
    gold = json.loads(GOLDEN.read_text())
    out = tmp_path / "now.json"
    code = main(["check", "--mechanism", "3ups_up", "--samples", "60", "--random", "10", "--grid-step", "0.1",
                 "--out", str(tmp_path / "rep"), "--json", str(out), "--no-progress"])
    assert code == 0
    now = json.loads(out.read_text())
    assert now["states"] == gold["states"] and now["summary"] == gold["summary"]
    assert now["parameters"] == gold["parameters"]
    g_terms = {(t["term"], t["variant"]): t for t in gold["terms"]}
    n_terms = {(t["term"], t["variant"]): t for t in now["terms"]}
    assert set(g_terms) == set(n_terms)
    for k, g in g_terms.items():
        n = n_terms[k]
        assert n["verdict"] == g["verdict"], k
        if g["verdict"] == "differs":
            assert n["max_abs_err"] == pytest.approx(g["max_abs_err"], rel=1e-6), k
            assert n["peak_state"] == g["peak_state"], k
    for key in ("attribution", "attribution_F"):
        assert [a["substituted"] for a in now[key]] == [a["substituted"] for a in gold[key]]
        for a, b in zip(now[key], gold[key], strict=True):
            assert a["max_rel_err"] == pytest.approx(b["max_rel_err"], rel=1e-6)
    claims = {(c["id"], c["model"]): c for c in now["claims"]}
    for c in gold["claims"]:
        assert claims[(c["id"], c["model"])]["holds"] == c["holds"], c["id"]


# ------------------------------------------------------------------ root causes (synthetic)
def _res(name, verdict):
    return TermResult(name, "v", verdict, None, None, None, 1e-9, "")


def test_lowest_differing_on_a_synthetic_graph():
    terms = (Term("a", "a", "", ""), Term("b", "b", "", "", depends=("a",)), Term("c", "c", "", "", depends=("b",)),
             Term("d", "d", "", "", depends=("x",)), Term("e", "e", "", "", depends=("a", "d")))
    res = [_res("a", "agrees"), _res("b", "differs"), _res("c", "differs"), _res("d", "differs"),
           _res("e", "differs")]
    # b: its input a agrees; d: its input x is not a compared term; c and e inherit from b and d
    assert lowest_differing(res, terms) == ["b", "d"]
    res[0] = _res("a", "differs")
    assert lowest_differing(res, terms) == ["a", "d"]


def test_input_attribution_repairs_one_input_at_a_time():
    from compare.models import Batch

    terms = (Term("p", "p", "", ""), Term("q", "q", "", ""),
             Term("s", "s", "", "", depends=("p", "q"), formula=lambda v, _: v["p"] + v["q"]))
    x = np.zeros((4, 1))
    ref = Batch("reference", x, x, x, {"p": np.ones(4), "q": np.ones(4), "s": 2 * np.ones(4)})
    # p off by 0.3, q off by 0.1: repairing p leaves 0.1 of 0.4, repairing q leaves 0.3
    var = Batch("v", x, x, x, {"p": np.full(4, 1.3), "q": np.full(4, 1.1), "s": np.full(4, 2.4)})
    res = [_res("p", "differs"), _res("q", "differs"), _res("s", "differs")]
    shares = {a.input: a.share for a in attribute_inputs(var, ref, res, terms)}
    assert shares["p"] == pytest.approx(0.75) and shares["q"] == pytest.approx(0.25)


# ------------------------------------------------------------------ the worked example as a plugin
def test_fivebar_plugin_check_finds_the_sign_error(fivebar_installed, tmp_path, capsys):
    out = tmp_path / "fb.json"
    code = main(["check", "--mechanism", "fivebar", "--samples", "40", "--random", "20",
                 "--out", str(tmp_path / "rep"), "--json", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    doc = json.loads(out.read_text())
    exact = [t for t in doc["terms"] if t["variant"] == "exact"]
    assert exact and all(t["verdict"] == "agrees" for t in exact)
    assert doc["lowest_differing"] == {"exact": [], "sign_error": ["J_C"]}
    wrong = {t["term"] for t in doc["terms"] if t["variant"] == "sign_error" and t["verdict"] == "differs"}
    # everything computed from the distal centroid Jacobian, and nothing else
    assert wrong == {"J_C", "Jdot_C_v", "M_red", "h", "g", "tau", "M_CI", "MCI"}
    # M_red depends on J_C and J_w only, and J_w agrees: repairing J_C repairs M_red entirely
    share = {(a["output"], a["input"]): a["share"] for a in doc["input_attribution"]}
    assert share[("M_red", "J_C")] == pytest.approx(1.0, abs=1e-9)
    assert share[("g", "J_C")] == pytest.approx(1.0, abs=1e-9)
    assert (tmp_path / "rep" / "report.html").is_file()
    assert (tmp_path / "rep" / "fivebar_tau_trajectory.png").is_file()


def test_fivebar_inverse_and_urdf(fivebar_installed, tmp_path, capsys):
    assert main(["inverse", "--mechanism", "fivebar", "--pose", "0.02", "0.33", "--velocity", "0.1", "0",
                 "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)
    assert main(["inverse", "--mechanism", "fivebar", "--model", "exact", "--pose", "0.02", "0.33",
                 "--velocity", "0.1", "0", "--json"]) == 0
    ex = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(ex["F"], ref["F"], rtol=1e-10)
    assert main(["inverse", "--mechanism", "fivebar", "--pose", "0", "0.3", "0.1"]) == 2
    assert "2 task coordinates" in capsys.readouterr().err
    assert main(["urdf", "--mechanism", "fivebar", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fivebar.urdf").is_file() and (tmp_path / "fivebar.closures.json").is_file()


def test_fivebar_explicit_jacobians_match_finite_differences(fivebar_installed):
    """The example's own hand derivation, checked by an independent route: central
    differences of its position maps (angles, centroids) along a random direction."""
    from pkm_xval_fivebar import explicit

    mech = fivebar_installed
    p = mech.default_params()
    rng = np.random.default_rng(3)
    x = np.array([[0.03, 0.34], [-0.08, 0.28]])
    v = rng.normal(size=x.shape)
    h = 1e-6
    vals = explicit.evaluate(p, x, v, np.zeros_like(x))

    def angles(y):
        th, ph = explicit.arm_angles(p, y)
        return np.stack([th[:, 0], ph[:, 0], th[:, 1], ph[:, 1]], axis=1)

    d_ang = (angles(x + h * v) - angles(x - h * v)) / (2 * h)
    np.testing.assert_allclose(np.einsum("nbj,nj->nb", vals["J_w"][:, :, 2], v), d_ang, rtol=1e-7, atol=1e-7)
    # second difference: Jdot v = d^2/ds^2 of the angles along x + s v
    dd_ang = (angles(x + 1e-4 * v) - 2 * angles(x) + angles(x - 1e-4 * v)) / 1e-8
    np.testing.assert_allclose(vals["Jdot_w_v"][:, :, 2], dd_ang, rtol=1e-5, atol=1e-5)
    assert math.isfinite(float(vals["F"].sum()))




# ------------------------------------------------------------------ the second mechanism
def test_stewart_is_installed_with_six_coordinates():
    m = mechanisms.get("stewart")
    assert [c.name for c in m.coordinates] == ["x", "y", "z", "roll", "pitch", "yaw"]
    assert m.variants == ("exact", "massless_legs")


def test_stewart_check_finds_what_massless_legs_leave_out(tmp_path):
    """The simplification drops the legs' own inertia and weight: every kinematic term must
    agree, and the lowest differing terms must be exactly the per-leg dynamics."""
    out = tmp_path / "st.json"
    code = main(["check", "--mechanism", "stewart", "--samples", "24", "--random", "8",
                 "--out", str(tmp_path / "rep"), "--json", str(out), "--no-progress"])
    assert code == 0
    doc = json.loads(out.read_text())
    exact = [t for t in doc["terms"] if t["variant"] == "exact"]
    assert len(exact) == len(mechanisms.get("stewart").terms) and all(t["verdict"] == "agrees" for t in exact)
    ml = {t["term"]: t["verdict"] for t in doc["terms"] if t["variant"] == "massless_legs"}
    kinematic = [n for n in ml if n.startswith(("L", "J"))]
    assert kinematic and all(ml[n] == "agrees" for n in kinematic)
    assert set(doc["lowest_differing"]["massless_legs"]) == {"M_i", "C_i", "G_i"}
    assert ml["tau"] == ml["M_CI"] == "differs"
    for name in ("stewart_F_trajectory", "stewart_MCI_trajectory", "stewart_F_slice", "stewart_MCI_slice"):
        assert (tmp_path / "rep" / f"{name}.png").stat().st_size > 1000


def test_stewart_inverse_takes_six_numbers(capsys):
    pose = ["0.02", "-0.01", "0.8", "0.05", "-0.04", "0.1"]
    assert main(["inverse", "--mechanism", "stewart", "--pose", *pose, "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)
    assert main(["inverse", "--mechanism", "stewart", "--model", "exact", "--pose", *pose, "--json"]) == 0
    ex = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(ex["F"], ref["F"], rtol=1e-9)
    assert main(["inverse", "--mechanism", "stewart", "--pose", "0", "0", "0.8"]) == 2
    assert "6 task coordinates" in capsys.readouterr().err


def test_stewart_sensitivity_regressor_matches_rebuilt_models():
    from compare.mechanisms.sensitivity import generic_states
    from compare.sensitivity import param_value, with_param
    from compare.sensitivity.evaluate import outputs
    from compare.sensitivity.routes import inertial_direction

    mech = mechanisms.get("stewart")
    p = mech.default_params()
    dyn = mech.dynamics(p)
    st = generic_states(mech, p, {"workspace_states": 2}, dyn, 4, "python")
    d_pi = inertial_direction(mech, p, "m_rod", dyn)
    assert d_pi is not None
    y0, dy, _ = outputs(dyn, st, dpi=d_pi[0][:, None], darm=d_pi[1][:, None])
    h = 1e-4 * param_value(p, "m_rod")
    yp = outputs(mech.dynamics(with_param(p, "m_rod", p.m_rod + h)), st)[0]
    ym = outputs(mech.dynamics(with_param(p, "m_rod", p.m_rod - h)), st)[0]
    np.testing.assert_allclose(dy[:, 0], (yp - ym) / (2 * h), rtol=1e-6, atol=1e-8 * np.abs(y0).max())
    assert inertial_direction(mech, p, "rod_com", dyn) is None  # a centroid offset is not linear in pi
