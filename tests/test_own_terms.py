"""Checking one's own model from values: states out, terms in, verdicts as for a built-in variant.

The "user" models are our own explicit variants exported to files: the exact one
must agree in every term, the published one must reproduce the built-in verdicts
exactly, and an error injected into one exported term must be reported there and
nowhere else.
"""

import json
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from compare.commands.own_terms import run_own_check
from compare.mechanisms.pkm_3ups_up.mechanism import MECHANISM
from compare.mechanisms.pkm_3ups_up.models import evaluate_batch
from compare.mechanisms.pkm_3ups_up.terms import AXES
from compare.models import Batch
from compare.own_terms import (
    STATE_ID,
    OwnTermsError,
    TermInfo,
    batch_columns,
    check_terms,
    column_names,
    describe_columns,
    lowest_differing,
    read_states,
    read_terms,
    write_states,
    write_terms,
)
from compare.registry import TERMS, Term, TermResult, compare_batches
from compare.tables import read_table, write_table

SPEC = MECHANISM.terms_spec()  # the paper's, made by the generic rule as every mechanism's

TERM_DEPENDS = {t.name: t.depends for t in TERMS}

FORMATS = (".csv", ".parquet", ".mat")
EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


@pytest.fixture(scope="module")
def setup(params):
    """12 states (8 on the Eq. 31 circle, 4 random with vertical motion), reference and both variants."""
    r1, v1, a1, _ = SPEC.sample(params, "trajectory", trajectory="circle", samples=8)
    r2, v2, a2, _ = SPEC.sample(params, "random", n=4, seed=5)
    q, qd, qdd = np.vstack([r1, r2]), np.vstack([v1, v2]), np.vstack([a1, a2])
    ref = evaluate_batch("reference", params, q, qd, qdd)
    exact = evaluate_batch("exact", params, q, qd, qdd)
    published = evaluate_batch("published", params, q, qd, qdd)
    return q, qd, qdd, ref, exact, published


@pytest.fixture
def states_file(tmp_path, params, setup):
    q, qd, qdd = setup[:3]
    return write_states(tmp_path / "states.csv", SPEC, params, q, qd, qdd, description="test states")


def _edit(batch: Batch, key: str, fn) -> Batch:
    values = dict(batch.values)
    values[key] = fn(np.array(batch[key], float))
    return Batch(batch.model, batch.r_A, batch.v_A, batch.vdot_A, values, dict(batch.defined))


# ------------------------------------------------------------------ declarations
def test_declared_shapes_units_and_dependencies_match_the_models(setup):
    ref = setup[3]
    assert [t.name for t in SPEC.terms] == [t.name for t in TERMS]
    for info in SPEC.terms:
        assert ref[info.term.key].shape[1:] == info.shape, info.name
        assert info.unit and info.unit == next(t.unit for t in TERMS if t.name == info.name)
    names = set(AXES)
    for name, deps in TERM_DEPENDS.items():
        assert set(deps) <= names - {name}, name
    # acyclic: a depth-first search never meets a term on its own path
    def visit(n, path):
        assert n not in path, f"cycle through {n}"
        for d in TERM_DEPENDS[n]:
            visit(d, path | {n})
    for n in TERM_DEPENDS:
        visit(n, frozenset())


def test_naming_rule_is_c_order_with_1_based_indices():
    info = SPEC.term("M_CI")
    assert column_names(info) == [f"M_CI_{i}_{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
    assert column_names(SPEC.term("tau")) == ["tau_1", "tau_2", "tau_3"]
    assert column_names(TermInfo(Term("s", "s", "", ""), (), "1")) == ["s"]
    # the element [leg, row, col] of a Batch lands in NAME_(leg+1)_(row+1)_(col+1)
    n = 2
    code = np.array([[[100 * i + 10 * j + k for k in range(3)] for j in range(3)] for i in range(3)], float)
    b = Batch("x", np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), {"J_Cri": np.stack([code] * n)})
    cols = batch_columns(b, SPEC, ["J_Cri"])
    assert cols["J_Cri_2_3_1"][0] == 120.0 and cols["J_Cri_1_1_3"][0] == 2.0 and len(cols) == 27
    text = describe_columns(SPEC)
    assert "M_CI_1_1 ... M_CI_3_3" in text and "J_Cri_1_1_1 ... J_Cri_3_3_3" in text and "vx  [m/s]" in text


