"""compare.sensitivity.table: identities of the paper's sensitivities, the routes the model
chooses, the step and route checks, the two backends, and bad arguments.

Independent expectations: Euler's theorem for homogeneous functions (F and M_CI are
linear and homogeneous in all inertial parameters together, MCI is a ratio of M_CI
entries), and the screw identity S_p = -2 S_I_mi (p and I_mi enter only through
M_s = (2 pi / p)^2 I_mi), which ties the difference route (p) to the regressor route (I_mi).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare import mechanisms
from compare.mechanisms.pkm_3ups_up.sensitivity import INERTIAL_PARAMS
from compare.sensitivity import SensitivityError, disagreements, format_table, sensitivity_table, tornado_plot

SMALL = {"grid_step": 0.4, "grid_extent": 0.8}


@pytest.fixture(scope="module")
def paper():
    return mechanisms.get("3ups_up")


@pytest.fixture(scope="module")
def small_table(paper, params):
    return sensitivity_table(paper, params, circle_samples=12, options=SMALL, names=INERTIAL_PARAMS + ("p", "b"))


def _S(table, out, par):
    return next(r for r in table["rows"] if r["output"] == out and r["parameter"] == par)


def _outputs(table):
    return [o["name"] for o in table["outputs"]]


def test_homogeneity_of_the_inertial_sensitivities(small_table):
    """F and M_CI are linear and homogeneous in all inertial parameters together (Euler:
    the sensitivities sum to 1); MCI is a ratio of M_CI entries (they sum to 0)."""
    for out in _outputs(small_table):
        total = sum(_S(small_table, out, n)["S"] for n in INERTIAL_PARAMS)
        expected = 0.0 if "MCI" in out else 1.0
        assert total == pytest.approx(expected, abs=1e-8), out


def test_screw_lead_and_rotor_inertia_act_through_M_s_only(small_table):
    """p enters only through M_s = (2 pi / p)^2 I_mi, so S_p = -2 S_Imi for every output:
    a check of the central-difference route (p) against the regressor route (I_mi)."""
    for out in _outputs(small_table):
        s_p, s_i = _S(small_table, out, "p"), _S(small_table, out, "I_mi")
        assert s_p["route"] == "central-difference" and s_i["route"].startswith("regressor")
        assert s_p["S"] == pytest.approx(-2.0 * s_i["S"], rel=1e-5, abs=1e-8), out
        assert s_p["step_diff"] < 1e-3 and not s_p["flag"]


def test_rows(small_table):
    rows = small_table["rows"]
    outs = _outputs(small_table)
    assert outs[:7] == ["peak_abs_F1", "peak_abs_F2", "peak_abs_F3", "mean_MCI1", "mean_MCI2", "mean_MCI3",
                        "mean_MCI"] and len(outs) == 16
    assert len(rows) == len(outs) * (len(INERTIAL_PARAMS) + 2)
    assert {(r["output"], r["parameter"]) for r in rows} == {(o, p) for o in outs for p in INERTIAL_PARAMS + ("p", "b")}
    b = _S(small_table, "Mci_11", "b")
    assert math.isfinite(b["S_h1"]) and math.isfinite(b["step_diff"]) and b["kind"] == "geometric"
    assert _S(small_table, "F1", "m")["kind"] == "inertial" and _S(small_table, "F1", "m")["unit"] == "N"
    assert _S(small_table, "Mci_12", "m")["unit"] == "kg" and _S(small_table, "mean_MCI", "m")["unit"] == "1"


def test_friction_evaluates_the_nominal_outputs_once_and_says_so_in_the_plot(paper, params, monkeypatch, tmp_path):
    from compare.sensitivity import table

    calls = []
    real = table.outputs_compiled

    def counting(*args, **kwargs):
        calls.append(kwargs.get("friction"))
        return real(*args, **kwargs)

    monkeypatch.setattr(table, "outputs_compiled", counting)
    monkeypatch.setattr(table, "outputs", lambda *a, **k: pytest.fail("the regressor route ran with friction"))
    opts = {"grid_step": 0.5, "grid_extent": 0.5}
    t = sensitivity_table(paper, params, circle_samples=6, options=opts, friction=True, names=("m", "a"))
    # nominal once, then 2 parameters x 2 relative steps x (+h, -h), every one with friction
    assert calls == [True] * (1 + 2 * 2 * 2)
    assert all(math.isfinite(r["S"]) for r in t["rows"]) and t["setup"]["friction"]
    assert {r["route"] for r in t["rows"]} == {"central-difference"}
    title = tornado_plot(t, tmp_path / "f.png", top=2)
    assert "regressor" not in title and "blue inertial (central differences)" in title and "friction" in title
    monkeypatch.undo()
    # without friction the inertial bars come from the regressor
    t0 = sensitivity_table(paper, params, circle_samples=6, options=opts, names=("m", "a"))
    title0 = tornado_plot(t0, tmp_path / "n.png", top=2)
    assert "blue inertial (regressor)" in title0 and "orange geometric (central differences)" in title0


def test_friction_is_refused_where_not_declared(fivebar_installed):
    mech = fivebar_installed
    with pytest.raises(SensitivityError, match="friction cannot be switched on"):
        sensitivity_table(mech, mech.default_params(), circle_samples=4, friction=True)


def test_check_option_compares_the_routes(paper, params):
    t = sensitivity_table(paper, params, circle_samples=8, options={"grid_step": 0.5, "grid_extent": 0.5},
                          names=("m_c", "I_m_zz"), check=True)
    for r in t["rows"]:
        assert math.isfinite(r["check_S"]) and r["check_diff"] < 1e-4 and not r["flag"], r


# --------------------------------------------------------------- the five-bar plugin (generic declaration)
def _small(mech, **kw):
    return sensitivity_table(mech, mech.default_params(), circle_samples=kw.pop("circle_samples", 8),
                             options={"workspace_states": 3}, **kw)


def test_routes_follow_the_model(fivebar_installed):
    res = _small(fivebar_installed)
    route = {r["parameter"]: r["route"] for r in res["rows"] if r["output"] == "F1"}
    assert {k for k, v in route.items() if v == "regressor"} == {"m_a", "m_b", "I_a", "I_b"}
    # a centroid offset moves pi quadratically (m c c^T): not a linear inertial parameter
    assert route["c_a"] == route["c_b"] == route["g"] == route["a"] == "central-difference"
    kinds = {r["parameter"]: r["kind"] for r in res["rows"]}
    assert {k for k, v in kinds.items() if v == "inertial"} == {"m_a", "m_b", "I_a", "I_b"}
    assert set(kinds.values()) == {"inertial", "other"}


@pytest.mark.parametrize("names, fragment", [(["m_z"], "unknown parameter(s) ['m_z'] of fivebar"),
                                             (["m_a", "I_a", "m_a"], "m_a is listed twice"),
                                             ([], "unknown parameter(s) []")])
def test_bad_names_are_refused(fivebar_installed, names, fragment):
    with pytest.raises(SensitivityError, match=fragment.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        _small(fivebar_installed, names=names, circle_samples=4)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"rel_steps": (0.0, 0.0)}, "--rel-steps 0 0: need 0 < H2 < H1 < 0.5"),
    ({"rel_steps": (float("nan"), 1e-4)}, "--rel-steps nan 0.0001"),
    ({"step_tol": -1.0}, "--step-tol -1"),
])
def test_bad_steps_are_refused(fivebar_installed, kwargs, fragment):
    with pytest.raises(SensitivityError, match=fragment.replace(".", r"\.")):
        _small(fivebar_installed, names=["a"], circle_samples=4, **kwargs)


def test_step_and_route_checks_are_reported(fivebar_installed):
    res = _small(fivebar_installed, names=["m_a", "a"], check=True, rel_steps=(1e-3, 1e-4))
    assert res["rel_steps"] == [1e-3, 1e-4]
    for r in res["rows"]:
        if r["parameter"] == "m_a":  # regressor vs its central-difference check
            assert r["route"].startswith("regressor") and not np.isfinite(r["step_diff"])
            assert r["check_diff"] < 1e-5 or not np.isfinite(r["S"]), r
        else:
            assert r["route"] == "central-difference" and not np.isfinite(r["check_diff"])
            assert r["step_diff"] < 1e-3 or not np.isfinite(r["S"]), r
    for fmt in ("md", "csv", "json"):
        assert "nan" not in format_table(res, fmt).lower()


def test_backends_give_the_same_table(fivebar_installed):
    c = _small(fivebar_installed, backend="compiled", check=True)
    py = _small(fivebar_installed, backend="python", check=True)
    assert c["backend"] == "compiled" and py["backend"] == "python"
    assert not disagreements(c, py)


def test_paper_backends_give_the_same_table(paper, params):
    kw = dict(circle_samples=6, options={"grid_step": 0.5, "grid_extent": 0.5}, names=("m", "I_mi", "a", "p"),
              check=True)
    c = sensitivity_table(paper, params, backend="compiled", **kw)
    py = sensitivity_table(paper, params, backend="python", **kw)
    assert not disagreements(c, py)


def test_disagreements_finds_what_rounding_cannot_explain(fivebar_installed):
    a = _small(fivebar_installed, names=["a", "m_a"])
    assert not disagreements(a, a)
    row = next(i for i, r in enumerate(a["rows"]) if r["route"] == "central-difference" and abs(r["S"]) > 0.01)
    for key, factor in (("S", 1 + 1e-6), ("y", 1 + 1e-9)):
        b = {**a, "rows": [dict(r) for r in a["rows"]]}
        b["rows"][row][key] *= factor
        assert [r["why"] for r in disagreements(b, a)] == [key]
    b = {**a, "rows": [dict(r) for r in a["rows"]]}
    b["rows"][row]["route"] = "forward-difference"
    assert [r["why"] for r in disagreements(b, a)] == ["output, parameter or route"]


def test_an_unknown_backend_is_refused(fivebar_installed):
    with pytest.raises(Exception, match="backend"):
        _small(fivebar_installed, backend="fortran")
