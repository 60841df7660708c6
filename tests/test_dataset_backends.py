"""``pkm-xval dataset`` with the compiled and the Python reference backend: the same
rows (sample indices, skip counts, candidates, values to 1e-12), the same errors."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from compare import dataset as ds


def _run(tmp_path, backend, argv):
    out = tmp_path / f"{backend}.parquet"
    code = ds.dataset_main(argv + ["--out", str(out), "--quiet", "--backend", backend])
    return code, out


@pytest.mark.parametrize("argv", [
    ["--random", "60", "--seed", "3", "--chunk-size", "25"],
    ["--trajectory", "circle", "--samples", "40", "--chunk-size", "16"],
    ["--grid", "--step", "0.25", "--planes", "1.2", "1.4", "--chunk-size", "30"],
    ["--random", "20", "--seed", "1", "--friction", "--v-range", "-0.2", "0.2"],
])
def test_same_rows_both_backends(tmp_path, argv):
    (cp, op), (cc, oc) = _run(tmp_path, "python", argv), _run(tmp_path, "compiled", argv)
    assert cp == cc == 0
    tp, tc = pq.read_table(op), pq.read_table(oc)
    assert tp.column_names == tc.column_names
    assert tp.column("sample").to_pylist() == tc.column("sample").to_pylist()
    mp, mc = ds.read_metadata(op), ds.read_metadata(oc)
    assert mp["stats"]["skipped"] == mc["stats"]["skipped"]
    assert mp["stats"]["candidates"] == mc["stats"]["candidates"]
    assert (mp["run"]["reference_backend"], mc["run"]["reference_backend"]) == ("python", "compiled")
    inputs = {"sample", "t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"}
    for name in tp.column_names:
        a, b = tp.column(name).to_numpy(), tc.column(name).to_numpy()
        if name in inputs:
            np.testing.assert_array_equal(a, b, err_msg=name)  # bit for bit
        else:  # reference outputs (ref_*): Newton stops at 1e-13, the rest is rounding
            assert np.abs(a - b).max() <= 1e-12 * max(np.abs(a).max(), 1e-300), name


def test_random_block_is_the_candidate_stream():
    """The paper's random candidates, drawn in blocks of any size, are the documented stream:
    chunk c's Generator(PCG64(SeedSequence(seed, spawn_key=(c,)))), 9 uniforms per candidate
    (position in the box, velocity in v_range, acceleration in a_range), one after another."""
    from compare.mechanisms import get
    from compare.mechanisms.pkm_3ups_up.dataset import BoxRandomSampling

    s = BoxRandomSampling()
    plan = {"mode": "random", "n_random": 10, "seed": 5, "box": [-1.0, 1.0, -1.0, 1.0, 0.9, 1.8],
            "v_range": [-0.3, 0.4], "a_range": [-1.0, 2.0]}
    mech = get("3ups_up")
    rng = s.rng(plan, 2)
    got = [s.draw(mech, None, plan, rng, n) for n in (64, 86)]
    one = np.random.Generator(np.random.PCG64(np.random.SeedSequence(5, spawn_key=(2,))))
    lo, hi = np.array([-1.0, -1.0, 0.9]), np.array([1.0, 1.0, 1.8])
    want = []
    for _ in range(150):
        u = one.random(9)
        want.append((lo + (hi - lo) * u[:3], -0.3 + 0.7 * u[3:6], -1.0 + 3.0 * u[6:]))
    for j in range(3):
        np.testing.assert_array_equal(np.vstack([g[j] for g in got]), np.array([w[j] for w in want]))


def test_hopeless_box_same_error(tmp_path, capsys):
    argv = ["--random", "5", "--box", "2", "3", "2", "3", "0.1", "0.2"]
    msgs = []
    for backend in ("python", "compiled"):
        code, _ = _run(tmp_path, backend, argv)
        assert code == 2
        msgs.append(capsys.readouterr().err)
    assert msgs[0] == msgs[1] and "hardly intersects" in msgs[0]
