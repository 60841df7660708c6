"""pkm-xval dataset: schema, metadata, determinism, checksum, kill-and-resume, locking, Dask,
bad arguments and failures.

Expected values come from docs/mechanism.md (Eq. 31 trajectory, Eq. 33 coupling index, Eq. 34
workspace, the documented checksum definition and grid index rule), or from calling the
reference model directly, never from numbers produced by compare.dataset itself.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from compare import dataset as ds
from compare.dataset import chunk, executors, final
from compare.dataset import run as ds_run
from compare.mechanisms import get
from compare.mechanisms.pkm_3ups_up import dataset as pkm_dataset
from pinmodel import ReferenceModel

LEGS = (1, 2, 3)


def _args(*argv):
    parser = ds.build_dataset_parser(ds._Parser(prog="test"))
    return parser.parse_args(list(argv))


def _cfg(*argv):
    return ds.config_from_args(_args(*argv))


def _expected_columns(trajectory: bool, prefixes=("ref",)) -> list[str]:
    """The column rule of docs/datasets.md, written out for the 3UPS/UP (schema_version 2)."""
    cols = ["sample"] + (["t"] if trajectory else []) + ["x", "y", "z"]
    cols += [f"v{c}" for c in "xyz"] + [f"a{c}" for c in "xyz"]  # the rate names its coordinates declare
    for p in prefixes:
        for key in ("L", "Ldot", "Lddot", "tau"):
            cols += [f"{p}_{key}_{i}" for i in LEGS]
        cols += [f"{p}_M_CI_{r}_{c}" for r in LEGS for c in LEGS]
        cols += [f"{p}_MCI_{i}" for i in LEGS]
        for key in ("F_a", "F_b", "F_n"):
            cols += [f"{p}_{key}_{i}_{c}" for i in LEGS for c in (1, 2, 3)]
    return cols


def _independent_checksum(path) -> str:
    """The checksum exactly as docs/datasets.md defines it (sha256-columns-v3, and v2 of the files
    before the schema version), written independently."""
    table = pq.read_table(path)
    total = hashlib.sha256()
    for field in table.schema:
        col = table.column(field.name).combine_chunks()
        if field.name == "sample":
            data = np.asarray(col.to_numpy(), dtype="<i8").tobytes()
        else:
            vals = np.asarray(col.to_numpy(zero_copy_only=False), dtype="<f8")
            bits = vals.view("<u8").copy()
            bits[np.isnan(vals)] = 0x7FF8000000000000
            data = bits.tobytes()
        unit = field.metadata[b"unit"]
        total.update(field.name.encode() + b"\0" + unit + b"\0" + hashlib.sha256(data).digest())
    md = table.schema.metadata
    keys = (b"pkm_xval:parameters", b"pkm_xval:run", b"pkm_xval:conventions")
    if json.loads(md[b"pkm_xval:checksum"])["algorithm"] == "sha256-columns-v3":
        keys = (b"pkm_xval:schema_version", *keys)
    for key in keys:
        canon = json.dumps(json.loads(md[key]), sort_keys=True, separators=(",", ":")).encode()
        total.update(key + b"\0" + hashlib.sha256(canon).digest())
    return total.hexdigest()


def _dead_pid() -> int:
    """The id of a process that has exited (and been reaped)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _sleeper() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])


def _one_line_error(capsys, code, *fragments):
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for f in fragments:
        assert f in err, err
    return err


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
    assert np.allclose([t[f"ref_tau_{i}"][k] for i in LEGS], out.F, rtol=1e-9)
    assert np.allclose([t[f"ref_L_{i}"][k] for i in LEGS], st.L, rtol=1e-12)
    assert np.allclose([t[f"ref_F_a_{i}_{c}"][k] for i in LEGS for c in LEGS], out.F_a.ravel(), rtol=1e-8,
                       atol=1e-6)
    # Eq. (33) recomputed from the stored M_CI columns
    for row in range(n):
        M = np.array([[t[f"ref_M_CI_{r}_{c}"][row] for c in LEGS] for r in LEGS])
        assert np.allclose(M, M.T, rtol=1e-12)
        A = np.abs(M)
        lam = (A.sum(axis=1) - np.diag(A)) / (2 * np.diag(A))
        assert np.allclose([t[f"ref_MCI_{i}"][row] for i in LEGS], np.log(1 + lam), rtol=1e-12)


