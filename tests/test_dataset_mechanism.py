"""``dataset --mechanism``: the shared dataset machinery on another mechanism's states and terms.

Independent checks: the reference columns against the mechanism's exact explicit
variant (a hand derivation of its own), the state columns against the mechanism's
trajectory formula, identical files for 1 and 2 workers and after an interrupted run,
the checksum, and one-line refusals of what is not generic.
"""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from compare import dataset as ds
from compare.mechanisms import get


def _run(tmp_path, name, *argv):
    out = tmp_path / name
    assert ds.dataset_main([*argv, "--out", str(out)]) == 0
    return out, pq.read_table(out)


def test_stewart_trajectory_columns_and_values(tmp_path):
    out, t = _run(tmp_path, "st.parquet", "--mechanism", "stewart", "--trajectory", "default", "--samples", "24",
                  "--models", "exact,massless_legs", "--chunk-size", "10")
    mech = get("stewart")
    names = t.column_names
    assert names[:2] == ["sample", "t"]
    assert names[2:8] == ["x", "y", "z", "roll", "pitch", "yaw"] and "yaw_ddot" in names
    assert [n for n in names if n.startswith("ref_tau_")] == [f"ref_tau_{i}" for i in range(1, 7)]
    assert "ref_M_CI_6_6" in names and "massless_legs_MCI_6" in names
    st = mech.trajectory(24, mech.default_params())
    np.testing.assert_array_equal(t.column("t").to_numpy(), st.t)
    np.testing.assert_array_equal(t.column("roll_dot").to_numpy(), st.xdot[:, 3])
    for key in ("tau_1", "M_CI_2_5", "MCI_4"):
        ref, ex = t.column(f"ref_{key}").to_numpy(), t.column(f"exact_{key}").to_numpy()
        assert np.abs(ref - ex).max() <= 1e-9 * np.abs(ref).max()
    # the simplification leaves out the legs' weight: visibly different forces
    ml = t.column("massless_legs_tau_1").to_numpy()
    assert np.abs(ml - t.column("ref_tau_1").to_numpy()).max() > 1.0
    assert ds.verify_file(out)[0]
    md = ds.read_metadata(out)
    assert md["conventions"]["mechanism"].startswith("stewart") and md["parameters"]["m_platform"] > 0


def test_random_states_same_file_for_one_and_two_workers_and_after_an_interruption(tmp_path):
    argv = ["--mechanism", "stewart", "--random", "18", "--seed", "4", "--chunk-size", "6", "--models", "exact"]
    _, one = _run(tmp_path, "a.parquet", *argv)
    _, two = _run(tmp_path, "b.parquet", *argv, "--workers", "2")
    assert one.equals(two) and one.num_rows == 18
    cfg = ds.config_from_args(ds.build_dataset_parser(ds._Parser()).parse_args(
        [*argv, "--out", str(tmp_path / "c.parquet")]))

    class Stop(Exception):
        pass

    def stop_after_one(n):
        if n == 1:
            raise Stop
    with pytest.raises(Stop):
        ds.generate(cfg, after_chunk=stop_after_one)
    assert not (tmp_path / "c.parquet").exists()
    ds.generate(cfg)  # resumes from the finished part
    assert pq.read_table(tmp_path / "c.parquet").equals(one)