# ------------------------------------------------------------------ states
@pytest.mark.parametrize("suffix", FORMATS)
def test_states_round_trip(tmp_path, params, setup, suffix):
    q, qd, qdd = setup[:3]
    path = write_states(tmp_path / f"s{suffix}", SPEC, params, q, qd, qdd, description="d", sampling={"mode": "x"})
    st = read_states(path, SPEC)
    assert np.array_equal(st.state_id, np.arange(len(q)))
    assert np.array_equal(st.q, q) and np.array_equal(st.qd, qd) and np.array_equal(st.qdd, qdd)
    meta = st.metadata
    assert meta["format"] == "pkm-xval-states/1" and meta["parameters"] == params.to_dict()
    assert meta["units"]["vz"] == "m/s" and meta["units"]["ax"] == "m/s^2" and meta["units"]["x"] == "m"
    assert meta["terms"]["M_CI"]["columns"][1] == "M_CI_1_2" and meta["terms"]["M_i"]["axes"][0] == "leg"
    assert read_table(path).names == [STATE_ID, "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"]


def test_states_refuse_to_overwrite_a_foreign_file(tmp_path, params, setup):
    q, qd, qdd = setup[:3]
    foreign = tmp_path / "mine.csv"
    foreign.write_text("a,b\n1,2\n")
    with pytest.raises(OwnTermsError, match="not a pkm-xval states file"):
        write_states(foreign, SPEC, params, q, qd, qdd)
    assert foreign.read_text() == "a,b\n1,2\n"
    ours = write_states(tmp_path / "s.csv", SPEC, params, q, qd, qdd)
    write_states(ours, SPEC, params, q[:3], qd[:3], qdd[:3])  # our own file may be replaced
    assert read_states(ours, SPEC).n == 3


# ------------------------------------------------------------------ the exact variant as a user's model
@pytest.mark.parametrize("suffix", FORMATS)
def test_exact_variant_exported_agrees_in_every_term(tmp_path, setup, states_file, suffix):
    q, _, _, ref, exact, _ = setup
    path = write_terms(tmp_path / f"exact{suffix}", exact, SPEC)
    own = read_terms(path, SPEC, states=states_file)
    assert own.name == "exact" and own.supplied == tuple(t.name for t in TERMS)
    assert np.array_equal(own.batch.r_A, q)
    res = check_terms(own, ref, SPEC)
    assert len(res) == len(TERMS) and all(r.verdict == "agrees" for r in res), [r for r in res if not r.agrees]
    assert lowest_differing(res, TERM_DEPENDS) == []


def test_values_written_like_matlab_writetable_agree(tmp_path, setup, states_file):
    """15 significant digits, no metadata line, the state columns repeated: still agrees, states still match."""
    _, _, _, ref, exact, _ = setup
    cols = read_table(write_terms(tmp_path / "e.csv", exact, SPEC, terms=["J", "M_i", "M_CI"])).columns
    lines = [",".join(cols)] + [",".join(f"{v:.15g}" for v in row) for row in zip(*cols.values(), strict=True)]
    p = tmp_path / "matlab.csv"
    p.write_text("\n".join(lines).replace("nan", "NaN") + "\n")
    own = read_terms(p, SPEC, states=states_file)
    assert [r.verdict for r in check_terms(own, ref, SPEC)] == ["agrees"] * 3
    # without --states the file's own (rounded) states are used: still a valid comparison
    own2 = read_terms(p, SPEC)
    assert np.allclose(own2.batch.r_A, ref.r_A, rtol=1e-14, atol=0)


# ------------------------------------------------------------------ the published variant as a user's model
@pytest.mark.parametrize("suffix", FORMATS)
def test_published_variant_exported_reproduces_the_builtin_verdicts(tmp_path, setup, states_file, suffix):
    _, _, _, ref, _, published = setup
    builtin = compare_batches(published, ref)
    own = read_terms(write_terms(tmp_path / f"paper{suffix}", published, SPEC), SPEC, states=states_file)
    mine = check_terms(own, ref, SPEC)
    assert [r.term for r in mine] == [r.term for r in builtin]
    for a, b in zip(mine, builtin, strict=True):
        assert (a.verdict, a.max_abs_err, a.max_rel_err, a.peak_state) == \
            (b.verdict, b.max_abs_err, b.max_rel_err, b.peak_state), a.term
    verdicts = {r.verdict for r in builtin}
    assert verdicts == {"agrees", "differs", "undefined"}  # every kind is exercised
    assert [c.to_dict() for c in lowest_differing(mine, TERM_DEPENDS)] == \
        [c.to_dict() for c in lowest_differing(builtin, TERM_DEPENDS)]


def test_undefined_at_some_states_is_compared_elsewhere(tmp_path, setup, states_file):
    _, _, _, ref, exact, _ = setup
    off = np.ones(exact.n, bool)
    off[[1, 4, 9]] = False
    masked = Batch("m", exact.r_A, exact.v_A, exact.vdot_A, exact.values, {"M_CI": off})
    builtin = {r.term: r for r in compare_batches(masked, ref)}["M_CI"]
    path = write_terms(tmp_path / "m.csv", masked, SPEC, terms=["M_CI"])
    assert np.isnan(read_table(path).columns["M_CI_2_3"][[1, 4, 9]]).all()
    (mine,) = check_terms(read_terms(path, SPEC, states=states_file), ref, SPEC)
    assert mine.to_dict() == {**builtin.to_dict(), "variant": "m"}
    assert "compared at 9 of 12 states" in mine.note