def test_metadata(circle_file, params):
    md = ds.read_metadata(circle_file)
    assert md["format"] == ds.FORMAT
    assert md["parameters"] == json.loads(json.dumps(params.to_dict()))
    assert md["run"]["friction"] is False
    # only what determines the rows: no seed, box or step for a trajectory
    assert md["run"]["sampling"] == {"mode": "trajectory", "trajectory": "circle", "samples": 16}
    import pinocchio
    import pyarrow

    assert md["versions"]["pinocchio"] == pinocchio.__version__
    assert md["versions"]["numpy"] == np.__version__ and md["versions"]["pyarrow"] == pyarrow.__version__
    assert "{B}" in md["conventions"]["frames"] and md["conventions"]["mechanism"].startswith("3ups_up")
    assert md["schema_version"] == ds.SCHEMA_VERSION == 2
    assert md["stats"]["rows"] == 16
    assert md["checksum"]["algorithm"] == "sha256-columns-v3"
    # the stored checksum follows the documented definition
    assert md["checksum"]["value"] == _independent_checksum(circle_file)
    assert ds.verify_file(circle_file)[0]


def test_late_metadata_reaches_every_reader(circle_file):
    """The final file is written while chunks compute; stats and checksum, known after the
    last row, must still be where docs/datasets.md says: the schema metadata that
    pyarrow.parquet.read_schema and read_table return, the file's key-value metadata (for
    non-Arrow readers), with the units on the fields."""
    import pyarrow.parquet as pq

    md = ds.read_metadata(circle_file)
    for schema in (pq.read_schema(circle_file), pq.read_table(circle_file).schema):
        got = {k.decode(): json.loads(v) for k, v in schema.metadata.items() if k.startswith(b"pkm_xval:")}
        assert got == {f"pkm_xval:{k}": v for k, v in md.items()}
        assert schema.field("ref_tau_1").metadata[b"unit"] == b"N" and schema.field("x").metadata[b"unit"] == b"m"
    kv = pq.read_metadata(circle_file).metadata
    assert json.loads(kv[b"pkm_xval:stats"]) == md["stats"] and b"pkm_xval:checksum" in kv
    assert pq.read_table(circle_file).num_rows == md["stats"]["rows"]


def test_checksum_detects_a_changed_value(circle_file, tmp_path):
    t = pq.read_table(circle_file)
    col = t.column("ref_tau_2").to_numpy().copy()
    col[3] += 1e-9
    import pyarrow as pa

    t2 = t.set_column(t.schema.get_field_index("ref_tau_2"), t.schema.field("ref_tau_2"), pa.array(col))
    bad = tmp_path / "bad.parquet"
    pq.write_table(t2.replace_schema_metadata(t.schema.metadata), bad)
    ok, stored, computed = ds.verify_file(bad)
    assert not ok and stored != computed
    assert ds.dataset_main(["--verify", str(bad)]) == 1
    assert ds.dataset_main(["--verify", str(circle_file)]) == 0


def _edit(md, key, change):
    doc = json.loads(md[key])
    change(doc)
    return {**md, key: json.dumps(doc).encode()}


@pytest.mark.parametrize("what", ["parameters", "run", "conventions", "schema_version", "unit", "none"])
def test_checksum_covers_parameters_run_conventions_and_units(circle_file, tmp_path, what):
    t = pq.read_table(circle_file)
    md = dict(t.schema.metadata)
    schema = t.schema
    if what == "parameters":
        md = _edit(md, b"pkm_xval:parameters", lambda d: d.update(m=d["m"] * 1.01))
    elif what == "run":
        md = _edit(md, b"pkm_xval:run", lambda d: d.update(friction=True))
    elif what == "conventions":
        md = _edit(md, b"pkm_xval:conventions", lambda d: d.update(frames="some other frame"))
    elif what == "schema_version":
        md = {**md, b"pkm_xval:schema_version": b"1"}
    elif what == "unit":
        i = schema.get_field_index("ref_tau_1")
        schema = schema.set(i, schema.field(i).with_metadata({"unit": "kN", "description": "edited"}))
    else:  # rewritten with the same content: still verifies (the check is not on the bytes)
        md = _edit(md, b"pkm_xval:run", lambda d: None)
    edited = tmp_path / "edited.parquet"
    pq.write_table(pa.Table.from_arrays(t.columns, schema=schema.with_metadata(md)), edited)
    assert ds.dataset_main(["--verify", str(edited)]) == (0 if what == "none" else 1)


