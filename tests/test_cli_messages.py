"""Messages that help (issue 24): every choice option suggests the closest choice, the metres
hint wherever states or planes are read, ``--version``, units in range messages. Each runs the
CLI's ``main`` in-process and reads its one-line error."""

from __future__ import annotations

import pytest

from compare.cli import main


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


def test_version_prints_the_installed_version_and_exits_0(capsys):
    from importlib import metadata

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"pkm-xval {metadata.version('pkm-xval')}"


@pytest.mark.parametrize("argv, meant", [
    (["chek"], "check"),                                                    # the subcommand
    (["check", "--backend", "compild"], "compiled"),                        # an argparse choice
    (["inverse", "--pose", "0", "0", "1.3", "--model", "publish"], "published"),  # a mechanism's variant
    (["inverse", "--mechanism", "stewart", "--pose", "0", "0", "0.8", "0", "0", "0", "--model", "exct"], "exact"),
])
def test_a_mistyped_choice_gets_the_closest_one(capsys, argv, meant):
    assert f"did you mean {meant!r}?" in _error(capsys, argv)


def test_a_choice_far_from_every_one_gets_no_guess(capsys):
    assert "did you mean" not in _error(capsys, ["check", "--backend", "gpu"])


def test_states_on_a_plane_typed_in_millimetres_get_the_metres_hint(capsys, tmp_path):
    err = _error(capsys, ["states", "--grid", "--planes", "1300", "--out", str(tmp_path / "s.csv")])
    assert "did you mean 1.3?" in err, err
    assert not (tmp_path / "s.csv").exists()


def test_own_terms_at_states_typed_in_millimetres_get_the_metres_hint(capsys, tmp_path):
    """States written by ``states`` (metres), then typed in millimetres: check --terms names the
    row and the pose in metres it likely means."""
    states = tmp_path / "s.csv"
    assert main(["states", "--random", "3", "--seed", "1", "--out", str(states)]) == 0
    capsys.readouterr()
    lines = states.read_text(encoding="utf-8").splitlines()
    header = next(i for i, ln in enumerate(lines) if ln.startswith("state_id"))
    first = lines[header + 1].split(",")
    mm = [f"{float(v) * 1000!r}" for v in first[1:4]]
    lines[header + 1] = ",".join([first[0], *mm, *first[4:]])
    states.write_text("\n".join(lines) + "\n", encoding="utf-8")
    terms = tmp_path / "t.csv"
    ids = [ln.split(",")[0] for ln in lines[header + 1:] if ln]
    terms.write_text("state_id,MCI_1,MCI_2,MCI_3\n" + "".join(f"{i},0.1,0.1,0.1\n" for i in ids), encoding="utf-8")
    err = _error(capsys, ["check", "--terms", str(terms), "--states", str(states)])
    expected = " ".join(f"{float(v):g}" for v in first[1:4])
    assert "row 1" in err and f"did you mean {expected}?" in err, err


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_a_stroke_outside_its_range_carries_the_unit(capsys, backend):
    """The reference's joint limit of a prismatic joint is in metres, on both backends."""
    err = _error(capsys, ["inverse", "--pose", "0", "0", "2.2", "--backend", backend])
    assert " m outside the valid range [0.95, 1.77] m" in err, err
