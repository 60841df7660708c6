"""The package layout: no import circle anywhere, the layer contracts of pyproject.toml.

``tools/import_graph.py`` reads every import statement (also inside functions); the
layers themselves are import-linter's (``lint-imports``, run by the README's test
command); here they run too when import-linter is installed.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import import_graph  # noqa: E402


def test_no_import_circle_among_first_party_modules():
    graph = import_graph.edges(import_graph.modules())
    assert len(graph) > 50  # the walk found the packages
    assert import_graph.circles(graph) == []


def test_the_circle_finder_finds_a_circle():
    # a synthetic graph with a known answer: a -> b -> c -> a, and d -> a outside it
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_graph.circles(graph) == [["a", "b", "c"]]
    assert import_graph.circles({"a": {"b"}, "b": set()}) == []


def test_a_function_level_import_is_an_edge(tmp_path):
    pkg = tmp_path / "compare"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "low.py").write_text("def f():\n    from compare.high import g\n    return g\n")
    (pkg / "high.py").write_text("from compare.low import f\n")
    for other in ("urdf", "pinmodel", "explicit"):
        (tmp_path / other).mkdir()
    graph = import_graph.edges(import_graph.modules(tmp_path))
    assert graph["compare.low"] == {"compare.high"} and graph["compare.high"] == {"compare.low"}
    assert import_graph.circles(graph) == [["compare.high", "compare.low"]]


@pytest.mark.skipif(importlib.util.find_spec("importlinter") is None, reason="import-linter not installed")
def test_import_linter_contracts_are_kept():
    code = "import sys; from importlinter.cli import lint_imports_command as c; sys.exit(c(['--no-cache']))"
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "0 broken" in run.stdout
