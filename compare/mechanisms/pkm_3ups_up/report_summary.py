"""The opening of the paper's report: a summary in plain words, the paper's values beside
ours, and the claims at a glance.

The plain summary is what a referee reads in a minute: what was checked, against what,
what is wrong in the printed model, how much it changes the driving forces and M_CI,
which claims fail and why. No notation beyond term names with their equation numbers.
Every number is a :class:`compare.document.Num` of this run's document.
"""

from __future__ import annotations

from compare.document import _Doc, _join

VERDICT = {True: "holds", False: "fails", None: "not testable"}

#: where a printed error starts, in plain words (the lowest differing terms of the printed model)
PLAIN_START = {
    "J_w": "the platform's angular velocity (Eq. 4 leaves out the spin the UP leg's universal joint imposes)",
    "J_wi": "the legs' angular velocities (Eq. 4 leaves out their spin)",
    "J_Cr4": "the velocity of the UP leg's centre of mass (a sign in Eq. 5)",
    "J_Cui": "the velocity of each cylinder's centre of mass (a sign in Eq. 5)",
    "G_i": "the weight of each cylinder (a sign in Eqs. 22-24)",
    "M_i": "the legs' inertia (Eq. 23)",
    "C_i": "the legs' velocity forces (a sign in Eq. 24)",
}
#: the claims whose verdict depends on the sign convention of F (compare.mechanisms.pkm_3ups_up.claims)
F_SIGN_CLAIMS = ("force_vs_length", "mci_vs_force")


def _word(n: int) -> str:
    """A small count in words (the summary's prose carries no unmarked digits)."""
    words = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve")
    return words[n] if 0 <= n < len(words) else f"{n:d}"


def _claims(doc: dict) -> dict:
    return {(c["id"], c.get("model", "reference")): c for c in doc.get("claims", [])}


def _term_err(D: _Doc, name: str, variant: str = "published"):
    ptr = D.term(name, variant)
    return None if ptr is None or D.get(ptr).get("max_rel_err") is None else ptr


def _why_fails(D: _Doc, cid: str, ptr: str) -> list:
    """Why claim ``cid`` fails for the reference, in plain words, from its data."""
    c = D.get(ptr)
    d = c.get("data") or {}
    alts = d.get("conventions") or []
    sign = next((k for k, a in enumerate(alts) if a["convention"].startswith("F_i > 0 pulling")
                 and a["holds"] is True), None)
    if cid in F_SIGN_CLAIMS and sign is not None:
        return ["holds only if a driving force is counted positive when it pulls the leg in, a sign the paper "
                "does not state"]
    if cid == "mean_mci_0405" and D.has(f"{ptr}/data/mean"):
        return ["the mean index is ", D.num(f"{ptr}/data/mean", ".3f"), ", about half the value claimed"]
    if cid == "x_trend":
        return ["the indices do not change steadily along X"]
    if cid == "y_trend":
        from compare.mechanisms.pkm_3ups_up.claims import FLAT_REL_TOL

        out: list = []
        if (d.get("mci1_relative_range") or 0.0) > FLAT_REL_TOL:
            out += ["MCI_1 varies by ", D.pct(f"{ptr}/data/mci1_relative_range"), " of its mean along Y"]
        if not all(d.get("monotone_23") or [False]):
            out += [" and " if out else "", "MCI_2, MCI_3 do not change steadily along Y"]
        return out or ["its rule is not met (Claims section)"]
    return ["its rule is not met (Claims section)"]