# ------------------------------------------------------------------ injected errors
@pytest.mark.parametrize("term, inject, peak", [
    ("M_i", lambda x: (x.__setitem__((7, 1, 2, 0), x[7, 1, 2, 0] + 0.05 * np.abs(x).max()), x)[1], 7),  # one element
    ("J_Cri", lambda x: (x.__setitem__((slice(None), 2), 1.01 * x[:, 2]), x)[1], None),  # one leg, every state
    ("J_Cui", lambda x: -x, None),  # one sign
])
def test_an_injected_error_is_found_in_that_term_only(tmp_path, setup, states_file, term, inject, peak):
    _, _, _, ref, exact, _ = setup
    user = _edit(exact, SPEC.term(term).term.key, inject)
    own = read_terms(write_terms(tmp_path / "user.parquet", user, SPEC), SPEC, states=states_file)
    res = {r.term: r for r in check_terms(own, ref, SPEC)}
    assert res[term].verdict == "differs"
    assert [n for n, r in res.items() if r.verdict != "agrees"] == [term]
    if peak is not None:
        assert res[term].peak_state == peak
    if term == "J_Cui":
        assert res[term].max_rel_err == pytest.approx(2.0, rel=1e-12)
    (cause,) = lowest_differing(list(res.values()), TERM_DEPENDS)
    assert cause.term == term and cause.lowest and cause.explained_by == ()


def test_an_error_that_propagates_is_traced_to_its_lowest_term(tmp_path, setup, states_file):
    """A user who exports J, M_i, M and tau, with an error in M_i carried into M and tau."""
    _, _, _, ref, exact, _ = setup
    user = exact
    for key in ("M_i", "A", "F"):
        user = _edit(user, key, lambda x: 1.002 * x)
    path = write_terms(tmp_path / "user.mat", user, SPEC, terms=["J", "M_i", "M", "tau"], with_states=False)
    own = read_terms(path, SPEC, states=states_file)
    res = check_terms(own, ref, SPEC)
    assert [(r.term, r.verdict) for r in res] == [("J", "agrees"), ("M_i", "differs"), ("M", "differs"),
                                                    ("tau", "differs")]
    causes = {c.term: c for c in lowest_differing(res, TERM_DEPENDS)}
    # M_i is written in J (compared, agrees) and J_wi (not compared, nor its own inputs J_w, L)
    assert causes["M_i"].lowest and set(causes["M_i"].unchecked) == {"J_wi", "J_w", "L"}
    assert not causes["M"].lowest and causes["M"].explained_by == ("M_i",)
    assert causes["tau"].explained_by == ("M_i",)  # M is explained by M_i itself, so only M_i is listed


def test_lowest_differing_on_a_small_graph():
    def r(name, verdict):
        return TermResult(name, "v", verdict, None, None, None, 1e-9, "")

    deps = {"a": (), "b": ("a",), "c": ("b",), "d": ("b", "x"), "x": ()}
    got = {c.term: c for c in lowest_differing([r("a", "agrees"), r("b", "differs"), r("c", "differs"),
                                                r("d", "differs"), r("x", "undefined")], deps)}
    assert got["b"].lowest and got["b"].unchecked == () and "every term it is computed from agrees" in got["b"].note
    assert not got["c"].lowest and got["c"].explained_by == ("b",)
    assert got["d"].explained_by == ("b",) and got["d"].unchecked == ("x",)
    only = lowest_differing([r("c", "differs")], deps)[0]
    assert only.lowest and only.unchecked == ("a", "b") and "not compared (a, b)" in only.note


# ------------------------------------------------------------------ bad files
def _exact_csv(tmp_path, setup, terms=("M_CI", "J")):
    return read_table(write_terms(tmp_path / "e.csv", setup[4], SPEC, terms=list(terms))).columns


def _write(tmp_path, cols, name="bad.csv", meta=None):
    return write_table(tmp_path / name, cols, meta)