# ------------------------------------------------------------------ grid
def _rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _eq34(r) -> bool:
    """Workspace of Eq. (34) written from docs/mechanism.md (Table 1 geometry, sections 2-3): leg
    length l_i = |r_A + R a0i - b_i|, R = Rx(alpha) Ry(beta) with e4 = r / |r|, beta =
    asin(e4.x), alpha = atan2(-e4.y, e4.z); stroke 0.95..1.77 m; angle between e_i and
    the platform normal R e_z <= pi/4 (spherical joint); angle between e_i and Z <= pi/4
    (universal joint)."""
    a, b = 0.150, 0.400
    s, c = math.sin(math.pi / 6), math.cos(math.pi / 6)
    unit = np.array([[-1.0, 0.0, 0.0], [s, -c, 0.0], [s, c, 0.0]])
    r = np.asarray(r, dtype=float)
    e4 = r / np.linalg.norm(r)
    R = _rx(math.atan2(-e4[1], e4[2])) @ _ry(math.asin(e4[0]))
    for i in range(3):
        d = r + R @ (a * unit[i]) - b * unit[i]
        li = np.linalg.norm(d)
        e = d / li
        if not 0.95 <= li <= 1.77:
            return False
        if math.acos(np.clip(e @ R[:, 2], -1, 1)) > math.pi / 4 or math.acos(np.clip(e[2], -1, 1)) > math.pi / 4:
            return False
    return True


def test_grid_rows_are_the_workspace_points(tmp_path):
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
                if _eq34([x, y, z]):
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
    box = pkm_dataset.DEFAULT_BOX
    for k, ax in enumerate("xyz"):
        assert all(box[2 * k] <= v <= box[2 * k + 1] for v in t[ax])
    for ax in "xyz":
        assert all(pkm_dataset.DEFAULT_V_RANGE[0] <= v <= pkm_dataset.DEFAULT_V_RANGE[1] for v in t[f"v{ax}"])
        assert all(pkm_dataset.DEFAULT_A_RANGE[0] <= v <= pkm_dataset.DEFAULT_A_RANGE[1] for v in t[f"a{ax}"])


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
    half = wd / f"part-000003.parquet.tmp-{_dead_pid()}"
    half.write_bytes(b"PAR1 half written")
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


def test_trajectory_resume_with_another_seed_is_accepted(tmp_path, capsys):
    """--seed does not change a trajectory's rows, so it is not part of its resume identity:
    the resumed file is the clean run's, byte for byte. --box and --step, which belong to
    the grid and the random sampling, are refused for a trajectory (they were ignored)."""
    argv = ["--trajectory", "circle", "--samples", "10", "--chunk-size", "3", "--quiet"]
    clean = tmp_path / "clean.parquet"
    assert ds.dataset_main(argv + ["--out", str(clean)]) == 0
    out = tmp_path / "resumed.parquet"
    with pytest.raises(_Killed):
        ds.generate(_cfg(*argv, "--seed", "7", "--out", str(out)), after_chunk=_kill_after(2))
    calls = []
    for extra in (["--step", "0.05"], ["--box", "-1", "1", "-1", "1", "1", "2"]):
        code = ds.dataset_main([*argv, *extra, "--out", str(out)])
        _one_line_error(capsys, code, f"{extra[0]}: applies to --grid", "of 3ups_up, not to --trajectory")
    ds.generate(_cfg(*argv, "--seed", "8", "--out", str(out)), after_chunk=calls.append)
    assert len(calls) == 4 - 2  # the two finished chunks were kept
    assert out.read_bytes() == clean.read_bytes()


# ------------------------------------------------------------------ locking
def test_refused_second_run_keeps_the_live_runs_temp_files(tmp_path, capsys):
    out = tmp_path / "x.parquet"
    argv = ["--trajectory", "circle", "--samples", "6", "--chunk-size", "3", "--out", str(out), "--quiet"]
    wd = ds._make_work_dir(out)[0]  # as a run creates it (with its marker)
    live = _sleeper()
    try:
        (wd / "lock").write_text(json.dumps({"pid": live.pid, "host": socket.gethostname()}))
        part_tmp = wd / f"part-000001.parquet.tmp-{live.pid}"
        final_tmp = wd / f"final.tmp-{live.pid}"
        dead_tmp = wd / f"part-000000.parquet.tmp-{_dead_pid()}"
        for f in (part_tmp, final_tmp, dead_tmp):
            f.write_bytes(b"being written")
        _one_line_error(capsys, ds.dataset_main(argv), f"in use by process {live.pid}")
        # the refused run touched nothing: not even the temp file of a dead process
        assert part_tmp.exists() and final_tmp.exists() and dead_tmp.exists() and not out.exists()
        assert json.loads((wd / "lock").read_text())["pid"] == live.pid
    finally:
        live.kill()
        live.wait()
    # the live run is gone: its lock is stale and taken over, its temp files are deleted
    assert ds.dataset_main(argv) == 0
    assert not final_tmp.exists() and not dead_tmp.exists() and not wd.exists()
    assert ds.verify_file(out)[0]


