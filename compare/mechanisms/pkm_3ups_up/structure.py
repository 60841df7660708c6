"""Structural facts a check reports besides the term errors (JSON-ready dicts, SI).

- :func:`published_structure`: what the printed model can and cannot compute, and
  why: numerical ranks and conditioning of S and M (Eqs. 26-27), how far their
  columns leave the plane normal to e4, the consistency of Eq. 27 along e4, and the
  shape of the printed M_CI (Eq. 32) that pins lambda near 1/2.
- :func:`inertia_findings`: inertia tensors of the parameters that no rigid body can
  have (principal moments violating I_a + I_b >= I_c), by how much, and how much the
  results move when the tensor is clipped to the nearest physical one.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from urdf.pkm_3ups_up.params import MechanismParams

__all__ = ["published_structure", "inertia_findings", "INERTIA_NAMES"]

INERTIA_NAMES = {"I_l": "rod component", "I_c": "UP leg", "I_m": "moving platform", "I_u": "cylinder block"}


def _range(x) -> list[float]:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return [float(x.min()), float(x.max())] if x.size else None


def published_structure(params: MechanismParams, r_A, v_A, vdot_A) -> dict:
    """Ranks and conditioning of the printed S, M, M_CI at the states (friction off).

    Keys: ``n``; ``S_rank``, ``M_rank``, ``M_CI_rank`` [min, max] numerical ranks
    (tolerance :data:`explicit.pkm_3ups_up.published.RANK_RTOL`); ``S_cond_min`` (smallest
    condition number met, inf = exactly singular); ``S_e4`` [min, max] of
    ||e4^T S|| / ||S|| and ``M_e4`` of ||e4^T M|| / ||M|| (0: every column normal to
    e4); ``rhs_e4_max`` max |e4^T rhs| / |rhs| of Eq. 27 (0: consistent along e4);
    ``M_CI_diag`` [min, max] diagonal entries of the printed M_CI, kg m;
    ``M_CI_asymmetry`` [min, max] of ||M_CI - M_CI^T|| / ||M_CI||; ``lambda`` [min,
    max] (Eq. 33) at these states; ``ln_1_5`` = ln(1 + 1/2), the MCI of lambda = 1/2.
    """
    from explicit.pkm_3ups_up.published import evaluate_published, numerical_rank

    x = evaluate_published(params, r_A, v_A, vdot_A, check_workspace=False)
    r = np.asarray(r_A, float)
    e4 = r / np.linalg.norm(r, axis=1)[:, None]
    S, M, Mci = x.S, x.M, x.M_CI
    nS = np.linalg.norm(S, axis=(1, 2))
    nM = np.linalg.norm(M, axis=(1, 2))
    rhs = np.linalg.norm(x.rhs, axis=1)
    mrank, _, _ = numerical_rank(Mci)
    diag = np.diagonal(Mci, axis1=1, axis2=2)
    asym = np.linalg.norm(Mci - np.swapaxes(Mci, 1, 2), axis=(1, 2)) / np.linalg.norm(Mci, axis=(1, 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        rhs_e4 = np.where(rhs > 0, np.abs(x.rhs_e4) / rhs, 0.0)
    cond = np.asarray(x.S_cond, float)
    return {
        "n": int(r.shape[0]),
        "S_rank": [int(np.min(x.S_rank)), int(np.max(x.S_rank))],
        "M_rank": [int(np.min(x.M_rank)), int(np.max(x.M_rank))],
        "M_CI_rank": [int(mrank.min()), int(mrank.max())],
        "S_cond_min": float(np.nanmin(cond)) if np.isfinite(cond).any() else None,
        "S_e4": _range(np.linalg.norm(np.einsum("ni,nij->nj", e4, S), axis=1) / nS),
        "M_e4": _range(np.linalg.norm(np.einsum("ni,nij->nj", e4, M), axis=1) / nM),
        "rhs_e4_max": float(np.max(rhs_e4)),
        "M_CI_diag": _range(diag),
        "M_CI_asymmetry": _range(asym),
        "lambda": _range(x.lambda_),
        "ln_1_5": math.log(1.5),
    }


def _principal(I: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ev, vec = np.linalg.eigh(I)
    return ev, vec


def inertia_findings(params: MechanismParams, r_A=None, v_A=None, vdot_A=None) -> list[dict]:
    """Inertia tensors of ``params`` that violate the triangle inequality.

    Per offending tensor: ``name``, ``body``, ``principal`` moments (kg m^2,
    ascending), ``excess`` = I_c - (I_a + I_b) > 0 (kg m^2) for the largest moment
    I_c, ``relative`` = excess / (I_a + I_b), ``accepted`` (listed in
    ``nonphysical_inertia_ok``: kept as given, with a warning at load). With states
    given, also the effect of clipping I_c to I_a + I_b (the nearest tensor a rigid
    body can have, same principal axes) on the exact model there:
    ``clipped_rel_change_F`` and ``clipped_rel_change_M_CI`` (max abs change / max abs
    value).
    """
    out = []
    for name, body in INERTIA_NAMES.items():
        I = params.inertia(name)
        ev, vec = _principal(I)
        excess = float(ev[2] - ev[0] - ev[1])
        if excess <= 1e-12 * float(ev.sum()):
            continue
        d = {"name": name, "body": body, "principal": [float(v) for v in ev], "excess": excess,
             "relative": excess / float(ev[0] + ev[1]), "accepted": name in params.nonphysical_inertia_ok}
        if r_A is not None:
            from compare.mechanisms.pkm_3ups_up.models import exact_batch

            ev2 = ev.copy()
            ev2[2] = ev[0] + ev[1]
            clipped = vec @ np.diag(ev2) @ vec.T
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                p2 = params.replace(**{name: clipped})
            a = exact_batch(params, r_A, v_A, vdot_A)
            b = exact_batch(p2, r_A, v_A, vdot_A)
            for key, out_key in (("F", "clipped_rel_change_F"), ("M_CI", "clipped_rel_change_M_CI")):
                d[out_key] = float(np.abs(b[key] - a[key]).max() / np.abs(a[key]).max())
        out.append(d)
    return out