@pytest.mark.parametrize("edit, fragment", [
    (lambda c: c.update(M_CI_1_21=c.pop("M_CI_1_2")), "unknown column 'M_CI_1_21' (did you mean 'M_CI_1_2'?)"),
    (lambda c: c.update(Mci_1_1=c.pop("M_CI_1_1")), "unknown column 'Mci_1_1' (did you mean 'M_CI_1_1'?)"),
    (lambda c: c.pop(STATE_ID), "missing column 'state_id'"),
    (lambda c: c["y"].__setitem__(3, c["y"][3] + 1e-6), "the state of state_id 3 does not match the states file"),
    (lambda c: c["M_CI_2_2"].__setitem__(5, np.nan), "M_CI_2_2 is NaN at state_id 5 while other columns of M_CI"),
    (lambda c: c["z"].__setitem__(2, np.nan), "state column 'z' is nan in row 3 (state_id 2)"),
    (lambda c: c.pop("M_CI_3_3"), "term M_CI is incomplete: 8 of 9 columns, missing M_CI_3_3"),
    (lambda c: c[STATE_ID].__setitem__(0, 99), "state_id 99 is not in the states file"),
    (lambda c: c[STATE_ID].__setitem__(0, 1), "state_id 1 appears 2 times"),
    (lambda c: c.__setitem__(STATE_ID, c[STATE_ID] + 0.5), "state_id in row 1 is 0.5"),
    (lambda c: c[STATE_ID].__setitem__(3, -1), "state_id in row 4 is -1.0; must be a non-negative integer"),
    (lambda c: c["J_1_1"].__setitem__(0, np.inf), "J_1_1 is inf at state_id 0"),
    (lambda c: c.update(M_CI_12=c["M_CI_1_2"]), "columns 'M_CI_1_2' and 'M_CI_12' are the same element of M_CI"),
    (lambda c: [c.pop(k) for k in list(c) if k.startswith(("M_CI", "J_"))], "no term columns"),
    (lambda c: [c.__setitem__(k, v[:0]) for k, v in list(c.items())], "no rows"),
])
def test_bad_terms_files(tmp_path, setup, states_file, edit, fragment):
    cols = _exact_csv(tmp_path, setup)
    edit(cols)
    with pytest.raises(OwnTermsError) as exc:
        read_terms(_write(tmp_path, cols), SPEC, states=states_file)
    assert fragment in str(exc.value) and "bad.csv" in str(exc.value)


def test_a_negative_state_id_is_refused_also_without_a_states_file(tmp_path, setup):
    """Without a states file nothing looks the rows up: the identifier rule alone refuses -1."""
    cols = _exact_csv(tmp_path, setup)
    cols[STATE_ID] = cols[STATE_ID] - 1  # -1, 0, 1, ...: unique integers, the first negative
    with pytest.raises(OwnTermsError, match=r"state_id in row 1 is -1.0; must be a non-negative integer"):
        read_terms(_write(tmp_path, cols), SPEC)


def test_a_terms_peak_is_reported_at_the_files_state_id(tmp_path, setup, states_file):
    """A terms file for states 2, 5, 9, 11 of the states file (4 rows), with an error injected
    at state_id 9 (row 3 of the file): the peak is state 9, the identifier the user wrote."""
    _, _, _, ref, exact, _ = setup
    ids = np.array([2, 5, 9, 11])
    user = _edit(exact.take(ids), "M_CI", lambda x: (x.__setitem__((2, 0, 1), x[2, 0, 1] * 1.5), x)[1])
    path = write_terms(tmp_path / "subset.csv", user, SPEC, terms=["M_CI"], state_id=ids)
    own = read_terms(path, SPEC, states=states_file)
    assert np.array_equal(own.states.state_id, ids)
    (res,) = check_terms(own, ref.take(ids), SPEC)
    assert res.verdict == "differs" and res.peak_state == 9


def test_a_generic_mechanisms_columns_carry_the_si_units_of_its_coordinates_and_terms():
    """The own-terms declarations of any mechanism (mechanism_spec): coordinate c in its unit,
    c_dot in unit/s, c_ddot in unit/s^2; each term in its declared unit, named by the rule."""
    from generic_cases import MECHANISM

    from compare.mechanisms.terms_spec import mechanism_spec

    spec = mechanism_spec(MECHANISM)
    assert [(n, u) for n, u, _ in spec.state_columns] == [("theta", "rad"), ("theta_dot", "rad/s"),
                                                         ("theta_ddot", "rad/s^2")]
    assert {t.name: (t.unit, t.shape) for t in spec.terms} == {"tau": ("N*m", (1,)), "J": ("1", (1, 1)),
                                                                "M_CI": ("kg*m^2", (1, 1))}
    assert column_names(spec.term("tau")) == ["tau_1"] and column_names(spec.term("M_CI")) == ["M_CI_1_1"]
    two_by_three = TermInfo(Term("X", "X", "", ""), (("row", 2), ("col", 3)), "m")
    assert column_names(two_by_three) == ["X_1_1", "X_1_2", "X_1_3", "X_2_1", "X_2_2", "X_2_3"]


