"""pkm-xval dataset: schema, metadata, determinism, checksum, kill-and-resume, Dask, bad arguments.

Expected values come from the spec (Eq. 31 trajectory, Eq. 33 coupling index, the
documented checksum definition and grid index rule), or from calling the reference
model directly, never from numbers produced by compare.dataset itself.
"""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from compare import dataset as ds
from pinmodel import ReferenceModel
from urdf.errors import PoseError

LEGS = (1, 2, 3)


def _args(*argv):
    parser = ds.build_dataset_parser(ds._Parser(prog="test"))
    return parser.parse_args(list(argv))


def _cfg(*argv):
    return ds.config_from_args(_args(*argv))


def _expected_columns(trajectory: bool, prefixes=("ref",)) -> list[str]:
    cols = ["sample"] + (["t"] if trajectory else []) + ["x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"]
    cols += [f"l{i}" for i in LEGS] + [f"l{i}_dot" for i in LEGS] + [f"l{i}_ddot" for i in LEGS]
    for p in prefixes:
        cols += [f"{p}_F{i}" for i in LEGS]
        cols += [f"{p}_Mci_{r}{c}" for r in LEGS for c in LEGS]
        cols += [f"{p}_MCI{i}" for i in LEGS]
        for key in ("Fa", "Fb", "Fn"):
            cols += [f"{p}_{key}{i}_{ax}" for i in LEGS for ax in "xyz"]
    return cols


def _independent_checksum(path) -> str:
    """The checksum exactly as docs/datasets.md defines it, written independently."""
    table = pq.read_table(path)
    total = hashlib.sha256()
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        if name == "sample":
            data = np.asarray(col.to_numpy(), dtype="<i8").tobytes()
        else:
            vals = np.asarray(col.to_numpy(zero_copy_only=False), dtype="<f8")
            bits = vals.view("<u8").copy()
            bits[np.isnan(vals)] = 0x7FF8000000000000
            data = bits.tobytes()
        total.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return total.hexdigest()


@pytest.fixture(scope="module")
def circle_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("circle") / "circle.parquet"
    assert ds.dataset_main(["--trajectory", "circle", "--samples", "16", "--chunk-size", "6",
                            "--out", str(out), "--quiet"]) == 0
    return out


# ------------------------------------------------------------------ schema and metadata
def test_schema_columns_and_types(circle_file):
    t = pq.read_table(circle_file)
    assert t.column_names == _expected_columns(True)
    assert str(t.schema.field("sample").type) == "int64"
    assert all(str(f.type) == "double" for f in t.schema if f.name != "sample")
    for f in t.schema:
        assert f.metadata and b"unit" in f.metadata and b"description" in f.metadata
    assert t.num_rows == 16


def test_rows_follow_eq31_and_the_reference(circle_file, ref):
    t = pq.read_table(circle_file).to_pydict()
    n = 16
    assert t["sample"] == list(range(n))
    tt = np.array(t["t"])
    assert np.allclose(tt, 5.0 * np.arange(n) / n, rtol=0, atol=1e-15)
    w = 0.4 * math.pi
    assert np.allclose(t["x"], 0.3 * np.cos(w * tt), atol=1e-15)
    assert np.allclose(t["y"], 0.3 * np.sin(w * tt), atol=1e-15)
    assert np.allclose(t["z"], 1.3) and np.allclose(t["vz"], 0) and np.allclose(t["az"], 0)
    assert np.allclose(t["vx"], -0.3 * w * np.sin(w * tt), atol=1e-15)
    assert np.allclose(t["ay"], -0.3 * w * w * np.sin(w * tt), atol=1e-15)
    # one row against a direct call of the reference model
    k = 7
    st = ref.state([t["x"][k], t["y"][k], t["z"][k]], [t["vx"][k], t["vy"][k], t["vz"][k]],
                   [t["ax"][k], t["ay"][k], t["az"][k]])
    out = ref.inverse_dynamics(st)
    assert np.allclose([t[f"ref_F{i}"][k] for i in LEGS], out.F, rtol=1e-9)
    assert np.allclose([t[f"l{i}"][k] for i in LEGS], st.L, rtol=1e-12)
    assert np.allclose([t[f"ref_Fa{i}_{ax}"][k] for i in LEGS for ax in "xyz"], out.F_a.ravel(), rtol=1e-8,
                       atol=1e-6)
    # Eq. (33) recomputed from the stored M_CI columns
    for row in range(n):
        M = np.array([[t[f"ref_Mci_{r}{c}"][row] for c in LEGS] for r in LEGS])
        assert np.allclose(M, M.T, rtol=1e-12)
        A = np.abs(M)
        lam = (A.sum(axis=1) - np.diag(A)) / (2 * np.diag(A))
        assert np.allclose([t[f"ref_MCI{i}"][row] for i in LEGS], np.log(1 + lam), rtol=1e-12)


