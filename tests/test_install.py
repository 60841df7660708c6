"""The install route of the README: the build requirements the two README commands install
by hand (``build-requirements.txt``, for ``pip install --no-build-isolation``) are those
that pip's isolated build would install ([build-system] requires of pyproject.toml), and the
commands themselves use that route with the fixed build directory, so that the second
command reuses the first one's compiled core."""

from __future__ import annotations

import re
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def _requirements(path: Path) -> list[str]:
    lines = (line.split("#", 1)[0].strip() for line in path.read_text(encoding="utf-8").splitlines())
    return [line for line in lines if line]


def _name(req: str) -> str:
    return re.split(r"[<>=!~;\[ ]", req, maxsplit=1)[0].lower().replace("_", "-")


def test_build_requirements_file_holds_every_build_system_requirement_verbatim():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    declared = pyproject["build-system"]["requires"]
    listed = _requirements(ROOT / "build-requirements.txt")
    missing = [r for r in declared if r not in listed]
    assert not missing, f"build-requirements.txt lacks {missing} of pyproject's [build-system] requires"
    # anything beyond them is a build tool that the isolated build would fetch on its own
    extra = {_name(r) for r in listed} - {_name(r) for r in declared}
    assert extra <= {"cmake", "ninja"}, extra


def test_build_directory_is_fixed_so_a_second_install_reuses_the_build():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    build_dir = pyproject["tool"]["scikit-build"]["build-dir"]
    assert build_dir and not Path(build_dir).is_absolute() and "{" in build_dir  # per wheel tag, in the tree
    assert "build/" in (ROOT / ".gitignore").read_text(encoding="utf-8").split()


def test_both_readme_commands_install_without_build_isolation_from_the_same_requirements():
    commands = [line[2:] for line in (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
                if line.startswith("$ ")][:2]
    assert len(commands) == 2
    for cmd in commands:
        assert "pip install -r build-requirements.txt" in cmd, cmd
        assert "pip install --no-build-isolation -e " in cmd, cmd
        # the requirements come before the install that needs them
        assert cmd.index("build-requirements.txt") < cmd.index("--no-build-isolation"), cmd