def test_a_generic_mechanisms_reference_gets_the_friction_option():
    """The own-terms reference of a generic mechanism with a friction pair: friction=True adds
    the pair's torque, the closed form of tests/generic_cases.py."""
    from generic_cases import MECHANISM, friction_torque, joint_rates

    from compare.mechanisms.terms_spec import mechanism_spec

    spec = mechanism_spec(MECHANISM)
    p = MECHANISM.default_params()
    st = MECHANISM.trajectory(6, p)
    on = spec.reference(p, st.x, st.xdot, st.xddot, friction=True)
    off = spec.reference(p, st.x, st.xdot, st.xddot, friction=False)
    rates = joint_rates(MECHANISM, p, st.x, st.xdot)
    want = friction_torque(rates[:, 0], rates[:, 1], st.xdot[:, 0])
    assert np.abs(want).min() > 1e-3
    assert np.abs(on["F"][:, 0] - off["F"][:, 0] - want).max() <= 1e-7 * np.abs(want).max()


def test_units_metadata_must_be_si(tmp_path, setup, states_file):
    cols = _exact_csv(tmp_path, setup)
    for units, fragment in (({"x": "mm"}, "column 'x' has unit 'mm' in the file's metadata; pkm-xval expects SI 'm'"),
                            ({"M_CI_1_1": "kg*m"}, "'M_CI_1_1' has unit 'kg*m'"),
                            ({"vz": "mm/s"}, "expects SI 'm/s'")):
        with pytest.raises(OwnTermsError, match="bad.csv") as exc:
            read_terms(_write(tmp_path, cols, meta={"units": units}), SPEC, states=states_file)
        assert fragment in str(exc.value)
    ok = _write(tmp_path, cols, "ok.csv", meta={"units": {"x": "m", "J_1_1": "", "M_CI_1_1": "kg", "az": "m/s2"}})
    assert read_terms(ok, SPEC, states=states_file).supplied == ("J", "M_CI")


def test_the_compact_spelling_is_accepted(tmp_path, setup, states_file):
    _, _, _, ref, exact, _ = setup
    cols = _exact_csv(tmp_path, setup, terms=("M_CI",))
    cols = {("M_CI_" + k[5] + k[7] if k.startswith("M_CI") else k): v for k, v in cols.items()}
    assert "M_CI_12" in cols and "M_CI_33" in cols and "M_CI_1_2" not in cols
    own = read_terms(_write(tmp_path, cols, "compact.csv"), SPEC, states=states_file)
    assert [r.verdict for r in check_terms(own, ref, SPEC)] == ["agrees"]


def test_states_required_without_a_states_file(tmp_path, setup):
    cols = _exact_csv(tmp_path, setup)
    cols.pop("vx")
    with pytest.raises(OwnTermsError, match="missing state column 'vx'"):
        read_terms(_write(tmp_path, cols), SPEC)


def test_a_bad_states_file(tmp_path, params, setup):
    q, qd, qdd = setup[:3]
    cols = read_table(write_states(tmp_path / "s.csv", SPEC, params, q, qd, qdd)).columns
    cols["xx"] = cols["x"]
    with pytest.raises(OwnTermsError, match="unknown column 'xx' in a states file"):
        read_states(_write(tmp_path, cols, "s2.csv"), SPEC)


# ------------------------------------------------------------------ parameters of the check
def test_parameters_come_from_the_states_file(tmp_path, params, setup):
    q, qd, qdd = setup[0][:4], setup[1][:4], setup[2][:4]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the default's documented Table 3 inertia warning
        other = params.replace(m_l=35.0, l_u2=0.15)
    states = write_states(tmp_path / "s.parquet", SPEC, other, q, qd, qdd)
    user = evaluate_batch("exact", other, q, qd, qdd)
    terms = write_terms(tmp_path / "t.csv", user, SPEC, terms=["M_i", "M_CI"], with_states=False)
    doc = run_own_check(SPEC, terms, states_path=states)
    assert doc["parameters"]["m_l"] == 35.0 and doc["summary"]["t"]["agrees"] == 2
    with pytest.raises(OwnTermsError, match="recorded mechanism parameters differ from those of --params .*l_u2"):
        run_own_check(SPEC, terms, states_path=states, params=params)


# ------------------------------------------------------------------ command line
def test_states_command_in_every_format(tmp_path, capsys):
    for suffix, argv in ((".csv", ["--trajectory", "circle", "--samples", "10"]), (".mat", ["--random", "3"]),
                         (".parquet", ["--grid", "--step", "0.2", "--planes", "1.2", "1.4"])):
        out = tmp_path / f"s{suffix}"
        assert main(["states", *argv, "--out", str(out)]) == 0
        st = read_states(out, SPEC)
        assert st.n >= 3 and st.metadata["sampling"]["mode"] in ("trajectory", "random", "grid")
        text = capsys.readouterr().out
        assert f"wrote {out}: {st.n} states" in text and "pkm-xval check --terms" in text
    assert set(read_states(tmp_path / "s.parquet", SPEC).q[:, 2]) == {1.2, 1.4}
    assert np.all(read_states(tmp_path / "s.parquet", SPEC).qd == 0)


