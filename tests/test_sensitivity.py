"""pkm-xval sensitivity: exact regressor derivatives vs central differences of the full
reference rebuilt with params.replace(...), homogeneity identities, routes, CLI.

Tolerances: central differences with relative step h = 1e-4 have truncation error
~h^2 ~ 1e-8 and round-off ~1e-13 / h ~ 1e-9 relative for parameters of order one;
for the smallest parameters (I_l_zz ~ 0.03 kg m^2, whose effect is ~1e-4 of the
output) round-off grows to ~1e-6, so derivatives are compared with
rtol = 1e-5 relative to the largest derivative of that output group.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest

from compare import sensitivity as sens
from pinmodel import ReferenceModel

STATE = ([0.25, -0.15, 1.35], [0.2, 0.3, -0.1], [-0.8, 0.5, 0.4])  # r_A, v_A, vdot_A (SI)
TOL = 1e-5


def _perturbed(params, name, value):
    """params with one parameter changed, through params.replace (independent of with_param)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if name.startswith("I_") and name != "I_mi":
            base, k = name[:3], {"xx": 0, "yy": 1, "zz": 2}[name[4:]]
            I = np.array(getattr(params, base))
            I[k, k] = value
            return params.replace(**{base: I})
        return params.replace(**{name: value})


def _value(params, name):
    if name.startswith("I_") and name != "I_mi":
        return float(np.array(getattr(params, name[:3]))[{"xx": 0, "yy": 1, "zz": 2}[name[4:]],
                                                          {"xx": 0, "yy": 1, "zz": 2}[name[4:]]])
    return float(getattr(params, name))


@pytest.fixture(scope="module")
def derivs(ref):
    st = ref.state(*STATE)
    return sens.inertial_derivatives(ref, st)


@pytest.fixture(scope="module")
def central(params):
    """Central differences of F, M_CI, MCI of the rebuilt reference, every inertial parameter."""
    out = {}
    for name in sens.INERTIAL_PARAMS:
        p0 = _value(params, name)
        h = 1e-4 * p0
        res = []
        for v in (p0 + h, p0 - h):
            ref = ReferenceModel.from_params(_perturbed(params, name, v))
            st = ref.state(*STATE)
            red = ref.reduced(st)
            res.append((ref.inverse_dynamics(st).F, red.M_CI, red.MCI))
        out[name] = tuple((a - b) / (2 * h) for a, b in zip(res[0], res[1], strict=True))
    return out


def test_regressor_driving_force_derivatives_equal_central_differences(derivs, central):
    dF = derivs["dF"]
    scale = np.abs(np.array([central[n][0] for n in sens.INERTIAL_PARAMS])).max()
    for k, name in enumerate(sens.INERTIAL_PARAMS):
        err = np.abs(dF[:, k] - central[name][0]).max()
        bound = TOL * max(np.abs(central[name][0]).max(), 1e-6 * scale)
        assert err <= bound, (name, dF[:, k], central[name][0])


def test_regressor_mci_derivatives_equal_central_differences(derivs, central):
    for k, name in enumerate(sens.INERTIAL_PARAMS):
        cd_M, cd_mci = central[name][1], central[name][2]
        assert np.abs(derivs["dM_CI"][:, :, k] - cd_M).max() <= TOL * np.abs(cd_M).max() + 1e-12, name
        assert np.abs(derivs["dMCI"][:, k] - cd_mci).max() <= TOL * np.abs(cd_mci).max() + 1e-14, name


def test_regressor_reproduces_the_tree_torques(ref):
    """Y(q, qdot, qddot) D phi + armature qddot = RNEA: the parameter map is complete."""
    import pinocchio as pin

    st = ref.state(*STATE)
    model, data = ref.model.model, ref.model.data
    D = sens.pi_map(ref)
    phi = np.array([sens.param_value(ref.params, n) for n in sens.MASS_PARAMS + sens.INERTIA_PARAMS])
    Y = pin.computeJointTorqueRegressor(model, data, st.q, st.qdot, st.qddot)
    tau = pin.rnea(model, data, st.q, st.qdot, st.qddot)
    M_s = (2 * math.pi / ref.params.p) ** 2 * ref.params.I_mi
    arm = np.zeros(model.nv)
    arm[ref.model.act_v] = M_s * st.qddot[ref.model.act_v]
    assert np.allclose(Y @ D @ phi + arm, tau, rtol=0, atol=1e-9 * np.abs(tau).max())


@pytest.fixture(scope="module")
def small_table(params):
    setup = sens.Setup(circle_samples=12, grid_step=0.4, grid_extent=0.8)
    return sens.sensitivity_table(params, setup, names=sens.INERTIAL_PARAMS + ("p", "b"), check=False)


