"""``check --terms FILE.py[:function]``: the SymPy route. The worked example of
docs/robots-from-files.md (docs/examples/sympy_fivebar/derive.py, a SymPy derivation of
the Gepetto five-bar by implicit differentiation of its closure) agrees term by term
with the reference; its variant with one slip is found with the slipped term as the
lowest differing one. Bad functions are refused in one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from compare.cli import main

ROOT = Path(__file__).resolve().parents[1]
FIVEBAR = str(ROOT / "tests" / "data" / "robots" / "gepetto_fivebar")
DERIVE = ROOT / "docs" / "examples" / "sympy_fivebar" / "derive.py"


@pytest.fixture(scope="module")
def states(tmp_path_factory):
    p = tmp_path_factory.mktemp("st") / "states.csv"
    assert main(["states", "--robot", FIVEBAR, "--random", "12", "--seed", "3", "--out", str(p)]) == 0
    return p


def _check(tmp_path, target, states):
    rc = main(["check", "--robot", FIVEBAR, "--terms", target, "--states", str(states),
               "--out", str(tmp_path / "rep"), "--json", str(tmp_path / "doc.json")])
    return rc, json.loads((tmp_path / "doc.json").read_text()) if (tmp_path / "doc.json").exists() else None


def test_sympy_derivation_agrees(tmp_path, states):
    pytest.importorskip("sympy")
    rc, doc = _check(tmp_path, f"{DERIVE}:terms", states)
    assert rc == 0
    assert {t["term"] for t in doc["terms"]} >= {"M_red", "M_CI", "J_C_link4", "J_w_link2"}
    assert all(t["verdict"] == "agrees" for t in doc["terms"])
    assert doc["source"]["terms"] == f"{DERIVE}:terms"


def test_injected_error_is_the_lowest_differing_term(tmp_path, states):
    pytest.importorskip("sympy")
    rc, doc = _check(tmp_path, f"{DERIVE}:terms_with_error", states)
    assert rc == 1
    assert doc["lowest_differing"][doc["variant"]] == ["J_C_link4"]
    verdicts = {t["term"]: t["verdict"] for t in doc["terms"]}
    assert verdicts["M_red"] == verdicts["M_CI"] == "differs" and verdicts["J_C_link2"] == "agrees"


BAD = {
    "missing": ("def terms(x, xd, xdd, p):\n    return {}\n", "nope", "defines no function 'nope'"),
    "empty": ("def terms(x, xd, xdd, p):\n    return {}\n", "terms", "returned dict; it must return a non-empty"),
    "unknown": ("def terms(x, xd, xdd, p):\n    return {'M_redd': x}\n", "terms",
                "'M_redd' is not a term of five_bar (did you mean 'M_red'?)"),
    "shape": ("import numpy as np\ndef terms(x, xd, xdd, p):\n    return {'M_red': np.zeros((len(x), 3))}\n", "terms",
              "term 'M_red' has shape (12, 3), expected (12, 2, 2)"),
    "raises": ("def terms(x, xd, xdd, p):\n    raise ValueError('boom')\n", "terms", "raised ValueError: boom"),
    "import": ("import not_a_module_xyz\n", "terms", "importing it raised ModuleNotFoundError"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_function_one_line_exit_2(tmp_path, capsys, states, case):
    code, func, pattern = BAD[case]
    f = tmp_path / "mine.py"
    f.write_text(code)
    rc, _ = _check(tmp_path, f"{f}:{func}", states)
    assert rc == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert pattern in line


def test_a_function_needs_states(tmp_path, capsys):
    f = tmp_path / "mine.py"
    f.write_text("def terms(x, xd, xdd, p):\n    return {}\n")
    assert main(["check", "--robot", FIVEBAR, "--terms", str(f), "--out", str(tmp_path / "r")]) == 2
    assert "needs --states FILE" in capsys.readouterr().err
