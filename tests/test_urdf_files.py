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