def test_metadata(circle_file, params):
    md = ds.read_metadata(circle_file)
    assert md["format"] == ds.FORMAT
    assert md["parameters"] == json.loads(json.dumps(params.to_dict()))
    assert md["run"]["friction"] is False and md["run"]["seed"] == 0
    assert md["run"]["sampling"]["mode"] == "trajectory" and md["run"]["sampling"]["samples"] == 16
    import pinocchio
    import pyarrow

    assert md["versions"]["pinocchio"] == pinocchio.__version__
    assert md["versions"]["numpy"] == np.__version__ and md["versions"]["pyarrow"] == pyarrow.__version__
    assert "frame" in md["conventions"]
    assert md["stats"]["rows"] == 16
    assert md["checksum"]["algorithm"] == "sha256-columns-v1"
    # the stored checksum follows the documented definition
    assert md["checksum"]["value"] == _independent_checksum(circle_file)
    assert ds.verify_file(circle_file)[0]


def test_checksum_detects_a_changed_value(circle_file, tmp_path):
    t = pq.read_table(circle_file)
    col = t.column("ref_F2").to_numpy().copy()
    col[3] += 1e-9
    import pyarrow as pa

    t2 = t.set_column(t.schema.get_field_index("ref_F2"), t.schema.field("ref_F2"), pa.array(col))
    bad = tmp_path / "bad.parquet"
    pq.write_table(t2.replace_schema_metadata(t.schema.metadata), bad)
    ok, stored, computed = ds.verify_file(bad)
    assert not ok and stored != computed
    assert ds.dataset_main(["--verify", str(bad)]) == 1
    assert ds.dataset_main(["--verify", str(circle_file)]) == 0


# ------------------------------------------------------------------ grid
def test_grid_rows_are_the_workspace_points(tmp_path, ref):
    out = tmp_path / "g.parquet"
    box = [0.5, 1.0, -0.2, 0.2, 1.0, 1.0]  # straddles the workspace boundary at Z = 1.3
    assert ds.dataset_main(["--grid", "--planes", "1.3", "1.4", "--box", *map(str, box), "--step", "0.1",
                            "--chunk-size", "7", "--out", str(out), "--quiet"]) == 0
    t = pq.read_table(out).to_pydict()
    xs, ys, zs = 0.5 + 0.1 * np.arange(6), -0.2 + 0.1 * np.arange(5), [1.3, 1.4]
    expected = []
    for iz, z in enumerate(zs):
        for iy, y in enumerate(ys):
            for ix, x in enumerate(xs):
                try:
                    ref.state([x, y, z])
                except PoseError:
                    continue
                expected.append(((iz * len(ys) + iy) * len(xs) + ix, x, y, z))
    assert 0 < len(expected) < 60  # some points inside, some outside
    assert t["sample"] == [e[0] for e in expected]
    assert np.allclose(t["x"], [e[1] for e in expected]) and np.allclose(t["y"], [e[2] for e in expected])
    assert np.allclose(t["z"], [e[3] for e in expected])
    assert np.allclose(t["vx"], 0) and np.allclose(t["ax"], 0)
    md = ds.read_metadata(out)
    assert md["stats"]["skipped"]["WorkspaceError"] == 60 - len(expected)