def _S(table, out, par):
    return next(r for r in table["rows"] if r["output"] == out and r["parameter"] == par)


def test_homogeneity_of_the_inertial_sensitivities(small_table):
    """F and M_CI are linear and homogeneous in all inertial parameters together (Euler:
    the sensitivities sum to 1); MCI is a ratio of M_CI entries (they sum to 0)."""
    for out in sens.OUTPUT_NAMES:
        total = sum(_S(small_table, out, n)["S"] for n in sens.INERTIAL_PARAMS)
        expected = 0.0 if "MCI" in out else 1.0
        assert total == pytest.approx(expected, abs=1e-8), out


def test_screw_lead_and_rotor_inertia_act_through_M_s_only(small_table):
    """p enters only through M_s = (2 pi / p)^2 I_mi, so S_p = -2 S_Imi for every output:
    a check of the central-difference route (p) against the regressor route (I_mi)."""
    for out in sens.OUTPUT_NAMES:
        s_p, s_i = _S(small_table, out, "p"), _S(small_table, out, "I_mi")
        assert s_p["route"] == "central-difference" and s_i["route"].startswith("regressor")
        assert s_p["S"] == pytest.approx(-2.0 * s_i["S"], rel=1e-5, abs=1e-8), out
        assert s_p["step_diff"] < 1e-3 and not s_p["flag"]


def test_rows(small_table):
    rows = small_table["rows"]
    assert len(rows) == len(sens.OUTPUT_NAMES) * (len(sens.INERTIAL_PARAMS) + 2)
    assert {(r["output"], r["parameter"]) for r in rows} == {
        (o, p) for o in sens.OUTPUT_NAMES for p in sens.INERTIAL_PARAMS + ("p", "b")}
    b = _S(small_table, "Mci_11", "b")
    assert math.isfinite(b["S_h1"]) and math.isfinite(b["step_diff"])


def test_default_pose_is_the_circle_at_t0():
    """Eq. (31) at t = 0: r = (0.3, 0, 1.3) m, v = (0, 0.3 w, 0), a = (-0.3 w^2, 0, 0), w = 0.4 pi."""
    w = 0.4 * math.pi
    d = sens.Setup()
    assert np.allclose(d.pose, [0.3, 0.0, 1.3], rtol=0, atol=1e-15)
    assert np.allclose(d.vel, [0.0, 0.3 * w, 0.0], rtol=0, atol=1e-15)
    assert np.allclose(d.acc, [-0.3 * w * w, 0.0, 0.0], rtol=0, atol=1e-15)
    r, v, a = sens.Setup(circle_samples=1).circle()  # one sample: t = 0 only
    assert r.shape == v.shape == a.shape == (1, 3)
    assert np.allclose(r[0], d.pose, rtol=0, atol=1e-15) and np.allclose(a[0], d.acc, rtol=0, atol=1e-15)
    r, _, _ = sens.Setup(circle_samples=4).circle()  # t_k = 5 k / 4 s: quarter turns
    assert np.allclose(r[:, :2], [[0.3, 0], [0, 0.3], [-0.3, 0], [0, -0.3]], rtol=0, atol=1e-15)


def test_friction_evaluates_the_nominal_outputs_once_and_says_so_in_the_plot(params, monkeypatch, tmp_path):
    setup = sens.Setup(circle_samples=6, grid_step=0.5, grid_extent=0.5, friction=True)
    calls = []
    real = sens.evaluate

    def counting(p, *args, **kwargs):
        calls.append(p == params)
        return real(p, *args, **kwargs)

    monkeypatch.setattr(sens, "evaluate", counting)
    t = sens.sensitivity_table(params, setup, names=("m", "a"))
    # nominal once, then 2 parameters x 2 relative steps x (+h, -h)
    assert calls.count(True) == 1 and len(calls) == 1 + 2 * 2 * 2
    assert all(math.isfinite(r["S"]) for r in t["rows"])
    title = sens.tornado_plot(t, tmp_path / "f.png", top=2)
    assert "regressor" not in title and "blue inertial (central differences)" in title and "friction" in title
    # without friction the inertial bars come from the regressor
    t0 = sens.sensitivity_table(params, dataclasses.replace(setup, friction=False), names=("m", "a"))
    title0 = sens.tornado_plot(t0, tmp_path / "n.png", top=2)
    assert "blue inertial (regressor)" in title0 and "orange geometric (central differences)" in title0


