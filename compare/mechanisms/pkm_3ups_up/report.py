"""The paper's report (``report.md``, ``report.html``): findings first, from the check document.

The sections of its study (:mod:`compare.mechanisms.pkm_3ups_up.study`): a summary
written from the results (what the printed model cannot compute and why, where its
errors start, the driving-force and M_CI attributions, the claims), the conventions,
the term table with causes, attributions and ablations, the claims in detail, Figs.
6-11 with captions that say what to see, then the diagnostics (each once, numbered),
parameters and versions. Built with the pieces of :mod:`compare.document`; rendered by
:mod:`compare.report`.
"""

from __future__ import annotations

from pathlib import Path

from compare.document import (
    _diag_numbers,
    _Doc,
    _join,
    _range,
    _tail,
    _unit,
    _vec,
    _verdict_cell,
    _with_refs,
)
from compare.mechanisms.pkm_3ups_up.report_summary import claims_table, paper_values, plain_summary

#: the generic study's sections this report gives in its own sections (Conventions; Ablations of
#: the reference): the study's ``covers``
COVERS = ("conventions", "reference_ablations")
MODEL_NAME = {"reference": "reference", "exact": "exact variant", "published": "printed model"}
VERDICT = {True: "holds", False: "fails", None: "not testable"}
#: what each correction of ``explicit.pkm_3ups_up.exact.CORRECTIONS`` changes (docs/exact_corrections.md)
CORRECTION_TEXT = {
    "spin": "exact universal-joint kinematics instead of the zero-spin J_w, J_wi (Eq. 4)",
    "tan": "leg U-joint reaction moment along x_i x v_i, not e_i (Eqs. 22-24)",
    "order": "tensor order e_i_cross I_i J_wi of Eq. 21 in M_i (Eq. 23)",
    "c_sign": "sign of the (1/l_i){...} group in C_i as in M_i (Eq. 24)",
    "cyl_sign": "cylinder centroid at +l_u2 e_i in G_i and J_Cui (Eqs. 5, 24)",
    "c4_sign": "sign of the normal part of J_Cr4 (Eq. 5)",
    "arm": "lever arm l4 instead of l4 - l_m along e4 (Eq. 25)",
    "projection": "moments about X and v at B plus the force along e4 instead of e4_cross (Eq. 25)",
    "screw_in_leg": "screw inertia M_s lddot_i counted in tau_i (Eq. 26)",
    "mci_form": "M_CI = S^-1 M J^-1 (Eq. 32)",
}


def _overview(D: _Doc) -> list:
    doc = D.doc
    s = doc.get("summary", {})
    out = []
    if "published" in s:
        p = "/summary/published"
        triv = [t["term"] for t in doc["terms"] if t["variant"] == "published" and t["verdict"] == "agrees"
                and t.get("reference_zero")]
        out += ["The printed model (`published`) agrees with the reference in ", D.num(f"{p}/agrees", "d"),
                " term" if s["published"]["agrees"] == 1 else " terms",
                (f" (trivially in {', '.join(triv)}: the reference is identically zero there)" if triv else ""),
                ", differs in ", D.num(f"{p}/differs", "d"),
                " and cannot compute ", D.num(f"{p}/undefined", "d"), ". "]
    if "exact" in s:
        ex = [(t.get("max_rel_err") or 0.0, i) for i, t in enumerate(doc["terms"]) if t["variant"] == "exact"
              and t["verdict"] == "agrees"]
        e = "/summary/exact"
        if s["exact"].get("differs", 0) or s["exact"].get("undefined", 0):
            out += ["**The exact variant does not agree everywhere** (", D.num(f"{e}/differs", "d"),
                    " terms differ, ", D.num(f"{e}/undefined", "d"), " undefined): the tool's own consistency "
                    "is broken and the findings below cannot be trusted."]
        else:
            out += ["The exact variant agrees in all ", D.num(f"{e}/agrees", "d"), " terms"]
            if ex:
                i = max(ex)[1]
                out += [" (largest relative error ", D.num(f"/terms/{i}/max_rel_err", ".1e"), ", in ",
                        doc["terms"][i]["term"], ")"]
            out += [", so the reference, the comparison and the corrections are consistent."]
    return [("p", out)] if out else []


