"""The console script's entry (compare/entry.py): interruptible while the CLI is imported."""

from __future__ import annotations

import builtins
from pathlib import Path

from compare import entry
from urdf.params_io import tomllib  # tomli on Python 3.10


def test_the_console_script_is_the_guarded_entry():
    meta = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert meta["project"]["scripts"]["pkm-xval"] == "compare.entry:main"


def test_ctrl_c_while_the_cli_is_imported_is_one_line(monkeypatch, capsys):
    real = builtins.__import__

    def interrupted(name, *args, **kwargs):
        if name == "compare.cli":
            raise KeyboardInterrupt
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", interrupted)
    assert entry.main(["mechanisms"]) == 130
    assert capsys.readouterr().err == "pkm-xval: interrupted\n"


def test_the_entry_runs_the_cli(capsys):
    assert entry.main(["mechanisms"]) == 0
    assert "3ups_up" in capsys.readouterr().out