def test_check_option_compares_the_routes(params):
    setup = sens.Setup(circle_samples=8, grid_step=0.5, grid_extent=0.5)
    t = sens.sensitivity_table(params, setup, names=("m_c", "I_m_zz"), check=True)
    for r in t["rows"]:
        assert math.isfinite(r["check_S"]) and r["check_diff"] < 1e-4 and not r["flag"], r


def test_cli_writes_table_and_plot(tmp_path, capsys):
    base = ["--circle-samples", "6", "--grid-step", "0.5", "--grid-extent", "0.5", "--only", "m_l,a",
            "--quiet"]
    j, c, m, png = (tmp_path / n for n in ("s.json", "s.csv", "s.md", "s.png"))
    assert sens.sensitivity_main(base + ["--out", str(j), "--plot", str(png)]) == 0
    doc = json.loads(j.read_text())
    assert {r["parameter"] for r in doc["rows"]} == {"m_l", "a"}
    assert len(doc["rows"]) == 2 * len(sens.OUTPUT_NAMES)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sens.sensitivity_main(base + ["--out", str(c)]) == 0
    lines = c.read_text().splitlines()
    assert lines[0].startswith("output,unit,parameter") and len(lines) == 1 + 2 * len(sens.OUTPUT_NAMES)
    assert sens.sensitivity_main(base + ["--format", "md", "--out", str(m)]) == 0
    assert "| output |" in m.read_text()


@pytest.mark.parametrize("argv, fragment", [
    (["--only", "m_l,warp"], "unknown parameter"),
    (["--rel-steps", "1e-4", "1e-3", "--only", "a"], "--rel-steps"),
    (["--pose", "0", "0", "3", "--only", "m"], "--pose"),
    (["--circle-samples", "0"], "--circle-samples"),
    (["--grid-step", "-1"], "--grid-step"),
    (["--format", "xml"], "invalid choice"),
    (["--params", "/nonexistent/p.toml"], "cannot read"),
])
def test_bad_arguments_exit_2(argv, fragment, capsys):
    code = sens.sensitivity_main(argv + ["--circle-samples", "4", "--grid-step", "0.5", "--quiet"]
                                 if "--circle-samples" not in argv and "--grid-step" not in argv else argv)
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("option", ["--out", "--plot"])
def test_cli_never_overwrites_an_existing_file(tmp_path, option, capsys):
    target = tmp_path / ("s.json" if option == "--out" else "s.png")
    target.write_bytes(b"user data")
    argv = ["--circle-samples", "6", "--grid-step", "0.5", "--grid-extent", "0.5", "--only", "m_l", "--quiet",
            option, str(target)]
    assert sens.sensitivity_main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "exists" in err and option in err
    assert target.read_bytes() == b"user data"


# --------------------------------------------------------------- other mechanisms (stewart)
STEWART = ["--mechanism", "stewart", "--circle-samples", "4", "--quiet"]


def _one_line_error(argv, capsys, *fragments):
    code = sens.sensitivity_main(argv)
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
    assert sens.sensitivity_main(argv) == 0, capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert doc["rel_steps"] == [2e-3, 2e-4] and doc["step_tol"] == 1e-2
    rows = {(r["output"], r["parameter"]): r for r in doc["rows"]}
    assert rows[("F1", "m_rod")]["route"] == "regressor" and rows[("F1", "m_rod")]["check_diff"] < 1e-6
    cd = rows[("F1", "screw_lead")]
    assert cd["route"] == "central-difference" and cd["step_diff"] < 1e-3 and cd["check_diff"] is None
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _stewart_params_file(tmp_path, **values):
    from pathlib import Path

    text = (Path(sens.__file__).parents[1] / "urdf" / "stewart" / "data" / "default.toml").read_text()
    lines = [next((f"{k} = {v}" for k, v in values.items() if ln.split("=")[0].strip() == k), ln)
             for ln in text.splitlines()]
    path = tmp_path / "p.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_stewart_rotor_inertia_at_its_bound_zero(tmp_path, capsys):
    """rotor_inertia = 0 (valid, >= 0): no step below 0, still the exact route. F and M_CI
    are linear in it, so dy/dp at 0 equals dy/dp at the default 1e-4 kg m^2."""
    argv = STEWART + ["--only", "rotor_inertia,screw_lead", "--format", "json"]
    assert sens.sensitivity_main(argv + ["--params", _stewart_params_file(tmp_path, rotor_inertia_kg_m2="0.0")]) == 0
    cap = capsys.readouterr()
    assert "-0.0001" not in cap.err and "must be" not in cap.err
    zero = {(r["output"], r["parameter"]): r for r in json.loads(cap.out)["rows"]}
    assert sens.sensitivity_main(argv) == 0
    nominal = {(r["output"], r["parameter"]): r for r in json.loads(capsys.readouterr().out)["rows"]}
    for (out, par), r in zero.items():
        if par != "rotor_inertia":
            continue
        assert r["p"] == 0.0 and r["route"] == "regressor" and r["S"] == 0.0, r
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
    assert sens.sensitivity_main(argv) == 0, capsys.readouterr().err
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert {r["route"] for r in rows} == {"forward-difference"}
    assert all(r["S"] is not None and math.isfinite(r["S"]) for r in rows if r["y"] != 0)
    assert all(r["step_diff"] < 1e-2 for r in rows if r["step_diff"] is not None)