@pytest.mark.parametrize("argv, fragment", [
    (["states", "--out", "x.csv"], "choose exactly one sampling"),
    (["states", "--grid", "--random", "3", "--out", "x.csv"], "got --grid and --random"),
    (["states", "--random", "3", "--out", "x.txt"], "unknown file type '.txt'"),
    (["states", "--trajectory", "square", "--out", "x.csv"], "declares one trajectory, 'default' or 'circle'"),
    (["states", "--random", "0", "--out", "x.csv"], "--random 0"),
    (["states", "--grid", "--planes", "3.0", "--out", "x.csv"], "no workspace point"),
    (["check", "--terms", "missing.csv"], "'missing.csv': no such file"),
    (["check", "--terms", "t.csv", "--states", "missing.csv"], "--states 'missing.csv': no such file"),
    (["check", "--states", "t.csv"], "apply to --terms FILE only"),
])
def test_cli_bad_input_exits_2_with_one_line(tmp_path, monkeypatch, capsys, argv, fragment):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.csv").write_text("state_id,L_1\n0,1\n")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "x.csv").exists()


def test_check_terms_end_to_end(tmp_path, capsys, params):
    states = tmp_path / "states.mat"
    assert main(["states", "--trajectory", "circle", "--samples", "6", "--out", str(states)]) == 0
    st = read_states(states, SPEC)
    user = evaluate_batch("exact", params, st.q, st.qd, st.qdd)
    good = write_terms(tmp_path / "good.csv", user, SPEC, terms=["J", "J_Cri", "J_Cui", "J_wi", "M_i", "M_CI"],
                       with_states=False)
    capsys.readouterr()
    out, js = tmp_path / "rep", tmp_path / "c.json"
    assert main(["check", "--terms", str(good), "--states", str(states), "--out", str(out), "--json", str(js)]) == 0
    doc = json.loads(js.read_text())
    assert doc["variant"] == "good" and doc["summary"] == {"good": {"agrees": 6, "differs": 0, "undefined": 0}}
    assert (out / "report.md").is_file() and (out / "report.html").is_file()
    assert "good: 6 agree, 0 differ, 0 undefined" in capsys.readouterr().out
    bad = write_terms(tmp_path / "bad.csv", _edit(user, "M_i", lambda x: -x), SPEC, terms=["J", "M_i", "M_CI"],
                      with_states=False)
    assert main(["check", "--terms", str(bad), "--states", str(states), "--out", str(out), "--name", "mine",
                 "--json", str(js)]) == 1
    doc = json.loads(js.read_text())
    assert doc["variant"] == "mine" and list(doc["root_causes"]["mine"]) == ["M_i"]
    text = capsys.readouterr().out
    assert "lowest differing: M_i" in text
    assert "lowest differing term" in (out / "report.md").read_text()


