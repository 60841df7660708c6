"""The generic study (compare.mechanisms.generic_study): inertia physicality, reference
ablations, conventions, for every mechanism; expectations from routes independent of the
study (the explicit models without gravity, hand-made inertias)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from compare.mechanisms import get
from compare.mechanisms.generic_study import STUDY, ablation_switches, inertia_physicality, reference_ablations


def _urdf(links: dict[str, tuple[float, float, float]]) -> str:
    body = "".join(
        f'<link name="{n}"><inertial><mass value="1.0"/><origin xyz="0 0 0" rpy="0 0 0"/>'
        f'<inertia ixx="{a!r}" ixy="0" ixz="0" iyy="{b!r}" iyz="0" izz="{c!r}"/></inertial></link>'
        for n, (a, b, c) in links.items())
    joints = "".join(f'<joint name="j{k}" type="fixed"><parent link="base"/><child link="{n}"/></joint>'
                     for k, n in enumerate(links))
    return f'<?xml version="1.0"?><robot name="t"><link name="base"/>{body}{joints}</robot>'


def test_a_made_up_nonphysical_inertia_is_flagged_by_name():
    # diag(1, 1, 3): I_3 exceeds I_1 + I_2 by 1 kg m^2; diag(2, 2, -0.5) is indefinite; a box
    # diag(2, 3, 4) is physical; diag(1, 1, 0) (an ideal thin rod) and diag(0, 0, 0) (a point
    # mass) are only semi-definite: the limits of thin bodies, valid models, named apart
    out = inertia_physicality(_urdf({"good_box": (2.0, 3.0, 4.0), "rod": (1.0, 1.0, 0.0),
                                     "impossible": (1.0, 1.0, 3.0), "negative": (2.0, 2.0, -0.5),
                                     "point": (0.0, 0.0, 0.0), "flat_bad": (0.0, 1.0, 3.0)}))
    assert out["nonphysical"] == ["impossible", "negative", "flat_bad"]
    assert out["limits"] == ["rod", "point"]
    by = {d["link"]: d for d in out["links"]}
    assert by["impossible"]["principal"] == pytest.approx([1.0, 1.0, 3.0])
    assert by["impossible"]["positive_definite"]
    assert by["impossible"]["triangle_excess"] == pytest.approx(1.0)
    assert by["impossible"]["triangle_relative"] == pytest.approx(0.5)
    assert not by["rod"]["positive_definite"] and by["rod"]["triangle_excess"] == pytest.approx(0.0)
    assert not by["negative"]["positive_definite"] and by["negative"]["principal"][0] == pytest.approx(-0.5)
    assert by["good_box"]["physical"] and by["good_box"]["triangle_excess"] == pytest.approx(-1.0)


def test_the_paper_cylinder_inertia_is_flagged_on_each_leg():
    # Table 3's cylinder block I_u violates the triangle inequality (parameter_findings of the paper)
    mech = get("3ups_up")
    out = inertia_physicality(mech.description(mech.default_params())[0])
    assert out["nonphysical"] == ["L1_cylinder", "L2_cylinder", "L3_cylinder"]


def _states(mech, n=6):
    params = mech.default_params()
    return params, mech.trajectory(n, params)


def test_stewart_gravity_off_changes_F_by_the_explicit_gravity_part():
    # gravity along -z; expectation: the explicit exact model with and without gravity (numpy, no Pinocchio)
    mech = get("stewart")
    params, st = _states(mech)
    base = mech.reference_batch(params, st.x, st.xdot, st.xddot)
    out = reference_ablations(mech, params, st, base, friction=False, backend="compiled")
    rows = {r["switch"]: r for r in out["rows"]}
    assert set(rows) == {"gravity", "armature"}  # no friction elements: no friction ablation
    assert out["not_applicable"] == [{"switch": "friction", "why": "the closure file declares no friction elements"}]
    F = mech.evaluate("exact", params, st.x, st.xdot, st.xddot)["F"]
    F0 = mech.evaluate("exact", dataclasses.replace(params, gravity=(0.0, 0.0, 0.0)), st.x, st.xdot, st.xddot)["F"]
    assert np.asarray(params.gravity)[2] < 0 and not np.any(np.asarray(params.gravity)[:2])
    assert rows["gravity"]["max_rel_change_F"] == pytest.approx(np.abs(F0 - F).max() / np.abs(F).max(), rel=1e-9)
    assert rows["gravity"]["max_rel_change_M_CI"] < 1e-12  # gravity does not enter the inertia
    # the armature M_s of each prismatic drive adds M_s to each diagonal entry of M_CI = J^-T M J^-1
    assert rows["armature"]["max_rel_change_M_CI"] == pytest.approx(
        params.M_s / np.abs(base["M_CI"]).max(), rel=1e-9)


def test_fivebar_has_only_gravity_and_its_change_is_J_inverse_transpose_g(fivebar_installed):
    mech = fivebar_installed
    params, st = _states(mech)
    spec = mech.description(params)[1]
    assert [s[0] for s in ablation_switches(spec, False)] == ["gravity"]  # no armature, no friction
    base = mech.reference_batch(params, st.x, st.xdot, st.xddot)
    out = reference_ablations(mech, params, st, base, friction=False, backend="compiled")
    row, = out["rows"]
    assert [r["switch"] for r in out["not_applicable"]] == ["armature", "friction"]
    ex = mech.evaluate("exact", params, st.x, st.xdot, st.xddot)
    dF = np.linalg.solve(np.swapaxes(ex["J"], 1, 2), ex["g"][..., None])[..., 0]  # J^T F = ... + g (Eq. 7)
    assert row["max_rel_change_F"] == pytest.approx(np.abs(dF).max() / np.abs(ex["F"]).max(), rel=1e-9)


def test_the_generic_study_runs_for_every_mechanism_in_check(fivebar_installed, tmp_path):
    from compare.check import all_studies, print_mechanism_summary, run_mechanism

    for name in ("stewart", "fivebar"):
        mech = get(name)
        assert all_studies(mech)[0] is STUDY
        doc = run_mechanism(mech, mech.default_params(), samples=5, random_n=0, out_dir=tmp_path / name)
        assert doc["studies"][0] == {"name": "generic", "sections": list(STUDY.sections)}
        assert doc["conventions"]["gravity"] == list(mech.description(mech.default_params())[1].gravity)
        assert "rows" in doc["reference_ablations"] and doc["inertia_physicality"]["nonphysical"] == []
        assert set(doc["trajectory_figure_facts"]) == set(mech.figure_terms)
        # trajectory only (random_n=0): a figure's largest difference is the term's error of the comparison
        for term, facts in doc["trajectory_figure_facts"].items():
            for variant, diff in facts["max_abs_diff"].items():
                t = next(t for t in doc["terms"] if t["term"] == term and t["variant"] == variant)
                assert diff == pytest.approx(t["max_abs_err"], rel=1e-12, abs=1e-300), (name, term, variant)
        import io

        buf = io.StringIO()
        print_mechanism_summary(mech, doc, file=buf)
        text = buf.getvalue()
        assert "gravity off: F " in text and "inertias: all" in text
        assert "no friction ablation: the closure file declares no friction elements" in text
        assert max(len(line) for line in text.splitlines()) <= 80
        assert "## Inertias, ablations and conventions (every mechanism)" in (tmp_path / name / "report.md").read_text()


def test_the_papers_report_gives_its_conventions_and_ablations_once(tmp_path):
    """The paper's study covers the generic conventions and ablations with its own sections:
    the generic section then keeps the inertias only and points to them."""
    from compare.cli import main

    assert main(["check", "--samples", "20", "--random", "0", "--grid-step", "0.2", "--no-progress",
                 "--out", str(tmp_path / "r"), "--json", str(tmp_path / "c.json")]) == 0
    md = (tmp_path / "r" / "report.md").read_text()
    assert md.count("## Conventions") == 1 and md.count("Conventions:") == 0
    assert md.count("## Ablations of the reference") == 1 and "| ablation | change of F |" not in md
    assert "## Inertias (every mechanism)" in md and "| `L1_cylinder` |" in md
    doc = json.loads((tmp_path / "c.json").read_text())
    assert doc["conventions"]["declared"] and doc["reference_ablations"]["rows"]  # the JSON keeps both


def test_the_deltas_thin_line_rods_are_limits_not_errors():
    """docs/delta.md models each forearm rod as a thin line (I_1 = 0 about its axis): the limit of
    rods of vanishing thickness, named as a limit, not as an impossible body."""
    mech = get("delta")
    out = inertia_physicality(mech.description(mech.default_params())[0])
    rods = [d["link"] for d in out["links"] if d["link"].endswith("_rod")]
    assert len(rods) == 6 and out["limits"] == rods and out["nonphysical"] == []
    line = "\n".join(STUDY.summary({"inertia_physicality": out}))
    assert "not physical" not in line and "6 of 10 links thin-body limits" in line
