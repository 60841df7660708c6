"""Docs that name what the program names: the term tables of the mechanism docs list only
terms that ``check`` and terms files know (docs/stewart.md once said ``F`` and ``lam`` where
the CLI says ``tau`` and ``lambda``)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _table_terms(doc: Path, heading: str) -> list[str]:
    """The backticked names in the first column of the table under ``heading``."""
    text = doc.read_text(encoding="utf-8")
    section = text.split(heading, 1)[1].split("\n## ", 1)[0]
    names = []
    for line in section.splitlines():
        if line.startswith("| `"):
            names += re.findall(r"`([^`]+)`", line.split("|")[1])
    return names


@pytest.mark.parametrize("mechanism, doc, heading", [("stewart", "docs/stewart.md", "| key | shape |")])
def test_a_mechanism_docs_term_table_names_its_terms(mechanism, doc, heading):
    from compare.mechanisms import get

    terms = {t.name for t in get(mechanism).terms}
    listed = _table_terms(ROOT / doc, heading)
    assert listed, "no term table found"
    unknown = [n for n in listed if n not in terms]
    assert not unknown, f"{doc} names terms that {mechanism} does not have: {unknown}"
