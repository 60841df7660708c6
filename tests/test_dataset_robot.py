"""``dataset --robot PATH``: a robot from files through the dataset machinery (chunks,
workers that rebuild the robot from its options, checksum, resume identity)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from compare.cli import main
from compare.mechanisms.from_files.mechanism import RobotMechanism
from urdf.readers.read import read_robot

ROBOTS = Path(__file__).parent / "data" / "robots"
FIVEBAR = str(ROBOTS / "gepetto_fivebar")


def _rows(path):
    t = pq.read_table(path)
    return {c: np.asarray(t.column(c)) for c in t.column_names}


@pytest.mark.parametrize("argv", [["--trajectory", "default", "--samples", "24"],
                                  ["--random", "20", "--seed", "5", "--chunk-size", "8", "--workers", "2"]])
def test_rows_are_the_reference(tmp_path, argv):
    out = tmp_path / "fb.parquet"
    assert main(["dataset", "--robot", FIVEBAR, *argv, "--out", str(out)]) == 0
    cols = _rows(out)
    x = np.column_stack([cols["mot1"], cols["mot2"]])
    xd = np.column_stack([cols["mot1_dot"], cols["mot2_dot"]])
    xdd = np.column_stack([cols["mot1_ddot"], cols["mot2_ddot"]])
    mech = RobotMechanism(read_robot(FIVEBAR))
    ref = mech.reference_batch(None, x, xd, xdd, backend="python")
    np.testing.assert_allclose(np.column_stack([cols["ref_F_1"], cols["ref_F_2"]]), ref["F"], rtol=1e-9,
                               atol=1e-12)
    np.testing.assert_allclose(cols["ref_M_CI_1_2"], ref["M_CI"][:, 0, 1], rtol=1e-9)
    assert main(["dataset", "--verify", str(out)]) == 0


def test_resume_identity_names_the_files_and_what_was_read(tmp_path):
    """A resumed run must have read the same description: the identity carries the robot's
    options and the digest of its translation (another --home gives another assembly)."""
    from compare.cli import build_parser
    from compare.dataset import config_from_args

    def identity(*extra):
        args = build_parser().parse_args(["dataset", "--robot", FIVEBAR, "--random", "6", *extra,
                                          "--out", str(tmp_path / "x.parquet")])
        return config_from_args(args).identity()["robot"]

    a, b = identity(), identity()
    c = identity("--home", "mot1=1.0032044,passive1=-2.378,mot2=-0.2658418,passive2=2.592")
    assert a == b and a["robot"] == str(Path(FIVEBAR).resolve()) and len(a["description_sha256"]) == 64
    assert c["description_sha256"] != a["description_sha256"] and c["home"].startswith("mot1=")