# ------------------------------------------------------------------ determinism
def test_same_seed_same_file_and_workers_do_not_matter(tmp_path):
    argv = ["--random", "24", "--seed", "11", "--chunk-size", "8", "--quiet"]
    a, b, c, d = (tmp_path / f"{k}.parquet" for k in "abcd")
    assert ds.dataset_main(argv + ["--out", str(a)]) == 0
    assert ds.dataset_main(argv + ["--out", str(b)]) == 0
    assert ds.dataset_main(argv + ["--out", str(c), "--workers", "2"]) == 0
    assert a.read_bytes() == b.read_bytes() == c.read_bytes()
    assert ds.dataset_main(["--random", "24", "--seed", "12", "--chunk-size", "8", "--quiet",
                            "--out", str(d)]) == 0
    assert ds.read_metadata(a)["checksum"]["value"] != ds.read_metadata(d)["checksum"]["value"]
    t = pq.read_table(a).to_pydict()
    assert t["sample"] == list(range(24))
    box = ds.DEFAULT_BOX
    for k, ax in enumerate("xyz"):
        assert all(box[2 * k] <= v <= box[2 * k + 1] for v in t[ax])
    for ax in "xyz":
        assert all(ds.DEFAULT_V_RANGE[0] <= v <= ds.DEFAULT_V_RANGE[1] for v in t["v" + ax])
        assert all(ds.DEFAULT_A_RANGE[0] <= v <= ds.DEFAULT_A_RANGE[1] for v in t["a" + ax])


# ------------------------------------------------------------------ kill and resume
class _Killed(RuntimeError):
    pass


def _kill_after(k):
    def cb(n):
        if n >= k:
            raise _Killed(f"simulated kill after {n} chunks")
    return cb


def test_kill_and_resume_gives_every_row_once(tmp_path):
    argv = ["--random", "30", "--seed", "5", "--chunk-size", "4", "--quiet"]
    clean = tmp_path / "clean.parquet"
    assert ds.dataset_main(argv + ["--out", str(clean)]) == 0
    out = tmp_path / "resumed.parquet"
    cfg = _cfg(*argv, "--out", str(out))
    with pytest.raises(_Killed):
        ds.generate(cfg, after_chunk=_kill_after(3))
    wd = ds.work_dir(out)
    parts = sorted(p.name for p in wd.glob("part-*.parquet"))
    assert parts == ["part-000000.parquet", "part-000001.parquet", "part-000002.parquet"]
    assert not out.exists()
    # a half-written temp part of the killed run, and a truncated "finished" part
    (wd / "part-000003.parquet.tmp-99999").write_bytes(b"PAR1 half written")
    (wd / "part-000004.parquet").write_bytes(b"PAR1 truncated")
    calls = []
    ds.generate(cfg, after_chunk=calls.append)
    assert len(calls) == 8 - 3  # 8 chunks: only the unfinished (and the corrupt) ones are recomputed
    assert not wd.exists()
    t = pq.read_table(out).to_pydict()
    assert t["sample"] == list(range(30))  # every row exactly once, in order
    assert ds.read_metadata(out)["checksum"]["value"] == ds.read_metadata(clean)["checksum"]["value"]
    assert pq.read_table(out).equals(pq.read_table(clean))


