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


def test_idle_rates_reach_the_function_as_the_last_columns_of_xdot(tmp_path):
    """A robot with an idle DOF (the MJCF RSSR): the function gets xdot (N, nt + ni) with
    the states file's idle rates last, and the check evaluates the reference at them."""
    import numpy as np

    from compare.mechanisms.from_files.mechanism import RobotMechanism
    from compare.tables import read_table, write_table
    from urdf.readers.read import read_robot

    rssr = ROOT / "tests" / "data" / "robots" / "mjcf_rssr" / "rssr.xml"
    st = tmp_path / "st.csv"
    assert main(["states", "--robot", str(rssr), "--random", "4", "--out", str(st)]) == 0
    t = read_table(st)
    cols = dict(t.columns)
    cols["coupler_ball__rz_dot"] = np.array([10.0, -5.0, 0.0, 25.0])
    spun = write_table(tmp_path / "spun.csv", cols, t.metadata, t.units, struct_name="states")
    mech = RobotMechanism(read_robot(rssr))
    q, qd, qdd = (np.column_stack([t.columns["crank_joint" + s]]) for s in ("", "_dot", "_ddot"))
    ref = mech.reference_batch(None, q, qd, qdd, backend="python", idle_rates=cols["coupler_ball__rz_dot"][:, None])
    np.save(tmp_path / "lam.npy", ref["lam_ball2"])
    fn = tmp_path / "mine.py"
    fn.write_text("import numpy as np\n"
                  "def terms(x, xdot, xddot, params):\n"
                  f"    np.save({str(tmp_path / 'xdot.npy')!r}, xdot)\n"
                  f"    return {{'lam_ball2': np.load({str(tmp_path / 'lam.npy')!r})}}\n")
    rc = main(["check", "--robot", str(rssr), "--terms", str(fn), "--states", str(spun),
               "--out", str(tmp_path / "rep")])
    xdot = np.load(tmp_path / "xdot.npy")
    np.testing.assert_array_equal(xdot, np.column_stack([qd[:, 0], cols["coupler_ball__rz_dot"]]))
    assert rc == 0  # the spin changes the closure forces: they agree only at the file's idle rates
