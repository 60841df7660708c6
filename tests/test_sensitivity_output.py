"""compare.sensitivity.output: the documents of ``pkm-xval sensitivity`` in one form for
every mechanism: the terminal table fits its width, every format states the tolerance,
a value that does not exist is null or empty, never NaN."""

from __future__ import annotations

import json
import math

import pytest

from compare.sensitivity import COLUMNS, format_table, print_table

RESULT = {
    "mechanism": "stewart", "rel_steps": [1e-3, 1e-4], "step_tol": 1e-3, "s_floor": 1e-3,
    "setup": {"trajectory": "4 samples of a circle", "mean_states": "3 random workspace states (seed 0)",
              "state": {"x": [0.1, 0.0, 0.8], "xdot": [0, 0.3, 0], "xddot": [0, 0, 0],
                        "description": "the trajectory's first state"}, "friction": False},
    "rows": [{"output": "peak_abs_F1", "unit": "N", "parameter": "home_height", "kind": "other", "p": 0.8,
              "y": 183.12, "dy_dp": 1.0, "S": -5.929e-13, "route": "central-difference", "S_h1": 1e-12,
              "step_diff": 2.3e-3, "check_S": math.nan, "check_diff": math.nan, "flag": True},
             {"output": "Mci_12", "unit": "kg", "parameter": "m_rod", "kind": "inertial", "p": 1.5, "y": -0.103,
              "dy_dp": 2.0, "S": 0.1805, "route": "regressor+chain", "S_h1": math.nan, "step_diff": math.nan,
              "check_S": math.nan, "check_diff": math.nan, "flag": False}],
}


@pytest.mark.parametrize("fmt", ["md", "csv", "json"])
def test_every_format_has_every_column_and_no_nan(fmt):
    text = format_table(RESULT, fmt)
    assert "nan" not in text.lower()
    if fmt == "json":
        doc = json.loads(text)
        assert doc["rows"][1]["step_diff"] is None and doc["rows"][0]["flag"] is True
        assert set(doc["rows"][0]) == set(COLUMNS)
    elif fmt == "csv":
        lines = text.splitlines()
        assert lines[0] == ",".join(COLUMNS) and lines[1].endswith(",,,1") and lines[2].endswith(",,0")
    else:
        assert "| " + " | ".join(COLUMNS) + " |" in text
        assert "flag: step_diff or check_diff > 0.001" in text and "h1 = 0.001, h2 = 0.0001" in text
        assert "3 random workspace states (seed 0)" in text and "x = (0.1, 0, 0.8)" in text


@pytest.mark.parametrize("columns", [80, 50])
def test_terminal_table_keeps_every_number_on_one_line(columns, monkeypatch):
    """A number folded over two lines reads as another number (-5.929e-1 / 3 for -5.929e-13):
    at 80 columns the grid folds names only; narrower, one line per row."""
    import io

    monkeypatch.setenv("COLUMNS", str(columns))
    rows = [{"output": "peak_abs_F1", "parameter": "home_height", "y": 183.12, "S": -5.929e-13,
             "step_diff": 2.3e-3, "route": "central-difference", "flag": True},
            {"output": "Mci_12", "parameter": "m_rod", "y": -0.103, "S": 0.1805, "step_diff": float("nan"),
             "route": "regressor", "flag": False}]
    buf = io.StringIO()
    print_table({"mechanism": "stewart", "rows": rows}, file=buf)
    text = buf.getvalue()
    assert max(len(ln) for ln in text.splitlines()) <= columns
    for number in ("183", "-5.93e-13", "0.0023", "-0.103", "0.18"):
        assert number in text, (number, text)
    assert "FLAG" in text and "central" in text and "regressor" in text


def test_terminal_table_gives_empty_columns_width_to_the_names(monkeypatch):
    """A robot's parameter names are long (I__link_xx, armature__closedloop1_B): with every S
    from the regressor and none flagged, step_diff and flag are empty in every row, so the
    table leaves them out and the names keep their line at 80 columns."""
    import io

    monkeypatch.setenv("COLUMNS", "80")
    rows = [{"output": out, "unit": "N*m", "parameter": name, "y": 0.0134, "S": 0.25, "step_diff": math.nan,
             "route": "regressor", "flag": False}
            for out in ("peak_abs_F1", "mean_MCI") for name in ("c__base_link_x", "I__link3_zz")]
    buf = io.StringIO()
    print_table({"mechanism": "five_bar", "rows": rows, "step_tol": 1e-3}, file=buf)
    lines = buf.getvalue().splitlines()
    header = next(ln for ln in lines if ln.lstrip().startswith("output"))
    assert "step_diff" not in header and "flag" not in header, header
    assert sum("c__base_link_x" in ln for ln in lines) == 2 and sum("I__link3_zz" in ln for ln in lines) == 2
    assert "step_diff: none (every S from the regressor" in " ".join(lines)




@pytest.mark.parametrize("columns", [80, 50])
def test_terminal_table_states_the_tolerance(columns, monkeypatch):
    import io

    monkeypatch.setenv("COLUMNS", str(columns))
    buf = io.StringIO()
    print_table(RESULT, file=buf)
    text = buf.getvalue()
    assert max(len(ln) for ln in text.splitlines()) <= columns
    assert "step_diff or check_diff > 0.001" in " ".join(text.split())
    assert "Normalised sensitivities" in text and "stewart" in text


def test_terminal_says_why_s_is_zero_at_a_zero_parameter(monkeypatch):
    import io

    monkeypatch.setenv("COLUMNS", "80")
    rows = [{"output": "F1", "unit": "N*m", "parameter": name, "p": p, "y": 0.5, "dy_dp": 2.0, "S": 0.0 if p == 0
             else 2.0 * p / 0.5, "step_diff": math.nan, "route": "regressor", "flag": False}
            for name, p in (("c__link1_y", 0.0), ("m__link1", 0.3))]
    buf = io.StringIO()
    print_table({"mechanism": "five_bar", "rows": rows}, file=buf)
    text = " ".join(buf.getvalue().split())
    assert "S is 0 where the parameter is 0 (c__link1_y)" in text and "dy/dp is in --format csv" in text
    buf = io.StringIO()
    print_table({"mechanism": "five_bar", "rows": rows[1:]}, file=buf)
    assert "S is 0 where" not in buf.getvalue()
