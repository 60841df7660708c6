"""The Delta robot through every command, on both reference backends.

The mechanism is made visible to ``importlib.metadata`` as an installed entry point
(as ``pip install -e .`` does from pyproject.toml), so discovery is the real one.
Checked: the closed-form workspace rule against the reference's assembly; ``check``
(exact agrees in every term, lumped differs in the dynamic terms); ``inverse``;
``states`` + ``check --terms``; ``dataset``; ``sensitivity`` (against finite
differences of the explicit model); both backends giving the same numbers.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import compare.mechanisms as mechanisms
from compare.cli import main
from compare.mechanisms.base import Mechanism
from tests.conftest import install_fake_distribution
from tests.descriptions import assert_same_description


@pytest.fixture(scope="module")
def delta(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    if "delta" not in mechanisms.available():  # until the package is re-installed with the new entry point
        mp.syspath_prepend(str(install_fake_distribution(tmp_path_factory.mktemp("dist"), "pkm_xval_delta_dev",
                                                         "delta = compare.mechanisms.delta:MECHANISM")))
        mechanisms.refresh()
    yield mechanisms.get("delta")
    mp.undo()
    mechanisms.refresh()


def test_listed_with_its_coordinates_and_variants(delta, capsys):
    assert main(["mechanisms", "--json"]) == 0
    by = {m["name"]: m for m in json.loads(capsys.readouterr().out)["mechanisms"]}
    assert [c["name"] for c in by["delta"]["coordinates"]] == ["x", "y", "z"]
    assert by["delta"]["variants"] == ["exact", "lumped"]


def test_urdf_command_writes_the_committed_description(delta, tmp_path):
    from urdf.delta import DELTA_CLOSURE_NAME, DELTA_DEFAULT_DIR, DELTA_URDF_NAME

    assert main(["urdf", "--mechanism", "delta", "--out", str(tmp_path)]) == 0
    for name in (DELTA_URDF_NAME, DELTA_CLOSURE_NAME):
        assert_same_description(tmp_path / name, DELTA_DEFAULT_DIR / name)
    assert main(["urdf", "--mechanism", "delta", "--out", str(tmp_path)]) == 2  # never overwrites


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_closed_form_workspace_is_the_reference_assembly_rule(delta, backend):
    p = delta.default_params()
    lo, hi, _, _ = delta.random_box(p)
    cand = np.random.default_rng(3).uniform(lo - 0.1, hi + 0.1, (150 if backend == "python" else 600, 3))
    mine = delta.in_workspace(p, cand)
    theirs = Mechanism.in_workspace(delta, p, cand, delta.reference(p), backend=backend)
    assert 0.2 < mine.mean() < 0.8  # both kinds of pose are tested
    assert np.array_equal(mine, theirs)


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_check_exact_agrees_lumped_differs_in_the_dynamics(delta, tmp_path, backend):
    js = tmp_path / "c.json"
    code = main(["check", "--mechanism", "delta", "--samples", "60", "--random", "20", "--out", str(tmp_path / "r"),
                 "--json", str(js), "--no-progress", "--backend", backend])
    assert code == 0
    doc = json.loads(js.read_text())
    verdict = {(t["variant"], t["term"]): t["verdict"] for t in doc["terms"]}
    assert all(v == "agrees" for (var, _), v in verdict.items() if var == "exact")
    assert {t for (var, t), v in verdict.items() if var == "lumped" and v == "differs"} == {
        "M_red", "h", "g", "tau", "M_CI", "MCI"}
    assert verdict[("lumped", "J")] == verdict[("lumped", "Jdot_v")] == "agrees"
    assert doc["lowest_differing"] == {"exact": [], "lumped": ["M_red", "h", "g"]}
    for name in ("delta_tau_trajectory.png", "delta_MCI_trajectory.png", "delta_lumping_split.png"):
        assert (tmp_path / "r" / name).is_file()
    # the lumping study, a declared study: its section, at the check's own states
    # the generic study of every mechanism first (issue 21), then the Delta's own
    assert doc["studies"][-1] == {"name": "lumping", "sections": ["lumping"]}
    assert [s["name"] for s in doc["studies"]] == ["generic", "lumping"]
    lump = doc["lumping"]
    assert {k: v["n"] for k, v in lump["sets"].items()} == {"cycle": 60, "random": 20}
    assert len(lump["mass_ratios"]) >= 3 and 0.0 <= lump["sets"]["cycle"]["best_for_max"]["split"] <= 1.0
    assert "Measured: cycle (60 states)" in doc["figure_captions"]["delta_lumping_split"]
    assert doc["summary"]["lumped"] == {"agrees": 2, "differs": 6, "undefined": 4}


def test_inverse_both_backends_and_the_lumped_variant(delta, capsys):
    argv = ["inverse", "--mechanism", "delta", "--pose", "0.05", "0", "-0.9", "--velocity", "0.5", "0", "0",
            "--acceleration", "0", "0", "10", "--json"]
    res = {}
    for extra in (["--backend", "compiled"], ["--backend", "python"], ["--model", "exact"], ["--model", "lumped"]):
        assert main(argv + extra) == 0
        res[extra[1]] = np.array(json.loads(capsys.readouterr().out)["F"])  # the driving torques, N*m
    assert res["compiled"] == pytest.approx(res["python"], rel=1e-12)
    assert res["exact"] == pytest.approx(res["compiled"], rel=1e-10)
    assert not np.allclose(res["lumped"], res["exact"], rtol=1e-4)
    for model, words in (("reference", "cannot be assembled at x = [0.0, 0.0, -1.3]"), ("exact", "arm A1")):
        assert main(["inverse", "--mechanism", "delta", "--pose", "0", "0", "-1.3", "--model", model]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0]


@pytest.mark.parametrize("model, extra, words", [
    ("reference", ["--velocity", "1e200", "0", "0"], "--velocity 1e+200 0 0 m/s: the results overflow"),
    ("exact", ["--velocity", "1e200", "0", "0"], "--velocity 1e+200 0 0 m/s: the results overflow"),
    ("lumped", ["--acceleration", "0", "0", "1e308"], "--acceleration 0 0 1e+308 m/s^2: the results overflow"),
])
def test_overflowing_rates_are_named_not_printed_as_nan(delta, capsys, model, extra, words):
    assert main(["inverse", "--mechanism", "delta", "--pose", "0", "0", "-0.9", "--model", model, *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_states_then_check_terms_with_the_lumped_model_as_ones_own(delta, tmp_path, capsys):
    from compare.mechanisms.terms_spec import mechanism_spec
    from compare.own_terms import read_states, write_terms

    spec = mechanism_spec(delta)
    states = tmp_path / "states.csv"
    assert main(["states", "--mechanism", "delta", "--random", "8", "--out", str(states)]) == 0
    st = read_states(states, spec)
    p = delta.default_params()
    for variant, code in (("exact", 0), ("lumped", 1)):
        b = delta.evaluate(variant, p, st.q, st.qd, st.qdd)
        b.model = variant
        path = write_terms(tmp_path / f"{variant}.csv", b, spec, terms=["J", "tau", "M_CI"], with_states=False)
        js = tmp_path / f"{variant}.json"
        assert main(["check", "--mechanism", "delta", "--terms", str(path), "--states", str(states),
                     "--out", str(tmp_path / f"rep_{variant}"), "--json", str(js)]) == code
        summary = json.loads(js.read_text())["summary"]
        assert list(summary.values())[0]["differs"] == (0 if variant == "exact" else 2)


def test_dataset_both_backends_same_values(delta, tmp_path):
    import pyarrow.parquet as pq

    tables = {}
    for backend in ("compiled", "python"):
        out = tmp_path / f"{backend}.parquet"
        assert main(["dataset", "--mechanism", "delta", "--random", "12", "--out", str(out), "--quiet",
                     "--backend", backend]) == 0
        tables[backend] = pq.read_table(out)
    a, b = tables["compiled"], tables["python"]
    assert a.column_names == b.column_names and a.num_rows == 12
    num = [c for c in a.column_names if str(a.schema.field(c).type) == "double"]
    assert any("tau" in c or "F" in c for c in num)
    for c in num:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        assert np.allclose(x, y, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(y).max())), c


def test_sensitivity_both_backends_and_against_the_explicit_model(delta, tmp_path):
    from explicit.delta import evaluate_exact

    rows = {}
    for backend in ("compiled", "python"):
        out = tmp_path / f"{backend}.json"
        assert main(["sensitivity", "--mechanism", "delta", "--only", "I_arm,m_platform", "--format", "json",
                     "--out", str(out), "--quiet", "--backend", backend]) == 0
        rows[backend] = {(r["output"], r["parameter"]): r for r in json.loads(out.read_text())["rows"]}
    for key, r in rows["compiled"].items():
        assert r["S"] == pytest.approx(rows["python"][key]["S"], rel=1e-7, abs=1e-9)
    # peak |tau_1| over the trajectory by the explicit exact model, central differences in I_arm
    p = delta.default_params()
    tr = delta.trajectory(100, p)

    def peak(q):
        return np.abs(evaluate_exact(q, tr.x, tr.xdot, tr.xddot)["tau"][:, 0]).max()

    h = 1e-6 * p.I_arm
    S = (peak(p.replace(I_arm=p.I_arm + h)) - peak(p.replace(I_arm=p.I_arm - h))) / (2 * h) * p.I_arm / peak(p)
    assert rows["compiled"][("peak_abs_F1", "I_arm")]["S"] == pytest.approx(S, rel=1e-5)
