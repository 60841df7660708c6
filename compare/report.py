"""Reports of a check: JSON (``docs/json.md``), Markdown and self-contained HTML.

Both documents are rendered from one list of blocks (:mod:`compare.document`) built
from the check's JSON document alone. The generic report of every mechanism: the
summary (verdict counts, where errors enter, input attribution), the term table, the
figures with captions, diagnostics, parameters and versions. A mechanism's study may
write the whole report instead (:attr:`compare.mechanisms.study.Study.report`; the
paper's: :mod:`compare.mechanisms.pkm_3ups_up.report`).
"""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path

from compare.document import (  # noqa: F401 - resolve, token, Num, Ref: their old home
    Num,
    Ref,
    _Doc,
    _tail,
    _unit,
    _vec,
    _verdict_cell,
    resolve,
    token,
)
from compare.registry import partial_note

__all__ = ["Num", "Ref", "build", "check_report_targets", "markdown", "to_html", "write_reports", "resolve"]


# ------------------------------------------------------------------ any other mechanism
def _plural(n: int, one: str, many: str) -> str:
    return one if n == 1 else many


def _generic_summary(D: _Doc) -> list:
    doc = D.doc
    items = []
    for v in doc.get("summary", {}):
        t, c = token(v), doc["summary"][v]
        items.append([f"`{v}`: ", D.num(f"/summary/{t}/agrees", "d"), _plural(c["agrees"], " term agrees, ",
                                                                             " terms agree, "),
                      D.num(f"/summary/{t}/differs", "d"), _plural(c["differs"], " differs, ", " differ, "),
                      D.num(f"/summary/{t}/undefined", "d"),
                      " undefined" + (" (the variant that must agree everywhere)."
                                      if v == doc.get("check_variant") else ".")])
    for v, names in doc.get("lowest_differing", {}).items():
        if not names:
            continue
        parts: list = [f"`{v}`: the error enters at "]
        for k, name in enumerate(names):
            ptr = D.term(name, v)
            parts += ([", "] if k else []) + [f"`{name}`", " (relative error ", D.num(f"{ptr}/max_rel_err", ".2g"),
                                                  ")"]
        parts.append(" (the lowest differing " + _plural(len(names), "term", "terms") + ": every term "
                     + _plural(len(names), "it is", "they are") + " computed from agrees); every other differing "
                     "term is computed from " + _plural(len(names), "it", "them") + ".")
        items.append(parts)
    for k, a in enumerate(doc.get("input_attribution", [])):
        items.append([f"`{a['variant']}`: repairing `{a['input']}` alone removes ",
                      D.pct(f"/input_attribution/{k}/share"), f" of the error of `{a['output']}`."])
    return [("open", "summary"), ("h", 2, "Summary", "summary-title"), ("ul", items), ("close",)]


def _coordinates(doc: dict) -> str:
    """The task coordinates as ``name [unit]`` (meaning), or a plain statement that the
    document names none."""
    cs = doc.get("coordinates") or []
    if not cs:
        return "the document names no task coordinates"
    return ", ".join(f"{c['name']} [{c['unit']}]" + (f" ({c['meaning']})" if c.get("meaning") else "") for c in cs)


def _peak_cell(D: _Doc, p: str, t: dict) -> list:
    """Where a term's largest error is: the state (its id in a user's file) and its coordinates."""
    out: list = []
    if "source" in D.doc and t.get("peak_state") is not None:
        out += ["state_id ", D.num(f"{p}/peak_state", "d")]
    if t.get("peak_x") is not None:
        cs = D.doc.get("coordinates") or []
        units = [c["unit"] for c in cs]
        label = "(" + ", ".join(c["name"] for c in cs) + ")" if len(cs) == len(t["peak_x"]) else "x"
        unit = "" if not units else f" {units[0]}" if len(set(units)) == 1 else " [" + ", ".join(units) + "]"
        out += ([", " if out else ""] + [f"{label} = "] + _vec(D, f"{p}/peak_x", ".4g", unit))
    if t.get("peak_t") is not None:
        out += [", t = ", D.num(f"{p}/peak_t", ".2f"), " s"]
    return out or ["-"]


