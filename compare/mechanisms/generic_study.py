"""The generic study: what ``check`` reports for every mechanism beyond the term comparison.

Run by ``check`` for every mechanism (the paper's, the Stewart platform, plugins) before
the mechanism's own :attr:`~compare.mechanisms.Mechanism.studies`; it needs nothing but
the mechanism's declaration (its URDF + closure file, its terms, its trajectory).
Its JSON sections (``docs/json.md``):

- ``inertia_physicality``: every link inertia of the mechanism's URDF (about the link's
  centroid), principal moments I_1 <= I_2 <= I_3 (kg m^2), whether the tensor is
  positive definite and satisfies the triangle inequality I_3 <= I_1 + I_2 that every
  rigid body's inertia satisfies. A tensor that is only positive *semi*-definite and meets
  the triangle inequality (a thin line: I_1 = 0, I_2 = I_3; a point mass: all zero) is the
  limit of rigid bodies of vanishing thickness, a valid model (the Delta's rods), named in
  ``limits``; the links that violate either rule are named in ``nonphysical``.
- ``reference_ablations``: the reference rerun along the trajectory with one ingredient
  of the closure file switched: gravity off (when the closure file has gravity),
  armature off (the rotor / screw inertia reflected on the joints, when it declares one),
  friction toggled (when it declares friction elements). Per ablation the change of the
  driving forces F and of M_CI, normalised as stated in ``normalisation``:
  max over states and components |F(ablated) - F| / max over states and components |F|
  (the same for M_CI), F and M_CI of the check's own reference on the trajectory.
- ``conventions``: what the mechanism declares (:attr:`Mechanism.conventions`; none by
  default) and what its closure file fixes (gravity vector, armature, friction elements).
- ``trajectory_figure_facts``: for each term the mechanism plots along the trajectory
  (:attr:`Mechanism.figure_terms`), the range of the reference and each variant's largest
  difference from it along the trajectory: the numbers its figure shows.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from compare.mechanisms.study import CheckContext, Study, StudyResult
from compare.terminal import round_err

#: relative slack of the triangle inequality (I_3 - I_1 - I_2 > TRIANGLE_RTOL (I_1 + I_2 + I_3) fails):
#: a thin rod or disc meets it with equality, up to the rounding of the URDF's decimals
TRIANGLE_RTOL = 1e-12
NORMALISATION = ("max over states and components |X(ablated) - X| / max over states and components |X|, "
                 "X = F (driving forces) or M_CI, on the trajectory samples of the check, the check's "
                 "reference (friction as the check) as X")


def inertia_physicality(urdf_text: str) -> dict:
    """Every link inertia of ``urdf_text`` checked (see the module docstring).

    Returns ``{"links": [{"link", "mass", "principal", "positive_definite",
    "triangle_excess", "triangle_relative", "physical", "limit"}], "nonphysical": [link
    names], "limits": [link names], "rule"}``; ``limit``: semi-definite (I_1 = 0 within the
    slack) with the triangle inequality, the limit of thin bodies; ``triangle_excess`` =
    I_3 - (I_1 + I_2) (kg m^2, > 0 violates),
    ``triangle_relative`` = excess / (I_1 + I_2). Links without an inertial are omitted.
    """
    from urdf.validate import summarize_urdf

    links = []
    for name, li in summarize_urdf(urdf_text).inertials.items():
        I = np.asarray(li.inertia, float)
        ev = np.linalg.eigvalsh(0.5 * (I + I.T))
        excess = float(ev[2] - ev[0] - ev[1])
        slack = TRIANGLE_RTOL * float(np.abs(ev).sum())
        pd = bool(ev[0] > 0.0)
        tri = excess <= slack
        physical = bool(pd and tri and li.mass > 0)
        limit = bool(not physical and ev[0] >= -slack and tri and li.mass > 0)
        links.append({"link": name, "mass": float(li.mass), "principal": [float(v) for v in ev],
                      "positive_definite": pd, "triangle_excess": excess,
                      "triangle_relative": excess / float(ev[0] + ev[1]) if ev[0] + ev[1] > 0 else None,
                      "physical": physical, "limit": limit})
    return {"links": links, "nonphysical": [d["link"] for d in links if not (d["physical"] or d["limit"])],
            "limits": [d["link"] for d in links if d["limit"]],
            "rule": "principal moments about the centroid: I_1 > 0 (positive definite) and I_3 <= I_1 + I_2 "
                    f"(triangle inequality, relative slack {TRIANGLE_RTOL:g}); mass > 0; a limit of thin bodies "
                    "(a line, a point mass): I_1 = 0 with the triangle inequality"}


def _key(mech, which: str) -> str | None:
    name = mech.inverse_terms.get(which)
    return next((t.key for t in mech.terms if t.name == name), None)


def _change(b, base, key) -> float | None:
    if key is None or key not in b.values or key not in base.values:
        return None
    x, y = np.asarray(b[key], float), np.asarray(base[key], float)
    scale = float(np.abs(y).max()) if y.size else 0.0
    return float(np.abs(x - y).max() / scale) if scale > 0 else None


def ablation_switches(spec, friction: bool) -> list[tuple[str, str, object, str]]:
    """The ablations a closure file allows: (switch, name, modified spec or None for the
    friction toggle, the joints it concerns), in the order gravity, armature, friction."""
    out = []
    if any(g != 0.0 for g in spec.gravity):
        out.append(("gravity", "gravity off", dataclasses.replace(spec, gravity=(0.0, 0.0, 0.0)), ""))
    if any(v != 0.0 for v in spec.armature.values()):
        joints = ", ".join(sorted(j for j, v in spec.armature.items() if v != 0.0))
        out.append(("armature", "armature off", dataclasses.replace(spec, armature={j: 0.0 for j in spec.armature}),
                    joints))
    if spec.friction:
        out.append(("friction", "friction off" if friction else "friction on", None, ""))
    return out


def reference_ablations(mech, params, states, base, *, friction: bool, backend: str) -> dict:
    """The ablations of the reference at ``states`` against ``base`` (the check's reference
    there): ``{"states", "n", "friction", "normalisation", "rows": [{"switch", "name",
    "max_rel_change_F", "max_rel_change_M_CI", "note"}]}``."""
    text, spec = mech.description(params)
    kF, kM = _key(mech, "F"), _key(mech, "M_CI")
    rows = []
    for switch, name, spec2, joints in ablation_switches(spec, friction):
        if spec2 is None:
            b = mech.reference_batch(params, states.x, states.xdot, states.xddot, friction=not friction,
                                     backend=backend)
        else:
            b = mech.reference_batch(params, states.x, states.xdot, states.xddot, friction=friction,
                                     ref=mech.reference_from(params, text, spec2), backend=backend)
        note = {"gravity": "closure file gravity [" + ", ".join(f"{g:g}" for g in spec.gravity) + "] m/s^2 -> 0",
                "armature": f"armature of the closure file -> 0 ({joints})",
                "friction": f"the closure file's {len(spec.friction)} friction elements "
                            + ("removed" if friction else "added")}[switch]
        rows.append({"switch": switch, "name": name, "max_rel_change_F": _change(b, base, kF),
                     "max_rel_change_M_CI": _change(b, base, kM), "note": note})
    why = {"gravity": "the closure file's gravity is zero", "armature": "the closure file declares no armature",
           "friction": "the closure file declares no friction elements"}
    done = {r["switch"] for r in rows}
    return {"states": states.description, "n": int(states.n), "friction": bool(friction),
            "normalisation": NORMALISATION, "rows": rows,
            "not_applicable": [{"switch": k, "why": w} for k, w in why.items() if k not in done]}


def conventions(mech, params) -> dict:
    """What the mechanism declares (:attr:`Mechanism.conventions`) and its closure file fixes."""
    spec = mech.description(params)[1]
    return {"declared": [{"topic": c.topic, "text": c.text} for c in mech.conventions],
            "gravity": [float(g) for g in spec.gravity],
            "armature": {j: float(v) for j, v in spec.armature.items()},
            "friction_elements": [el.name for el in spec.friction],
            "coordinates": [f"{c.name} [{c.unit}]: {c.meaning}" for c in mech.coordinates]}


def trajectory_figure_facts(mech, R, batches: dict, n: int) -> dict:
    """Per term of :attr:`Mechanism.figure_terms`: reference range and each variant's largest
    absolute difference along the first ``n`` (trajectory) states."""
    out = {}
    for t in mech.terms:
        if t.name not in mech.figure_terms or t.key not in R.values:
            continue
        ref = np.asarray(R[t.key], float)[:n]
        d = {"unit": t.unit, "n": int(min(n, len(ref))), "reference_range": [float(ref.min()), float(ref.max())],
             "max_abs_diff": {}}
        for v, B in batches.items():
            if t.key in B.values and bool(np.all(B.mask(t.key)[:n])):
                d["max_abs_diff"][v] = float(np.abs(np.asarray(B[t.key], float)[:n] - ref).max())
            else:
                d["max_abs_diff"][v] = None
        out[t.name] = d
    return out


class GenericStudy(Study):
    """Inertia physicality, reference ablations, conventions, trajectory figure facts (any mechanism)."""

    name = "generic"
    sections = ("inertia_physicality", "reference_ablations", "conventions", "trajectory_figure_facts")

    def run(self, ctx: CheckContext) -> StudyResult:
        mech, params = ctx.mech, ctx.params
        n = min(ctx.samples, ctx.states.n)
        traj = dataclasses.replace(ctx.states, x=ctx.states.x[:n], xdot=ctx.states.xdot[:n],
                                   xddot=ctx.states.xddot[:n], t=ctx.states.t[:n],
                                   description=f"{n} trajectory samples")
        text = mech.description(params)[0]
        return StudyResult({
            "inertia_physicality": inertia_physicality(text),
            "reference_ablations": reference_ablations(mech, params, traj, ctx.reference.take(slice(0, n)),
                                                       friction=ctx.friction, backend=ctx.backend),
            "conventions": conventions(mech, params),
            "trajectory_figure_facts": trajectory_figure_facts(mech, ctx.reference, ctx.batches, n),
        })

    def summary(self, doc: dict) -> list:
        """One line for the inertias, one per ablation (80 columns)."""
        lines = []
        ip = doc.get("inertia_physicality")
        if ip is not None:
            bad, lim, n = ip["nonphysical"], ip.get("limits", []), len(ip["links"])
            if bad:
                lines.append(f"inertias: {len(bad)} of {n} links not physical: {', '.join(bad)}")
            if lim:
                lines.append(f"inertias: {len(lim)} of {n} links thin-body limits (I_1 = 0): {', '.join(lim)}")
            if not bad and not lim:
                lines.append(f"inertias: all {n} links physical (positive definite, triangle)")
        ab = doc.get("reference_ablations")
        if ab and ab["rows"]:
            lines.append("reference ablations (max |change| / max |value|, trajectory):")
            for r in ab["rows"]:
                def num(v):
                    return "-" if v is None else round_err(v)
                lines.append(f"  {r['name']}: F {num(r['max_rel_change_F'])}, M_CI {num(r['max_rel_change_M_CI'])}")
            for r in ab.get("not_applicable", []):
                lines.append(f"  no {r['switch']} ablation: {r['why']}")
        return lines

    def report_blocks(self, D, covered: tuple[str, ...] = ()) -> list:
        """The report's section of the generic study (blocks of :mod:`compare.document`);
        ``covered``: its sections that a mechanism's study reports itself (:attr:`Study.covers`),
        given as a pointer, not repeated."""
        doc = D.doc
        if not any(k in doc for k in self.sections):  # a document written before the study existed
            return []
        shown = {"inertia_physicality": "inertias", "reference_ablations": "ablations", "conventions": "conventions"}
        parts = [w for k, w in shown.items() if k not in covered]
        title = (", ".join(parts[:-1]) + " and " + parts[-1] if len(parts) > 1 else parts[0]).capitalize()
        out: list = [("h", 2, f"{title} (every mechanism)", "generic-study")]
        if covered:
            said = [w for k, w in shown.items() if k in covered]
            out.append(("p", [f"The mechanism's own sections above give its {' and '.join(said)} (the JSON "
                              "document has both forms); they are not repeated here."]))
        ip = doc.get("inertia_physicality")
        if ip is not None:
            rows, cls = [], []
            for k, li in enumerate(ip["links"]):
                p = f"/inertia_physicality/links/{k}"
                rows.append([[f"`{li['link']}`"], [D.num(f"{p}/mass", ".4g")],
                             [D.num(f"{p}/principal/0", ".4g"), ", ", D.num(f"{p}/principal/1", ".4g"), ", ",
                              D.num(f"{p}/principal/2", ".4g")],
                               ["yes" if li["positive_definite"] else "**no**"],
                             [D.num(f"{p}/triangle_excess", ".3g")],
                             ["yes" if li["physical"] else "limit (thin body)" if li.get("limit") else "**no**"]])
                cls.append("" if li["physical"] or li.get("limit") else "differs")
            out += [("p", ["Every link inertia of the URDF: ", ip["rule"], ". "
                           + (f"Not physical: {', '.join(ip['nonphysical'])}. " if ip["nonphysical"] else "")
                           + (f"Limits of thin bodies (I_1 = 0, valid models): {', '.join(ip['limits'])}."
                              if ip.get("limits") else "")
                           + ("All physical." if not ip["nonphysical"] and not ip.get("limits") else "")]),
                    ("table", ["link", "mass, kg", "principal moments, kg m^2", "positive definite",
                               "I_3 - (I_1 + I_2), kg m^2", "physical"], rows, cls)]
        ab = doc.get("reference_ablations") if "reference_ablations" not in covered else None
        if ab and ab["rows"]:
            rows = [[[r["name"]], [D.num(f"/reference_ablations/rows/{k}/max_rel_change_F", ".3g")],
                     [D.num(f"/reference_ablations/rows/{k}/max_rel_change_M_CI", ".3g")], [r["note"]]]
                    for k, r in enumerate(ab["rows"])]
            out += [("p", [f"Ablations of the reference on the {ab['states']}, one ingredient of the closure "
                           f"file at a time; change = {ab['normalisation']}."]),
                    ("table", ["ablation", "change of F", "change of M_CI", "note"], rows, [""] * len(rows))]
            if ab.get("not_applicable"):
                out.append(("p", ["Not applicable: " + "; ".join(f"{r['switch']} ({r['why']})"
                                                                 for r in ab["not_applicable"]) + "."]))
        cv = doc.get("conventions") if "conventions" not in covered else None
        if cv is not None:
            items = [[f"{c['topic']}: {c['text']}"] for c in cv["declared"]]
            items.append(["Gravity (closure file): "
                          + ", ".join(f"{g:g}" for g in cv["gravity"]) + " m/s^2 in the world frame."])
            if not cv["declared"]:
                items.append(["The mechanism declares no further conventions."])
            out += [("p", ["Conventions:"]), ("ul", items)]
        return out


STUDY = GenericStudy()