def _cannot_compute(D: _Doc) -> list:
    doc = D.doc
    st = doc.get("published_structure")
    first = doc.get("lowest_undefined", {}).get("published")
    if not st or first is None:
        return []
    ps = "/published_structure"
    undefined = [t["term"] for t in doc["terms"] if t["variant"] == "published" and t["verdict"] == "undefined"]
    lo, hi = st["S_rank"]
    out = ["**What the printed model cannot compute, and why.** "]
    if hi < 3:
        out += ["S = [P_i e_i] of Eq. 27 has numerical rank ", D.num(f"{ps}/S_rank/1", "d"), " of 3 at ",
                "every one" if lo == hi else "each", " of the ", D.num(f"{ps}/n", "d"), " states",
                (" (smallest condition number " if st.get("S_cond_min") is not None else ""),
                (D.num(f"{ps}/S_cond_min", ".2g") if st.get("S_cond_min") is not None else ""),
                (")" if st.get("S_cond_min") is not None else ""),
                ", and M of Eq. 26 rank ", D.num(f"{ps}/M_rank/1", "d"), ": every column of S and of M^T is "
                "normal to e4 (||e4^T S|| / ||S|| <= ", D.num(f"{ps}/S_e4/1", ".1e"), ", ||e4^T M|| / ||M|| <= ",
                D.num(f"{ps}/M_e4/1", ".1e"), "), because every P_i of Eq. 25 begins with e4_cross. "
                "Eq. 27 stays consistent (|e4^T rhs| / |rhs| <= ", D.num(f"{ps}/rhs_e4_max", ".1e"),
                ") but has lost one equation, the force balance along the passive UP slide e4, so it cannot "
                "be solved for the driving forces. "]
    else:
        out += ["S of Eq. 27 has full rank at these states. "]
    if undefined:
        rest = [t for t in undefined if t not in first]
        out += ["Undefined, although every term they are computed from is defined: ",
                ", ".join(_label(D, t) for t in first) or "-", "; undefined because they are computed from "
                "those: ", ", ".join(_label(D, t) for t in rest) or "none", "."]
    return [("p", out)]


def _label(D: _Doc, name: str) -> str:
    """A term name with what it is when the name alone misleads (registry ``meaning``)."""
    short = {"M": "the canonical A = S^-1 M", "S": "the canonical bias b", "tau": "the driving forces",
             "F_a": "leg-platform forces", "F_b": "U-joint reactions", "F_n": "rod-cylinder normal forces",
             "tau_fi": "leg friction", "tau_i": "per-leg resultant"}
    return f"{name} ({short[name]})" if name in short else name


def _lowest(D: _Doc) -> list:
    doc = D.doc
    lowest = doc.get("lowest_differing", {}).get("published")
    if lowest is None:
        return []
    rows = []
    for name in lowest:
        ptr = D.term(name, "published")
        t = D.get(ptr)
        rows.append([[name, f" ({t['eq']})"],
                     [D.num(f"{ptr}/max_rel_err", "#.2g")],
                     [D.num(f"{ptr}/max_abs_err", ".3g"), _unit(t["unit"])],
                     [D.ref(f"{ptr}/declared_cause")] if t["declared_cause"] else
                     ["not diagnosed (no declared cause in compare/registry.py)"]])
    out = [("p", ["**Where the errors start.** The terms below differ from the reference while every term "
                  "they are computed from agrees (declared inputs, `compare/registry.py`): each printed error "
                  "starts there."])]
    if rows:
        out.append(("table", ["term", "relative error", "max abs. error", "cause"], rows, ["differs"] * len(rows),
                    (14, 11, 15, 60)))
    own = []
    for t in doc["terms"]:
        if t["variant"] == "published" and t["verdict"] == "differs" and t.get("declared_cause") \
                and t["term"] not in lowest:
            own.append([t["term"], " (", D.num(f"{D.term(t['term'], 'published')}/max_rel_err", "#.2g"), ")"])
    if own:
        out.append(("p", ["Every other differing term is computed from at least one of these and inherits its "
                          "error; printed errors of their own on top of an inherited one: "] + _join(own)
                    + [" (Cause column of the term table)."]))
    return out