def plain_summary(D: _Doc) -> list:
    """Three to six sentences, no notation: the opening of the report (what was checked and
    against what; then what is wrong, how much it matters and which claims fail)."""
    doc = D.doc
    s = doc.get("summary", {})
    intro: list = ["We checked the dynamic model printed in the paper (Eqs. 1-33, transcribed exactly as printed) "
                 "against an independent multibody simulation of the same mechanism with its closed loops "
                 "(Pinocchio), at ", D.num("/states/n", "d"), " positions and motions of the moving platform: "
                 "along the paper's circular path and at random points of the workspace. "]
    if "exact" in s and not s["exact"].get("differs") and not s["exact"].get("undefined"):
        ex = [(t.get("max_rel_err") or 0.0, i) for i, t in enumerate(doc["terms"]) if t["variant"] == "exact"]
        intro += ["A corrected version of the same equations agrees with the simulation in every one of its ",
                D.num("/summary/exact/agrees", "d"), " quantities, to ",
                D.num(f"/terms/{max(ex)[1]}/max_rel_err", ".0e"), " of their size, so the comparison itself "
                "is sound."]
    out: list = []
    low = (doc.get("lowest_differing") or {}).get("published") or []
    starts = [PLAIN_START.get(n, n) for n in low]
    st = doc.get("published_structure") or {}
    if starts:
        out += ["In the printed model the errors start in ", "; in ".join(starts), ". "]
    if st.get("S_rank") and st["S_rank"][1] < 3:
        out += ["Worse, Eq. 25 drops one of the three force balances of the moving platform, so the printed model "
                "cannot give the driving forces at all"]
        att = doc.get("attribution_F") or []
        if len(att) > 2:
            best = max(range(1, len(att) - 1), key=lambda k: att[k]["removed_fraction"])
            out += ["; with that one step repaired they are off by ", D.pct("/attribution_F/0/max_rel_err"),
                    " of the largest driving force, ", D.pct(f"/attribution_F/{best}/removed_fraction"),
                    " of which is the cylinder-weight sign"
                    if att[best]["substituted"] == "cyl_sign" else f" of which is `{att[best]['substituted']}`"]
        out += [". "]
    mci = _term_err(D, "M_CI")
    cm, cr = D.claim("mean_mci_0405", "published"), D.claim("mean_mci_0405", "reference")
    if mci is not None:
        out += ["The printed coupling matrix M_CI (Eq. 32) is off by ", D.pct(f"{mci}/max_rel_err"),
                " of its largest entry"]
        if cm and cr and D.get(cm)["holds"] is not None:
            out += [": it is not an inertia, and it pins every coupling index near ln 1.5, which gives the "
                    "paper's mean value (printed model ", D.num(f"{cm}/data/mean", ".3f"), "), while the real "
                    "mechanism gives ",
                    D.num(f"{cr}/data/mean", ".3f")]
        out += [". "]
    C = _claims(doc)
    ids = list(dict.fromkeys(c["id"] for c in doc.get("claims", [])))
    fails = [cid for cid in ids if (cid, "reference") in C and C[(cid, "reference")]["holds"] is False]
    if ids:
        out += ["Of the paper's ", _word(len(ids)), " claims, ", _word(len(ids) - len(fails)),
                " hold for the real mechanism"]
        if fails:
            out += [" and ", _word(len(fails)), " fail: "]
            out += _join([[f"`{cid}` ("] + _why_fails(D, cid, D.claim(cid, "reference")) + [")"] for cid in fails],
                         "; ")
        out += ["."]
    return [("p", intro), ("p", out)]


def paper_values(D: _Doc) -> list:
    """Every value the paper states in its text (docs/mechanism.md sections 3 and 6), beside ours."""
    doc = D.doc
    rows = []
    lr, lp = D.claim("lambda_in_0_1", "reference"), D.claim("lambda_in_0_1", "published")

    def rng(ptr, lo, hi, fmt=".3f"):
        if ptr is None or not D.has(f"{ptr}/data/{lo}"):
            return ["-"]
        return [D.num(f"{ptr}/data/{lo}", fmt), "..", D.num(f"{ptr}/data/{hi}", fmt)]

    if lr or lp:
        rows.append([["lambda_i in [0, 1] (Eq. 33)"], rng(lr, "lambda_min", "lambda_max"),
                     rng(lp, "lambda_min", "lambda_max")])
        rows.append([["so MCI_i between zero and ln 2"], rng(lr, "MCI_min", "MCI_max"), rng(lp, "MCI_min", "MCI_max")])
    mr, mp = D.claim("mean_mci_0405", "reference"), D.claim("mean_mci_0405", "published")
    if mr or mp:
        def mean(ptr):
            if ptr is None or not D.has(f"{ptr}/data/mean"):
                return ["-"]
            return [D.num(f"{ptr}/data/mean", ".4f"), " (map "] + rng(ptr, "map_min", "map_max") + [")"]
        rows.append([[D.ref(f"{mr or mp}/claim")], mean(mr), mean(mp)])
    zr, zp = D.claim("z_trend", "reference"), D.claim("z_trend", "published")
    if zr or zp:
        def zs(ptr):
            if ptr is None or not D.has(f"{ptr}/data/means"):
                return ["-"]
            n = len(D.get(f"{ptr}/data/means"))
            return ["plane means of MCI_1 "] + _join([[D.num(f"{ptr}/data/means/{k}/0", ".4f")] for k in range(n)],
                                                     ", ")
        rows.append([[D.ref(f"{zr or zp}/claim"), " (planes of Fig. 11, from low to high Z)"], zs(zr), zs(zp)])
    for k, f in enumerate(doc.get("parameter_findings") or []):
        p = f"/parameter_findings/{k}"
        rows.append([[f"Table 3: {f['body']} inertia, principal moments (kg mm^2) "]
                     + _join([D.num(f"{p}/principal/{j}", ".0f", 1e6) for j in range(3)]),
                     ["not a rigid body's: the largest exceeds the sum of the other two by ",
                      D.pct(f"{p}/relative", ".2f"), " of that sum"], ["used as printed"]])
    if not rows:
        return []
    return [("p", ["**The paper's values beside ours.** Every value the paper states in its text about the results, "
                   "with what the real mechanism (the reference) and the printed model give here."]),
            ("table", ["the paper states", "reference (the mechanism)", "printed model"], rows, [""] * len(rows),
             (40, 30, 30))]