def _generic_terms(D: _Doc) -> list:
    doc = D.doc
    variants = list(dict.fromkeys(t["variant"] for t in doc.get("terms", [])))
    names = list(dict.fromkeys(t["term"] for t in doc.get("terms", [])))
    rows, cls = [], []
    for name in names:
        ptrs = [D.term(name, v) for v in variants]
        t0 = D.get(next(p for p in ptrs if p))
        unit = t0.get("unit", "")
        cells = [[f"`{name}`"], [t0.get("meaning", "") or "-", f" ({t0['eq']})" if t0.get("eq") else "",
                                 f"; unit {unit}" if unit not in ("", "1") else "; dimensionless"]]
        cells += [_verdict_cell(D, p) for p in ptrs]
        bad = [(p, D.get(p)) for p in ptrs if p and D.get(p)["verdict"] == "differs"]
        if bad:
            p, t = max(bad, key=lambda pt: pt[1].get("max_rel_err") or 0.0)
            cells += [[D.num(f"{p}/max_abs_err", ".3g"), _unit(unit) if unit not in ("", "1") else " (dimensionless)",
                       f" ({t['variant']})" if len(variants) > 1 else ""], _peak_cell(D, p, t)]
            cls.append("differs")
        else:
            cells += [["-"], ["-"]]
            cls.append("")
        rows.append(cells)
    head = ["term", "meaning (Eq.); unit"] + [f"{v}: relative error" for v in variants] + [
        "largest abs. error (unit)", "at state"]
    partly = [f"`{t['term']}`" + (f" ({t['variant']})" if len(variants) > 1 else "") + f": {n}"
              for t in doc.get("terms", []) for n in [partial_note(t)] if n]
    extra = [("p", ["**Compared at part of the states** (undefined at the others: NaN in every column there): "
                    + "; ".join(partly) + "."])] if partly else []
    return [("h", 2, "Terms", "terms"),
            ("p", ["Each term supplied against the reference at the " if "source" in doc else
                   "Each declared term of the explicit variants against the reference at the ",
                   f"{doc['states']['description']} (", D.num("/states/n", "d"), " states). Relative error = "
                   "max over states of max |value - reference| / max over states of max |reference| "
                   "(dimensionless); absolute error in the term's unit; `agrees` within ", D.num("/rtol", ".0e"),
                   ". Meaning, equation and unit from the term registry (`compare/registry.py`)."]),
            ("table", head, rows, cls), *extra]


def _build_generic(D: _Doc, figures: list[Path]) -> list:
    doc = D.doc
    if "source" in doc:  # a user's own values (check --terms)
        src = doc["source"]
        what = (f"The values compared are the ones in your file `{src['terms']}` (variant `{doc['variant']}`"
                + (f"; states from `{src['states']}`" if src.get("states") else "") + "); the reference is the "
                "multibody model of `pinmodel` (Pinocchio) on the mechanism's URDF and closure file, evaluated "
                "at exactly those states.")
    else:
        what = ("The reference is the multibody model of `pinmodel` (Pinocchio) on the mechanism's URDF and closure "
                "file; the variants are the mechanism's hand-derived explicit models.")
    head = [("h", 1, f"pkm-xval check: {doc['mechanism']}", "top"),
            ("p", [f"Mechanism `{doc['mechanism_name']}`; states: {doc['states']['description']}; "
                   "friction "
                   f"{'on' if doc['friction'] else 'off'}; run time ",
                   D.num("/elapsed_s", ".1f", suffix=" s") if "elapsed_s" in doc else "-",
                   f". {what} Task coordinates: {_coordinates(doc)}."])]
    figs = []
    if figures:
        figs = [("h", 2, "Figures", "figures")]
        captions = doc.get("figure_captions", {})
        figs += [("fig", f.name, [captions.get(f.stem, f.stem)]) for f in figures]
    from compare.mechanisms.generic_study import STUDY

    studies = _studies_of(doc)
    covered = tuple(k for study in studies for k in study.covers)
    return (head + _generic_summary(D) + _generic_terms(D) + figs + STUDY.report_blocks(D, covered)
            + [b for study in studies for b in study.report_blocks(D)] + _tail(D))