def test_resume_with_different_arguments_is_refused(tmp_path, capsys):
    out = tmp_path / "x.parquet"
    cfg = _cfg("--random", "12", "--seed", "1", "--chunk-size", "4", "--out", str(out))
    with pytest.raises(_Killed):
        ds.generate(cfg, after_chunk=_kill_after(1))
    code = ds.dataset_main(["--random", "12", "--seed", "2", "--chunk-size", "4", "--out", str(out),
                            "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot resume" in err and "sampling" in err and len(err.strip().splitlines()) == 1
    # the original arguments still resume
    assert ds.dataset_main(["--random", "12", "--seed", "1", "--chunk-size", "4", "--out", str(out),
                            "--quiet"]) == 0
    assert pq.read_table(out).column("sample").to_pylist() == list(range(12))


# ------------------------------------------------------------------ Dask
@pytest.mark.parametrize("processes", [False, True])
def test_dask_local_cluster_gives_the_same_file(tmp_path, processes):
    distributed = pytest.importorskip("distributed")
    argv = ["--trajectory", "circle", "--samples", "12", "--chunk-size", "5", "--quiet"]
    serial, viadask = tmp_path / "s.parquet", tmp_path / "d.parquet"
    assert ds.dataset_main(argv + ["--out", str(serial)]) == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=processes,
                                  dashboard_address=None) as cluster:
        assert ds.dataset_main(argv + ["--out", str(viadask), "--scheduler", cluster.scheduler_address]) == 0
    assert serial.read_bytes() == viadask.read_bytes()


# ------------------------------------------------------------------ friction
def test_friction_option(tmp_path, ref):
    on, off = tmp_path / "on.parquet", tmp_path / "off.parquet"
    argv = ["--trajectory", "circle", "--samples", "4", "--quiet"]
    assert ds.dataset_main(argv + ["--friction", "--out", str(on)]) == 0
    assert ds.dataset_main(argv + ["--out", str(off)]) == 0
    assert ds.read_metadata(on)["run"]["friction"] is True
    t_on, t_off = pq.read_table(on).to_pydict(), pq.read_table(off).to_pydict()
    k = 1
    st = ref.state([t_on["x"][k], t_on["y"][k], t_on["z"][k]], [t_on["vx"][k], t_on["vy"][k], t_on["vz"][k]],
                   [t_on["ax"][k], t_on["ay"][k], t_on["az"][k]])
    F = ref.inverse_dynamics(st, friction=True).F
    assert np.allclose([t_on[f"ref_F{i}"][k] for i in LEGS], F, rtol=1e-9)
    assert not np.allclose([t_on[f"ref_F{i}"][k] for i in LEGS], [t_off[f"ref_F{i}"][k] for i in LEGS],
                           rtol=1e-6, atol=0)


def test_grid_with_velocity_range_and_stale_temp_output(tmp_path):
    out = tmp_path / "g.parquet"
    stale = tmp_path / "g.parquet.tmp-424242"  # final file half-written by a killed run
    stale.write_bytes(b"junk")
    assert ds.dataset_main(["--grid", "--box", "-0.2", "0.2", "-0.2", "0.2", "1", "1", "--step", "0.2",
                            "--v-range", "-0.1", "0.3", "--out", str(out), "--quiet"]) == 0
    assert not stale.exists()
    t = pq.read_table(out).to_pydict()
    assert len(t["sample"]) == 9
    for ax in "xyz":
        assert all(-0.1 <= v <= 0.3 for v in t["v" + ax]) and len(set(t["v" + ax])) == 9
        assert all(v == 0.0 for v in t["a" + ax])
    run = ds.read_metadata(out)["run"]["sampling"]
    assert run["mode"] == "grid" and run["v_range"] == [-0.1, 0.3] and run["planes"] == [1.3]


# ------------------------------------------------------------------ explicit models
def test_explicit_model_columns(tmp_path):
    pytest.importorskip("explicit.exact")
    published = pytest.importorskip("explicit.published")
    out = tmp_path / "m.parquet"
    assert ds.dataset_main(["--trajectory", "circle", "--samples", "6", "--models", "exact,published",
                            "--out", str(out), "--quiet"]) == 0
    t = pq.read_table(out)
    assert t.column_names == _expected_columns(True, ("ref", "exact", "published"))
    d = t.to_pydict()
    # the exact explicit model agrees with the reference (spec: to round-off)
    for i in LEGS:
        assert np.allclose(d[f"exact_F{i}"], d[f"ref_F{i}"], rtol=1e-8)
    # published: null exactly where the model itself says F is undefined
    r = np.column_stack([d["x"], d["y"], d["z"]])
    v = np.column_stack([d["vx"], d["vy"], d["vz"]])
    a = np.column_stack([d["ax"], d["ay"], d["az"]])
    res = published.evaluate_published(ds.params_from_dict(ds.read_metadata(out)["parameters"]), r, v, a)
    assert t.column("published_F1").null_count == int((~np.asarray(res.F_defined)).sum())
    assert np.allclose(np.array(d["published_MCI2"], dtype=float), res.MCI[:, 1], equal_nan=True)


def test_missing_model_module_is_a_clear_error(monkeypatch, tmp_path, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "explicit.exact", None)  # import raises ImportError
    code = ds.dataset_main(["--random", "3", "--models", "exact", "--out", str(tmp_path / "x.parquet")])
    err = capsys.readouterr().err
    assert code == 2 and "explicit/exact.py" in err and "Traceback" not in err


# ------------------------------------------------------------------ bad arguments
@pytest.mark.parametrize("argv, fragment", [
    (["--random", "-5", "--out", "{d}/x.parquet"], "--random -5"),
    (["--trajectory", "circle", "--samples", "0", "--out", "{d}/x.parquet"], "--samples 0"),
    (["--trajectory", "circle", "--random", "5", "--out", "{d}/x.parquet"], "exactly one sampling"),
    (["--random", "5"], "--out"),
    (["--random", "5", "--models", "exact,magic", "--out", "{d}/x.parquet"], "unknown model"),
    (["--random", "5", "--out", "{d}/no/such/dir/x.parquet"], "does not exist"),
    (["--random", "5", "--out", "{d}"], "directory"),
    (["--trajectory", "spiral", "--out", "{d}/x.parquet"], "circle"),
    (["--grid", "--step", "-0.1", "--out", "{d}/x.parquet"], "--step"),
    (["--random", "4", "--box", "1", "0", "0", "1", "1", "2", "--out", "{d}/x.parquet"], "--box"),
    (["--random", "4", "--chunk-size", "0", "--out", "{d}/x.parquet"], "--chunk-size"),
    (["--random", "4", "--params", "{d}/missing.toml", "--out", "{d}/x.parquet"], "cannot read"),
    (["--random", "four", "--out", "{d}/x.parquet"], "--random"),
    (["--random", "4", "--no-such-option"], "unrecognized"),
])
def test_bad_arguments_exit_2_with_one_line(argv, fragment, tmp_path, capsys):
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    code = ds.dataset_main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert fragment in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.parquet").exists()


def test_unwritable_output_directory(tmp_path, capsys):
    import os

    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as a user that can write anywhere (root)")
        code = ds.dataset_main(["--random", "3", "--out", str(ro / "x.parquet")])
        assert code == 2 and "not writable" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def test_random_box_outside_the_workspace_is_reported(tmp_path, capsys):
    code = ds.dataset_main(["--random", "2", "--box", "5", "6", "5", "6", "5", "6", "--out",
                            str(tmp_path / "x.parquet"), "--quiet"])
    assert code == 2 and "hardly intersects" in capsys.readouterr().err


def test_reference_fixture_is_independent_of_dataset_cache(ref):
    # compute_chunk's per-thread model cache must not hand out the session fixture
    ref2, _ = ds._reference(json.dumps(ref.params.to_dict(), sort_keys=True))
    assert isinstance(ref2, ReferenceModel) and ref2 is not ref