def test_temp_files_of_live_processes_survive_a_takeover(tmp_path):
    out = tmp_path / "x.parquet"
    wd = ds._make_work_dir(out)[0]  # as a run creates it (with its marker)
    (wd / "lock").write_text(json.dumps({"pid": _dead_pid(), "host": socket.gethostname()}))
    live = _sleeper()
    try:
        live_tmp = tmp_path / f"x.parquet.tmp-{live.pid}"
        live_tmp.write_bytes(b"not ours to delete")
        seen = []

        def during(n):
            seen.append(json.loads((wd / "lock").read_text()))
        ds.generate(_cfg("--trajectory", "circle", "--samples", "4", "--out", str(out)), after_chunk=during)
        assert seen == [{"pid": os.getpid(), "host": socket.gethostname()}]  # the stale lock was taken over
        assert live_tmp.exists() and not wd.exists()
    finally:
        live.kill()
        live.wait()


def test_lock_is_created_atomically(tmp_path):
    """Contenders that start together: exactly one gets the lock, even within one process
    (where the lock's pid is alive), because creation is O_CREAT | O_EXCL."""
    wd = tmp_path / "w"
    wd.mkdir()
    n = 8
    barrier = threading.Barrier(n)
    got, refused = [], []

    def contender():
        barrier.wait()
        try:
            with ds._lock(wd):
                got.append(1)
                time.sleep(0.5)
        except ds.DatasetError as exc:
            refused.append(str(exc))

    threads = [threading.Thread(target=contender) for _ in range(n)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(got) == 1 and len(refused) == n - 1
    assert all("in use by process" in m or "just locked" in m for m in refused)
    assert not (wd / "lock").exists()


def test_lock_of_another_host_is_not_taken_over(tmp_path, capsys):
    out = tmp_path / "x.parquet"
    wd = ds._make_work_dir(out)[0]  # as a run creates it (with its marker)
    (wd / "lock").write_text(json.dumps({"pid": 1, "host": socket.gethostname() + "-elsewhere"}))
    code = ds.dataset_main(["--trajectory", "circle", "--samples", "4", "--out", str(out), "--quiet"])
    _one_line_error(capsys, code, "on host", "delete")
    assert (wd / "lock").exists() and not out.exists()


# ------------------------------------------------------------------ failures: one line, exit 2
def test_verify_of_files_that_are_not_datasets(circle_file, tmp_path, capsys):
    text = tmp_path / "text.parquet"
    text.write_bytes(b"this is not a Parquet file, only some text of a few dozen bytes" * 4)
    _one_line_error(capsys, ds.dataset_main(["--verify", str(text)]), "Parquet")
    other = tmp_path / "other.parquet"
    pq.write_table(pa.table({"a": [1.0, 2.0]}), other)
    _one_line_error(capsys, ds.dataset_main(["--verify", str(other)]), "'sample' column")
    t = pq.read_table(circle_file)
    broken = tmp_path / "broken.parquet"
    pq.write_table(t.replace_schema_metadata({**t.schema.metadata, b"pkm_xval:run": b"{not json"}), broken)
    _one_line_error(capsys, ds.dataset_main(["--verify", str(broken)]), "pkm_xval:run", "not valid JSON")
    truncated = tmp_path / "truncated.parquet"
    truncated.write_bytes(circle_file.read_bytes()[:-100])
    _one_line_error(capsys, ds.dataset_main(["--verify", str(truncated)]))


def test_tiny_grid_step_is_rejected_before_allocating(tmp_path, capsys):
    t0 = time.perf_counter()
    for step in ("1e-9", "1e-320"):
        code = ds.dataset_main(["--grid", "--step", step, "--out", str(tmp_path / "x.parquet")])
        _one_line_error(capsys, code, "--step", str(ds.MAX_SAMPLE_INDICES))
    code = ds.dataset_main(["--grid", "--z-step", "1e-12", "--out", str(tmp_path / "x.parquet")])
    _one_line_error(capsys, code, "--z-step")
    assert time.perf_counter() - t0 < 5 and not ds.work_dir(tmp_path / "x.parquet").exists()


def test_a_dead_worker_process_is_one_line(monkeypatch, tmp_path, capsys):
    from concurrent.futures import Future
    from concurrent.futures.process import BrokenProcessPool

    class DeadPool:  # every worker "dies": what ProcessPoolExecutor reports when one is killed
        def __init__(self, *args, **kwargs):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def submit(self, fn, *args):
            fut = Future()
            fut.set_exception(BrokenProcessPool("A process in the process pool was terminated abruptly"))
            return fut

    monkeypatch.setattr(executors, "ProcessPoolExecutor", DeadPool)
    out = tmp_path / "x.parquet"
    code = ds.dataset_main(["--trajectory", "circle", "--samples", "6", "--chunk-size", "2", "--workers", "2",
                            "--out", str(out), "--quiet"])
    _one_line_error(capsys, code, "worker process died", "resume")
    monkeypatch.undo()
    assert ds.dataset_main(["--trajectory", "circle", "--samples", "6", "--chunk-size", "2", "--workers",
                            "2", "--out", str(out), "--quiet"]) == 0


def test_unexpected_error_of_an_explicit_model_is_one_line(monkeypatch, tmp_path, capsys):
    exact = pytest.importorskip("explicit.pkm_3ups_up.exact")

    def broken(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(exact, "evaluate_exact", broken)
    code = ds.dataset_main(["--trajectory", "circle", "--samples", "4", "--models", "exact",
                            "--out", str(tmp_path / "x.parquet"), "--quiet"])
    _one_line_error(capsys, code, "--models exact", "ZeroDivisionError", "chunk 0")


def test_explicit_output_of_unexpected_shape_is_an_error_not_null(monkeypatch, tmp_path, capsys):
    pytest.importorskip("explicit.pkm_3ups_up.exact")
    from compare.mechanisms.pkm_3ups_up import models

    real = models.evaluate_batch

    def two_legs(model, *args, **kwargs):
        b = real(model, *args, **kwargs)
        b.values["F"] = b["F"][:, :2]
        return b

    monkeypatch.setattr(models, "evaluate_batch", two_legs)
    code = ds.dataset_main(["--trajectory", "circle", "--samples", "4", "--models", "exact",
                            "--out", str(tmp_path / "x.parquet"), "--quiet"])
    _one_line_error(capsys, code, "--models exact", "output F has shape (4, 2)", "expected (4, 3)")
    assert not (tmp_path / "x.parquet").exists()


def test_any_other_exception_is_one_line_and_the_run_resumes(monkeypatch, tmp_path, capsys):
    out = tmp_path / "x.parquet"
    argv = ["--trajectory", "circle", "--samples", "6", "--chunk-size", "2", "--out", str(out), "--quiet"]

    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(ds_run, "_assemble", boom)
    _one_line_error(capsys, ds.dataset_main(argv), "RuntimeError", "disk on fire", "resume")
    monkeypatch.undo()
    assert len(list(ds.work_dir(out).glob("part-*.parquet"))) == 3  # nothing lost
    assert ds.dataset_main(argv) == 0 and ds.verify_file(out)[0]


def test_keyboard_interrupt_exits_130_and_resumes(monkeypatch, tmp_path, capsys):
    out, clean = tmp_path / "x.parquet", tmp_path / "clean.parquet"
    argv = ["--trajectory", "circle", "--samples", "6", "--chunk-size", "2", "--quiet"]
    assert ds.dataset_main(argv + ["--out", str(clean)]) == 0
    real = ds_run._write_part
    written = []

    def interrupted(*args):
        if written:
            raise KeyboardInterrupt
        real(*args)
        written.append(1)

    monkeypatch.setattr(ds_run, "_write_part", interrupted)
    assert ds.dataset_main(argv + ["--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert "resume" in err and "Traceback" not in err
    monkeypatch.undo()
    assert [p.name for p in ds.work_dir(out).glob("part-*.parquet")] == ["part-000000.parquet"]
    assert not (ds.work_dir(out) / "lock").exists()
    assert ds.dataset_main(argv + ["--out", str(out)]) == 0
    assert out.read_bytes() == clean.read_bytes()


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_non_finite_reference_outputs_are_skipped_and_counted(monkeypatch, tmp_path, backend):
    if backend == "python":
        real = ReferenceModel.inverse_dynamics

        def nan_where_y_positive(self, st, **kwargs):
            out = real(self, st, **kwargs)
            return dataclasses.replace(out, F=np.full(3, np.nan)) if st.x[1] > 1e-9 else out

        monkeypatch.setattr(ReferenceModel, "inverse_dynamics", nan_where_y_positive)
    else:
        real_batch = ReferenceModel.batch

        def nan_rows_where_y_positive(self, r_A, *args, **kwargs):
            out = real_batch(self, r_A, *args, **kwargs)
            out.values["F"][np.asarray(r_A)[:, 1] > 1e-9] = np.nan
            return out

        monkeypatch.setattr(ReferenceModel, "batch", nan_rows_where_y_positive)
    out = tmp_path / "x.parquet"
    assert ds.dataset_main(["--trajectory", "circle", "--samples", "8", "--out", str(out), "--quiet",
                            "--backend", backend]) == 0
    t = pq.read_table(out)
    # Eq. (31): y = 0.3 sin(0.4 pi t_k) > 0 for t_k = 0.625, 1.25, 1.875 s (k = 1, 2, 3)
    assert t.column("sample").to_pylist() == [0, 4, 5, 6, 7]
    assert ds.read_metadata(out)["stats"]["skipped"] == {"NonFiniteReference": 3}
    for name in t.column_names:
        if name.startswith("ref_"):
            col = t.column(name)
            assert col.null_count == 0 and np.all(np.isfinite(col.to_numpy())), name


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
    assert np.allclose([t_on[f"ref_tau_{i}"][k] for i in LEGS], F, rtol=1e-9)
    assert not np.allclose([t_on[f"ref_tau_{i}"][k] for i in LEGS], [t_off[f"ref_tau_{i}"][k] for i in LEGS],
                           rtol=1e-6, atol=0)


def test_grid_with_velocity_range_and_stale_temp_output(tmp_path):
    out = tmp_path / "g.parquet"
    stale = tmp_path / f"g.parquet.tmp-{_dead_pid()}"  # named like a temp file, but not in our work directory
    stale.write_bytes(b"junk")
    assert ds.dataset_main(["--grid", "--box", "-0.2", "0.2", "-0.2", "0.2", "1", "1", "--step", "0.2",
                            "--v-range", "-0.1", "0.3", "--out", str(out), "--quiet"]) == 0
    assert stale.read_bytes() == b"junk"  # not ours: never deleted
    t = pq.read_table(out).to_pydict()
    assert len(t["sample"]) == 9
    for ax in "xyz":
        assert all(-0.1 <= v <= 0.3 for v in t[f"v{ax}"]) and len(set(t[f"v{ax}"])) == 9
        assert all(v == 0.0 for v in t[f"a{ax}"])
    run = ds.read_metadata(out)["run"]["sampling"]
    assert run["mode"] == "grid" and run["v_range"] == [-0.1, 0.3] and run["planes"] == [1.3]


# ------------------------------------------------------------------ explicit models
def test_explicit_model_columns(tmp_path):
    pytest.importorskip("explicit.pkm_3ups_up.exact")
    published = pytest.importorskip("explicit.pkm_3ups_up.published")
    out = tmp_path / "m.parquet"
    assert ds.dataset_main(["--trajectory", "circle", "--samples", "6", "--models", "exact,published",
                            "--out", str(out), "--quiet"]) == 0
    t = pq.read_table(out)
    assert t.column_names == _expected_columns(True, ("ref", "exact", "published"))
    d = t.to_pydict()
    # the exact explicit model agrees with the reference (to round-off)
    for i in LEGS:
        assert np.allclose(d[f"exact_tau_{i}"], d[f"ref_tau_{i}"], rtol=1e-8)
    # published: null exactly where the model itself says F is undefined
    r = np.column_stack([d["x"], d["y"], d["z"]])
    v = np.column_stack([d["vx"], d["vy"], d["vz"]])
    a = np.column_stack([d["ax"], d["ay"], d["az"]])
    params = ds.params_from_dict(get("3ups_up"), ds.read_metadata(out)["parameters"])
    res = published.evaluate_published(params, r, v, a)
    assert t.column("published_tau_1").null_count == int((~np.asarray(res.F_defined)).sum())
    assert np.allclose(np.array(d["published_MCI_2"], dtype=float), res.MCI[:, 1], equal_nan=True)


def test_missing_model_module_is_a_clear_error(monkeypatch, tmp_path, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "explicit.pkm_3ups_up.exact", None)  # import raises ImportError
    code = ds.dataset_main(["--random", "3", "--models", "exact", "--out", str(tmp_path / "x.parquet")])
    err = capsys.readouterr().err
    assert code == 2 and "explicit/pkm_3ups_up/exact.py" in err and "Traceback" not in err


# ------------------------------------------------------------------ bad arguments
@pytest.mark.parametrize("argv, fragment", [
    (["--random", "-5", "--out", "{d}/x.parquet"], "--random -5"),
    (["--trajectory", "circle", "--samples", "0", "--out", "{d}/x.parquet"], "--samples 0"),
    (["--trajectory", "circle", "--random", "5", "--out", "{d}/x.parquet"], "exactly one sampling"),
    (["--random", "5"], "--out"),
    (["--random", "5", "--models", "exact,magic", "--out", "{d}/x.parquet"], "unknown variant 'magic' of 3ups_up"),
    (["--random", "5", "--out", "{d}/no/such/dir/x.parquet"], "does not exist"),
    (["--random", "5", "--out", "{d}"], "directory"),
    (["--trajectory", "spiral", "--out", "{d}/x.parquet"], "circle"),
    (["--grid", "--step", "-0.1", "--out", "{d}/x.parquet"], "--step"),
    (["--trajectory", "circle", "--samples", "100000000", "--out", "{d}/x.parquet"], "--samples"),
    (["--random", str(10 ** 12), "--out", "{d}/x.parquet"], "--random"),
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
    assert code == 2 and "out of reach" in capsys.readouterr().err  # told before any sampling
    code = ds.dataset_main(["--random", "2", "--box", "5", "6", "5", "6", "1", "1.2", "--out",
                            str(tmp_path / "x.parquet"), "--quiet"])
    assert code == 2 and "hardly intersects" in capsys.readouterr().err


def test_reference_cache_per_parameters_and_thread(params):
    """compute_chunk's model cache: built once per thread, rebuilt when the parameters change."""
    def job(p):
        return {"mechanism": "3ups_up", "params_json": json.dumps(p.to_dict(), sort_keys=True)}

    _, p1, first = chunk._reference(job(params))
    again = chunk._reference(job(params))[2]
    assert isinstance(first, ReferenceModel) and again is first and p1 == params
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented Table 3 I_u violation
        heavier = params.replace(m=params.m * 1.5)
    _, p2, other = chunk._reference(job(heavier))
    assert other is not first and p2.m == other.params.m == pytest.approx(1.5 * params.m)
    box = []
    th = threading.Thread(target=lambda: box.append(chunk._reference(job(params))[2]))
    th.start()
    th.join()
    assert box[0] is not first and box[0] is not other and box[0].params.m == params.m


def test_the_final_file_is_synced_while_it_streams(tmp_path, monkeypatch):
    """With a sync threshold of one byte every streamed part is flushed to disk as it is
    written (the final fsync then waits for the last part only); the file is unchanged."""
    calls = []
    real = getattr(os, "fdatasync", os.fsync)
    monkeypatch.setattr(final, "SYNC_BYTES", 1)
    monkeypatch.setattr(os, "fdatasync" if hasattr(os, "fdatasync") else "fsync",
                        lambda fd: (calls.append(fd), real(fd))[1])
    out = tmp_path / "s.parquet"
    meta = ds.generate(_cfg("--trajectory", "circle", "--samples", "40", "--chunk-size", "10", "--out", str(out)))
    assert len(calls) >= 4  # one per streamed part (plus the final fsync where fdatasync is fsync)
    assert ds.verify_file(out)[0] and meta["stats"]["rows"] == pq.read_table(out).num_rows


# ------------------------------------------------------------------ bounds and refused runs
@pytest.mark.parametrize("argv, fragments", [
    (["--random", "10", "--box", "-1e308", "1e308", "-1", "1", "0.9", "1.8"],
     ["--box -1e+308 1e+308", "XMIN = -1e+308", "[-10000, 10000] m"]),
    (["--random", "10", "--box", "-1", "1", "-1", "1", "0.9", "nan"], ["--box", "ZMAX = nan", "[-10000, 10000] m"]),
    (["--random", "10", "--a-range", "-1e308", "1e308"], ["--a-range -1e+308 1e+308", "[-1e+06, 1e+06] m/s^2"]),
    (["--random", "10", "--v-range", "-1e200", "1e200"], ["--v-range -1e+200 1e+200", "[-1000, 1000] m/s"]),
    (["--random", "10", "--v-range", "0", "inf"], ["--v-range 0 inf", "HI = inf", "[-1000, 1000] m/s"]),
    (["--random", "10", "--v-range", "1", "-1"], ["--v-range 1 -1", "LO <= HI"]),
    (["--grid", "--a-range", "-2e6", "0"], ["--a-range -2e+06 0", "LO = -2e+06", "[-1e+06, 1e+06] m/s^2"]),
])
def test_box_and_ranges_out_of_bounds_are_refused_up_front(argv, fragments, tmp_path, capsys):
    """Values whose widths or products overflow float64 are named with the valid range before
    the work directory exists (before: "x: entries must be finite", a wrong "hardly
    intersects" and a stale <out>.work that refused the corrected command)."""
    out = tmp_path / "e.parquet"
    err = _one_line_error(capsys, ds.dataset_main([*argv, "--out", str(out), "--quiet"]), *fragments)
    assert "finite" not in err.replace("not finite", "") and "hardly intersects" not in err and "unexpected" not in err
    assert not ds.work_dir(out).exists()
    assert ds.dataset_main(["--random", "10", "--out", str(out), "--quiet"]) == 0  # the corrected command


def test_ranges_at_their_bounds_give_finite_rows(tmp_path):
    out = tmp_path / "b.parquet"
    assert ds.dataset_main(["--random", "6", "--v-range", "-1000", "1000", "--a-range", "-1e6", "1e6",
                            "--out", str(out), "--quiet"]) == 0
    t = pq.read_table(out)
    assert t.num_rows == 6
    v = np.column_stack([t.column(c).to_numpy() for c in ("vx", "vy", "vz")])
    assert np.abs(v).max() <= 1000 and np.abs(v).max() > 10  # drawn from the whole range
    for name in ("ref_tau_1", "ref_F_a_1_1", "ref_M_CI_1_2"):
        assert np.all(np.isfinite(t.column(name).to_numpy())), name


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_first_chunk_refused_for_its_input_leaves_nothing_behind(workers, tmp_path, capsys):
    """No finished chunk, and the run created the work directory: it is removed, so the
    corrected command starts afresh instead of "cannot resume"."""
    out = tmp_path / "h.parquet"
    code = ds.dataset_main(["--random", "4", "--chunk-size", "2", "--workers", workers, "--box", "5", "6", "5", "6",
                            "1", "1.2", "--out", str(out), "--quiet"])
    err = _one_line_error(capsys, code, "hardly intersects", "rejected: WorkspaceError")
    assert "resume" not in err and not ds.work_dir(out).exists() and not out.exists()
    assert ds.dataset_main(["--random", "4", "--chunk-size", "2", "--out", str(out), "--quiet"]) == 0


def test_an_unexpected_error_before_any_chunk_has_no_resume_hint(monkeypatch, tmp_path, capsys):
    def boom(job):
        raise RuntimeError("no chunk today")

    monkeypatch.setattr(executors, "compute_chunk", boom)
    out = tmp_path / "u.parquet"
    err = _one_line_error(capsys, ds.dataset_main(["--random", "4", "--out", str(out), "--quiet"]), "no chunk today")
    assert "finished chunks are kept" not in err and not ds.work_dir(out).exists()


def test_finished_chunks_and_interrupted_runs_keep_their_work_directory(monkeypatch, tmp_path, capsys):
    """The cleanup of a refused run stops where a resume has something to offer: a finished
    chunk, a Ctrl-C, or a work directory an earlier run created."""
    real = executors.compute_chunk

    def argv(name):
        return ["--random", "6", "--chunk-size", "2", "--out", str(tmp_path / name), "--quiet"]

    def fail_on_chunk_1(job):
        if job["chunk"] == 1:
            raise ds.DatasetError("chunk 1 refused")
        return real(job)

    monkeypatch.setattr(executors, "compute_chunk", fail_on_chunk_1)
    _one_line_error(capsys, ds.dataset_main(argv("a.parquet")), "chunk 1 refused")
    assert [p.name for p in ds.work_dir(tmp_path / "a.parquet").glob("part-*")] == ["part-000000.parquet"]

    def interrupted(job):
        raise KeyboardInterrupt

    monkeypatch.setattr(executors, "compute_chunk", interrupted)  # Ctrl-C before any chunk finished
    assert ds.dataset_main(argv("b.parquet")) == 130
    capsys.readouterr()
    manifest = ds.work_dir(tmp_path / "b.parquet") / "manifest.json"
    assert manifest.exists()

    def refused(job):
        raise ds.DatasetError("refused")

    monkeypatch.setattr(executors, "compute_chunk", refused)  # the directory is the interrupted run's
    _one_line_error(capsys, ds.dataset_main(argv("b.parquet")), "refused")
    assert manifest.exists()
    monkeypatch.undo()
    assert ds.dataset_main(argv("a.parquet")) == 0 and ds.dataset_main(argv("b.parquet")) == 0
    assert pq.read_table(tmp_path / "a.parquet").equals(pq.read_table(tmp_path / "b.parquet"))


def test_verify_names_a_path_that_is_not_a_regular_file(tmp_path, capsys):
    fifo = tmp_path / "f.parquet"
    os.mkfifo(fifo)
    (tmp_path / "d.parquet").mkdir()
    for p in (fifo, tmp_path / "d.parquet"):
        _one_line_error(capsys, ds.dataset_main(["--verify", str(p)]), "not a regular file")
    _one_line_error(capsys, ds.dataset_main(["--verify", str(tmp_path / "none.parquet")]), "no such file")


def test_a_resumed_run_says_how_many_chunks_were_already_done(tmp_path, capsys):
    """The CLI of a run that resumes says so on stderr, with the count of finished chunks that
    the killed run left (3 of the 8 chunks of 30 rows by 4), and only then; the final line
    counts rows and chunks in words that agree with their numbers."""
    out = tmp_path / "resumed.parquet"
    argv = ["--random", "30", "--seed", "5", "--chunk-size", "4", "--out", str(out)]
    with pytest.raises(_Killed):
        ds.generate(_cfg(*argv), after_chunk=_kill_after(3))
    capsys.readouterr()
    assert ds.dataset_main(argv) == 0
    captured = capsys.readouterr()
    assert "resumed: 3 of 8 chunks were already done" in captured.err
    assert re.search(r"wrote .*: 30 rows \(8 chunks;", captured.out), captured.out
    fresh = tmp_path / "fresh.parquet"
    assert ds.dataset_main(["--random", "3", "--seed", "5", "--chunk-size", "4", "--out", str(fresh)]) == 0
    captured = capsys.readouterr()
    assert "resumed" not in captured.err
    assert re.search(r"wrote .*: 3 rows \(1 chunk;", captured.out), captured.out