def _force_attribution(D: _Doc) -> list:
    doc = D.doc
    rows = doc.get("attribution_F") or []
    if len(rows) < 3:
        return []
    a = "/attribution_F"
    singles = [(k, r) for k, r in enumerate(rows[1:-1], start=1)]
    best_k, best = max(singles, key=lambda kr: kr[1]["removed_fraction"])
    others = [(k, r) for k, r in singles if k != best_k]
    worst_k, _ = max(others, key=lambda kr: abs(kr[1]["removed_fraction"])) if others else (None, None)
    out = ["**What the error in the driving forces is made of.** With only the projection of Eq. 25 "
           "repaired (the one change that makes F defined), the printed model's driving forces are off by ",
           D.pct(f"{a}/0/max_rel_err"), " of the peak force on the circle (friction off). Applied alone, "
           "the correction `", rows[best_k]["substituted"], "` (",
           CORRECTION_TEXT.get(rows[best_k]["substituted"], rows[best_k]["substituted"]), ") removes ",
           D.pct(f"{a}/{best_k}/removed_fraction"), " of that error (", D.pct(f"{a}/{best_k}/max_rel_err", ".1f"),
           " left)"]
    if worst_k is not None:
        w = rows[worst_k]["removed_fraction"]
        out += ["; the largest effect of any other correction alone is `", rows[worst_k]["substituted"], "`, "
                "which makes it " + ("smaller" if w >= 0 else "larger") + " by ",
                D.num(f"{a}/{worst_k}/removed_fraction", ".1f", 100.0 if w >= 0 else -100.0, " %")]
    out += ["; all corrections together leave ", D.num(f"{a}/{len(rows) - 1}/max_rel_err", ".1e"), "."]
    ff = "/figure_facts/fig7"
    if D.has(ff):
        out += [" Fig. 7 draws that curve against the reference, both friction off (", D.pct(f"{ff}/rel_err_printed_"
                "repaired"), " of the peak reference force off there)."]
    return [("p", out)]


def _mci_claim(D: _Doc) -> list:
    doc = D.doc
    cp, cr = D.claim("mean_mci_0405", "published"), D.claim("mean_mci_0405", "reference")
    st = doc.get("published_structure")
    if cp is None or cr is None or not st or D.get(cp)["holds"] is None:
        return []
    ps = "/published_structure"
    out = ["**The MCI claim** (\"", D.ref(f"{cr}/claim"), "\"). The printed model's plane mean is ",
           D.num(f"{cp}/data/mean", ".4f"), " against ln 1.5 = ", D.num(f"{ps}/ln_1_5", ".4f"),
           ", the MCI of lambda = 1/2, so the claim ", VERDICT[D.get(cp)["holds"]], " for it; the reference's "
           "mean is ", D.num(f"{cr}/data/mean", ".3f"), " (map ", D.num(f"{cr}/data/map_min", ".3f"), "..",
           D.num(f"{cr}/data/map_max", ".3f"), "), so the claim ", VERDICT[D.get(cr)["holds"]],
           " for the mechanism. Root cause: the printed M_CI has numerical rank ",
           D.num(f"{ps}/M_CI_rank/1", "d"), " at the ", D.num(f"{ps}/n", "d"), " check states (diagonal ",
           D.num(f"{ps}/M_CI_diag/0", ".0f"), "..", D.num(f"{ps}/M_CI_diag/1", ".0f"),
           " kg m, not an inertia): Eq. 32 applies J^-T ... J^-1 to the moment-like M of Eq. 25, not to a "
           "task-space inertia. A singular matrix cannot be strictly diagonally dominant, so some lambda_i >= 1/2; "
           "the printed lambda stays within "]
    cl = D.claim("lambda_in_0_1", "published")
    if cl is not None and D.has(f"{cl}/data/lambda_min"):
        out += [D.num(f"{cl}/data/lambda_min", ".3f"), "..", D.num(f"{cl}/data/lambda_max", ".3f"),
                " over every study point"]
    else:
        out += _range(D, f"{ps}/lambda", ".3f") + [" at the check states"]
    att = doc.get("attribution") or []
    k4 = next((k for k, r in enumerate(att) if r["substituted"].startswith("J, M_i")), None)
    ks = next((k for k, r in enumerate(att) if r["substituted"].startswith("structure")), None)
    if k4 is not None and ks is not None:
        out += [". Substituting the reference's J, M_i, P_i and M_m together leaves the M_CI error at ",
                D.num(f"/attribution/{k4}/max_rel_err", ".3g"), "; replacing the assembled M by the task-space "
                "inertia removes ", D.pct(f"/attribution/{ks}/removed_fraction"), " of it: the error is "
                "structural, not in one term"]
    out += ["."]
    return [("p", out)]


def _parameter_findings(D: _Doc) -> list:
    out = []
    for k, f in enumerate(D.doc.get("parameter_findings") or []):
        p = f"/parameter_findings/{k}"
        s = [f"**Table 3's {f['body']} inertia is not a rigid body's.** Its principal moments "] + _join(
            [D.num(f"{p}/principal/{j}", ".0f", 1e6) for j in range(3)]) + [
            " kg mm^2 violate the triangle inequality: the largest exceeds the sum of the other two by ",
            D.num(f"{p}/excess", ".0f", 1e6), " kg mm^2 (", D.pct(f"{p}/relative", ".2f"), " of that sum). "]
        if f.get("accepted"):
            s += [f"The tool keeps it as printed, in every model, because the shipped parameter file lists "
                  f"`{f['name']}` in `nonphysical_inertia_ok`"]
        else:
            s += ["The parameters were accepted"]
        if "clipped_rel_change_F" in f:
            s += ["; clipping the largest moment to the sum of the other two changes the driving forces on "
                  "the circle by ", D.pct(f"{p}/clipped_rel_change_F", ".4f"), " and M_CI by ",
                  D.pct(f"{p}/clipped_rel_change_M_CI", ".3f"), " (exact variant; largest change relative to the "
                  "largest value), so no finding depends on it"]
        out.append(("p", s + ["."]))
    return out


