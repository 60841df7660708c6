"""The report a referee reads: findings first, numbers from this run's JSON, no truncated
text, figures that load, no overflowing text (headless Chromium), an 80-column terminal
summary that ends with the report's path."""

from __future__ import annotations

import html.parser
import io
import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from compare.check import print_summary
from compare.cli import main
from compare.report import resolve

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    code = main(["check", "--out", str(out), "--json", str(out / "check.json"), "--samples", "40",
                 "--random", "8", "--grid-step", "0.15", "--no-progress"])
    assert code == 0
    return out, json.loads((out / "check.json").read_text())


class _Spans(html.parser.HTMLParser):
    """Text and marked numbers of the element with id ``root`` (and of the whole page)."""

    def __init__(self, root: str):
        super().__init__()
        self.root, self.depth, self.inside, self.span = root, 0, False, None
        self.nums, self.refs, self.text, self.order = [], [], [], []

    VOID = ("col", "img", "br", "meta", "hr", "input", "link")

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in self.VOID:
            return
        if a.get("id") == self.root:
            self.inside, self.depth = True, 0
        if self.inside:
            self.depth += 1
            if tag == "span" and a.get("class") in ("num", "json"):
                self.span = [a, ""]
        if tag in ("h1", "h2", "section"):
            self.order.append((tag, a.get("id")))

    def handle_endtag(self, tag):
        if not self.inside or tag in self.VOID:
            return
        if tag == "span" and self.span is not None:
            (self.nums if self.span[0]["class"] == "num" else self.refs).append(tuple(self.span))
            self.span = None
        self.depth -= 1
        if self.depth == 0:
            self.inside = False

    def handle_data(self, data):
        if not self.inside:
            return
        if self.span is not None:
            self.span[1] += data
        else:
            self.text.append(data)


def _parse(path: Path, root="summary") -> _Spans:
    p = _Spans(root)
    p.feed(path.read_text(encoding="utf-8"))
    return p


def test_summary_comes_first_and_every_number_in_it_is_this_runs(run):
    out, doc = run
    p = _parse(out / "report.html")
    # the first section after the title is the summary
    assert p.order[0][0] == "h1" and p.order[1] == ("section", "summary")
    assert len(p.nums) >= 30
    for attrs, text in p.nums:
        v = resolve(doc, attrs["data-json"])
        x = float(v) * float(attrs["data-scale"])
        fmt = attrs["data-fmt"]
        assert text == format(round(x) if fmt.endswith("d") else x, fmt) + attrs.get("data-suffix", ""), attrs
    for attrs, text in p.refs:
        assert text == resolve(doc, attrs["data-json"])
    # no number typed into the summary's prose: what is left after the marked numbers is
    # names with digits (e4, MCI_1, L2), equation/table/figure numbers and 1/2, ln 1.5, ln 2
    prose = " ".join(p.text)
    allowed = [r"\bEqs?\. \d+(?:-\d+)?(?:, \d+(?:-\d+)?)*", r"\bTables? \d", r"\bFigs?\. \d+", r"\b[A-Za-z]\w*\d\w*",
               r"\^-1", r"\^-T", r"\^2\b", r"\bln 1\.5\b", r"\bln 2\b", r"\b1/2\b", r"\bof 3\b", r"\[0, 1\]"]
    rest = prose
    for pat in allowed:
        rest = re.sub(pat, " ", rest)
    assert not re.search(r"\d", rest), re.findall(r".{30}\d.{30}", rest)


def test_summary_states_the_findings(run):
    out, doc = run
    text = " ".join(_parse(out / "report.html").text)
    rc = {k: doc[k]["published"] for k in ("lowest_differing", "lowest_undefined")}
    # the printed model's structural failure, the lowest differing terms and the claims
    assert doc["published_structure"]["S_rank"] == [2, 2]
    assert "lost one equation, the force balance along the passive UP slide" in text
    assert set(rc["lowest_differing"]) == {"J_w", "J_Cr4", "G_i"}
    assert set(rc["lowest_undefined"]) == {"M", "S"}
    md = (out / "report.md").read_text()
    summary = md[md.index("## Summary"):md.index("## Conventions")]
    for name in rc["lowest_differing"]:
        assert f"| {name} (" in summary
    for c in doc["claims"]:
        assert c["claim"] in summary
    assert "cyl_sign" in summary and "ln 1.5" in summary and "Table 3's cylinder block inertia" in summary


def test_terms_carry_units_causes_and_peak_coordinates(run):
    _, doc = run
    n_circle = 40
    for t in doc["terms"]:
        assert t["unit"]
        if t["verdict"] == "differs":
            assert len(t["peak_x"]) == 3 and all(math.isfinite(x) for x in t["peak_x"])
            if t["peak_state"] < n_circle:
                assert 0.0 <= t["peak_t"] < 5.0
                assert math.hypot(*t["peak_x"][:2]) == pytest.approx(0.3)  # on the Eq. 31 circle
            else:
                assert t["peak_t"] is None
        if t["verdict"] != "agrees" and t["variant"] == "published":
            rc = doc["root_causes"]["published"][t["term"]]
            assert t["declared_cause"] or rc["bad_inputs"], t["term"]  # every disagreement has a cause
    tau_f = next(t for t in doc["terms"] if t["term"] == "tau_fi" and t["variant"] == "published")
    assert tau_f["verdict"] == "agrees" and tau_f["reference_zero"]  # friction off: 0 = 0


