"""Every finding of the sensitivity before issue 21 item 5 survives the one implementation.

The golden documents in ``tests/data/sensitivity_golden`` were written by the code
*before the change* (commit dfd2145: ``compare/sensitivity.py`` for the paper's 3UPS/UP,
``compare/generic_sensitivity.py`` for every other mechanism; the commands are in that
directory's README). Each test maps every number of a golden document to its place in
today's document and asserts it is equal:

- exactly where it is deterministic (parameter values, counts, samples, steps, flags,
  kinds, routes);
- to 1e-12 where the two implementations compute the same quantity by different
  rounding (the paper's regressor route had an analytic dpi/dphi; it is now the model's
  difference over a linear stencil; its outputs y came from the Python route, now from
  the compiled core): y relative; the difference quotients S (absolute below 1), dy_dp
  (in S's scale, dy_dp p / y) and the ratios step_diff and check_diff (they are compared
  with tolerances of 1e-3) to the resolution a difference quotient has between machines
  (``Y_REPRODUCIBLE``).

The one new output, ``mean_MCI`` (the mean of the n mean_MCI_i; the paper's document
had it already), is checked against the mean_MCI_i rows of the same document.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from compare.sensitivity import sensitivity_main
from compare.sensitivity.routes import regressor_route

GOLDEN = Path(__file__).parent / "data" / "sensitivity_golden"
FOURBAR = Path(__file__).parent / "data" / "robots" / "mjcf_fourbar" / "fourbar.xml"
TOL = 1e-12
#: a model output y is the same between machines to about 1e-13 relative (the closure
#: solver stops within rounding of the mechanism's size, and numpy's kernels round
#: differently with and without AVX-512); a central difference with relative step h
#: magnifies that by 1/h. On the machine the golden files were written on, S agreed to
#: 1e-12; on another one (AVX-512) it differs by up to 9e-10 at h = 1e-4. So the
#: difference quotients (S, S_h1, check_S, dy_dp in S's scale) compare to
#: Y_REPRODUCIBLE / h, the ratios step_diff, check_diff to twice that over their
#: denominator max(|S|, s_floor): still five orders below the step_tol they are judged by.
Y_REPRODUCIBLE = 1e-12


def _run(tmp_path_factory, argv) -> dict:
    out = tmp_path_factory.mktemp("sens") / "s.json"
    assert sensitivity_main(argv + ["--format", "json", "--out", str(out), "--quiet"]) == 0
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    return _run(tmp_path_factory, [])


@pytest.fixture(scope="module")
def paper_check(tmp_path_factory):
    return _run(tmp_path_factory, ["--check"])


def _golden(name: str) -> dict:
    return json.loads((GOLDEN / name).read_text())


def _close(a, b, rtol: float = TOL, atol: float = 0.0) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= max(rtol * abs(a), atol)


def _assert_rows(golden: dict, new: dict, generic: bool, check_fields: bool = True) -> None:
    """Every golden row, number by number, in today's rows."""
    rows = {(r["output"], r["parameter"]): r for r in new["rows"]}
    assert len(rows) == len(new["rows"])
    for g in golden["rows"]:
        key = (g["output"], g["parameter"])
        n = rows[key]
        where = (key, g, n)
        assert n["p"] == g["p"] and n["kind"] == g["kind"] and n["flag"] == g["flag"], where
        # the generic route said "regressor" for every output; the paper's vocabulary names the chain
        assert n["route"] == (regressor_route(g["output"]) if generic and g["route"] == "regressor"
                              else g["route"]), where
        if "unit" in g:
            assert n["unit"] == g["unit"], where
        assert _close(g["y"], n["y"]), where
        fd = max(TOL, Y_REPRODUCIBLE / min(golden["rel_steps"]))  # a difference quotient's resolution
        for k in ("S", "S_h1") + (("check_S",) if check_fields else ()):
            assert _close(g[k], n[k], atol=fd), (k, where)
        denominator = max(abs(g["S"] or 0.0), golden["s_floor"])
        for k in ("step_diff",) + (("check_diff",) if check_fields else ()):
            assert _close(g[k], n[k], rtol=0.0, atol=2 * fd / denominator), (k, where)
        if g["y"] != 0 and g["p"] != 0:  # dy_dp in the scale of S
            assert _close(g["dy_dp"], n["dy_dp"], atol=fd * abs(g["y"] / g["p"])), where
        else:
            group = max(abs(r["dy_dp"]) for r in golden["rows"] if r["output"] == g["output"])
            assert _close(g["dy_dp"], n["dy_dp"], atol=fd * group), where


def _here(parameters: dict) -> dict:
    """The parameters with a robot's ``source`` path relative to the repository: the golden
    file holds it so, today's document holds the absolute path where it runs (the path is
    where it ran, not a finding)."""
    out = dict(parameters)
    if isinstance(out.get("source"), str) and "/tests/data/" in out["source"]:
        out["source"] = "tests/data/" + out["source"].split("/tests/data/", 1)[1]
    return out


def _assert_common(golden: dict, new: dict) -> None:
    assert new["rel_steps"] == golden["rel_steps"] and new["step_tol"] == golden["step_tol"]
    assert new["s_floor"] == golden["s_floor"] and _here(new["parameters"]) == _here(golden["parameters"])
    names = [o["name"] for o in new["outputs"]]
    for o in golden["outputs"]:
        n = new["outputs"][names.index(o["name"])]
        if "unit" in o:
            assert n["unit"] == o["unit"], (o, n)