def _summary(D: _Doc) -> list:
    """The plain summary, the paper's values beside ours and the claims at a glance
    (:mod:`compare.mechanisms.pkm_3ups_up.report_summary`), then the findings in detail."""
    return ([("open", "summary"), ("h", 2, "Summary", "summary-title")] + plain_summary(D) + paper_values(D)
            + claims_table(D) + [("h", 3, "The findings in detail", "summary-detail")] + _overview(D)
            + _cannot_compute(D) + _lowest(D) + _force_attribution(D) + _mci_claim(D) + _parameter_findings(D)
            + [("close",)])


# ------------------------------------------------------------------ conventions
def _conventions(D: _Doc) -> list:
    doc = D.doc
    p = doc.get("parameters", {})
    items = [["Frames: every vector in the base frame {B} (origin at the static platform centre B, Z towards "
              "the moving platform, X along the base-fixed axis of the UP universal joint); SI units "
              "(docs/mechanism.md section 2)."]]
    if "gravity" in p:
        items.append(["Gravity g = "] + _vec(D, "/parameters/gravity", ".3f", " m/s^2") + [
            " in {B}: the paper only says the static platform is tilted 30 deg about Y with the moving "
            "platform below; its sign of tilt is this project's choice (a parameter; section 3)."])
    items.append(["Sign of F: F_i > 0 pushes the rod out along e_i (from B_i towards A_i). Per-leg terms use "
                  "the screw-nut force of Eq. 24 (F_i minus the reflected screw inertia M_s lddot_i)."])
    if "u_axis" in p:
        items.append([f"U-joint axes of the UPS legs: `{p['u_axis']}` far axis (x_i = Z x b_i/|b_i| when "
                      "tangential); the paper does not say."])
    if "beta_B_max" in p:
        items.append(["Universal-joint angle limit beta_max = ", D.num("/parameters/beta_B_max", ".0f",
                                                                      180 / 3.141592653589793, " deg"),
                      " (not given in the paper); spherical-joint limit ",
                      D.num("/parameters/alpha_A_max", ".0f", 180 / 3.141592653589793, " deg"), " (Eq. 34)."])
    if "spherical_friction_frame" in p:
        items.append([f"Spherical-joint friction acts on the `{p['spherical_friction_frame']}` angular velocity "
                      "(rod relative to platform, in the leg frame, by default; the paper uses omega_i). The "
                      "second rod friction force F_fi of Eq. 24 is never defined in the paper: taken as zero."])
    items.append(["l_m = ", D.num("/parameters/l_m", ".0f", 1e3, " mm"), " is the UP leg's front end to A (the "
                  "text's reading; Table 1's wording says centroid to A)."])
    items.append(["Error of a term: max over states of max |term - ref| (absolute, in the term's unit), divided "
                  "by max over states of max |ref| (relative); `agrees` when the relative error is <= ",
                  D.num("/rtol", ".0e"), " (an absolute 1e-9 when the reference is identically zero: a "
                  "trivial agreement)."])
    items.append(["Claims whose verdict depends on one of these conventions are given under each of them (the "
                  "Claims table above and the Claims section)."])
    return [("h", 2, "Conventions", "conventions"), ("ul", items)]


# ------------------------------------------------------------------ terms
def _peak(D: _Doc, ptr: str) -> list:
    t = D.get(ptr)
    if t.get("peak_x") is None:
        return ["-"]
    out = ["r_A = "] + _vec(D, f"{ptr}/peak_x")
    if t.get("peak_t") is not None:
        out += [", t = ", D.num(f"{ptr}/peak_t", ".2f"), " s (circle)"]
    else:
        out += [" (random state)"]
    return out


