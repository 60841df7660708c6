"""The one check JSON keeps every finding of the paper's old one.

``tests/data/check_3ups_up_golden.json`` is the document of ``pkm-xval check --samples 60
--random 10 --grid-step 0.1`` written by the code before issue 21 (two roads, schema 1;
``elapsed_s`` and ``versions`` removed). Every number, string and boolean of it is mapped
to its place in the document of the one road (schema 2) and must be equal there: exactly
for verdicts, names, counts, booleans, states and parameters; to 1e-9 relative for
floating-point results (the same computation, so equal up to summation order); round-off
errors of agreeing terms (|err| < 1e-9 relative, backend-dependent) only by verdict, and
every other number at rounding level (below 1e-12: an attribution's error, the asymmetry
of M_CI, a figure's difference between two routes; above 1e15: the condition number of
a matrix singular to rounding) only by being at rounding level still, in numbers and in
texts (its digits differ between machines: AVX-512 or not).

Changed on purpose since (issue 24, :func:`issue24`): the diagnostics say "rank 2 of 3"
(was "rank [2] of 3"); Fig. 7 draws every curve friction off, so its old friction-on
numbers are gone and the printed curve's error is the old frictionless one. The claim
``y_trend``'s Spearman rho of MCI_1, an even function of y, is 0 (ties within rounding
share their rank since 2026-12-22; before, rounding broke them and the value differed
between machines).
"""

from __future__ import annotations

import json
import math
import re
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


#: Fig. 7 numbers of the friction-on reference the figure no longer draws (issue 24)
FIG7_FRICTION_ON = {"F_ref_max_abs", "F_ref_range", "friction", "printed_friction", "rel_err_exact",
                    "rel_err_printed_repaired", "friction_effect"}


def issue24(path: tuple, g):
    """(new path, expected value) of an old value after issue 24's changes; None to skip."""
    if path[:2] == ("figure_facts", "fig7"):
        if path[2] == "rel_err_printed_repaired_vs_frictionless":
            return ("figure_facts", "fig7", "rel_err_printed_repaired", *path[3:]), g
        if path[2] in FIG7_FRICTION_ON:
            return None
    if path[-1] == "mci1_spearman":
        # MCI_1 is even in y to rounding: its mirrored pairs are ties since the ranks take
        # values equal to 1e-12 as one (the old value, -2e-3 or -1e-4, was the machine's
        # rounding deciding the ties); the rank correlation of an even function is 0
        return path, 0.0
    if isinstance(g, str):
        g = g.replace("rank [2] of 3", "rank 2 of 3")
    elif isinstance(g, list) and all(isinstance(e, str) for e in g):
        g = [e.replace("rank [2] of 3", "rank 2 of 3") for e in g]
    return path, g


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


#: below this a number of the document is a rounding error: a difference, an asymmetry or
#: an error size of two computations that agree (the document holds no physical quantity
#: this small; the list is in the test below)
ROUNDING = 1e-12


#: above this a number of the document is the inverse of a rounding error (the condition
#: number of a matrix singular to rounding, S of Eq. 27)
SINGULAR = 1e15


def _rounding_error_size(path: tuple, g) -> bool:
    """A float of the old document at rounding level (not a term's, those go by verdict)."""
    return isinstance(g, float) and (0 < abs(g) < ROUNDING or abs(g) > SINGULAR)


#: a number below 1e-12, or above 1e15 or inf (the condition number of a matrix singular
#: to rounding), printed in a text
_ROUNDING_IN_TEXT = re.compile(r"\b(\d(\.\d+)?e(-(1[3-9]|[2-9]\d|\d{3})|\+(1[5-9]|[2-9]\d|\d{3}))|inf)\b")


def _rounding_digits(text):
    """``text`` (or a list of texts) with each rounding-level number in it as ``<rounding>``."""
    if isinstance(text, list):
        return [_rounding_digits(t) for t in text]
    return _ROUNDING_IN_TEXT.sub("<rounding>", text) if isinstance(text, str) else text


def test_every_value_of_the_old_document_is_in_the_new_one(docs):
    gold, now = docs
    assert now["schema_version"] == 2 and "schema_version" not in gold
    n = 0
    for path, g in leaves(gold):
        if _roundoff(gold, path):
            continue
        moved = issue24(path, g)
        if moved is None:
            continue
        new, g = moved
        v = at(now, new_place(new))
        if path == ("mechanism",):  # a label: the registry's title (Mechanism.title + citation) now
            assert "3UPS/UP parallel manipulator" in v and "Guo, Cheng, Pang" in v and "104509" in v
            continue
        if _rounding_error_size(path, g):
            # its digits are the machine's rounding (they differ between CPUs with and
            # without AVX-512); that it is at rounding level is the finding
            assert isinstance(v, (int, float)), (path, v)
            assert abs(v) < ROUNDING if abs(g) < ROUNDING else abs(v) > SINGULAR, (path, v)
        elif isinstance(g, float) and isinstance(v, (int, float)) and not isinstance(v, bool):
            assert v == pytest.approx(g, rel=1e-9, abs=1e-300) or (math.isnan(g) and math.isnan(v)), path
        elif isinstance(g, list) and g and all(isinstance(e, float) for e in g):
            assert v == pytest.approx(g, rel=1e-9), path
        elif isinstance(g, (str, list)) and isinstance(v, type(g)):
            assert _rounding_digits(v) == _rounding_digits(g), path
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


def test_the_generic_ablations_reproduce_the_paper_s(docs):
    # two routes: the paper's parameters changed (gravity = 0, I_mi -> 1e-12 I_mi) and the reference
    # rebuilt from them, against the generic study's closure file changed (gravity, armature -> 0)
    gold, now = docs
    old = {a["name"]: a for a in gold["ablations"]}
    rows = {r["switch"]: r for r in now["reference_ablations"]["rows"]}
    pairs = {"gravity": "gravity off", "armature": "rotor inertia off (I_mi -> 0, Eq. 26)",
             "friction": "friction on (Eqs. 28-30) vs off"}
    assert set(rows) == set(pairs)
    for switch, name in pairs.items():
        # I_mi -> 1e-12 I_mi leaves 1e-12 of the armature: equal to 1e-9, not exactly
        assert rows[switch]["max_rel_change_F"] == pytest.approx(old[name]["max_rel_change_F"], rel=1e-9)
        assert rows[switch]["max_rel_change_M_CI"] == pytest.approx(old[name]["max_rel_change_M_CI"], rel=1e-9,
                                                                    abs=1e-300)
    assert now["inertia_physicality"]["nonphysical"] == ["L1_cylinder", "L2_cylinder", "L3_cylinder"]
    principal = next(d for d in now["inertia_physicality"]["links"] if d["link"] == "L1_cylinder")["principal"]
    # the URDF link's inertia is the parameter I_u: the same principal moments as parameter_findings
    assert principal == pytest.approx(gold["parameter_findings"][0]["principal"], rel=1e-9)


def test_the_numbers_at_rounding_level_are_differences_of_agreeing_routes():
    # the rule above would hide a physical quantity this small: there is none
    gold = json.loads(GOLDEN.read_text())
    small = {tuple(k for k in p if isinstance(k, str)) for p, g in leaves(gold)
             if not _roundoff(gold, p) and _rounding_error_size(p, g)}
    names = {k[-1] for k in small}
    assert names <= {"max_rel_err", "measured", "max_abs_diff", "mci1_asymmetry", "rhs_e4_max",
                     "rel_err_exact", "S_cond_min", "S_cond_max"} | {n for n in names if "max_diff" in n}, names
