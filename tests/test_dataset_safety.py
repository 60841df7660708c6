"""`pkm-xval dataset` never deletes or overwrites what it did not create, and never hangs.

Each victim file must survive byte for byte; every refusal is exit 2 with one line.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from compare import dataset as ds
from compare.dataset import executors
from compare.dataset import run as ds_run
from compare.dataset.storage import WORK_MARKER

SMALL = ["--trajectory", "circle", "--samples", "4", "--chunk-size", "2", "--quiet"]


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _one_line_error(capsys, code, *fragments) -> str:
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for f in fragments:
        assert f in err, err
    return err


def _victims(d, n=3) -> dict:
    d.mkdir(parents=True, exist_ok=True)
    files = {d / f"precious-{k}.dat": os.urandom(64) for k in range(n)}
    for f, data in files.items():
        f.write_bytes(data)
    return files


def _intact(files: dict) -> bool:
    return all(f.exists() and f.read_bytes() == data for f, data in files.items())


def test_a_work_directory_symlink_is_refused_and_its_target_untouched(tmp_path, capsys):
    other = tmp_path / "elsewhere"
    victims = _victims(other)
    out = tmp_path / "x.parquet"
    ds.work_dir(out).symlink_to(other, target_is_directory=True)
    _one_line_error(capsys, ds.dataset_main(SMALL + ["--out", str(out)]), "symbolic link")
    assert _intact(victims) and sorted(p.name for p in other.iterdir()) == sorted(f.name for f in victims)
    assert not out.exists()


def test_a_work_directory_not_created_by_us_is_refused(tmp_path, capsys):
    out = tmp_path / "x.parquet"
    victims = _victims(ds.work_dir(out))  # the user's own directory that happens to have this name
    _one_line_error(capsys, ds.dataset_main(SMALL + ["--out", str(out)]), "not a pkm-xval work directory")
    assert _intact(victims) and not out.exists()


def test_user_files_inside_our_work_directory_survive_a_finished_run(tmp_path):
    out = tmp_path / "x.parquet"
    wd = ds._make_work_dir(out)[0]
    victims = _victims(wd)
    victims[wd / f"notes.tmp-{_dead_pid()}"] = b"named like a temp file, but not one of ours"
    for f, data in victims.items():
        f.write_bytes(data)
    assert ds.dataset_main(SMALL + ["--out", str(out)]) == 0
    assert _intact(victims) and ds.verify_file(out)[0]
    assert sorted(p.name for p in wd.iterdir()) == sorted(f.name for f in victims)  # only ours removed


def test_a_file_named_like_our_old_temp_files_beside_the_output_survives(tmp_path):
    out = tmp_path / "x.parquet"
    victim = tmp_path / "x.parquet.tmp-999999"
    victim.write_bytes(b"a user's file")
    dead = tmp_path / f"x.parquet.tmp-{_dead_pid()}"
    dead.write_bytes(b"another")
    assert ds.dataset_main(SMALL + ["--out", str(out)]) == 0
    assert victim.read_bytes() == b"a user's file" and dead.read_bytes() == b"another"


def test_an_output_that_is_a_device_is_refused(tmp_path, capsys):
    # the real /dev/full only through the validation (which writes nothing, even if it regressed)
    with pytest.raises(ds.DatasetError, match="not a regular file"):
        ds.check_out(Path("/dev/full"))
    # a whole run against a device node of our own (the same device as /dev/full)
    node = tmp_path / "full.parquet"
    try:
        os.mknod(node, 0o666 | stat.S_IFCHR, os.stat("/dev/full").st_rdev)
    except (OSError, AttributeError):
        pytest.skip("cannot create a device node here (not root)")
    before = os.lstat(node)
    _one_line_error(capsys, ds.dataset_main(SMALL + ["--out", str(node)]), "not a regular file")
    after = os.lstat(node)
    assert stat.S_ISCHR(after.st_mode) and (after.st_rdev, after.st_ino) == (before.st_rdev, before.st_ino)


def test_outputs_that_are_not_ours_to_replace_are_refused(tmp_path, capsys):
    fifo = tmp_path / "f.parquet"
    os.mkfifo(fifo)
    _one_line_error(capsys, ds.dataset_main(SMALL + ["--out", str(fifo)]), "not a regular file")
    assert fifo.exists() and not fifo.is_file()
    real = tmp_path / "real.parquet"
    real.write_bytes(b"the user's own file, not a dataset")
    link = tmp_path / "link.parquet"
    link.symlink_to(real)
    _one_line_error(capsys, ds.dataset_main(SMALL + ["--out", str(link)]), "symbolic link")
    _one_line_error(capsys, ds.dataset_main(SMALL + ["--out", str(real)]), "not a pkm-xval dataset")
    assert real.read_bytes() == b"the user's own file, not a dataset" and link.is_symlink()
    # a dataset of ours is replaced by the new run
    mine = tmp_path / "mine.parquet"
    assert ds.dataset_main(SMALL + ["--out", str(mine)]) == 0
    assert ds.dataset_main(["--trajectory", "circle", "--samples", "3", "--quiet", "--out", str(mine)]) == 0
    assert pq.read_metadata(mine).num_rows == 3


def test_csv_output_is_refused_not_silently_parquet(tmp_path, capsys):
    for name in ("x.csv", "x.txt", "x"):
        out = tmp_path / name
        _one_line_error(capsys, ds.dataset_main(SMALL + ["--out", str(out)]), "Parquet", ".parquet")
        assert not out.exists() and not ds.work_dir(out).exists()
    assert ds.dataset_main(SMALL + ["--out", str(tmp_path / "X.PARQUET")]) == 0


def test_an_empty_result_is_exit_2_not_a_zero_row_file(tmp_path, capsys):
    out = tmp_path / "x.parquet"
    # every grid point of this box lies outside the workspace
    code = ds.dataset_main(["--grid", "--box", "1.5", "1.7", "1.5", "1.7", "0", "1", "--step", "0.1",
                            "--out", str(out), "--quiet"])
    _one_line_error(capsys, code, "no sample lies in the workspace", "nothing written")
    assert not out.exists() and not ds.work_dir(out).exists()


def test_planes_in_millimetres_get_the_metres_hint(tmp_path, capsys):
    out = tmp_path / "x.parquet"
    code = ds.dataset_main(["--grid", "--planes", "1300", "--out", str(out), "--quiet"])
    _one_line_error(capsys, code, "out of reach", "inputs are in metres (SI): did you mean 1.3?")
    assert not out.exists()
    code = ds.dataset_main(["--random", "5", "--box", "-300", "300", "-300", "300", "1200", "1400",
                            "--out", str(out), "--quiet"])
    _one_line_error(capsys, code, "did you mean 0 0 1.3?")


# ------------------------------------------------------------------ distributed
# The scheduler and the runs against it are separate processes with deadlines: a regression
# (a hang) fails the test instead of blocking the suite, and no Dask state leaks between tests.
def _dataset_subprocess(argv: list[str], timeout: float = 90) -> subprocess.CompletedProcess:
    code = "import sys; from compare.dataset import dataset_main; sys.exit(dataset_main(sys.argv[1:]))"
    try:
        return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"dataset {' '.join(argv)}: still running after {timeout} s")


@pytest.fixture
def scheduler_without_workers(tmp_path):
    """A real Dask scheduler (its own process) on the loopback interface, with no worker."""
    pytest.importorskip("distributed")
    info = tmp_path / "scheduler.json"
    proc = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                             "--port", "0", "--no-dashboard", "--scheduler-file", str(info)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while not info.exists() and time.monotonic() - t0 < 60 and proc.poll() is None:
            time.sleep(0.2)
        if not info.exists():
            pytest.skip("the Dask scheduler did not start")
        time.sleep(0.2)  # the file is written whole before the scheduler listens
        yield json.loads(info.read_text())["address"]
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_a_scheduler_without_workers_fails_fast_keeping_finished_chunks(scheduler_without_workers, tmp_path,
                                                                        monkeypatch, capsys):
    out = tmp_path / "x.parquet"
    argv = ["--trajectory", "circle", "--samples", "6", "--chunk-size", "2", "--quiet", "--out", str(out)]
    real = ds_run._write_part

    def stop_after_one(*args):  # a first run that finished one chunk, then was interrupted
        real(*args)
        raise KeyboardInterrupt

    monkeypatch.setattr(ds_run, "_write_part", stop_after_one)
    assert ds.dataset_main(argv) == 130
    monkeypatch.undo()
    capsys.readouterr()
    wd = ds.work_dir(out)
    parts = {p.name: p.read_bytes() for p in wd.glob("part-*.parquet")}
    assert list(parts) == ["part-000000.parquet"]
    t0 = time.monotonic()
    res = _dataset_subprocess(argv + ["--scheduler", scheduler_without_workers, "--worker-timeout", "1"])
    assert time.monotonic() - t0 < 60  # before the fix: forever
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "no worker joined within 1 s" in res.stderr and "--worker-timeout" in res.stderr
    assert not (wd / "lock").exists()  # released
    assert {p.name: p.read_bytes() for p in wd.glob("part-*.parquet")} == parts  # kept
    assert ds.dataset_main(argv) == 0 and ds.verify_file(out)[0]  # and resumed without a scheduler


@pytest.mark.parametrize("address", ["ucx://127.0.0.1:1", "tls://127.0.0.1:1", "inproc://x", "foo://x"])
def test_unusable_scheduler_addresses_are_one_line(address, tmp_path):
    res = _dataset_subprocess(SMALL + ["--out", str(tmp_path / "x.parquet"), "--scheduler", address])
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "--scheduler" in res.stderr and "cannot connect" in res.stderr and "unexpected" not in res.stderr


def test_worker_timeout_must_be_positive(tmp_path, capsys):
    code = ds.dataset_main(SMALL + ["--out", str(tmp_path / "x.parquet"), "--worker-timeout", "0"])
    _one_line_error(capsys, code, "--worker-timeout")


def test_a_refused_first_chunk_removes_only_what_the_run_created(monkeypatch, tmp_path, capsys):
    """A run that created its work directory and fails before finishing a chunk removes its
    own files; a file someone put into the directory meanwhile survives (and so does the
    directory), and nothing beside the output is touched."""
    out = tmp_path / "x.parquet"
    beside = _victims(tmp_path / "beside")
    wd = ds.work_dir(out)
    inside = {}

    def refused(job):
        inside.update(_victims(wd, 1))  # e.g. a user's file dropped into the directory
        assert (wd / WORK_MARKER).exists() and (wd / "manifest.json").exists()
        raise ds.DatasetError("--box hardly intersects (simulated)")

    monkeypatch.setattr(executors, "compute_chunk", refused)
    _one_line_error(capsys, ds.dataset_main(SMALL + ["--out", str(out)]), "simulated")
    assert _intact(inside) and _intact(beside)
    assert sorted(p.name for p in wd.iterdir()) == sorted(p.name for p in inside)  # ours gone: marker, manifest, lock
    assert not out.exists()