def _mark(D: _Doc, cid: str, ptr: str | None) -> list:
    """Whether a reading the paper leaves open flips the reference's verdict: the sign of F
    said once for the claims that depend on it, every other flip by name, else 'no'."""
    if ptr is None:
        return ["-"]
    c = D.get(ptr)
    alts = (c.get("data") or {}).get("conventions") or []
    flips = [k for k, a in enumerate(alts) if a["holds"] != c["holds"]]
    pulling = [k for k, a in enumerate(alts) if "F_i > 0 pulling" in a["convention"]]
    out: list = []
    if cid in F_SIGN_CLAIMS:
        out.append("**yes: on the sign convention of F**")
        if pulling and all(k in flips for k in pulling):
            out += [f"; {VERDICT[alts[pulling[0]]['holds']]} with ",
                    D.ref(f"{ptr}/data/conventions/{pulling[0]}/convention"), " in every one of the ",
                    _word(len(pulling)), " readings checked with that sign (listed in the Claims section)"]
            flips = [k for k in flips if k not in pulling]
    if flips:
        out += (["; " if out else "yes: "] + _join([[VERDICT[alts[k]["holds"]], " with ",
                                                     D.ref(f"{ptr}/data/conventions/{k}/convention")]
                                                    for k in flips], "; "))
    if out:
        return out
    return ["no (checked: "] + _join([[D.ref(f"{ptr}/data/conventions/{k}/convention")]
                                      for k in range(len(alts))], "; ") + [")"] if alts else ["-"]


def _scaled(D: _Doc, ptr: str | None) -> list:
    if ptr is None or not D.has(f"{ptr}/data/thresholds"):
        return ["no threshold (strict rule)"]
    t = D.get(f"{ptr}/data/thresholds")
    return [f"{VERDICT[t['half']]} / {VERDICT[t['twice']]}"]


def claims_table(D: _Doc) -> list:
    """The headline table: one row per claim, the rule once in the Claims section."""
    doc = D.doc
    ids = list(dict.fromkeys(c["id"] for c in doc.get("claims", [])))
    if not ids:
        return []
    rows, cls = [], []
    for cid in ids:
        cr, cp = D.claim(cid, "reference"), D.claim(cid, "published")
        rows.append([[f"`{cid}`: ", D.ref(f"{cr or cp}/claim")],
                     [VERDICT[D.get(cr)["holds"]]] if cr else ["-"],
                     [VERDICT[D.get(cp)["holds"]]] if cp else ["-"],
                     _scaled(D, cr), _mark(D, cid, cr)])
        cls.append({True: "agrees", False: "differs", None: "undefined"}[D.get(cr)["holds"] if cr else None])
    return [("p", ["**The paper's claims.** Each claim's verdict for the reference (the real mechanism) and for the "
                   "printed model under this project's conventions (Conventions section); the reference's verdict "
                   "with the claim's threshold halved and doubled (the rule and what is scaled: Claims section); and "
                   "whether a reading the paper leaves open changes the reference's verdict (each checked with the "
                   "exact variant)."]),
            ("table", ["claim", "reference", "printed model", "reference at half / twice the threshold",
                       "depends on a convention"], rows, cls, (30, 10, 10, 16, 34))]


__all__ = ["claims_table", "paper_values", "plain_summary"]
