"""Root-cause analysis on synthetic dependency graphs, then on the registry's own graph."""

import pytest

from compare.registry import TERMS
from compare.rootcause import analyse, lowest_differing, lowest_undefined

# a -> b -> d, c -> d, d -> e; f is on its own; g <-> h is a cycle
DEPENDS = {"a": (), "b": ("a",), "c": (), "d": ("b", "c"), "e": ("d",), "f": (), "g": ("h",), "h": ("g", "a")}


def verdicts(**bad):
    v = dict.fromkeys(DEPENDS, "agrees")
    v.update(bad)
    return v


def test_an_error_starts_at_the_lowest_differing_term():
    v = verdicts(b="differs", d="differs", e="differs")
    assert lowest_differing(v, DEPENDS) == ["b"]
    rc = analyse(v, DEPENDS)
    assert rc["e"].roots == ("b",) and not rc["e"].lowest and rc["e"].bad_inputs == ("d",)
    assert rc["d"].bad_inputs == ("b",)  # c agrees: not blamed
    assert rc["b"].lowest and rc["b"].roots == ("b",)
    assert rc["a"].roots == () and not rc["a"].lowest


def test_two_independent_roots_meet_downstream():
    v = verdicts(a="differs", b="differs", c="differs", d="differs")
    assert lowest_differing(v, DEPENDS) == ["a", "c"]
    assert analyse(v, DEPENDS)["d"].roots == ("a", "c")


def test_a_term_differing_with_agreeing_inputs_is_its_own_root_even_downstream():
    v = verdicts(e="differs")
    assert lowest_differing(v, DEPENDS) == ["e"]


def test_undefinedness_starts_where_all_inputs_are_defined():
    # d cannot be computed although b (differing) and c are: d is where "undefined" starts
    v = verdicts(b="differs", d="undefined", e="undefined")
    assert lowest_undefined(v, DEPENDS) == ["d"]
    assert lowest_differing(v, DEPENDS) == ["b"]
    rc = analyse(v, DEPENDS)
    assert rc["e"].roots == ("d",)
    assert rc["d"].lowest and rc["d"].bad_inputs == ("b",)


def test_cycles_terminate():
    v = verdicts(g="differs", h="differs")
    assert lowest_differing(v, DEPENDS) == []  # each blames the other
    assert analyse(v, DEPENDS)["g"].roots == ()
    v = verdicts(a="differs", g="differs", h="differs")
    assert analyse(v, DEPENDS)["g"].roots == ("a",)


def test_bad_graphs_are_rejected():
    with pytest.raises(ValueError, match="unknown terms"):
        lowest_differing({"a": "agrees"}, {"a": ("zz",)})
    with pytest.raises(ValueError, match="verdict"):
        analyse({"a": "maybe"}, {})


def test_registry_dependencies_name_registered_terms():
    names = [t.name for t in TERMS]
    v = dict.fromkeys(names, "agrees")
    analyse(v, {t.name: t.depends for t in TERMS})  # raises on an unknown name
    assert all(t.name not in t.depends for t in TERMS)
    # units are declared for the absolute errors of every term
    assert all(t.unit for t in TERMS)