def test_no_truncated_text_and_diagnostics_once(run, params):
    out, doc = run
    from compare.mechanisms.pkm_3ups_up.models import published_batch
    from compare.mechanisms.pkm_3ups_up.studies import circle_states

    _, r, v, a = circle_states(40)
    full = set(published_batch(params, r, v, a).diagnostics)

    def strings(x):
        if isinstance(x, str):
            yield x
        elif isinstance(x, dict):
            for y in x.values():
                yield from strings(y)
        elif isinstance(x, list):
            for y in x:
                yield from strings(y)

    for s in strings(doc):
        assert not s.rstrip().endswith(("...", "\u2026")), s
    cut = [c for c in doc["claims"] if c["holds"] is None]
    assert cut
    for c in cut:  # the diagnostics behind an untestable claim are the model's own, whole
        assert set(c["data"]["diagnostics"]) == full
    md = (out / "report.md").read_text()
    body = md[:md.index("## Diagnostics")]
    for d in doc["diagnostics"]:
        assert d not in body  # referenced as [Dk] by the rows that share it
        assert md.count(d) == 1


def test_conventions_and_alternative_verdicts(run):
    out, doc = run
    md = (out / "report.md").read_text()
    assert md.index("## Summary") < md.index("## Conventions") < md.index("## Terms")
    ref = {c["id"]: c for c in doc["claims"] if c["model"] == "reference"}
    fvl = ref["force_vs_length"]
    assert fvl["holds"] is False
    flipped = [a for a in fvl["data"]["conventions"] if a["convention"].startswith("F_i > 0 pulling")]
    assert flipped and flipped[0]["holds"] is True  # the paper's reading of the sign of F
    assert any("gravity" in a["convention"] for a in fvl["data"]["conventions"])
    assert any("radial" in a["convention"] for a in ref["mean_mci_0405"]["data"]["conventions"])
    assert "holds with F_i > 0 pulling" in md[:md.index("## Conventions")]


def test_table_3_inertia_is_a_finding(run):
    _, doc = run
    (f,) = doc["parameter_findings"]
    # Table 3, kg mm^2: the cylinder block's I_yy against I_xx + I_zz
    assert f["name"] == "I_u" and f["accepted"] is True
    assert f["excess"] * 1e6 == pytest.approx(14597782 - (14263739 + 203094), abs=1e-3)
    assert f["relative"] == pytest.approx((14597782 - 14466833) / 14466833, rel=1e-9)
    assert 0 < f["clipped_rel_change_F"] < 1e-3


def test_figure_captions_say_what_to_see(run):
    out, doc = run
    md = (out / "report.md").read_text()
    for k in range(6, 12):
        m = re.search(rf"!\[fig{k}\.png\]\(fig{k}\.png\)\n\n(.+)", md)
        assert m and m.group(1).startswith(f"**Fig. {k}.**") and len(m.group(1)) > 150
    f7 = doc["figure_facts"]["fig7"]
    assert f7["friction"] is True and f7["rel_err_exact"] < 1e-9
    # the printed model with only the projection repaired: the attribution's starting point
    assert f7["rel_err_printed_repaired_vs_frictionless"] == pytest.approx(doc["attribution_F"][0]["max_rel_err"])


def test_terminal_summary_fits_80_columns_and_ends_with_the_report(run):
    out, doc = run
    buf = io.StringIO()
    print_summary(doc, file=buf, report=out / "report.html", also=[out / "report.md"])
    lines = buf.getvalue().rstrip("\n").splitlines()
    assert max(len(x) for x in lines) <= 80
    assert lines[-1] == f"report: {out / 'report.html'}"
    for num in re.findall(r"\b\d+\.\d+(?:e[-+]\d+)?", buf.getvalue()):  # rounded numbers
        mantissa = num.split("e")[0].replace(".", "").lstrip("0")
        assert len(mantissa) <= 3, num


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed (Debian package 'chromium')")
def test_report_renders_in_chromium(run, tmp_path):
    """Every figure decodes, nothing overflows its box, the page has no horizontal scroll."""
    out, _ = run
    probe = """<script>
window.addEventListener('load', function () {
  var r = {overflow: [], images: [], first: null, pageOverflow: 0};
  document.querySelectorAll('td,th,p,li,figcaption,h1,h2,h3').forEach(function (el) {
    if (el.scrollWidth > el.clientWidth + 1) r.overflow.push(el.tagName + ': ' + el.textContent.slice(0, 60));
  });
  document.querySelectorAll('img').forEach(function (im) {
    r.images.push([im.alt, im.complete, im.naturalWidth, im.naturalHeight, im.getBoundingClientRect().width]);
  });
  var h = document.querySelector('h2');
  r.first = [h.textContent, h.closest('section') ? h.closest('section').id : null];
  r.pageOverflow = document.documentElement.scrollWidth - document.documentElement.clientWidth;
  var pre = document.createElement('pre'); pre.id = 'probe'; pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
});
</script>"""
    page = tmp_path / "probe.html"
    page.write_text((out / "report.html").read_text().replace("</body>", probe + "</body>"), encoding="utf-8")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,2000", "--virtual-time-budget=10000",
           "--dump-dom", page.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120).stdout
    m = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.S)
    assert m, "the probe did not run"
    import html as _html

    r = json.loads(_html.unescape(m.group(1)))
    assert r["first"] == ["Summary", "summary"]
    assert len(r["images"]) == 6
    for alt, complete, w, h, shown in r["images"]:
        assert complete and w > 300 and h > 150 and shown > 300, alt
    assert r["overflow"] == []
    assert r["pageOverflow"] <= 0
