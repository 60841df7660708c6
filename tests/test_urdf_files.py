"""urdf.files: outputs are created new; an existing file is never overwritten."""

from __future__ import annotations

import os

import pytest

from compare.cli import main
from urdf import CLOSURE_NAME, URDF_NAME, PkmXvalError
from urdf.files import OutputExistsError, refuse_existing, write_new, write_new_files


def test_write_new_creates_the_file_and_leaves_no_temporary(tmp_path):
    p = write_new(tmp_path / "a.txt", "héllo")
    assert p.read_bytes() == "héllo".encode()
    assert sorted(os.listdir(tmp_path)) == ["a.txt"]


def test_an_existing_file_survives_byte_for_byte(tmp_path):
    p = tmp_path / "mine.txt"
    p.write_bytes(b"user data")
    with pytest.raises(OutputExistsError, match="mine.txt.*exists.*--plot"):
        write_new(p, b"ours", "--plot")
    assert p.read_bytes() == b"user data"
    assert sorted(os.listdir(tmp_path)) == ["mine.txt"]


def test_a_dangling_symlink_is_refused(tmp_path):
    link = tmp_path / "link.txt"
    link.symlink_to(tmp_path / "elsewhere.txt")
    with pytest.raises(OutputExistsError):
        refuse_existing([link])
    with pytest.raises(OutputExistsError):
        write_new(link, "x")
    assert not (tmp_path / "elsewhere.txt").exists()


def test_several_files_all_or_none(tmp_path):
    (tmp_path / "b").write_text("keep")
    with pytest.raises(OutputExistsError):
        write_new_files([(tmp_path / "a", "1"), (tmp_path / "b", "2")])
    assert not (tmp_path / "a").exists() and (tmp_path / "b").read_text() == "keep"


def test_the_error_is_a_pkm_xval_error():
    assert issubclass(OutputExistsError, PkmXvalError)


def test_urdf_command_refuses_to_overwrite(tmp_path, capsys):
    assert main(["urdf", "--out", str(tmp_path)]) == 0
    (tmp_path / URDF_NAME).write_text("edited by hand")
    before = (tmp_path / CLOSURE_NAME).read_bytes()
    assert main(["urdf", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and URDF_NAME in err and "exists" in err
    assert (tmp_path / URDF_NAME).read_text() == "edited by hand"
    assert (tmp_path / CLOSURE_NAME).read_bytes() == before


def test_urdf_command_of_another_mechanism_refuses_too(tmp_path, capsys):
    assert main(["urdf", "--mechanism", "stewart", "--out", str(tmp_path)]) == 0
    names = sorted(os.listdir(tmp_path))
    assert main(["urdf", "--mechanism", "stewart", "--out", str(tmp_path)]) == 2
    assert sorted(os.listdir(tmp_path)) == names
    assert "exists" in capsys.readouterr().err


# ------------------------------------------------------------------ files pkm-xval rewrites (check --out)
def test_replace_own_replaces_only_pkm_xval_files(tmp_path):
    from urdf.files import is_ours, replace_own

    md = tmp_path / "report.md"
    replace_own(md, "# pkm-xval check: first\n")
    replace_own(md, "# pkm-xval check: second\n")  # its own: replaced
    assert md.read_text() == "# pkm-xval check: second\n" and sorted(os.listdir(tmp_path)) == ["report.md"]
    notes = tmp_path / "notes.md"
    notes.write_text("my notes about pkm-xval\n")  # names pkm-xval, but is not its report
    assert not is_ours(notes)
    with pytest.raises(OutputExistsError, match="not written by pkm-xval"):
        replace_own(notes, "# pkm-xval check\n")
    assert notes.read_text() == "my notes about pkm-xval\n"


def test_is_ours_by_kind(tmp_path):
    import json

    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from urdf.files import PNG_METADATA, is_ours

    fig = Figure()
    fig.add_subplot().plot([0, 1])
    ours, theirs = tmp_path / "a.png", tmp_path / "b.png"
    fig.savefig(ours, metadata=PNG_METADATA)
    fig.savefig(theirs)  # matplotlib's own metadata only
    assert is_ours(ours) and not is_ours(theirs)
    j = tmp_path / "doc.json"
    j.write_text(json.dumps({"terms": [], "versions": {"pkm-xval": "0.1.0"}}))
    assert is_ours(j)
    j.write_text(json.dumps({"pkm-xval": 1}))
    assert not is_ours(j)
    (tmp_path / "x.txt").write_text("pkm-xval")
    assert not is_ours(tmp_path / "x.txt") and not is_ours(tmp_path / "missing.md")


def test_check_keeps_files_it_did_not_write(tmp_path, capsys):
    out = tmp_path / "rep"
    argv = ["check", "--out", str(out), "--samples", "10", "--random", "0", "--no-progress"]
    assert main(argv) == 0
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(argv) == 0  # its own report and figures: replaced
    assert set(before) == {p.name for p in out.iterdir()}
    (out / "report.html").write_text("<html>the user's page</html>")
    capsys.readouterr()
    assert main(argv) == 2  # refused before the run
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "report.html" in err and "not written by pkm-xval" in err
    assert (out / "report.html").read_text() == "<html>the user's page</html>"
    (out / "report.html").unlink()
    (out / "fig6.png").write_bytes(b"\x89PNG\r\n\x1a\nsomebody's figure")
    assert main(argv) == 2
    assert (out / "fig6.png").read_bytes() == b"\x89PNG\r\n\x1a\nsomebody's figure"


@pytest.mark.parametrize(("argv", "last"), [
    (["--samples", "10", "--random", "0"], "fig11.png"),
    (["--mechanism", "stewart", "--samples", "12", "--random", "0"], "stewart_MCI_slice.png"),
])
def test_check_refuses_a_foreign_figure_before_writing_anything(tmp_path, capsys, argv, last):
    """The figure written last is somebody else's: the check stops before the run, so no
    report or other figure is left beside it."""
    out = tmp_path / "rep"
    out.mkdir()
    (out / last).write_bytes(b"\x89PNG\r\n\x1a\nsomebody's figure")
    assert main(["check", "--out", str(out), "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert last in err and "not written by pkm-xval" in err and len(err.strip().splitlines()) == 1
    assert [p.name for p in out.iterdir()] == [last]
    assert (out / last).read_bytes() == b"\x89PNG\r\n\x1a\nsomebody's figure"
