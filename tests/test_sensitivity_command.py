"""compare.sensitivity.command: ``pkm-xval sensitivity`` from the command line, for the
paper's mechanism and another (stewart): the files written, the options each declares
and refuses, bad input in one line with exit 2, files never overwritten."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from compare.sensitivity import command as cmd
from compare.sensitivity import disagreements, sensitivity_main
from compare.sensitivity.routes import regressor_route

N_PAPER_OUTPUTS = 16  # 3 peak forces, 3 + 1 mean MCI, 6 M_CI entries, 3 forces


def test_cli_writes_table_and_plot(tmp_path, capsys):
    base = ["--circle-samples", "6", "--grid-step", "0.5", "--grid-extent", "0.5", "--only", "m_l,a",
            "--quiet"]
    j, c, m, png = (tmp_path / n for n in ("s.json", "s.csv", "s.md", "s.png"))
    assert sensitivity_main(base + ["--out", str(j), "--plot", str(png)]) == 0
    doc = json.loads(j.read_text())
    assert {r["parameter"] for r in doc["rows"]} == {"m_l", "a"}
    assert len(doc["rows"]) == 2 * N_PAPER_OUTPUTS
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sensitivity_main(base + ["--out", str(c)]) == 0
    lines = c.read_text().splitlines()
    assert lines[0].startswith("output,unit,parameter") and len(lines) == 1 + 2 * N_PAPER_OUTPUTS
    assert sensitivity_main(base + ["--format", "md", "--out", str(m)]) == 0
    assert "| output |" in m.read_text()


@pytest.mark.parametrize("argv, fragment", [
    (["--only", "m_l,warp"], "unknown parameter"),
    (["--rel-steps", "1e-4", "1e-3", "--only", "a"], "--rel-steps"),
    (["--pose", "0", "0", "3", "--only", "m"], "--pose"),
    (["--circle-samples", "0"], "--circle-samples"),
    (["--grid-step", "-1"], "--grid-step"),
    (["--grid-step", "1e-9", "--only", "m"], "2e+09 x 2e+09 grid points, at most 1000000"),
    (["--grid-extent", "1e300", "--only", "m"], "at most 1000000"),
    (["--format", "xml"], "invalid choice"),
    (["--params", "/nonexistent/p.toml"], "cannot read"),
])
def test_bad_arguments_exit_2(argv, fragment, capsys):
    code = sensitivity_main(argv + ["--circle-samples", "4", "--grid-step", "0.5", "--quiet"]
                                 if "--circle-samples" not in argv and "--grid-step" not in argv else argv)
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("option", ["--out", "--plot"])
def test_cli_never_overwrites_an_existing_file(tmp_path, option, capsys):
    target = tmp_path / ("s.json" if option == "--out" else "s.png")
    target.write_bytes(b"user data")
    argv = ["--circle-samples", "6", "--grid-step", "0.5", "--grid-extent", "0.5", "--only", "m_l", "--quiet",
            option, str(target)]
    assert sensitivity_main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "exists" in err and option in err
    assert target.read_bytes() == b"user data"


# --------------------------------------------------------------- other mechanisms (stewart)
STEWART = ["--mechanism", "stewart", "--circle-samples", "4", "--quiet"]


def _one_line_error(argv, capsys, *fragments):
    code = sensitivity_main(argv)
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for f in fragments:
        assert f in err, (f, err)
    return err


@pytest.mark.parametrize("extra, option", [
    (["--pose", "5", "5", "5"], "--pose"), (["--vel", "0", "0", "0"], "--vel"), (["--acc", "0", "0", "0"], "--acc"),
    (["--grid-step", "0"], "--grid-step"), (["--grid-extent", "1"], "--grid-extent"), (["--plane-z", "1"], "--plane-z"),
    (["--friction"], "--friction"),
])
def test_stewart_refuses_options_only_3ups_up_implements(extra, option, capsys):
    err = _one_line_error(STEWART + ["--only", "m_rod"] + extra, capsys,
                          f"--mechanism stewart does not support {option}", "it supports --params")
    assert "--rel-steps" in err and "--plot" in err  # what it does support


@pytest.mark.parametrize("extra, fragment", [
    (["--rel-steps", "0", "0"], "--rel-steps 0 0: need 0 < H2 < H1 < 0.5"),
    (["--rel-steps", "nan", "1e-4"], "--rel-steps nan 0.0001: need 0 < H2 < H1 < 0.5"),
    (["--step-tol", "-1"], "--step-tol -1: must be > 0"),
    (["--top", "0"], "--top 0: must be >= 1"),
    (["--circle-samples", "0"], "--circle-samples 0: must be >= 1"),
    (["--circle-samples", "1000001"], "--circle-samples 1000001: at most 1000000"),
])
@pytest.mark.parametrize("mechanism", [["--mechanism", "stewart"], []])
def test_shared_options_are_validated_alike_for_every_mechanism(mechanism, extra, fragment, capsys):
    _one_line_error(mechanism + ["--only", "m_rod" if mechanism else "m_l", "--quiet"] + extra, capsys, fragment)


@pytest.mark.parametrize("argv, name", [
    (STEWART + ["--only", "m_rod,m_rod"], "m_rod"),
    (STEWART + ["--only", "m_rod, rod_com ,m_rod"], "m_rod"),
    (["--only", "m_l,m_l", "--circle-samples", "4", "--quiet"], "m_l"),
])
def test_a_parameter_listed_twice_is_refused(argv, name, capsys):
    _one_line_error(argv, capsys, f"{name} is listed twice")


def test_stewart_check_rel_steps_and_plot(tmp_path, capsys):
    out, png = tmp_path / "s.json", tmp_path / "s.png"
    argv = STEWART + ["--only", "m_rod,screw_lead", "--check", "--rel-steps", "2e-3", "2e-4", "--step-tol", "1e-2",
                      "--out", str(out), "--plot", str(png), "--top", "2"]
    assert sensitivity_main(argv) == 0, capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert doc["rel_steps"] == [2e-3, 2e-4] and doc["step_tol"] == 1e-2
    rows = {(r["output"], r["parameter"]): r for r in doc["rows"]}
    assert rows[("F1", "m_rod")]["route"] == "regressor" and rows[("F1", "m_rod")]["check_diff"] < 1e-6
    cd = rows[("F1", "screw_lead")]
    assert cd["route"] == "central-difference" and cd["step_diff"] < 1e-3 and cd["check_diff"] is None
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _stewart_params_file(tmp_path, **values):
    text = (Path(cmd.__file__).parents[2] / "urdf" / "stewart" / "data" / "default.toml").read_text()
    lines = [next((f"{k} = {v}" for k, v in values.items() if ln.split("=")[0].strip() == k), ln)
             for ln in text.splitlines()]
    path = tmp_path / "p.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_stewart_rotor_inertia_at_its_bound_zero(tmp_path, capsys):
    """rotor_inertia = 0 (valid, >= 0): no step below 0, still the exact route. F and M_CI
    are linear in it, so dy/dp at 0 equals dy/dp at the default 1e-4 kg m^2."""
    argv = STEWART + ["--only", "rotor_inertia,screw_lead", "--format", "json"]
    assert sensitivity_main(argv + ["--params", _stewart_params_file(tmp_path, rotor_inertia_kg_m2="0.0")]) == 0
    cap = capsys.readouterr()
    assert "-0.0001" not in cap.err and "must be" not in cap.err
    zero = {(r["output"], r["parameter"]): r for r in json.loads(cap.out)["rows"]}
    assert sensitivity_main(argv) == 0
    nominal = {(r["output"], r["parameter"]): r for r in json.loads(capsys.readouterr().out)["rows"]}
    for (out, par), r in zero.items():
        if par != "rotor_inertia":
            continue
        assert r["p"] == 0.0 and r["route"] == regressor_route(out) and r["S"] == 0.0, r
        if out.startswith(("F", "Mci")):
            ref = nominal[(out, par)]["dy_dp"]
            group = max(abs(v["dy_dp"]) for (o, q), v in nominal.items() if q == par and o[0] == out[0])
            assert r["dy_dp"] == pytest.approx(ref, rel=1e-9, abs=1e-12 * group), out
    # nothing depends on the lead once the rotor has no inertia
    assert all(r["dy_dp"] == 0.0 for (_, par), r in zero.items() if par == "screw_lead")


def test_stewart_geometric_parameter_at_its_bound(tmp_path, capsys):
    """l_min = rod_length (its lower bound, rod_length <= l_min): the forward difference,
    said in the route (a kinematic parameter: no regressor)."""
    argv = STEWART + ["--only", "l_min", "--format", "json",
                      "--params", _stewart_params_file(tmp_path, rod_length_m="0.65")]
    assert sensitivity_main(argv) == 0, capsys.readouterr().err
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert {r["route"] for r in rows} == {"forward-difference"}
    assert all(r["S"] is not None and math.isfinite(r["S"]) for r in rows if r["y"] != 0)
    assert all(r["step_diff"] < 1e-2 for r in rows if r["step_diff"] is not None)


@pytest.mark.parametrize("rotor_inertia", [None, 0.0])
def test_stewart_backends_give_the_same_table(tmp_path, capsys, rotor_inertia):
    """--backend compiled (the default) and python: the same routes, and outputs and
    sensitivities within what the outputs' rounding explains
    (compare.sensitivity.disagreements); at a rotor inertia of 0 too."""
    extra = [] if rotor_inertia is None else [
        "--params", _stewart_params_file(tmp_path, rotor_inertia_kg_m2=rotor_inertia)]
    tables = {}
    for backend in ("compiled", "python"):
        out = tmp_path / f"{backend}.json"
        argv = STEWART + extra + ["--only", "m_rod,screw_lead,base_radius,home_height", "--check",
                                  "--backend", backend, "--out", str(out)]
        assert sensitivity_main(argv) == 0, capsys.readouterr().err
        tables[backend] = json.loads(out.read_text(), parse_constant=float)
    c, p = tables["compiled"], tables["python"]
    assert c["backend"] == "compiled" and p["backend"] == "python"
    assert {r["route"] for r in c["rows"]} >= {"regressor", "central-difference"}
    for t in (c, p):  # JSON null: no value
        for r in t["rows"]:
            for key in ("S", "check_S", "S_h1", "y"):
                r[key] = float("nan") if r[key] is None else r[key]
    assert not disagreements(c, p)


@pytest.mark.parametrize("plot, fragment", [("t.xyz", "format 'xyz' not supported"),
                                            ("o.md", "--out and --plot name the same file")])
def test_plot_target_refused_before_the_run(tmp_path, capsys, monkeypatch, plot, fragment):
    monkeypatch.setattr(cmd, "sensitivity_table", lambda *a, **k: pytest.fail("ran before refusing"))
    monkeypatch.chdir(tmp_path)
    _one_line_error(STEWART + ["--only", "m_rod", "--out", "o.md", "--plot", plot], capsys, fragment)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("exc, code", [(KeyboardInterrupt, 130), (ValueError, 2)])
def test_a_failed_or_interrupted_plot_leaves_no_table(tmp_path, capsys, monkeypatch, exc, code):
    def boom(*a, **k):
        raise exc("in the plot")

    monkeypatch.setattr(cmd, "tornado_plot", boom)
    out, png = tmp_path / "t.md", tmp_path / "t.png"
    assert sensitivity_main(STEWART + ["--only", "m_rod", "--out", str(out), "--plot", str(png)]) == code
    assert not out.exists() and not png.exists()
    (tmp_path / "mine.md").write_text("not ours")  # an existing file is still never touched
    assert sensitivity_main(STEWART + ["--only", "m_rod", "--out", str(tmp_path / "mine.md")]) == 2
    assert (tmp_path / "mine.md").read_text() == "not ours"


def test_top_beyond_the_parameters_is_the_parameters(tmp_path, capsys):
    png = tmp_path / "t.png"
    assert sensitivity_main(STEWART + ["--only", "m_rod,screw_lead", "--top", "100000", "--plot", str(png),
                                            "--format", "csv"]) == 0
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("option", ["--out", "--plot"])
def test_an_empty_target_name_is_refused(option, capsys):
    _one_line_error(STEWART + ["--only", "m_rod", option, ""], capsys, f"{option} '': empty file name")


def test_out_dash_is_standard_output(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert sensitivity_main(STEWART + ["--only", "m_rod", "--out", "-", "--format", "csv"]) == 0
    assert capsys.readouterr().out.startswith("output,unit,parameter,")
    assert not list(tmp_path.iterdir())


def test_declared_options_are_in_the_help_with_who_declares_them(capsys):
    assert sensitivity_main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for flag in ("--pose", "--vel", "--acc", "--plane-z", "--grid-step", "--grid-extent", "--friction"):
        assert flag in text, flag
    assert "3ups_up only" in text


def test_a_robot_refuses_the_paper_options_naming_what_it_has(capsys):
    robot = str(Path(__file__).parent / "data" / "robots" / "mjcf_fourbar" / "fourbar.xml")
    err = _one_line_error(["--robot", robot, "--plane-z", "1.3", "--quiet"], capsys, "does not support --plane-z",
                          "(only 3ups_up does)", "it supports --params, --only, --circle-samples")
    assert "--pose" not in err.split("it supports")[1]


def test_one_document_form_for_every_mechanism(tmp_path, capsys):
    """The same top-level keys, row keys, setup keys and output entries for the paper and stewart."""
    docs = {}
    for name, extra in (("3ups_up", ["--grid-step", "0.5"]), ("stewart", [])):
        out = tmp_path / f"{name}.json"
        assert sensitivity_main(["--mechanism", name, "--only", "m_rod" if name == "stewart" else "m_l",
                                 "--circle-samples", "4", "--quiet", "--out", str(out)] + extra) == 0
        docs[name] = json.loads(out.read_text())
    a, b = docs["3ups_up"], docs["stewart"]
    assert set(a) == set(b) and set(a["setup"]) == set(b["setup"])
    assert set(a["rows"][0]) == set(b["rows"][0]) and set(a["outputs"][0]) == set(b["outputs"][0])
    assert a["mechanism"] == "3ups_up" and b["outputs"][0]["unit"] == "N"


def test_a_robot_with_idle_dofs_is_refused_in_one_line_naming_them(capsys):
    """The routes solve the square [S^T J_c^T] [F; lambda] = tau; an idle spin makes it
    rectangular, so the command says so instead of failing on a shape (it did)."""
    from pathlib import Path

    rssr = Path(__file__).parent / "data" / "robots" / "mjcf_rssr" / "rssr.xml"
    from compare.cli import main

    assert main(["sensitivity", "--robot", str(rssr)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "1 idle DOF (rates coupler_ball__rz_dot)" in err and "not supported yet" in err
