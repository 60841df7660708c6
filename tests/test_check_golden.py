"""The one check JSON keeps every finding of the paper's old one.

``tests/data/check_3ups_up_golden.json`` is the document of ``pkm-xval check --samples 60
--random 10 --grid-step 0.1`` written by the code before issue 21 (two roads, schema 1;
``elapsed_s`` and ``versions`` removed). Every number, string and boolean of it is mapped
to its place in the document of the one road (schema 2) and must be equal there: exactly
for verdicts, names, counts, booleans, states and parameters; to 1e-9 relative for
floating-point results (the same computation, so equal up to summation order); round-off
errors of agreeing terms (|err| < 1e-9 relative, backend-dependent) only by verdict.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from compare.cli import main

GOLDEN = Path(__file__).with_name("data") / "check_3ups_up_golden.json"
ARGS = ["--samples", "60", "--random", "10", "--grid-step", "0.1"]


def new_place(path: tuple) -> tuple:
    """Where the value at ``path`` of the schema-1 document lives in the schema-2 one."""
    head, rest = path[0], path[1:]
    if head == "root_cause":  # root_cause/<variant>/{lowest_differing, lowest_undefined, terms/<term>/...}
        variant, key, *tail = rest
        if key == "terms":
            return ("root_causes", variant, *tail)
        return (key, variant, *tail)
    if head == "terms" and len(rest) >= 2 and rest[1] == "peak_r_A":
        return ("terms", rest[0], "peak_x", *rest[2:])
    return path


def leaves(x, path=()):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from leaves(v, (*path, k))
    elif isinstance(x, list) and x and all(isinstance(v, (dict, list)) for v in x):
        for k, v in enumerate(x):
            yield from leaves(v, (*path, k))
    else:
        yield path, x


def at(doc, path):
    for k in path:
        doc = doc[k]
    return doc


@pytest.fixture(scope="module")
def docs(tmp_path_factory):
    out = tmp_path_factory.mktemp("golden")
    code = main(["check", *ARGS, "--out", str(out / "rep"), "--json", str(out / "now.json"), "--no-progress"])
    assert code == 0
    return json.loads(GOLDEN.read_text()), json.loads((out / "now.json").read_text())


def _roundoff(gold: dict, path: tuple) -> bool:
    """An error size of an agreeing term (round-off, backend-dependent)."""
    if path[0] != "terms" or path[-1] not in ("max_abs_err", "max_rel_err", "peak_state", "peak_r_A", "peak_t") \
            and "peak_r_A" not in path:
        return False
    return gold["terms"][path[1]]["verdict"] == "agrees"


def test_every_value_of_the_old_document_is_in_the_new_one(docs):
    gold, now = docs
    assert now["schema_version"] == 2 and "schema_version" not in gold
    n = 0
    for path, g in leaves(gold):
        if _roundoff(gold, path):
            continue
        v = at(now, new_place(path))
        if path == ("mechanism",):  # a label: the registry's title (Mechanism.title + citation) now
            assert "3UPS/UP parallel manipulator" in v and "Guo, Cheng, Pang" in v and "104509" in v
            continue
        if isinstance(g, float) and isinstance(v, (int, float)) and not isinstance(v, bool):
            assert v == pytest.approx(g, rel=1e-9, abs=1e-300) or (math.isnan(g) and math.isnan(v)), path
        elif isinstance(g, list) and g and all(isinstance(e, float) for e in g):
            assert v == pytest.approx(g, rel=1e-9), path
        else:
            assert v == g, path
        n += 1
    assert n > 1000  # the walk reached the numbers, not just the top keys


def test_agreeing_terms_keep_their_verdict_and_the_terms_their_order(docs):
    gold, now = docs
    assert [(t["term"], t["variant"], t["verdict"]) for t in gold["terms"]] == \
        [(t["term"], t["variant"], t["verdict"]) for t in now["terms"]]
    for g, t in zip(gold["terms"], now["terms"], strict=True):
        if g["verdict"] == "agrees" and not g["reference_zero"]:
            assert t["max_rel_err"] < g["rtol"]


def test_the_mapping_is_not_vacuous():
    # a value moved by the mapping is found at the new place only
    assert new_place(("root_cause", "published", "lowest_differing", 0)) == ("lowest_differing", "published", 0)
    assert new_place(("root_cause", "published", "terms", "M", "roots")) == ("root_causes", "published", "M", "roots")
    assert new_place(("terms", 3, "peak_r_A", 2)) == ("terms", 3, "peak_x", 2)
    assert new_place(("claims", 0, "holds")) == ("claims", 0, "holds")
