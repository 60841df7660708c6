"""`pkm-xval check`: JSON schema, report files, verdicts that must hold."""

import json

import pytest

from compare.cli import main
from compare.registry import TERMS

CLAIM_IDS = {"lambda_in_0_1", "mean_mci_0405", "mirror_L2_L3", "x_trend", "y_trend", "z_trend",
             "force_vs_length", "mci_vs_force"}
REQUIRED_TERMS = {"J", "J_w", "J_wi", "J_Cri", "J_Cui", "J_Cr4", "M_i", "C_i", "G_i", "tau_i", "F_a", "S", "M",
                  "tau", "M_CI", "MCI"}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    code = main(["check", "--out", str(out), "--json", str(out / "check.json"), "--samples", "24",
                 "--random", "6", "--grid-step", "0.15", "--no-progress", "--friction"])
    return code, out, json.loads((out / "check.json").read_text())


def test_exit_code_and_files(run):
    code, out, _ = run
    assert code == 0
    for name in ("report.md", "report.html", "check.json"):
        assert (out / name).stat().st_size > 0
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and 'src="http' not in html  # self-contained
    assert len(list(out.glob("fig*.png"))) >= 6


def test_json_schema(run):
    _, _, doc = run
    for key in ("terms", "claims", "parameters", "versions", "attribution", "ablations", "summary", "states"):
        assert key in doc
    for t in doc["terms"]:
        assert set(t) >= {"term", "variant", "verdict", "max_abs_err", "max_rel_err", "note"}
        assert t["verdict"] in ("agrees", "differs", "undefined")
    assert {t["term"] for t in doc["terms"]} == {t.name for t in TERMS} >= REQUIRED_TERMS
    assert {c["id"] for c in doc["claims"]} == CLAIM_IDS
    for c in doc["claims"]:
        assert set(c) >= {"id", "claim", "holds", "measured", "note"}
    assert doc["parameters"]["m_l"] == pytest.approx(29.19)
    assert "pin" in doc["versions"] and "numpy" in doc["versions"]


def test_verdicts_with_friction(run):
    _, _, doc = run
    by = {(t["term"], t["variant"]): t for t in doc["terms"]}
    # the exact variant agrees everywhere, friction on
    assert all(t["verdict"] == "agrees" for t in doc["terms"] if t["variant"] == "exact")
    # the printed model cannot produce driving forces (rank-2 S) and says so
    assert by[("tau", "published")]["verdict"] == "undefined"
    assert "rank" in by[("tau", "published")]["note"]
    # and its printed cylinder-centroid Jacobian has the wrong sign: error 2 relative
    assert by[("J_Cui", "published")]["max_rel_err"] == pytest.approx(2.0, rel=0.05)


def test_exit_code_1_when_the_exact_variant_disagrees(tmp_path, monkeypatch, capsys):
    """The exit code is the exact variant's verdict: with its driving forces off by one
    part in 1e6 (a fault the registry flags at rtol 1e-9), check still writes the report
    but exits 1 and names the term."""
    import compare.mechanisms.pkm_3ups_up.models as models

    real = models.evaluate_batch

    def broken(name, *args, **kwargs):
        b = real(name, *args, **kwargs)
        if name == "exact":
            b.values = dict(b.values, F=b.values["F"] * (1 + 1e-6))
        return b

    monkeypatch.setattr(models, "evaluate_batch", broken)
    out = tmp_path / "report"
    code = main(["check", "--out", str(out), "--json", str(out / "c.json"), "--samples", "10", "--random", "2",
                 "--grid-step", "0.2", "--no-progress"])
    assert code == 1
    doc = json.loads((out / "c.json").read_text())
    bad = [t["term"] for t in doc["terms"] if t["variant"] == "exact" and t["verdict"] != "agrees"]
    assert bad == ["tau"]
    assert doc["summary"]["exact"]["differs"] == 1