def _studies_of(doc: dict) -> list:
    """The studies of the document's mechanism that ran in it (none for a user's own terms,
    or for a mechanism not installed here)."""
    names = {s["name"] for s in doc.get("studies", [])}
    if not names or "source" in doc:
        return []
    from compare.mechanisms import MechanismError, get

    try:
        mech = get(doc.get("mechanism_name"))
    except MechanismError:
        return []
    return [study for study in mech.studies if study.name in names]


def _study_report(doc: dict, figures: list[Path]) -> list | None:
    """The report a study of the document's mechanism writes instead of the generic one."""
    for study in _studies_of(doc):
        blocks = study.report(doc, figures)
        if blocks is not None:
            return blocks
    return None


def build(doc: dict, figures: list[Path]) -> list:
    """The report as a list of blocks (:mod:`compare.document`)."""
    blocks = _study_report(doc, figures)
    return blocks if blocks is not None else _build_generic(_Doc(doc), figures)


# ------------------------------------------------------------------ rendering
def _md_inline(parts, cell: bool = False) -> str:
    s = "".join(p.text if isinstance(p, (Num, Ref)) else str(p) for p in parts)
    return s.replace("|", "\\|").replace("\n", " ") if cell else s


def markdown(doc: dict, figures: list[Path]) -> str:
    """The Markdown report."""
    out = []
    for b in build(doc, figures):
        kind = b[0]
        if kind == "h":
            out += ["#" * b[1] + " " + b[2], ""]
        elif kind == "p":
            out += [_md_inline(b[1]), ""]
        elif kind == "ul":
            out += [f"- {_md_inline(i)}" for i in b[1]] + [""]
        elif kind == "table":
            out += ["| " + " | ".join(h.replace("|", "\\|") for h in b[1]) + " |", "|" + "---|" * len(b[1])]
            out += ["| " + " | ".join(_md_inline(c, True) for c in r) + " |" for r in b[2]] + [""]
        elif kind == "fig":
            out += [f"![{b[1]}]({b[1]})", "", _md_inline(b[2]), ""]
    return "\n".join(out)


_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*(.+?)\*\*")


def _html_text(s: str) -> str:
    s = html.escape(s, quote=False)
    s = _CODE.sub(lambda m: f"<code>{m.group(1)}</code>", s)
    return _BOLD.sub(lambda m: f"<strong>{m.group(1)}</strong>", s)


def _html_inline(parts) -> str:
    out, buf = [], []

    def flush():
        if buf:
            out.append(_html_text("".join(buf)))
            buf.clear()

    for p in parts:
        if isinstance(p, Num):
            flush()
            out.append(f'<span class="num" data-json="{html.escape(p.pointer)}" data-fmt="{p.fmt}" '
                       f'data-scale="{p.scale!r}" data-suffix="{html.escape(p.suffix)}">{html.escape(p.text)}</span>')
        elif isinstance(p, Ref):
            flush()
            out.append(f'<span class="json" data-json="{html.escape(p.pointer)}">{html.escape(p.text)}</span>')
        else:
            buf.append(str(p))
    flush()
    return "".join(out)