def test_paper_default_golden(paper):
    g = _golden("3ups_up.json")
    assert set(g) == {"rows", "outputs", "setup", "rel_steps", "step_tol", "s_floor", "parameters", "seconds"}
    _assert_common(g, paper)
    s, n = g["setup"], paper["setup"]
    assert n["trajectory_samples"] == s["circle_samples"] and n["friction"] == s["friction"]
    assert n["mean_states_n"] == s["grid_points_in_workspace"] and n["peak_samples"] == s["peak_samples"]
    for k in ("plane_z", "grid_step", "grid_extent", "pose", "vel", "acc"):
        assert n["options"][k] == s[k], k
    assert (n["state"]["x"], n["state"]["xdot"], n["state"]["xddot"]) == (s["pose"], s["vel"], s["acc"])
    assert len(paper["rows"]) == len(g["rows"])  # the paper's outputs and parameters, no more
    _assert_rows(g, paper, generic=False)


def test_paper_check_golden(paper_check):
    g = _golden("3ups_up_check.json")
    _assert_common(g, paper_check)
    assert len(paper_check["rows"]) == len(g["rows"])
    _assert_rows(g, paper_check, generic=False)
    assert max(r["check_diff"] for r in paper_check["rows"] if r["check_diff"] is not None) < 1e-8


def test_paper_csv_golden(paper):
    """The CSV of the paper: the same header, and every cell of every row."""
    from compare.sensitivity import format_table

    golden = list(csv.DictReader((GOLDEN / "3ups_up.csv").open()))
    text = format_table({**paper, "rows": [{k: (math.nan if v is None else v) for k, v in r.items()}
                                           for r in paper["rows"]]}, "csv")
    header = text.splitlines()[0].split(",")
    assert header == list(golden[0])
    new = {(r["output"], r["parameter"]): r for r in csv.DictReader(text.splitlines())}
    for g in golden:
        n = new[(g["output"], g["parameter"])]
        for k in ("output", "unit", "parameter", "kind", "p", "flag", "S_h1", "check_S", "check_diff"):
            if k in ("S_h1",) and g[k]:
                assert _close(float(g[k]), float(n[k]), atol=TOL), (k, g, n)
            else:
                assert n[k] == g[k], (k, g, n)
        assert n["route"] == g["route"]
        for k in ("y", "S"):
            assert _close(float(g[k]), float(n[k]), atol=TOL if k == "S" else 0.0), (k, g, n)
        assert (g["step_diff"] == "") == (n["step_diff"] == "")
        if g["step_diff"]:
            assert abs(float(g["step_diff"]) - float(n["step_diff"])) <= TOL


def _assert_mean_mci(new: dict) -> None:
    """mean_MCI (new for these mechanisms) is the mean of the mean_MCI_i: its y and, since
    d(mean)/dp = mean(dy_i/dp), its dy_dp."""
    rows = {(r["output"], r["parameter"]): r for r in new["rows"]}
    na = sum(o["name"].startswith("mean_MCI") for o in new["outputs"]) - 1
    for par in {r["parameter"] for r in new["rows"]}:
        parts = [rows[(f"mean_MCI{i + 1}", par)] for i in range(na)]
        m = rows[("mean_MCI", par)]
        assert m["y"] == pytest.approx(sum(r["y"] for r in parts) / na, rel=1e-14)
        mean_d = sum(r["dy_dp"] for r in parts) / na
        # in S's scale: rounding only on the regressor route; a difference of the mean at
        # step h2 = 1e-4 carries the outputs' rounding (1e-13) / h2 against the mean of differences
        tol = 1e-12 if m["route"].startswith("regressor") else 1e-8
        scale = abs(m["p"] / m["y"]) if m["p"] != 0 and m["y"] != 0 else 1.0
        assert abs(m["dy_dp"] - mean_d) * scale <= tol, (par, m, mean_d)


@pytest.mark.parametrize("golden_name, argv", [
    ("stewart_check.json", ["--mechanism", "stewart", "--check"]),
    ("fourbar_check.json", ["--robot", str(FOURBAR), "--check"]),
])
def test_generic_golden(tmp_path_factory, golden_name, argv):
    g = _golden(golden_name)
    assert set(g) == {"mechanism", "rows", "outputs", "setup", "rel_steps", "step_tol", "s_floor", "backend",
                      "parameters", "seconds"}
    new = _run(tmp_path_factory, argv)
    assert new["mechanism"] == g["mechanism"] and new["backend"] == g["backend"]
    _assert_common(g, new)
    s, n = g["setup"], new["setup"]
    assert n["trajectory_samples"] == s["trajectory_samples"] and n["friction"] == s["friction"]
    assert n["mean_states_n"] == n["options"]["workspace_states"] == s["workspace_states"]
    assert n["options"]["seed"] == s["seed"]
    _assert_rows(g, new, generic=True)
    extra = {(r["output"], r["parameter"]) for r in new["rows"]} - {(r["output"], r["parameter"]) for r in g["rows"]}
    assert {o for o, _ in extra} == {"mean_MCI"} and len(new["rows"]) == len(g["rows"]) + len(extra)
    _assert_mean_mci(new)
