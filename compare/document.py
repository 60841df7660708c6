"""The check document as a report reads it: JSON pointers, marked numbers, the block vocabulary.

Engine level, so that a mechanism's study can write its own report sections
(:attr:`compare.mechanisms.study.Study.report`) with the same pieces the generic report
uses. Every number in a report's text is a :class:`Num`: the value at an RFC 6901 JSON
pointer of the document, with its format; the HTML marks each one, so a test can check
that every number printed is this run's.

A block is a tuple: ("h", level, text, anchor), ("p", inlines), ("ul", [inlines]),
("table", headers, rows, row_classes), ("fig", file name, caption inlines),
("open", section id), ("close",). Inlines: a list of str (with `code` and **bold**),
:class:`Num` and :class:`Ref`.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

import numpy as np


def json_ready(x):
    """``x`` as plain JSON values: arrays and tuples as lists, numpy scalars as Python ones,
    dict keys as strings, and a non-finite float as ``None`` (JSON has no NaN: the documents
    say "undefined" with null)."""
    if isinstance(x, dict):
        return {str(k): json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [json_ready(v) for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


# ------------------------------------------------------------------ document access
def resolve(doc, pointer: str):
    """The value at an RFC 6901 JSON pointer (``""`` is the whole document)."""
    node = doc
    if pointer == "":
        return node
    for part in pointer.lstrip("/").split("/"):
        part = part.replace("~1", "/").replace("~0", "~")
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def token(key: str) -> str:
    """``key`` escaped as one RFC 6901 reference token (a variant named ``a/b`` is one key)."""
    return str(key).replace("~", "~0").replace("/", "~1")


@dataclass(frozen=True)
class Num:
    """A number of the JSON document: pointer, value, Python format spec, display scale
    and suffix (the text is ``format(value * scale, fmt) + suffix``)."""

    pointer: str
    value: float
    fmt: str = ".3g"
    scale: float = 1.0
    suffix: str = ""

    @property
    def text(self) -> str:
        x = self.value * self.scale
        return format(round(x) if self.fmt.endswith("d") else x, self.fmt) + self.suffix


@dataclass(frozen=True)
class Ref:
    """A string of the JSON document shown verbatim (a label that may contain digits)."""

    pointer: str
    value: str

    @property
    def text(self) -> str:
        return self.value


class _Doc:
    """Pointer helpers over the JSON document."""

    def __init__(self, doc: dict):
        self.doc = doc
        self.term_index = {(t["term"], t["variant"]): i for i, t in enumerate(doc.get("terms", []))}
        self.claim_index = {(c["id"], c.get("model", "reference")): i for i, c in enumerate(doc.get("claims", []))}

    def get(self, ptr: str):
        return resolve(self.doc, ptr)

    def has(self, ptr: str) -> bool:
        try:
            return resolve(self.doc, ptr) is not None
        except (KeyError, IndexError, TypeError, ValueError):
            return False

    def num(self, ptr: str, fmt: str = ".3g", scale: float = 1.0, suffix: str = "") -> Num | str:
        v = self.get(ptr)
        if v is None:
            return "n/a"
        return Num(ptr, float(v), fmt, scale, suffix)

    def pct(self, ptr: str, fmt: str = ".0f") -> Num | str:
        return self.num(ptr, fmt, 100.0, " %")

    def ref(self, ptr: str) -> Ref:
        return Ref(ptr, str(self.get(ptr)))

    def term(self, name: str, variant: str) -> str | None:
        i = self.term_index.get((name, variant))
        return None if i is None else f"/terms/{i}"

    def claim(self, cid: str, model: str) -> str | None:
        i = self.claim_index.get((cid, model))
        return None if i is None else f"/claims/{i}"


# ------------------------------------------------------------------ blocks
# A block is a tuple: ("h", level, text, anchor), ("p", inlines), ("ul", [inlines]),
# ("table", headers, rows, row_classes), ("fig", file name, caption inlines),
# ("open", section id), ("close",). Inlines: a list of str (with `code` and **bold**),
# Num and Ref.


def _join(parts, sep=", "):
    out = []
    for k, p in enumerate(parts):
        if k:
            out.append(sep)
        out.extend(p if isinstance(p, list) else [p])
    return out


def _vec(D: _Doc, ptr: str, fmt: str = ".3f", unit: str = " m") -> list:
    v = D.get(ptr)
    return ["("] + _join([D.num(f"{ptr}/{k}", fmt) for k in range(len(v))]) + [")" + unit]


def _range(D: _Doc, ptr: str, fmt: str = ".3g", sep: str = "..", unit: str = "") -> list:
    return [D.num(f"{ptr}/0", fmt), sep, D.num(f"{ptr}/1", fmt), unit]


def _unit(u: str) -> str:
    return "" if u in ("", "1") else " " + u


_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?|\binf\b")


def _diag_template(text: str) -> str:
    """A diagnostic with its numbers blanked: two diagnostics of one cause at different state
    sets (the check states, the claims' circle) share it."""
    return _NUMBER.sub("#", text)


def _diag_groups(doc: dict) -> list[list[str]]:
    """Every diagnostic of the run (the check's, then the claims'), grouped by template; the
    groups sorted by their first text, which is the one shown (the check states' own)."""
    seen = list(dict.fromkeys(doc.get("diagnostics", [])))
    for c in doc.get("claims", []):
        for d in (c.get("data") or {}).get("diagnostics", []):
            if d not in seen:
                seen.append(d)
    groups: dict[str, list[str]] = {}
    for d in seen:
        groups.setdefault(_diag_template(d), []).append(d)
    return sorted(groups.values(), key=lambda g: g[0])


def _diag_ids(doc: dict) -> list[str]:
    """The distinct diagnostics of the run, sorted, numbered D1, D2, ... in this order."""
    return [g[0] for g in _diag_groups(doc)]


def _diag_numbers(doc: dict) -> dict[str, int]:
    """Every diagnostic text of the run -> its number k of [Dk] (shared by its group)."""
    return {d: k + 1 for k, g in enumerate(_diag_groups(doc)) for d in g}


def _with_refs(text: str, numbers: dict[str, int]) -> str:
    """``text`` with every full diagnostic replaced by its reference [Dk]."""
    for d in sorted(numbers, key=len, reverse=True):
        if d and d in text:
            text = text.replace(d, f"[D{numbers[d]}]")
    return text


def _short(x):
    """A parameter value for display: floats as their shortest round-trip text or 6
    significant digits, whichever is shorter (0.65708, not 0.6570800000000001)."""
    if isinstance(x, bool) or x is None:
        return json.dumps(x)
    if isinstance(x, float):
        r, g = repr(x), f"{x:.6g}"
        return g if len(g) < len(r) else r
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_short(v) for v in x) + "]"
    return json.dumps(x)


