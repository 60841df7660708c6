"""Stewart check building blocks: study states, error table, figures, command line."""

import numpy as np
import pytest
import stewart_cases as sc

from compare.mechanisms.stewart.studies import (
    in_workspace,
    main,
    random_states,
    slice_states,
    term_errors,
    trajectory_at,
    trajectory_states,
)
from pinmodel.stewart import StewartReference
from urdf.errors import WorkspaceError
from urdf.stewart import default_stewart_params


@pytest.fixture(scope="module")
def p():
    return default_stewart_params()


def test_trajectory_rates_are_the_time_derivatives(p):
    t, x, xd, xdd = trajectory_states(p, 50)
    assert t[-1] < 2.0 and np.allclose(np.diff(t), 2.0 / 50)
    h = 1e-4
    for k in (0, 17, 33):
        assert np.abs(sc.d_dt(lambda s, k=k: trajectory_at(p, t[k] + s)[0][0], h) - xd[k]).max() < 1e-10
        assert np.abs(sc.d_dt(lambda s, k=k: trajectory_at(p, t[k] + s)[1][0], h) - xdd[k]).max() < 1e-9
    # one period: the path closes on itself
    assert np.abs(trajectory_at(p, 2.0)[0][0] - x[0]).max() < 1e-15


def test_states_lie_in_the_reference_workspace(p):
    ref = StewartReference.from_params(p)
    _, x, _, _ = trajectory_states(p, 40)
    xr, _, _ = random_states(p, 20, seed=4)
    for xk in np.vstack([x[::8], xr[::4]]):
        ref.state(xk)  # raises WorkspaceError outside
    a, b = random_states(p, 5, seed=4), random_states(p, 5, seed=4)
    assert all(np.array_equal(u, v) for u, v in zip(a, b, strict=True))