_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1180px;margin:1em auto;padding:0 1em;line-height:1.4;color:#222}
h1{font-size:1.45em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ddd}h3{font-size:1em}
#summary{background:#f7f7fb;border:1px solid #dde;padding:.2em 1em 1em;border-radius:6px}
table{border-collapse:collapse;font-size:13px;width:100%;margin:.4em 0}
table.fixed{table-layout:fixed}
td,th{border:1px solid #ccc;padding:3px 6px;vertical-align:top;text-align:left;overflow-wrap:break-word}
table.fixed td{overflow-wrap:anywhere}
th{overflow-wrap:normal;word-break:normal;hyphens:manual}
@media (max-width:900px){table.fixed{table-layout:auto}table.fixed td{overflow-wrap:break-word}
table{font-size:12px}td,th{padding:2px 4px}}
th{background:#eee}tr.differs{background:#fde8e8}tr.agrees{background:#e6f5e6}tr.undefined{background:#fff4d6}
code{font-size:92%;background:#eef;padding:0 2px;border-radius:3px}
figure{margin:1.2em 0}img{max-width:100%;height:auto;display:block}figcaption{font-size:14px;margin-top:.3em}
p,li,figcaption{overflow-wrap:break-word}
"""


def to_html(doc: dict, figures: list[Path]) -> str:
    """Self-contained HTML (figures embedded as base64 PNG)."""
    fig = {f.name: base64.b64encode(f.read_bytes()).decode("ascii") for f in figures}
    out = []
    for b in build(doc, figures):
        kind = b[0]
        if kind == "h":
            out.append(f'<h{b[1]} id="{html.escape(b[3])}">{_html_text(b[2])}</h{b[1]}>')
        elif kind == "p":
            out.append(f"<p>{_html_inline(b[1])}</p>")
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{_html_inline(i)}</li>" for i in b[1]) + "</ul>")
        elif kind == "table":
            rows = []
            for r, cls in zip(b[2], b[3], strict=True):
                c = f' class="{cls}"' if cls else ""
                rows.append(f"<tr{c}>" + "".join(f"<td>{_html_inline(x)}</td>" for x in r) + "</tr>")
            cols = ""
            if len(b) > 4 and b[4]:
                cols = "<colgroup>" + "".join(f'<col style="width:{w}%">' for w in b[4]) + "</colgroup>"
            fixed = ' class="fixed"' if cols else ""
            out.append(f"<table{fixed}>{cols}<thead><tr>" + "".join(f"<th>{_html_text(h)}</th>" for h in b[1])
                       + "</tr></thead><tbody>" + "".join(rows) + "</tbody></table>")
        elif kind == "fig":
            src = f"data:image/png;base64,{fig[b[1]]}" if b[1] in fig else html.escape(b[1])
            out.append(f'<figure id="{html.escape(Path(b[1]).stem)}"><img alt="{html.escape(b[1])}" src="{src}">'
                       f"<figcaption>{_html_inline(b[2])}</figcaption></figure>")
        elif kind == "open":
            out.append(f'<section id="{b[1]}">')
        elif kind == "close":
            out.append("</section>")
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>pkm-xval report</title>"
            f"<style>{_STYLE}</style></head><body>\n" + "\n".join(out) + "\n</body></html>\n")


def check_report_targets(out_dir: Path, json_path: Path | None, figures: tuple[str, ...] = ()) -> None:
    """OutputExistsError if report.md, report.html, a figure file named in ``figures`` (in
    ``out_dir``) or the JSON document exists and was not written by pkm-xval
    (:func:`urdf.files.refuse_foreign`); ``check`` calls it with the mechanism's figure files
    before the run, :func:`write_reports` again before writing."""
    from urdf.files import refuse_foreign, require_directory

    require_directory(out_dir)
    refuse_foreign([out_dir / "report.md", out_dir / "report.html", *(out_dir / f for f in figures)])
    if json_path is not None:
        refuse_foreign([json_path], "--json")


def write_reports(doc: dict, out_dir: Path, figures: list[Path], json_path: Path | None) -> list[Path]:
    """Write report.md, report.html (and the JSON document); atomic per file."""
    from urdf.files import replace_own

    out_dir.mkdir(parents=True, exist_ok=True)
    check_report_targets(out_dir, json_path)  # all checked before any is written
    written = []
    for path, text in ((out_dir / "report.md", markdown(doc, figures)), (out_dir / "report.html",
                                                                           to_html(doc, figures))):
        written.append(replace_own(path, text))
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        written.append(replace_own(json_path, json.dumps(doc, indent=2, allow_nan=False), "--json"))
    return written
