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


def ablations(params: MechanismParams, r, v, a, base: Batch, *, friction_batch: Batch | None = None,
              backend: str = "compiled") -> list[Ablation]:
    """Reference driving forces and M_CI with rotor inertia, spin inertias, friction,
    gravity switched off, relative to ``base`` (same states, friction off)."""
    from compare.mechanisms.pkm_3ups_up.models import reference_batch
    from pinmodel import ReferenceModel

    def spin_off(name):
        I = params.inertia(name).copy()
        I[2, 2] = 1e-9 * I[0, 0]  # spin axis is the body z axis (leg axis e_i / e4)
        return I

    variants = {
        "rotor inertia off (I_mi -> 0, Eq. 26)": params.replace(I_mi=1e-12 * params.I_mi),
        "spin inertias off (axial moments of rods, cylinders, platform, UP leg)": params.replace(
            I_l=spin_off("I_l"), I_u=spin_off("I_u"), I_m=spin_off("I_m"), I_c=spin_off("I_c"),
            nonphysical_inertia_ok=("I_l", "I_u", "I_m", "I_c")),
        "gravity off": params.replace(gravity=(0.0, 0.0, 0.0)),
    }
    out = []
    sF, sM = np.abs(base["F"]).max(), np.abs(base["M_CI"]).max()
    import warnings

    for name, p in variants.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            b = reference_batch(ReferenceModel.from_params(p), r, v, a, decompose=False, backend=backend)
        out.append(Ablation(name, float(np.abs(b["F"] - base["F"]).max() / sF),
                            float(np.abs(b["M_CI"] - base["M_CI"]).max() / sM), ""))
    if friction_batch is not None:
        out.append(Ablation("friction on (Eqs. 28-30) vs off",
                            float(np.abs(friction_batch["F"] - base["F"]).max() / sF), 0.0,
                            "friction does not enter M_CI"))
    return out
