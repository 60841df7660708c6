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
    for key in ("F", "Mci", "MCI", "L", "diagnostics", "model"):
        assert key in out
    assert np.asarray(out["Mci"], float).shape == (3, 3) and len(out["MCI"]) == 3 and len(out["L"]) == 3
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