def test_slice_mask_matches_the_reference_limits(p):
    sl = slice_states(p, step=0.05)
    ref = StewartReference.from_params(p)
    assert sl.x.shape[0] == int(sl.mask.sum()) and np.all(sl.x[:, 2] == p.home_height)
    inside = np.argwhere(sl.mask)
    outside = np.argwhere(~sl.mask)
    for i, j in inside[:: max(1, len(inside) // 6)]:
        ref.state([sl.X[i, j], sl.Y[i, j], p.home_height, 0, 0, 0])
    for i, j in outside[:: max(1, len(outside) // 6)]:
        with pytest.raises(WorkspaceError):
            ref.state([sl.X[i, j], sl.Y[i, j], p.home_height, 0, 0, 0])
    m = sl.to_map(np.arange(len(sl.x), dtype=float))
    assert np.isnan(m[~sl.mask]).all() and np.array_equal(m[sl.mask], np.arange(len(sl.x)))
    assert in_workspace(p, sl.x).all()


def test_term_errors_definition():
    ref = {"F": np.array([[1.0, -4.0, 0, 0, 0, 0], [2.0, 0, 0, 0, 0, 0]])}
    var = {"F": ref["F"] + np.array([[0.0, 0.2, 0, 0, 0, 0], [0.5, 0, 0, 0, 0, 0]])}
    (row,) = term_errors(var, ref)
    assert row["term"] == "F" and row["peak_state"] == 1
    assert row["max_abs_err"] == pytest.approx(0.5) and row["max_rel_err"] == pytest.approx(0.5 / 4.0)


def test_command_line(tmp_path, capsys):
    keep = tmp_path / "notes.txt"
    keep.write_text("not ours")
    assert main(["--samples", "20", "--random", "5", "--step", "0.1", "--figures", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "exact" in out and "massless_legs" in out
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted(
        ["notes.txt", "stewart_F_slice.png", "stewart_F_trajectory.png", "stewart_MCI_slice.png",
         "stewart_MCI_trajectory.png"])
    assert keep.read_text() == "not ours"
    assert main(["--params", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: cannot read parameter file") and err.count("\n") == 1
    assert main(["--random", "-1"]) == 2
    assert main(["--samples", "x"]) == 2
    err = capsys.readouterr().err
    assert "--samples" in err and err.count("\n") == 2  # one line each for --random and --samples


@pytest.mark.parametrize("backend, unused", [("compiled", "evaluate"), ("python", "evaluate_compiled")])
def test_check_figures_use_the_runs_backend(tmp_path, monkeypatch, backend, unused):
    """check --mechanism stewart --backend B: the home-height slice of the figures is
    evaluated by backend B too (the other path would raise here)."""
    from compare.check import run_mechanism
    from compare.mechanisms import get

    def refuse(*a, **k):
        raise AssertionError(f"StewartReference.{unused} called with --backend {backend}")

    monkeypatch.setattr(StewartReference, unused, refuse)
    mech = get("stewart")
    doc = run_mechanism(mech, mech.default_params(), samples=8, random_n=0, out_dir=tmp_path, backend=backend)
    assert doc["reference_backend"] == backend
    assert {p.stem for p in tmp_path.glob("*.png")} >= {"stewart_F_slice", "stewart_MCI_slice"}


# ------------------------------------------------------------------ overflow is bad input
_POSE = ["--pose", "0", "0", "0.8", "0", "0", "0"]
_V200 = ["--velocity", "1e200", "0", "0", "0", "0", "0"]
_V160 = ["--velocity", "1e160", "0", "0", "0", "0", "0"]
_A307 = ["--acceleration"] + ["1e307"] * 6


@pytest.mark.parametrize("json_flag", [[], ["--json"]], ids=["text", "json"])
@pytest.mark.parametrize(("extra", "who"), [
    (_V200, "--velocity 1e+200 0 0 0 0 0 (m/s, rad/s): "),
    (_V160 + ["--model", "exact"], "--velocity 1e+160 0 0 0 0 0 (m/s, rad/s): "),
    (_V160 + ["--model", "massless_legs"], "--velocity 1e+160 0 0 0 0 0 (m/s, rad/s): "),
    (_V160 + ["--backend", "python"], "--velocity 1e+160 0 0 0 0 0 (m/s, rad/s): "),
    (_A307, "--acceleration 1e+307 1e+307 1e+307 1e+307 1e+307 1e+307 (m/s^2, rad/s^2): "),
    (_A307 + ["--model", "massless_legs"], "--acceleration 1e+307"),
    (_V160 + _A307 + ["--backend", "python"], "--velocity 1e+160 0 0 0 0 0 (m/s, rad/s) with --acceleration 1e+307"),
], ids=["reference", "exact", "massless_legs", "python", "acceleration", "massless_acceleration", "both"])
def test_inverse_overflow_is_one_line_of_bad_input(capsys, extra, who, json_flag):
    """Results beyond double precision are refused before anything is printed (exit 2), never
    printed as NaN or null, never an internal error; the line names the input that causes it."""
    from compare.cli import main

    rc = main(["inverse", "--mechanism", "stewart", *_POSE, *extra, *json_flag])
    out, err = capsys.readouterr()
    assert rc == 2
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("pkm-xval inverse: error: ")
    assert who in err
    assert "the results overflow (" in err and "tau" in err and err.rstrip().endswith("give smaller values")
    assert "internal error" not in err and "nan" not in err.lower() and "null" not in err


def test_inverse_overflowing_parameters_are_refused_by_their_bounds(capsys, tmp_path):
    from compare.cli import main
    from urdf.stewart import DEFAULT_STEWART_FILE

    path = tmp_path / "g.toml"
    path.write_text(DEFAULT_STEWART_FILE.read_text().replace("[0.0, 0.0, -9.81]", "[0, 0, -1e308]"))
    for flag in ([], ["--json"]):
        assert main(["inverse", "--mechanism", "stewart", *_POSE, "--params", str(path), *flag]) == 2
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1
        assert "gravity = [0.0, 0.0, -1e+308] m/s^2: every component must lie in [-1000, 1000] m/s^2" in err


def test_an_overflowing_state_of_a_batch_is_named_by_its_index(p):
    from compare.mechanisms.stewart import MECHANISM
    from urdf.errors import NonFiniteResultError

    x = np.tile(p.home_pose, (3, 1))
    xd = np.zeros((3, 6))
    xd[1, 0] = 1e200
    for run in (lambda: MECHANISM.evaluate("exact", p, x, xd, np.zeros((3, 6))),
                lambda: MECHANISM.reference_batch(p, x, xd, np.zeros((3, 6)))):
        with np.errstate(all="ignore"), pytest.raises(
                NonFiniteResultError, match=r"^state 1: --velocity 1e\+200 0 0 0 0 0 \(m/s, rad/s\): the results "):
            run()
    # finite results pass through unchanged
    b = MECHANISM.evaluate("exact", p, x, np.zeros((3, 6)), np.zeros((3, 6)))
    assert np.all(np.isfinite(b["F"]))


def test_overflow_in_every_rate_names_the_parameters_when_rest_overflows(p, monkeypatch):
    """When the state at rest overflows too, the parameters are named (unreachable within the
    stated bounds, so the variant is patched to overflow at rest)."""
    from compare.mechanisms.stewart import MECHANISM, studies
    from urdf.errors import NonFiniteResultError

    class Inf:
        def as_dict(self):
            return {"F": np.full((1, 6), np.inf)}

    monkeypatch.setitem(studies.VARIANTS, "exact", lambda *a: Inf())
    with pytest.raises(NonFiniteResultError, match=r"^the parameters \(masses, inertias, gravity\): the results "
                                                   r"overflow \(tau not finite"):
        MECHANISM.evaluate("exact", p, p.home_pose, None, None)