def _cause(D: _Doc, t: dict, diags: dict[str, int]) -> list:
    if t["verdict"] == "agrees":
        return ["trivial: the reference is identically zero"] if t.get("reference_zero") else [""]
    rc = D.doc.get("root_causes", {}).get(t["variant"], {}).get(t["term"], {})
    parts = []
    if t.get("declared_cause"):
        parts.append(t["declared_cause"])
    bad = rc.get("bad_inputs") or []
    if bad:
        parts.append("inputs that do not agree: " + ", ".join(bad))
    refs = sorted({k for d, k in diags.items() if d and d in t.get("note", "")})
    if refs:
        parts.append("see " + ", ".join(f"[D{k}]" for k in refs))
    if t["verdict"] == "differs" and not parts:
        parts.append("not diagnosed")
    return ["; ".join(parts)]


def _terms(D: _Doc) -> list:
    doc = D.doc
    diags = _diag_numbers(doc)
    names = list(dict.fromkeys(t["term"] for t in doc.get("terms", [])))
    rows, cls = [], []
    for name in names:
        pe, pp = D.term(name, "exact"), D.term(name, "published")
        any_t = D.get(pp or pe)
        unit = any_t.get("unit", "")
        cells = [[f"`{name}`"], [any_t.get("meaning", ""), f" ({any_t['eq']})" if any_t.get("eq") else "",
                                 f"; unit {unit}" if unit not in ("", "1") else "; dimensionless"],
                 _verdict_cell(D, pe), _verdict_cell(D, pp)]
        t = D.get(pp) if pp else None
        if t is not None:
            cells += [[D.num(f"{pp}/max_abs_err", ".3g"), _unit(unit)] if t.get("max_abs_err") is not None
                      else ["-"],
                      _peak(D, pp) if t["verdict"] == "differs" else ["-"],
                      _cause(D, t, diags)]
            cls.append(t["verdict"])
        else:
            cells += [["-"]] * 3
            cls.append("")
        rows.append(cells)
    head = ["term", "meaning (Eq.)", "exact variant: relative error", "printed model: relative error",
            "printed: max abs. error", "printed: largest error at", "cause of the printed model's error"]
    return [("h", 2, "Terms", "terms"),
            ("p", [f"Each term of the explicit models against the reference at the {doc['states']['description']}"
                   " (", D.num("/states/n", "d"), " states). Relative error = max abs. error / max |reference|; "
                   "`agrees` within ", D.num("/rtol", ".0e"), "; \"trivial\": the reference is identically zero "
                   "there, so agreement says nothing. Cause: the known printed error of the term itself "
                   "(`compare/registry.py`), then the inputs it is computed from that do not agree, then the "
                   "diagnostics [Dk] that explain an undefined term."]),
            ("table", head, rows, cls, (8, 20, 9, 10, 10, 14, 29))]


# ------------------------------------------------------------------ attribution, ablations
def _attributions(D: _Doc) -> list:
    doc = D.doc
    out = []
    if doc.get("attribution_F"):
        rows = []
        for k, a in enumerate(doc["attribution_F"]):
            p = f"/attribution_F/{k}"
            rows.append([[f"`{a['substituted']}`" if a["substituted"] in CORRECTION_TEXT else a["substituted"]],
                         [CORRECTION_TEXT.get(a["substituted"], a["note"])],
                         [D.num(f"{p}/max_rel_err", ".3g")], [D.pct(f"{p}/removed_fraction", ".3g")]])
        out += [("h", 2, "The driving-force error, one correction at a time", "attribution-f"),
                ("p", ["The printed Eq. 27 has no solution (rank-2 S). Starting from the printed model with the "
                       "projection of Eq. 25 repaired, one correction of "
                       "`explicit.pkm_3ups_up.exact.CORRECTIONS` at a time "
                       "(`explicit.pkm_3ups_up.exact.paper_form`), on the Eq. 31 circle, friction off. "
                       "Error relative to the "
                       "peak reference force; a negative share makes the error larger."]),
                ("table", ["applied", "what it changes", "F error / max |F_ref|", "share of the error removed"],
                 rows,
                 [""] * len(rows), (24, 50, 11, 15))]
    if doc.get("attribution"):
        rows = [[[a["substituted"]], [a["note"]], [D.num(f"/attribution/{k}/max_rel_err", ".3g")],
                 [D.pct(f"/attribution/{k}/removed_fraction", ".3g")]] for k, a in enumerate(doc["attribution"])]
        out += [("h", 2, "The M_CI error, one term at a time", "attribution-mci"),
                ("p", ["In the printed M_CI = J^-T M J^-1 with M = M_m + sum_i P_i M_i + S M_s J (Eqs. 26, 32), "
                       "one printed term at a time replaced by the reference's, at the check states. Error: "
                       "max |M_CI - M_CI_ref| / max |M_CI_ref| over the states and entries."]),
                ("table", ["substituted", "note", "M_CI error / max |M_CI_ref|", "share of the error removed"], rows,
                 [""] * len(rows), (26, 48, 11, 15))]
    if doc.get("ablations"):
        rows = [[[a["name"]], [D.pct(f"/ablations/{k}/max_rel_change_F", ".3g")],
                 [D.pct(f"/ablations/{k}/max_rel_change_M_CI", ".3g")], [a.get("note", "")]]
                for k, a in enumerate(doc["ablations"])]
        out += [("h", 2, "Ablations of the reference", "ablations"),
                ("p", ["One modelling ingredient of the reference switched off at a time, on the circle (friction "
                       "off unless switched on): the largest change over the states and legs, divided by the "
                       "largest value of the unchanged reference, max |F - F_ref| / max |F_ref| and likewise for "
                       "M_CI. A change above 100 % means the ingredient is larger than the rest together (gravity: "
                       "the forces are mostly the weight)."]),
                ("table", ["ingredient", "change of F / max |F_ref|", "change of M_CI / max |M_CI_ref|", "note"],
                 rows, [""] * len(rows),
                 (45, 15, 15, 25))]
    return out


