"""``dataset`` options: a sampling option is accepted only by a sampling that declares it
(compare.dataset.plan), the parser offers what the installed mechanisms declare, and a
mechanism of one's own adds a sampling through the interface alone (no code of
compare.dataset knows it)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pyarrow.parquet as pq
import pytest

from compare import dataset as ds
from compare.mechanisms.sampling import GENERIC_SAMPLINGS, Block, Sampling, SamplingOption


def _refused(capsys, argv, *fragments):
    assert ds.dataset_main([*argv, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for f in fragments:
        assert f in err[0], err


@pytest.mark.parametrize("argv, fragments", [
    (["--trajectory", "circle", "--v-range", "0", "1"], ["--v-range: applies to --grid, --random of 3ups_up",
                                                         "not to --trajectory"]),
    (["--random", "3", "--planes", "1.3"], ["--planes: applies to --grid of 3ups_up, not to --random"]),
    (["--random", "3", "--samples", "4"], ["--samples: applies to --trajectory of 3ups_up, not to --random"]),
    (["--grid", "--samples", "4"], ["--samples: applies to --trajectory of 3ups_up, not to --grid"]),
    (["--mechanism", "stewart", "--trajectory", "default", "--z-step", "0.1"],
     ["--z-step: stewart declares no --z-step", "--random N [--seed S]"]),
    (["--grid", "--random", "3"], ["choose exactly one sampling of 3ups_up", "(got --grid and --random)"]),
    ([], ["choose exactly one sampling of 3ups_up: --trajectory circle, --grid, --random N"]),
])
def test_an_option_the_chosen_sampling_does_not_declare_is_refused(argv, fragments, tmp_path, capsys):
    out = tmp_path / "x.parquet"
    _refused(capsys, [*argv, "--out", str(out)], *fragments)
    assert not out.exists() and not ds.work_dir(out).exists()


def test_default_names_the_papers_circle(tmp_path):
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    for name, out in (("circle", a), ("default", b)):
        assert ds.dataset_main(["--trajectory", name, "--samples", "5", "--out", str(out), "--quiet"]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert ds.read_metadata(b)["run"]["sampling"]["trajectory"] == "circle"


def test_the_help_lists_each_declared_option_with_who_declares_it(capsys):
    with pytest.raises(SystemExit):
        ds.build_dataset_parser(ds._Parser(prog="x")).parse_args(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--grid grid over workspace plane(s)" in text and "[3ups_up]" in text
    assert "NAME: circle [3ups_up], default" in text
    assert "--random N N random workspace states" in text  # every mechanism's: no owner named


# ------------------------------------------------------------------ a sampling of one's own
class SweepSampling(Sampling):
    """The trajectory's poses with the rates scaled by --gain (a sampling no built-in has)."""

    mode = "sweep"
    mode_option = SamplingOption("--sweep", {"type": int, "metavar": "N", "help": "N poses of the trajectory"})
    options = (SamplingOption("--gain", {"type": float, "metavar": "G", "help": "rate factor"}),)
    timed = False

    def plan(self, mech, params, args):
        return {"mode": "sweep", "n": int(args.sweep), "gain": 1.0 if args.gain is None else float(args.gain)}

    def n_indices(self, plan):
        return plan["n"]

    def block(self, mech, params, plan, chunk, start, stop, ref=None):
        st = mech.trajectory(plan["n"], params)
        k = np.arange(start, stop)
        return Block(k, st.x[k], plan["gain"] * st.xdot[k], st.xddot[k])

    def convention(self, plan):
        return f"trajectory poses, rates times {plan['gain']}"


@pytest.fixture
def sweeping(monkeypatch):
    """The four-bar of tests/generic_cases.py with the sweep sampling, installed."""
    from generic_cases import FrictionFourBar

    import compare.mechanisms

    class Sweeping(FrictionFourBar):
        name = "sweeping_fourbar"
        samplings: ClassVar[tuple] = (*GENERIC_SAMPLINGS, SweepSampling())

        def dataset_samplings(self):
            return self.samplings

    mech = Sweeping()
    real_get, real_available = compare.mechanisms.get, compare.mechanisms.available
    monkeypatch.setattr(compare.mechanisms, "get", lambda name: mech if name == mech.name else real_get(name))
    monkeypatch.setattr(compare.mechanisms, "available", lambda: {**real_available(), mech.name: mech})
    return mech


def test_a_mechanism_declares_a_sampling_of_its_own(sweeping, tmp_path, capsys):
    out = tmp_path / "s.parquet"
    assert ds.dataset_main(["--mechanism", sweeping.name, "--sweep", "8", "--gain", "3", "--chunk-size", "3",
                            "--out", str(out), "--quiet"]) == 0
    t = pq.read_table(out)
    st = sweeping.trajectory(8, sweeping.default_params())
    np.testing.assert_array_equal(t.column("theta").to_numpy(), st.x[:, 0])
    np.testing.assert_array_equal(t.column("theta_dot").to_numpy(), 3 * st.xdot[:, 0])
    assert t.column_names[:4] == ["sample", "theta", "theta_dot", "theta_ddot"]  # not timed: no t
    md = ds.read_metadata(out)
    assert md["run"]["sampling"] == {"mode": "sweep", "n": 8, "gain": 3.0} and ds.verify_file(out)[0]
    assert md["conventions"]["sampling"] == "trajectory poses, rates times 3.0"
    _refused(capsys, ["--mechanism", "stewart", "--sweep", "4", "--out", str(tmp_path / "x.parquet")],
             "--sweep: stewart declares no sweep sampling; its samplings: --trajectory default")
    _refused(capsys, ["--mechanism", sweeping.name, "--random", "4", "--gain", "2", "--out",
                      str(tmp_path / "x.parquet")], f"--gain: applies to --sweep of {sweeping.name}, not to --random")


def test_no_progress_hides_the_bar_only_as_in_check(tmp_path, capsys):
    """`--no-progress` (check's name) hides the progress bar; the closing line stays (a trial
    user lost it when --no-progress was --quiet); `--quiet` hides both."""
    from compare.cli import main

    out = tmp_path / "s.parquet"
    assert main(["dataset", "--mechanism", "stewart", "--random", "3", "--out", str(out), "--no-progress"]) == 0
    cap = capsys.readouterr()
    assert out.exists() and "Traceback" not in cap.err and f"wrote {out}: 3 rows" in " ".join(cap.out.split())
    out2 = tmp_path / "q.parquet"
    assert main(["dataset", "--mechanism", "stewart", "--random", "3", "--out", str(out2), "--quiet"]) == 0
    cap = capsys.readouterr()
    assert out2.exists() and cap.out == cap.err == ""