@pytest.mark.parametrize("argv, fragment", [
    (["--grid"], "declares no grid"),
    (["--random", "3", "--models", "published"], "unknown variant 'published' of stewart"),
    (["--random", "3", "--box", "-1", "1", "-1", "1", "0", "1"], "--box: stewart declares no --box"),
    (["--trajectory", "circle"], "has one trajectory, 'default'"),
])
def test_what_is_not_generic_is_one_line(tmp_path, capsys, argv, fragment):
    assert ds.dataset_main(["--mechanism", "stewart", *argv, "--out", str(tmp_path / "x.parquet")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err


def test_a_plugin_mechanism_dataset(fivebar_installed, tmp_path):
    _, t = _run(tmp_path, "fb.parquet", "--mechanism", "fivebar", "--trajectory", "default", "--samples", "10",
                "--models", "exact,sign_error")
    ref, ex, bad = (t.column(f"{m}_tau_1").to_numpy() for m in ("ref", "exact", "sign_error"))
    assert np.abs(ref - ex).max() <= 1e-9 * np.abs(ref).max() < np.abs(ref - bad).max()


def test_rejected_states_are_skipped_by_halving_the_batch(monkeypatch):
    """A chunk whose batch is rejected is halved until each rejected state stands alone:
    exactly those states are skipped (counted by error class), every other row carries the
    values of the whole batch, and far fewer batches run than one per state."""
    import json

    from compare.dataset.chunk import compute_chunk
    from urdf.errors import PoseError

    mech = get("stewart")
    p = mech.default_params()
    st = mech.trajectory(40, p)
    bad = {5, 6, 23}
    cls = type(mech)
    real = cls.reference_batch
    calls = []

    def picky(self, params, x, *args, **kw):
        calls.append(len(x))
        hit = [k for k in bad if np.any(np.all(np.asarray(x) == st.x[k], axis=1))]
        if hit:
            raise PoseError(f"state {hit[0]} rejected")
        return real(self, params, x, *args, **kw)

    whole = real(mech, p, st.x, st.xdot, st.xddot, decompose=False)
    monkeypatch.setattr(cls, "reference_batch", picky)
    job = {"mechanism": "stewart", "params_json": json.dumps(mech.params_dict(p)), "friction": False,
           "sampling": {"mode": "trajectory", "samples": 40}, "models": [], "chunk": 0, "start": 0, "stop": 40,
           "backend": "compiled"}
    res = compute_chunk(job)
    keep = [k for k in range(40) if k not in bad]
    assert res["skipped"] == {"PoseError": 3} and res["rows"] == 37
    np.testing.assert_array_equal(res["columns"]["sample"], keep)
    np.testing.assert_allclose(res["columns"]["ref_tau_1"], whole["F"][keep, 0], rtol=1e-12, atol=0)
    assert len(calls) < 25  # one batch per state would be 41


@pytest.mark.parametrize("mechanism", ["stewart", "3ups_up"])
def test_a_model_listed_twice_is_refused_before_the_work_directory(mechanism, tmp_path, capsys):
    """Before: stewart failed in Arrow ("Multiple matches for FieldRef") and left a work
    directory that refused the corrected command ("cannot resume ... differs in: models")."""
    out = tmp_path / "d3.parquet"
    argv = ["--mechanism", mechanism, "--random", "4", "--out", str(out), "--quiet"]
    assert ds.dataset_main([*argv, "--models", "exact,exact"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--models 'exact,exact': a model is listed twice (exact)" in err[0], err
    assert not ds.work_dir(out).exists()
    assert ds.dataset_main([*argv, "--models", "exact"]) == 0
    assert [c for c in pq.read_table(out).column_names if c.startswith("exact_")]


def test_a_generate_call_with_a_model_twice_is_refused(tmp_path):
    import dataclasses

    cfg = ds.config_from_args(ds.build_dataset_parser(ds._Parser()).parse_args(
        ["--mechanism", "stewart", "--random", "3", "--models", "exact", "--out", str(tmp_path / "g.parquet")]))
    with pytest.raises(ds.DatasetError, match="listed twice"):
        ds.generate(dataclasses.replace(cfg, models=("exact", "exact")))
    assert not ds.work_dir(tmp_path / "g.parquet").exists()


def test_a_first_chunk_error_of_the_mechanism_leaves_no_work_directory(monkeypatch, tmp_path, capsys):
    """The mechanism's sampler refuses (as for parameters whose workspace it cannot hit):
    nothing finished, so nothing is left to refuse the next run."""
    from urdf.errors import PkmXvalError

    cls = type(get("stewart"))

    def hopeless(self, params, n, seed, ref=None):
        raise PkmXvalError(f"only 0 of {n} random poses in the workspace after 100000 draws")

    monkeypatch.setattr(cls, "random_states", hopeless)
    out = tmp_path / "s.parquet"
    argv = ["--mechanism", "stewart", "--random", "4", "--out", str(out), "--quiet"]
    assert ds.dataset_main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "only 0 of 4 random poses" in err[0], err
    assert not ds.work_dir(out).exists()
    monkeypatch.undo()
    assert ds.dataset_main([*argv, "--seed", "3"]) == 0  # another identity: not "cannot resume"


@pytest.mark.parametrize("option", [["--v-range", "-1e200", "1e200"], ["--a-range", "-1", "1"],
                                    ["--box", "-1e308", "1e308", "-1", "1", "0", "1"]])
def test_options_stewart_does_not_declare_are_refused_up_front(option, tmp_path, capsys):
    out = tmp_path / "r.parquet"
    assert ds.dataset_main(["--mechanism", "stewart", "--random", "3", *option, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{option[0]}: stewart declares no {option[0]}" in err[0], err
    assert not ds.work_dir(out).exists()


def _fourbar_job(p, **kw):
    import json

    from generic_cases import MECHANISM

    job = {"mechanism": MECHANISM.name, "params_json": json.dumps(MECHANISM.params_dict(p)), "friction": False,
           "sampling": {"mode": "trajectory", "samples": 12}, "models": [], "chunk": 0, "start": 0, "stop": 12,
           "backend": "compiled"}
    return job | kw


@pytest.fixture
def fourbar_registered(monkeypatch):
    """The friction four-bar of tests/generic_cases.py as the mechanism a chunk job names."""
    from generic_cases import MECHANISM

    import compare.mechanisms

    monkeypatch.setattr(compare.mechanisms, "get", lambda name: MECHANISM if name == MECHANISM.name else get(name))
    return MECHANISM


def test_random_chunks_are_seeded_by_their_chunk_number(fourbar_registered):
    """Chunk c of ``--random`` holds the mechanism's random states of seed
    SeedSequence(seed, spawn_key=(c,)).generate_state(1)[0] (the documented rule, computed
    here with numpy), numbered from the chunk's start: two chunks, two sets of states."""
    from compare.dataset.chunk import compute_chunk

    mech = fourbar_registered
    p = mech.default_params()
    cols = {}
    for c, (start, stop) in enumerate([(0, 6), (6, 12)]):
        res = compute_chunk(_fourbar_job(p, sampling={"mode": "random", "seed": 7}, chunk=c, start=start, stop=stop))
        cols[c] = res["columns"]
        seed = int(np.random.SeedSequence(7, spawn_key=(c,)).generate_state(1)[0])
        want = mech.random_states(p, 6, seed)
        np.testing.assert_array_equal(cols[c]["theta"], want.x[:, 0])
        np.testing.assert_array_equal(cols[c]["theta_ddot"], want.xddot[:, 0])
        np.testing.assert_array_equal(cols[c]["sample"], np.arange(start, stop))
    assert not np.intersect1d(cols[0]["theta"], cols[1]["theta"]).size


def test_the_reference_gets_the_friction_the_variants_get(fourbar_registered):
    """``--friction``: the reference columns carry the friction pair's torque, the closed form
    of tests/generic_cases.py (sum mu_v r^2 qdot_j^2 / thetadot) over the frictionless ones."""
    from generic_cases import friction_torque, joint_rates

    from compare.dataset.chunk import compute_chunk

    mech = fourbar_registered
    p = mech.default_params()
    on = compute_chunk(_fourbar_job(p, friction=True))["columns"]
    off = compute_chunk(_fourbar_job(p, friction=False))["columns"]
    st = mech.trajectory(12, p)
    np.testing.assert_array_equal(on["theta"], st.x[:, 0])
    rates = joint_rates(mech, p, st.x, st.xdot)
    want = friction_torque(rates[:, 0], rates[:, 1], st.xdot[:, 0])
    assert np.abs(want).min() > 1e-3
    assert np.abs(on["ref_tau_1"] - off["ref_tau_1"] - want).max() <= 1e-7 * np.abs(want).max()


def test_friction_for_a_mechanism_without_friction_is_one_line_and_no_file(tmp_path, capsys):
    """The reference now gets --friction: the Stewart platform refuses it as its check does,
    in one line that fits 80 columns with the program's prefix, and writes nothing."""
    out = tmp_path / "sw.parquet"
    rc = ds.dataset_main(["--mechanism", "stewart", "--trajectory", "default", "--samples", "5", "--friction",
                          "--out", str(out)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert rc == 2 and not out.exists() and not list(tmp_path.iterdir())
    assert len(err) == 1 and "--friction" in err[0] and "no joint friction" in err[0]
    assert len(err[0]) <= 80, err[0]