# ------------------------------------------------------------------ claims
def _split_rule(note: str) -> tuple[str, str]:
    """(the rule, the rest) of a claim note ``"rule: ...; rest"`` (claims.py writes the rule
    first, up to the first "; " or ". "); ("", note) for a note without a rule."""
    if not note.startswith("rule: "):
        return "", note
    cuts = [k for k in (note.find("; "), note.find(". ")) if k >= 0]
    k = min(cuts) if cuts else len(note)
    return note[:k], note[k + 2:].strip()


def _threshold_text(D: _Doc, ptrs: dict) -> list:
    """What is scaled in the headline table's half / twice column, and the verdicts."""
    tv = {m: D.get(f"{p}/data/thresholds") for m, p in ptrs.items() if D.has(f"{p}/data/thresholds")}
    if not tv:
        return [" No tolerance: the rule is strict, so there is no threshold to halve or double."]
    t = next(iter(tv.values()))
    out = [f" Threshold scaled in the headline table: {t['scaled']} ({t['value']}); verdicts at half / twice it: "]
    return out + _join([[f"{MODEL_NAME[m]} {VERDICT[x['half']]} / {VERDICT[x['twice']]}"] for m, x in tv.items()
                        if m != "exact"]) + ["."]


def _claims(D: _Doc) -> list:
    doc = D.doc
    diags = _diag_numbers(doc)
    ids = list(dict.fromkeys(c["id"] for c in doc.get("claims", [])))
    if not ids:
        return []
    out = [("h", 2, "Claims", "claims"),
           ("p", ["Each claim's rule and tolerance are fixed in `compare/mechanisms/pkm_3ups_up/claims.py` "
                  "before any result is seen; the rule is given once per claim, the rows hold what differs between "
                  "the models. The exact variant equals the reference term by term, so its rows repeat the "
                  "reference's."])]
    for cid in ids:
        first = D.get(D.claim(cid, next(m for m in ("reference", "exact", "published") if D.claim(cid, m))))
        out.append(("h", 3, f"{cid}: {first['claim']}", f"claim-{cid}"))
        ptrs = {m: D.claim(cid, m) for m in ("reference", "exact", "published") if D.claim(cid, m)}
        rules = {m: _split_rule(D.get(p)["note"])[0] for m, p in ptrs.items()}
        rule = next((r for r in rules.values() if r), "")
        if rule:
            out.append(("p", ["**Rule.** ", rule[len("rule: "):] + "."] + _threshold_text(D, ptrs)))
        rows, cls = [], []
        for m, ptr in ptrs.items():
            c = D.get(ptr)
            own_rule, rest = _split_rule(c["note"])
            note = _with_refs(rest if own_rule == rule else c["note"], diags)
            ref_c = D.get(ptrs["reference"]) if m == "exact" and "reference" in ptrs else None
            if ref_c is not None and ref_c["note"] == c["note"]:
                note = "as for the reference"
            refs = sorted({diags[d] for d in (c.get("data") or {}).get("diagnostics", []) if d in diags})
            if refs:
                note += " Diagnostics: " + ", ".join(f"[D{k}]" for k in refs) + "."
            rows.append([[MODEL_NAME[m]], [VERDICT[c["holds"]]], [D.ref(f"{ptr}/measured")
                                                                  if isinstance(c["measured"], str) else
                                                                  D.num(f"{ptr}/measured", ".4g")], [note or "-"]])
            cls.append({True: "agrees", False: "differs", None: "undefined"}[c["holds"]])
        out.append(("table", ["model", "verdict", "measured", "notes"], rows, cls, (11, 9, 35, 45)))
        cr = D.claim(cid, "reference")
        alts = (D.get(cr).get("data") or {}).get("conventions") if cr else None
        if alts:
            rows = [[[D.ref(f"{cr}/data/conventions/{k}/convention")], [VERDICT[a["holds"]]],
                     [D.ref(f"{cr}/data/conventions/{k}/measured") if isinstance(a["measured"], str)
                      else D.num(f"{cr}/data/conventions/{k}/measured", ".4g")]] for k, a in enumerate(alts)]
            out.append(("p", ["The reference under the other conventions (exact variant):"]))
            out.append(("table", ["convention", "verdict", "measured"], rows,
                        [{True: "agrees", False: "differs", None: "undefined"}[a["holds"]] for a in alts],
                        (38, 9, 53)))
    return out


