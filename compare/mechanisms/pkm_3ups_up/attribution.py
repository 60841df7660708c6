"""Attribution of the published model's output errors to its terms, and ablations.

Attribution (docs/mechanism.md section 7): in the published joint-space inertia
M_CI = J^-T M J^-1 with M = M_m + sum_i P_i M_i + S M_s J (Eqs. 26, 32), replace
one published term at a time by the reference quantity of the same meaning and
watch the M_CI error fall. The reference counterparts in the printed equation
space (moments about B, projected by e4_cross, Eq. 25) are

- J, M_i: the reference's J and per-leg M_i (nut convention);
- P_i: e4_cross (r_A + a_i)_cross, the exact moment arm about B of a force at A_i;
- M_m: e4_cross [I_p J_w + m r_A_cross + m_c C4_cross J_Cr4] with the reference's
  platform angular-velocity and UP-leg centroid Jacobians (coefficient of vdot_A
  in the moment about B of the platform + UP-leg inertial forces).

The published driving forces are undefined (Eq. 27 is unsolvable at every state: S
has rank 2), so their attribution starts from the printed model with only the
projection of Eq. 25 repaired (the one change that makes F defined), then applies one
further correction at a time (``explicit.pkm_3ups_up.exact.paper_form``; each corrected term is
the reference's, as the exact variant's term-by-term agreement shows).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from compare.models import Batch
from explicit.pkm_3ups_up.geometry import skew as _skew
from urdf.pkm_3ups_up.params import MechanismParams


@dataclass(frozen=True)
class Attribution:
    """M_CI error of the published model with one (or all) term(s) replaced."""

    substituted: str
    max_rel_err: float
    removed_fraction: float
    note: str

    def to_dict(self) -> dict:
        return asdict(self)


def _rel(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.abs(x - y).max() / np.abs(y).max())


def attribute_mci(params: MechanismParams, ref: Batch) -> list[Attribution]:
    """Attribution table of the published M_CI error at the states of ``ref``."""
    from explicit.pkm_3ups_up.published import evaluate_published

    pub = evaluate_published(params, ref.r_A, ref.v_A, ref.vdot_A, check_workspace=False)
    r = ref.r_A
    l4 = np.linalg.norm(r, axis=1)
    e4 = r / l4[:, None]
    E4 = _skew(e4)
    a_i = pub.pose.a  # (N, 3, 3), R a_0i in {B}
    e = pub.pose.e
    R = pub.pose.R
    I_p = R @ (params.inertia("I_m") + params.inertia("I_c")) @ np.swapaxes(R, 1, 2)
    C4 = r - (params.l_m + params.l_c1) * e4
    P_ref = E4[:, None] @ _skew(r[:, None, :] + a_i)
    M_m_ref = E4 @ (I_p @ ref["J_w"] + params.m * _skew(r) + params.m_c * _skew(C4) @ ref["J_Cr4"])
    Ms = params.M_s
    pieces = {"J": (pub.J, ref["J"]), "M_i": (pub.M_i, ref["M_i"]), "P_i": (pub.P, P_ref),
              "M_m": (pub.M_m, M_m_ref)}

    def mci(use: set[str]) -> np.ndarray:
        J, M_i, P, M_m = (pieces[k][1] if k in use else pieces[k][0] for k in ("J", "M_i", "P_i", "M_m"))
        S = np.einsum("nikl,nil->nki", P, e)  # column i = P_i e_i (Eq. 27)
        M = M_m + np.einsum("nikl,nilm->nkm", P, M_i) + Ms * S @ J  # Eq. 26
        Jinv = np.linalg.inv(J)
        return np.swapaxes(Jinv, 1, 2) @ M @ Jinv  # Eq. 32

    target = ref["M_CI"]
    base = _rel(mci(set()), target)
    check = _rel(pub.M_CI, target)
    out = [Attribution("none (as printed)", base, 0.0,
                       f"recomputed from the printed terms; the model's own M_CI gives {check:.3g}")]
    for k in ("J", "M_i", "P_i", "M_m"):
        err = _rel(mci({k}), target)
        out.append(Attribution(k, err, (base - err) / base, "this term alone from the reference"))
    err = _rel(mci(set(pieces)), target)
    out.append(Attribution("J, M_i, P_i, M_m", err, (base - err) / base,
                           "all four from the reference; what remains is the e4_cross projection of "
                           "Eq. 25 (rank 2) and Eq. 32 treating M as a task-space inertia"))
    Jinv = np.linalg.inv(ref["J"])
    exact_structure = np.swapaxes(Jinv, 1, 2) @ (np.swapaxes(ref["J"], 1, 2) @ ref["A"]) @ Jinv
    err = _rel(exact_structure, target)
    out.append(Attribution("structure: M -> M_red = J^T A (task-space inertia)", err, (base - err) / base,
                           "the whole assembled M replaced by the reference's task-space inertia: the "
                           "error left by the four terms above is structural"))
    return out


def attribute_forces(params: MechanismParams, ref: Batch) -> list[Attribution]:
    """Driving-force error of the printed model (projection repaired) with one
    correction at a time applied; ``ref`` must be frictionless without a wrench."""
    from explicit.pkm_3ups_up.exact import CORRECTIONS, paper_form

    target = ref["F"]
    keep = {"projection"}  # without it F does not exist
    others = [c for c in CORRECTIONS if c not in keep]

    def err(applied: set[str]) -> float:
        out = paper_form(params, ref.r_A, ref.v_A, ref.vdot_A, revert=tuple(set(others) - applied),
                         check_workspace=False)
        return _rel(out["F"], target)

    base = err(set())
    rows = [Attribution("printed, projection of Eq. 25 repaired", base, 0.0,
                        "F is undefined as printed (rank-2 S); this is the closest defined variant")]
    for c in others:
        e = err({c})
        rows.append(Attribution(c, e, (base - e) / base, "this correction alone"))
    e = err(set(others))
    rows.append(Attribution("all corrections", e, (base - e) / base, "the exact variant"))
    return rows


@dataclass(frozen=True)
class Ablation:
    """Effect of switching one modelling ingredient off in the reference."""

    name: str
    max_rel_change_F: float
    max_rel_change_M_CI: float
    note: str

    def to_dict(self) -> dict:
        return asdict(self)


#: the paper's names of the generic study's ablations (compare.mechanisms.generic_study), in its order
PAPER_ABLATIONS = (("armature", "rotor inertia off (I_mi -> 0, Eq. 26)", ""), ("spin", "", ""),
                   ("gravity", "gravity off", ""), ("friction", "friction on (Eqs. 28-30) vs off",
                                                    "friction does not enter M_CI"))


def spin_ablation(params: MechanismParams, r, v, a, base: Batch, *, backend: str = "compiled") -> Ablation:
    """Reference F and M_CI with the axial (spin) moments of the rods, cylinders, platform and UP
    leg about their body z axes (leg axes e_i, e4) switched off, relative to ``base`` (friction off):
    the paper's own ablation (it needs the paper's parameters)."""
    import warnings

    from compare.mechanisms.pkm_3ups_up.models import reference_batch
    from pinmodel import ReferenceModel

    def spin_off(name):
        I = params.inertia(name).copy()
        I[2, 2] = 1e-9 * I[0, 0]  # spin axis is the body z axis (leg axis e_i / e4)
        return I

    with warnings.catch_warnings():  # the spin-less tensors are non-physical by design (accepted)
        warnings.simplefilter("ignore")
        p = params.replace(I_l=spin_off("I_l"), I_u=spin_off("I_u"), I_m=spin_off("I_m"), I_c=spin_off("I_c"),
                           nonphysical_inertia_ok=("I_l", "I_u", "I_m", "I_c"))
        b = reference_batch(ReferenceModel.from_params(p), r, v, a, decompose=False, backend=backend)
    return Ablation("spin inertias off (axial moments of rods, cylinders, platform, UP leg)",
                    float(np.abs(b["F"] - base["F"]).max() / np.abs(base["F"]).max()),
                    float(np.abs(b["M_CI"] - base["M_CI"]).max() / np.abs(base["M_CI"]).max()), "")


def ablations(params: MechanismParams, r, v, a, base: Batch, *, mech, generic: dict | None = None,
              backend: str = "compiled") -> list[Ablation]:
    """Reference driving forces and M_CI with rotor inertia, spin inertias, gravity switched off
    and friction on, relative to ``base`` (the reference at the same states, friction off).

    Rotor inertia (the reflected screw inertia M_s = (2 pi / p)^2 I_mi, the armature of the
    prismatic joints, Eq. 26), gravity and friction are the generic study's ablations
    (:func:`compare.mechanisms.generic_study.reference_ablations` of ``mech``, the paper's
    mechanism): ``generic``, its section when it was computed at these states against a
    frictionless base, or computed here; the spin inertias are the paper's own
    (:func:`spin_ablation`)."""
    from compare.mechanisms.base import States
    from compare.mechanisms.generic_study import reference_ablations

    if generic is None:
        st = States(np.asarray(r, float), np.asarray(v, float), np.asarray(a, float),
                    np.full(len(r), np.nan), f"{len(r)} states")
        generic = reference_ablations(mech, params, st, base, friction=False, backend=backend)
    rows = {x["switch"]: x for x in generic["rows"]}
    out = []
    for switch, name, note in PAPER_ABLATIONS:
        if switch == "spin":
            out.append(spin_ablation(params, r, v, a, base, backend=backend))
        elif switch in rows:
            x = rows[switch]
            out.append(Ablation(name, x["max_rel_change_F"], x["max_rel_change_M_CI"], note))
    return out