# ------------------------------------------------------------------ Octave (optional)
@pytest.mark.skipif(shutil.which("octave-cli") is None, reason="GNU Octave (octave-cli) is not installed")
def test_octave_script_computes_m_ci_that_agrees(tmp_path, params):
    """docs/examples/mci_from_terms.m reads the states file and exported J, M (exact model) and computes
    M_CI = M J^-1 in Octave; pkm-xval compares that against the Pinocchio reference's M_CI."""
    states = tmp_path / "states.csv"
    assert main(["states", "--random", "5", "--seed", "2", "--out", str(states)]) == 0
    st = read_states(states, SPEC)
    jm = write_terms(tmp_path / "jm.csv", evaluate_batch("exact", params, st.q, st.qd, st.qdd), SPEC,
                     terms=["J", "M"], with_states=False)
    out = tmp_path / "mci.csv"
    script = f"addpath('{EXAMPLES}'); mci_from_terms('{states}', '{jm}', '{out}')"
    proc = subprocess.run(["octave-cli", "--no-gui", "--quiet", "--no-init-file", "--eval", script],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    doc = run_own_check(SPEC, out, states_path=states)
    (t,) = doc["terms"]
    assert t["term"] == "M_CI" and t["verdict"] == "agrees" and t["max_rel_err"] < 1e-12


@pytest.mark.skipif(shutil.which("octave-cli") is None, reason="GNU Octave (octave-cli) is not installed")
def test_octave_leg_kinematics_example(tmp_path, params):
    """docs/examples/legs_example.m codes the printed Eqs. 2, 4, 5 in Octave from the .mat states file:
    its L, J, J_w equal the published variant's, and the check finds J_w where the error enters."""
    states = tmp_path / "states.mat"
    assert main(["states", "--trajectory", "circle", "--samples", "12", "--out", str(states)]) == 0
    out = tmp_path / "legs.mat"
    script = f"addpath('{EXAMPLES}'); legs_example('{states}', '{out}')"
    proc = subprocess.run(["octave-cli", "--no-gui", "--quiet", "--no-init-file", "--eval", script],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    own = read_terms(out, SPEC, states=states)
    assert own.supplied == ("L", "J", "J_w")
    st = own.states
    published = evaluate_batch("published", params, st.q, st.qd, st.qdd)
    for key in own.supplied:
        assert np.allclose(own.batch[key], published[key], rtol=1e-12, atol=1e-15), key
    doc = run_own_check(SPEC, out, states_path=states)
    assert [(t["term"], t["verdict"]) for t in doc["terms"]] == [("L", "agrees"), ("J", "differs"),
                                                                   ("J_w", "differs")]
    causes = doc["root_causes"][doc["variant"]]
    assert causes["J_w"]["lowest"] and list(causes["J"]["explained_by"]) == ["J_w"]


def test_check_terms_end_to_end_on_the_stewart_platform(tmp_path, capsys):
    """The second mechanism through the same workflow: its states file (parameters recorded
    in the metadata), its reference's values as the user's, then one term negated."""
    from compare.mechanisms import get
    from compare.mechanisms.terms_spec import mechanism_spec

    mech = get("stewart")
    spec = mechanism_spec(mech)
    states = tmp_path / "states.csv"
    assert main(["states", "--mechanism", "stewart", "--random", "5", "--out", str(states)]) == 0
    st = read_states(states, spec)
    assert st.n == 5 and st.metadata["parameters"] == mech.default_params().to_dict()
    ref = mech.reference_batch(mech.default_params(), st.q, st.qd, st.qdd)
    good = write_terms(tmp_path / "good.csv", ref, spec, terms=["J", "tau", "M_CI"], with_states=False)
    capsys.readouterr()
    js = tmp_path / "c.json"
    assert main(["check", "--mechanism", "stewart", "--terms", str(good), "--states", str(states),
                 "--out", str(tmp_path / "rep"), "--json", str(js)]) == 0
    assert json.loads(js.read_text())["summary"] == {"good": {"agrees": 3, "differs": 0, "undefined": 0}}
    bad = write_terms(tmp_path / "bad.csv", _edit(ref, "F", lambda x: -x), spec, terms=["J", "tau"],  # key of tau: F
                      with_states=False)
    assert main(["check", "--mechanism", "stewart", "--terms", str(bad), "--states", str(states),
                 "--out", str(tmp_path / "rep"), "--json", str(js)]) == 1
    doc = json.loads(js.read_text())
    assert list(doc["root_causes"][doc["variant"]]) == ["tau"]


@pytest.mark.parametrize("argv, fragment", [
    (["--random", "-3"], "--random -3: must be in 1..1000000"),
    (["--random", "1000001"], "--random 1000001"),
    (["--trajectory", "default", "--samples", "1"], "--samples 1: must be in 2..1000000"),
])
def test_stewart_states_bad_counts_exit_2(tmp_path, capsys, argv, fragment):
    out = tmp_path / "x.csv"
    assert main(["states", "--mechanism", "stewart", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1 and "internal error" not in err
    assert not out.exists()


def test_a_variant_name_with_json_pointer_characters(tmp_path, capsys, params):
    """--name is a free label: '/' and '~' are escaped in the report's JSON pointers (RFC 6901)."""
    from compare.report import resolve, token

    assert resolve({"summary": {"a/b~c": 1}}, f"/summary/{token('a/b~c')}") == 1
    states = tmp_path / "states.csv"
    assert main(["states", "--trajectory", "circle", "--samples", "4", "--out", str(states)]) == 0
    st = read_states(states, SPEC)
    good = write_terms(tmp_path / "good.csv", evaluate_batch("exact", params, st.q, st.qd, st.qdd), SPEC,
                       terms=["J", "M_CI"], with_states=False)
    out = tmp_path / "rep"
    assert main(["check", "--terms", str(good), "--states", str(states), "--name", "mine/v2~x",
                 "--out", str(out)]) == 0
    assert "mine/v2~x: 2 agree, 0 differ, 0 undefined" in capsys.readouterr().out
    assert "`mine/v2~x`: 2 terms agree" in (out / "report.md").read_text()


def test_a_states_file_of_the_other_mechanism_is_named_as_such(tmp_path, capsys):
    paper, stewart = tmp_path / "paper.csv", tmp_path / "stewart.csv"
    assert main(["states", "--random", "3", "--out", str(paper)]) == 0
    assert main(["states", "--mechanism", "stewart", "--random", "3", "--out", str(stewart)]) == 0
    terms = tmp_path / "t.csv"
    terms.write_text("state_id,L_1\n0,1\n")
    capsys.readouterr()
    assert main(["check", "--terms", str(terms), "--states", str(stewart), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "written for mechanism 'stewart', not '3ups_up': use --mechanism stewart" in " ".join(err.split())
    assert main(["check", "--mechanism", "stewart", "--terms", str(terms), "--states", str(paper),
                 "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "written for mechanism '3ups_up', not 'stewart': use --mechanism 3ups_up" in " ".join(err.split())


def test_a_states_file_with_the_papers_former_id_is_still_the_papers(tmp_path):
    """Files written before the one road carry mechanism_id '3ups-up' (the paper's declared former id)."""
    path = tmp_path / "old.csv"
    assert main(["states", "--random", "3", "--out", str(path)]) == 0
    text = path.read_text()
    assert '"mechanism_id":"3ups_up"' in text
    old = tmp_path / "older.csv"
    old.write_text(text.replace('"mechanism_id":"3ups_up"', '"mechanism_id":"3ups-up"'))
    st = read_states(old, SPEC)
    assert st.n == 3 and np.array_equal(st.q, read_states(path, SPEC).q)
    from compare.mechanisms import get

    with pytest.raises(OwnTermsError, match="written for mechanism '3ups-up', not 'stewart'"):
        read_states(old, get("stewart").terms_spec())


def test_a_stewart_state_outside_the_workspace_is_named_by_its_row(tmp_path, capsys):
    from compare.tables import read_table

    states = tmp_path / "states.csv"
    assert main(["states", "--mechanism", "stewart", "--random", "3", "--out", str(states)]) == 0
    t = read_table(states)
    z = t.columns["z"].copy()
    z[1] = 5.0  # row 2: far above the legs' reach
    write_table(tmp_path / "bad.csv", {**t.columns, "z": z}, t.metadata, t.units, struct_name="states")
    terms = tmp_path / "t.csv"
    terms.write_text("state_id,L_1,L_2,L_3,L_4,L_5,L_6\n" + "".join(f"{i},1,1,1,1,1,1\n" for i in range(3)))
    capsys.readouterr()
    assert main(["check", "--mechanism", "stewart", "--terms", str(terms), "--states", str(tmp_path / "bad.csv"),
                 "--out", str(tmp_path / "r")]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "state in row 2 (x, y, z, roll, pitch, yaw = [" in err and "outside the workspace of stewart" in err
    assert "stroke" in err and "Traceback" not in err


def test_check_terms_report_names_coordinates_terms_units_and_peaks(tmp_path, params):
    """The report of a user's file: the task coordinates, each term's meaning, Eq. and unit
    from the registry, the state of the largest error with its coordinates, units on the
    errors, plurals, and words for a user's file (not the mechanism's own models)."""
    states = tmp_path / "states.mat"
    assert main(["states", "--trajectory", "circle", "--samples", "6", "--out", str(states)]) == 0
    st = read_states(states, SPEC)
    user = evaluate_batch("published", params, st.q, st.qd, st.qdd)
    path = write_terms(tmp_path / "mine.csv", user, SPEC, terms=["L", "J", "J_w", "lambda"], with_states=False)
    out, js = tmp_path / "rep", tmp_path / "c.json"
    assert main(["check", "--terms", str(path), "--states", str(states), "--out", str(out), "--json", str(js),
                 "--no-progress"]) == 1
    doc = json.loads(js.read_text())
    assert doc["mechanism_name"] == "3ups_up" and doc["schema_version"] == 2  # the keys of every check
    md = (out / "report.md").read_text()
    assert "Mechanism `3ups_up`" in md
    assert "Task coordinates: x [m] (X of the platform point A in the base frame {B}), y [m]" in md
    assert "coordinates: ." not in md
    assert "your file" in md and "hand-derived explicit models" not in md
    assert "`mine`: 1 term agrees, 3 differ, 0 undefined." in md
    assert "the lowest differing term: every term it is computed from agrees" in md
    rows = {r.split("|")[1].strip(" `"): [c.strip() for c in r.split("|")[1:-1]]
            for r in md.splitlines() if r.startswith("| `")}
    for name in ("L", "J", "J_w", "lambda"):
        info = SPEC.term(name)
        cell = rows[name][1]
        assert cell.startswith(info.term.meaning) and f"({info.term.eq})" in cell, cell
        assert (f"unit {info.unit}" if info.unit not in ("", "1") else "dimensionless") in cell
    for t in doc["terms"]:
        if t["verdict"] != "differs":
            continue
        k = int(np.flatnonzero(st.state_id == t["peak_state"])[0])
        assert t["peak_x"] == pytest.approx(list(st.q[k]))
        err, at = rows[t["term"]][3], rows[t["term"]][4]
        unit = SPEC.term(t["term"]).unit
        assert err.endswith(unit if unit not in ("", "1") else "(dimensionless)"), err
        x, y, z = st.q[k]
        assert at == f"state_id {t['peak_state']}, (x, y, z) = ({x:.4g}, {y:.4g}, {z:.4g}) m", at
    assert rows["L"][4] == "-"  # agrees: no peak to show