# ------------------------------------------------------------------ figures
def _caption(D: _Doc, name: str) -> list:
    ff = f"/figure_facts/{name}"
    if not D.has(ff):
        return [name]
    term_rel = {n: D.term(n, "published") for n in ("J", "MCI")}
    if name == "fig6":
        out = ["**Fig. 6.** Leg lengths, velocities and accelerations on the circle of Eq. 31 (one 5 s period), "
               "the three legs on each axis (colour = leg). Top: every model; the printed model's curves (dashed) "
               "lie under the reference's. Bottom: printed model minus reference, per leg: its leg velocities "
               "differ by at most "]
        out += [D.num(f"{ff}/Ldot_max_diff_published", ".2g", 1e3, " mm/s"), " and its accelerations by ",
                D.num(f"{ff}/Lddot_max_diff_published", ".2g", 1e3, " mm/s^2")]
        if term_rel["J"]:
            out += [" (its J is off by ", D.num(f"{term_rel['J']}/max_rel_err", ".1e"), " of max |J|)"]
        return out + ["; the exact variant (markers) matches to ", D.num(f"{ff}/Ldot_max_diff_exact", ".0e", 1e3,
                                                                          " mm/s"), "."]
    if name == "fig7":
        cond = "on" if D.get(f"{ff}/friction") else "off"
        out = [f"**Fig. 7.** Driving forces on the circle, every curve with friction {cond}; F_i > 0 pushes the "
               "rod out along e_i. The reference (black) and the exact variant (markers) coincide (",
               D.num(f"{ff}/rel_err_exact", ".0e"), " of the peak reference force). The printed model has no "
               "driving forces (rank-2 S, see the Summary); the dashed curve is the printed model with only the "
               "projection of Eq. 25 repaired (it has no friction terms of its own, so friction is off for "
               "every curve): off by ", D.pct(f"{ff}/rel_err_printed_repaired"), " of the peak reference force"]
        att = D.doc.get("attribution_F") or []
        if len(att) > 2:
            k = max(range(1, len(att) - 1), key=lambda j: att[j]["removed_fraction"])
            out += [", of which the correction `", att[k]["substituted"], "` alone removes ",
                    D.pct(f"/attribution_F/{k}/removed_fraction")]
        out += [". The paper's ADAMS run had the joint friction of Table 4 on: it changes the reference forces by ",
                D.pct(f"{ff}/friction_effect", ".2f"), " of the peak friction-off force. Reference ranges: "]
        return out + _join([[f"F_{i + 1} "] + _range(D, f"{ff}/F_ref_range/{i}", ".0f", unit=" N")
                            for i in range(3)]) + ["."]
    if name == "fig8":
        out = ["**Fig. 8.** MCI_1..3 along the circle (legs on one axis as in the paper). Left and middle, on one "
               "shared y axis: the reference (exact variant as markers, within ",
               D.num(f"{ff}/MCI_max_diff_exact", ".0e"), ") and the printed model, about twice as large: the "
               "reference varies over "]
        out += _range(D, f"{ff}/MCI_range_reference", ".3f") if D.has(f"{ff}/MCI_range_reference") else ["-"]
        out += [", the printed model over "]
        out += _range(D, f"{ff}/MCI_range_published", ".3f") if D.has(f"{ff}/MCI_range_published") else ["-"]
        return out + [" (dotted: ln 1.5, the MCI of lambda = 1/2; the MCI claim in the Summary). Right: the "
                      "reference on its own y axis, to show its shape."]
    if name == "fig9":
        out = ["**Fig. 9.** MCI along X (top, Y = 0) and along Y (bottom, X = 0) on Z = 1300 mm at rest, over "
               "the workspace segments X "]
        out += _range(D, f"{ff}/x_span_mm", ".0f", unit=" mm") + [" and Y "] + _range(D, f"{ff}/y_span_mm", ".0f",
                                                                                      unit=" mm")
        out += [". Range along X: reference "] + _range(D, f"{ff}/x_MCI_range_reference", ".3f")
        out += [", printed model "] + _range(D, f"{ff}/x_MCI_range_published", ".3f") + [". "]
        out += _trend_verdicts(D) + ["Along X, L2 and L3 coincide when the mechanism is mirror symmetric (claim "
                                     "`mirror_L2_L3`)."]
        return out
    if name == "fig10":
        out = ["**Fig. 10.** MCI_1, MCI_2, MCI_3 and their mean on the plane Z = ",
               D.num(f"{ff}/z_mm", ".0f"), " mm (", D.num(f"{ff}/n_points", "d"), " workspace points on a ",
               D.num(f"{ff}/step_mm", ".0f"), " mm grid; blank = outside Eq. 34), one colour scale per row. "
               "The reference's mean map spans "]
        out += _range(D, f"{ff}/mean_range_reference", ".3f") + [", the printed model's only "]
        out += _range(D, f"{ff}/mean_range_published", ".4f") + [" (claim `mean_mci_0405`). The exact variant's "
                                                                 "maps equal the reference's (max difference ",
                                                                 D.num(f"{ff}/MCI_max_diff_exact", ".0e"),
                                                                 "); they are not drawn twice."]
        return out
    if name == "fig11":
        out = ["**Fig. 11.** MCI_2 on the planes Z = 1200, 1300 and 1400 mm, one colour scale per row: the "
               "reference spans "]
        out += _range(D, f"{ff}/MCI2_range_reference", ".3f") + [", the printed model "]
        out += _range(D, f"{ff}/MCI2_range_published", ".3f") + ["."]
        cr, cp = D.claim("z_trend", "reference"), D.claim("z_trend", "published")
        if cr and cp:
            out += [" \"MCI grows with Z\" (claim `z_trend`, plane means): ", VERDICT[D.get(cr)["holds"]],
                    " for the reference, ", VERDICT[D.get(cp)["holds"]], " for the printed model."]
        return out
    return [name]


