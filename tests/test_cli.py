"""CLI: parser, inverse JSON for every model, urdf, bad input -> exit 2 with one line."""

import json

import numpy as np
import pytest

from compare.cli import build_parser, main
from urdf.pkm_3ups_up.generate import CLOSURE_NAME, URDF_NAME


def test_parser_knows_the_subcommands():
    p = build_parser()
    args = p.parse_args(["inverse", "--pose", "0.3", "0", "1.3", "--json", "--no-friction"])
    assert args.command == "inverse" and args.pose == [0.3, 0.0, 1.3] and args.friction is False
    for cmd in ("check", "dataset", "sensitivity", "urdf"):
        assert cmd in p._subparsers._group_actions[0].choices


@pytest.mark.parametrize("model", ["reference", "exact", "published"])
def test_inverse_json_has_the_same_keys_for_every_model(model, capsys):
    code = main(["inverse", "--model", model, "--pose", "0.3", "0", "1.3", "--velocity", "0", "0.377", "0",
                 "--acceleration", "-0.474", "0", "0", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("F", "M_CI", "MCI", "M_red", "units", "coordinates", "actuators", "q", "v", "a", "extras",
                "diagnostics", "model"):
        assert key in out
    assert np.asarray(out["M_CI"], float).shape == (3, 3) and len(out["MCI"]) == 3 and len(out["extras"]["L"]) == 3
    assert out["units"]["F"] == "N" and [c["name"] for c in out["coordinates"]] == ["x", "y", "z"]
    # the open tree: the actuated joints' coordinates are the leg lengths L
    assert [out["q"][j] for j in out["actuators"]] == pytest.approx(out["extras"]["L"], rel=1e-12)
    if model == "published":
        assert out["F"] is None and any("rank" in d for d in out["diagnostics"])
    else:
        assert len(out["F"]) == 3


def test_reference_and_exact_agree_through_the_cli(capsys):
    res = {}
    for model in ("reference", "exact"):
        main(["inverse", "--model", model, "--pose", "0.1", "-0.2", "1.35", "--velocity", "0.1", "0.2", "-0.1",
              "--acceleration", "0.5", "-1", "0.3", "--friction", "--json"])
        res[model] = json.loads(capsys.readouterr().out)
    assert np.allclose(res["reference"]["F"], res["exact"]["F"], rtol=1e-9, atol=0)


@pytest.mark.parametrize("argv, fragment", [
    (["inverse", "--pose", "0", "0", "3.0", "--json"], "stroke"),
    (["inverse", "--pose", "0", "0", "nan"], "finite"),
    (["inverse", "--pose", "0", "0", "1.3", "--params", "/nonexistent.toml"], "cannot read"),
    (["check", "--samples", "3"], "--samples"),
])
def test_bad_input_exits_2_with_one_line(argv, fragment, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv", [["inverse"], ["frobnicate"], ["inverse", "--pose", "a", "b", "c"],
                                  ["dataset", "--random", "four", "--out", "x.parquet"], []])
def test_usage_error_exits_2_with_one_line(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "error:" in err and "usage:" not in err


def test_urdf_command_writes_both_files(tmp_path, capsys):
    assert main(["urdf", "--out", str(tmp_path)]) == 0
    assert (tmp_path / URDF_NAME).is_file() and (tmp_path / CLOSURE_NAME).is_file()


def test_check_on_a_mechanism_without_the_papers_workspace_exits_2(tmp_path, params, capsys):
    f = tmp_path / "narrow.toml"
    f.write_text(params.replace(l_min=1.76, l_max=1.77).to_toml())
    assert main(["check", "--params", str(f), "--out", str(tmp_path / "r"), "--samples", "10", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "outside the valid range" in err and "Traceback" not in err


def test_a_reader_that_stops_early_is_not_a_verdict(tmp_path):
    """`pkm-xval check ... | head -1`: the pipe closes before the summary is printed; exit 141
    (128 + SIGPIPE), never 1 (which means "a term differs") or a traceback."""
    import subprocess
    import sys

    code = "import sys; from compare.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, "check", "--samples", "5", "--random", "0",
                             "--no-progress", "--out", str(tmp_path / "rep")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # the reader is gone before anything is written
    err = proc.stderr.read()
    assert proc.wait(timeout=300) == 141, err
    assert "Traceback" not in err and "error" not in err, err
    assert (tmp_path / "rep" / "report.html").is_file()  # the work itself completed


def test_a_stewart_pose_in_millimetres_gets_the_metres_hint(capsys):
    """As for the paper's mechanism: lengths divided by 1000 (angles kept) reach the workspace."""
    assert main(["inverse", "--mechanism", "stewart", "--pose", "20", "-10", "800", "0.05", "-0.04", "0.1"]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "inputs are in metres (SI): did you mean 0.02 -0.01 0.8 0.05 -0.04 0.1?" in err
    assert main(["inverse", "--mechanism", "stewart", "--pose", "0", "0", "8", "0", "0", "0"]) == 2
    assert "did you mean" not in capsys.readouterr().err  # 8 mm is not in the workspace either