@pytest.mark.parametrize("rotor_inertia", [None, 0.0])
def test_stewart_backends_give_the_same_table(tmp_path, capsys, rotor_inertia):
    """--backend compiled (the default) and python: the same routes, and outputs and
    sensitivities within what the outputs' rounding explains
    (compare.generic_sensitivity.disagreements); at a rotor inertia of 0 too."""
    from compare import generic_sensitivity as gs

    extra = [] if rotor_inertia is None else [
        "--params", _stewart_params_file(tmp_path, rotor_inertia_kg_m2=rotor_inertia)]
    tables = {}
    for backend in ("compiled", "python"):
        out = tmp_path / f"{backend}.json"
        argv = STEWART + extra + ["--only", "m_rod,screw_lead,base_radius,home_height", "--check",
                                  "--backend", backend, "--out", str(out)]
        assert sens.sensitivity_main(argv) == 0, capsys.readouterr().err
        tables[backend] = json.loads(out.read_text(), parse_constant=float)
    c, p = tables["compiled"], tables["python"]
    assert c["backend"] == "compiled" and p["backend"] == "python"
    assert {r["route"] for r in c["rows"]} >= {"regressor", "central-difference"}
    for t in (c, p):  # JSON null: no value
        for r in t["rows"]:
            for key in ("S", "check_S", "S_h1", "y"):
                r[key] = float("nan") if r[key] is None else r[key]
    assert not gs.disagreements(c, p)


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
    sens.print_table({"mechanism": "stewart", "rows": rows}, file=buf)
    text = buf.getvalue()
    assert max(len(ln) for ln in text.splitlines()) <= columns
    for number in ("183", "-5.93e-13", "0.0023", "-0.103", "0.18"):
        assert number in text, (number, text)
    assert "FLAG" in text and "central" in text and "regressor" in text


@pytest.mark.parametrize("plot, fragment", [("t.xyz", "format 'xyz' not supported"),
                                            ("o.md", "--out and --plot name the same file")])
def test_plot_target_refused_before_the_run(tmp_path, capsys, monkeypatch, plot, fragment):
    monkeypatch.setattr(sens, "sensitivity_table", lambda *a, **k: pytest.fail("ran before refusing"))
    monkeypatch.chdir(tmp_path)
    _one_line_error(STEWART + ["--only", "m_rod", "--out", "o.md", "--plot", plot], capsys, fragment)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("exc, code", [(KeyboardInterrupt, 130), (ValueError, 2)])
def test_a_failed_or_interrupted_plot_leaves_no_table(tmp_path, capsys, monkeypatch, exc, code):
    def boom(*a, **k):
        raise exc("in the plot")

    monkeypatch.setattr(sens, "tornado_plot", boom)
    out, png = tmp_path / "t.md", tmp_path / "t.png"
    assert sens.sensitivity_main(STEWART + ["--only", "m_rod", "--out", str(out), "--plot", str(png)]) == code
    assert not out.exists() and not png.exists()
    (tmp_path / "mine.md").write_text("not ours")  # an existing file is still never touched
    assert sens.sensitivity_main(STEWART + ["--only", "m_rod", "--out", str(tmp_path / "mine.md")]) == 2
    assert (tmp_path / "mine.md").read_text() == "not ours"


def test_top_beyond_the_parameters_is_the_parameters(tmp_path, capsys):
    png = tmp_path / "t.png"
    assert sens.sensitivity_main(STEWART + ["--only", "m_rod,screw_lead", "--top", "100000", "--plot", str(png),
                                            "--format", "csv"]) == 0
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("option", ["--out", "--plot"])
def test_an_empty_target_name_is_refused(option, capsys):
    _one_line_error(STEWART + ["--only", "m_rod", option, ""], capsys, f"{option} '': empty file name")


def test_out_dash_is_standard_output(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert sens.sensitivity_main(STEWART + ["--only", "m_rod", "--out", "-", "--format", "csv"]) == 0
    assert capsys.readouterr().out.startswith("output,parameter,")
    assert not list(tmp_path.iterdir())