# ------------------------------------------------------------------ summary
def _verdict_cell(D: _Doc, ptr: str | None) -> list:
    if ptr is None:
        return ["-"]
    t = D.get(ptr)
    if t["verdict"] == "agrees":
        return ["agrees (trivial)"] if t.get("reference_zero") else ["agrees ", D.num(f"{ptr}/max_rel_err", ".0e")]
    if t["verdict"] == "differs":
        return ["**differs** ", D.num(f"{ptr}/max_rel_err", "#.2g")] if t.get("max_rel_err") is not None \
            else ["**differs**"]
    return ["undefined"]


# ------------------------------------------------------------------ tail: diagnostics, parameters, versions
def _tail(D: _Doc) -> list:
    doc = D.doc
    out = []
    groups = _diag_groups(doc)
    if groups:
        out += [("h", 2, "Diagnostics of the printed model", "diagnostics"),
                ("ul", [[f"[D{k + 1}] ", g[0]] + ([" (The same at the states of the claims' circle, with their own "
                                                     "numbers.)"] if len(g) > 1 else [])
                        for k, g in enumerate(groups)])]
    if doc.get("parameters"):
        rows = [[[f"`{k}`"], [_short(v)]] for k, v in doc["parameters"].items()]
        out += [("h", 2, "Parameters (SI; floats as their shortest round-trip value or 6 significant digits)",
                 "parameters"),
                ("table", ["name", "value"], rows, [""] * len(rows), (25, 75))]
    if doc.get("versions"):
        rows = [[[k], [v]] for k, v in doc["versions"].items()]
        out += [("h", 2, "Versions", "versions"), ("table", ["package", "version"], rows, [""] * len(rows),
                                                         (25, 75))]
    return out
