"""Reports of a check: JSON (schema in the README), Markdown and self-contained HTML."""

from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return "nan" if not math.isfinite(x) else f"{x:.3g}"
    return str(x)


def _table(headers: list[str], rows: list[list]) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(_fmt(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(out)


def term_rows(doc: dict) -> list[list]:
    return [[t["term"], t["variant"], t["verdict"], t["max_abs_err"], t["max_rel_err"], t["note"]]
            for t in doc["terms"]]


def claim_rows(doc: dict) -> list[list]:
    return [[c["id"], c.get("model", "reference"), c["holds"], c["measured"], c["claim"], c["note"]]
            for c in doc["claims"]]


def markdown(doc: dict, figures: list[Path]) -> str:
    """The Markdown report: verdicts, attribution, ablations, claims, figures."""
    s = [f"# pkm-xval check: {doc['mechanism']}", ""]
    s += [f"States compared: {doc['states']['description']}. Friction: {'on' if doc['friction'] else 'off'}. "
          f"Tolerance of `agrees`: relative error <= {doc['rtol']:g} (error = max over states of "
          "max |term - ref| / max over states of max |ref|).", ""]
    s += ["## Terms", "", _table(["term", "variant", "verdict", "max abs err", "max rel err", "note"],
                                 term_rows(doc)), ""]
    if doc.get("attribution"):
        s += ["## Attribution of the published M_CI error", "",
              "One published term at a time replaced by its reference counterpart (Eqs. 26, 32).", "",
              _table(["substituted", "M_CI max rel err", "error removed", "note"],
                     [[a["substituted"], a["max_rel_err"], a["removed_fraction"], a["note"]]
                      for a in doc["attribution"]]), ""]
    if doc.get("attribution_F"):
        s += ["## Attribution of the published driving-force error", "",
              "The printed Eq. 27 has no solution (rank-2 S); starting from the printed model with the "
              "projection of Eq. 25 repaired, one correction at a time (Eq. 31 circle, friction off).", "",
              _table(["applied", "F max rel err", "error removed", "note"],
                     [[a["substituted"], a["max_rel_err"], a["removed_fraction"], a["note"]]
                      for a in doc["attribution_F"]]), ""]
    if doc.get("ablations"):
        s += ["## Ablations (reference)", "",
              _table(["ingredient", "max rel change of F", "max rel change of M_CI"],
                     [[a["name"], a["max_rel_change_F"], a["max_rel_change_M_CI"]] for a in doc["ablations"]]),
              ""]
    s += ["## Claims of the paper", "", _table(["id", "model", "holds", "measured", "claim", "note"],
                                                claim_rows(doc)), ""]
    if doc.get("diagnostics"):
        s += ["## Diagnostics of the published model", ""] + [f"- {d}" for d in doc["diagnostics"]] + [""]
    if figures:
        s += ["## Figures", ""] + [f"![{f.stem}]({f.name})" for f in figures] + [""]
    s += ["## Versions", "", _table(["package", "version"], [[k, v] for k, v in doc["versions"].items()]), ""]
    return "\n".join(s)


def _md_table_to_html(block: list[str]) -> str:
    rows = [[c.strip().replace("\\|", "|") for c in line.strip().strip("|").split(" | ")] for line in block]
    head, body = rows[0], rows[2:]
    out = ["<table><thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr></thead><tbody>"]
    for r in body:
        cls = ""
        if "differs" in r:
            cls = ' class="differs"'
        elif "agrees" in r:
            cls = ' class="agrees"'
        out.append(f"<tr{cls}>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>")
    return "\n".join(out + ["</tbody></table>"])


def to_html(md: str, figures: list[Path]) -> str:
    """Self-contained HTML (figures embedded as base64 PNG) of the Markdown report."""
    fig = {f.name: base64.b64encode(f.read_bytes()).decode("ascii") for f in figures}
    out, table = [], []
    for line in md.splitlines() + [""]:
        if line.startswith("|"):
            table.append(line)
            continue
        if table:
            out.append(_md_table_to_html(table))
            table = []
        if line.startswith("# "):
            out.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            out.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("!["):
            name = line[line.index("(") + 1: -1]
            if name in fig:
                out.append(f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,{fig[name]}">'
                           f"<figcaption>{html.escape(name)}</figcaption></figure>")
        elif line.startswith("- "):
            out.append(f"<p>&bull; {html.escape(line[2:])}</p>")
        elif line:
            out.append(f"<p>{html.escape(line)}</p>")
    style = ("body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:collapse;"
             "font-size:13px}td,th{border:1px solid #ccc;padding:2px 6px}tr.differs{background:#fde2e2}"
             "tr.agrees{background:#e3f6e3}img{max-width:100%}")
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>pkm-xval report</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(out) + "\n</body></html>\n")


def write_reports(doc: dict, out_dir: Path, figures: list[Path], json_path: Path | None) -> list[Path]:
    """Write report.md, report.html (and the JSON document); atomic per file."""
    out_dir.mkdir(parents=True, exist_ok=True)
    md = markdown(doc, figures)
    written = []
    for path, text in ((out_dir / "report.md", md), (out_dir / "report.html", to_html(md, figures))):
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
        written.append(path)
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = json_path.with_suffix(json_path.suffix + ".tmp")
        tmp.write_text(json.dumps(doc, indent=2, allow_nan=False), encoding="utf-8")
        tmp.replace(json_path)
        written.append(json_path)
    return written