def _trend_verdicts(D: _Doc) -> list:
    """Verdicts of the X and Y trend claims, with the circle's-span reading of the printed model."""
    out = []
    for cid, axis in (("x_trend", "X"), ("y_trend", "Y")):
        cr, cp = D.claim(cid, "reference"), D.claim(cid, "published")
        if not (cr and cp):
            continue
        out += [f"The {axis} trend claim (`{cid}`) ", VERDICT[D.get(cr)["holds"]], " for the reference and ",
                VERDICT[D.get(cp)["holds"]], " for the printed model"]
        alts = (D.get(cp).get("data") or {}).get("conventions") or []
        k = next((j for j, a in enumerate(alts) if a["convention"].startswith("only |s|")), None)
        if k is not None:
            out += [" (", VERDICT[alts[k]["holds"]], " for it with ", D.ref(f"{cp}/data/conventions/{k}/convention"),
                    ")"]
        out += [". "]
    return out


def _figures(D: _Doc, figures: list[Path]) -> list:
    if not figures:
        return []
    out = [("h", 2, "Figures", "figures"),
           ("p", ["Redrawn for comparison with the paper's Figs. 6-11: colour = leg (L1, L2, L3), solid = "
                  "reference, markers = exact variant, dashed = printed model."])]
    for f in figures:
        out.append(("fig", f.name, _caption(D, f.stem)))
    return out


def build(doc: dict, figures: list[Path]) -> list:
    """The paper's report as a list of blocks (:mod:`compare.document`)."""
    D = _Doc(doc)
    head = [("h", 1, f"pkm-xval check: {doc['mechanism']}", "top"),
            ("p", [f"States: {doc['states']['description']}; friction {'on' if doc['friction'] else 'off'}; "
                   "run time ", D.num("/elapsed_s", ".1f", suffix=" s") if "elapsed_s" in doc else "-",
                   ". The printed model is `explicit/pkm_3ups_up/published.py` (the paper's equations as printed, "
                   "never "
                   "patched); the reference is the multibody model of `pinmodel` (Pinocchio); the exact variant "
                   "is `explicit/pkm_3ups_up/exact.py`. Mechanism, frames and conventions: `docs/mechanism.md`."])]
    from compare.mechanisms.generic_study import STUDY
    return head + _summary(D) + _conventions(D) + _terms(D) + _attributions(D) + _claims(D) + _figures(D, figures) \
        + STUDY.report_blocks(D, COVERS) + _tail(D)
