"""The column rule of compare.dataset.columns for every installed mechanism, against the
mechanism's own declarations and its reference (not against the dataset code's own
naming): coordinates, rates, then ``<model>_<term>_<i>_<j>`` per declared term."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from compare.dataset.columns import column_docs, schema
from compare.mechanisms import Mechanism, available


@pytest.mark.parametrize("name", sorted(available()))
def test_columns_follow_the_declarations(name):
    mech = available()[name]
    p = mech.default_params()
    st = mech.trajectory(2, p)
    ref = mech.reference_batch(p, st.x[:1], st.xdot[:1], st.xddot[:1])
    by = {t.name: t for t in (*mech.terms, *mech.dataset_only_terms)}
    models = mech.variants[:2]
    want = ["sample", "t"] + [c.name for c in mech.coordinates]
    # the rate and acceleration names a coordinate declares, else <name>_dot, <name>_ddot
    want += [c.rate_name or f"{c.name}_dot" for c in mech.coordinates]
    want += [c.accel_name or f"{c.name}_ddot" for c in mech.coordinates]
    for prefix in ("ref", *models):
        for n in mech.dataset_terms:
            shape = np.shape(ref[by[n].key])[1:]
            want += [f"{prefix}_{n}" + "".join(f"_{i + 1}" for i in ix)
                     for ix in itertools.product(*(range(k) for k in shape))]
    docs = column_docs(mech, True, models, p)
    assert [d[0] for d in docs] == want
    units = dict((d[0], d[1]) for d in docs)
    c0 = mech.coordinates[0]
    assert units["t"] == "s" and units[c0.accel_name or f"{c0.name}_ddot"] == f"{c0.unit}/s^2"
    if name == "3ups_up":  # its files have always named the rates as its states files do
        assert want[5:11] == ["vx", "vy", "vz", "ax", "ay", "az"]
    for n in mech.dataset_terms:
        first = next(c for c in want if c.startswith(f"ref_{n}"))
        assert units[first] == (by[n].unit or "1"), first
    s = schema(mech, False, (), p)
    assert "t" not in s.names and str(s.field("sample").type) == "int64"


@pytest.mark.parametrize("name", sorted(available()))
def test_declared_shapes_are_the_references(name):
    """A mechanism that declares its terms' shapes (the paper's) declares those of its reference."""
    mech = available()[name]
    p = mech.default_params()
    assert mech.dataset_shapes(p) == Mechanism.dataset_shapes(mech, p)


def test_the_published_m_ci_keeps_its_printed_unit():
    mech = available()["3ups_up"]
    units = {d[0]: d[1] for d in column_docs(mech, False, ("exact", "published"))}
    assert units["published_M_CI_2_3"] == "kg*m" and units["exact_M_CI_2_3"] == units["ref_M_CI_2_3"] == "kg"
    assert units["ref_Ldot_1"] == "m/s" and units["ref_tau_1"] == "N" and units["ref_F_n_3_3"] == "N"
