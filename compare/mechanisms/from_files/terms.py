"""Term declarations shared by the robots from files (:mod:`compare.mechanisms.from_files.mechanism`
and :mod:`compare.mechanisms.from_files.idle`): per-link Jacobians and closure forces.

Frames and units: world frame, SI. A closure's forces act on its ``link1``.
"""

from __future__ import annotations

import re

import numpy as np

from compare.registry import Term


def _ident(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", name)


def link_terms(links, rates: str = "xdot") -> list[Term]:
    """``J_w_<link>``, ``Jdot_w_v_<link>``, ``J_C_<link>``, ``Jdot_C_v_<link>`` per link
    (world frame; ``rates``: what the Jacobians multiply)."""
    out = []
    zero = "xddot = 0" if rates == "xdot" else "xddot = sddot = 0"
    for link in links:
        k = _ident(link)
        out += [
            Term(f"J_w_{k}", f"J_w_{k}", f"angular velocity of {link} = J_w {rates}, world", "pinmodel.terms",
                 unit="rad/s per x/s", ref=lambda s, link=link: s.angular_jacobian(link)[0]),
            Term(f"Jdot_w_v_{k}", f"Jdot_w_v_{k}", f"angular acceleration of {link} at {zero}, world",
                 "pinmodel.terms", unit="rad/s^2", depends=(f"J_w_{k}",),
                 ref=lambda s, link=link: s.angular_jacobian(link)[1]),
            Term(f"J_C_{k}", f"J_C_{k}", f"velocity of the centre of mass of {link} = J_C {rates}, world",
                 "pinmodel.terms", unit="m/s per x/s", ref=lambda s, link=link: s.centroid_jacobian(link)[0]),
            Term(f"Jdot_C_v_{k}", f"Jdot_C_v_{k}", f"acceleration of the centre of mass of {link} at {zero}, "
                 "world", "pinmodel.terms", unit="m/s^2", depends=(f"J_C_{k}",),
                 ref=lambda s, link=link: s.centroid_jacobian(link)[1]),
        ]
    return out


#: the words that open the meaning of a term whose values are not unique (least-norm choices)
NOT_UNIQUE = "NOT UNIQUE (least-norm choice among equivalent forces)"


def closure_terms(mech) -> tuple[Term, ...]:
    """``lam_<closure>``: the closure forces on the independent rows (unique); where rows
    are redundant also ``lam_ln_<closure>``: the least-norm forces over every row of the
    closure as the file declares it (:meth:`pinmodel.redundancy.RedundantModel.reactions`),
    flagged :data:`NOT_UNIQUE` in their meaning and ``unique: false`` in the JSON."""
    rm = mech.redundant
    out = []
    for c, *_ in rm.model.closure_frames:
        k = _ident(c.name)
        out.append(Term(f"lam_{k}", f"lam_{k}", f"closure forces of {c.name} on {c.link1} (independent rows "
                        f"{[int(a) for a in c.axes]}), world", "pinmodel.dynamics", unit="N or N*m",
                        depends=("F",), ref=lambda s, name=c.name: s.closure_force(name)))
    if not rm.redundant:
        return tuple(out)
    for c, _, _, axes in rm.full.closure_frames:
        k = _ident(c.name)
        rows = [i for i, (name, _) in enumerate(rm.rows.names) if name == c.name]
        out.append(Term(f"lam_ln_{k}", f"lam_ln_{k}", f"{NOT_UNIQUE}: closure forces of {c.name} on {c.link1}, "
                        f"every row {[int(a) for a in axes]}, world; the file's rows are redundant, only J_c^T "
                        "lam is determined", "pinmodel.redundancy", unit="N or N*m", depends=("F",),
                        ref=lambda s, rows=rows: _least_norm(s, rm)[rows]))
    return tuple(out)


def _least_norm(s, rm) -> np.ndarray:
    """Least-norm closure forces over all rows at a view ``s`` (cached on it)."""
    lam = getattr(s, "_least_norm", None)
    if lam is None:
        lam = s._least_norm = rm.reactions(s.st.q, s.inverse().lam).lam
    return lam
