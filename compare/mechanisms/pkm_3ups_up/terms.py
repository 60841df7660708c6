"""The 3UPS/UP declarations for checking one's own model from values (:mod:`compare.own_terms`).

What :class:`compare.mechanisms.pkm_3ups_up.mechanism.Pkm3UpsUp` declares for ``states`` and
``check --terms`` beyond its coordinates and terms: each term's axes (which index is the
leg, the row, the column: ``Mechanism.term_axes``) and its grid of workspace planes
(``Mechanism.grid_states``). The generic :func:`compare.mechanisms.terms_spec.mechanism_spec` does the
rest, as for every mechanism.

Coordinates: the platform point A in the base frame {B}: ``x, y, z`` [m], rates
``vx, vy, vz`` [m/s], accelerations ``ax, ay, az`` [m/s^2] (the columns of
``pkm-xval dataset``).

Axes: ``leg`` is the UPS leg i = 1..3 (Eq. 1 numbering); a *component* index is an
x, y, z component in {B}; the last index of every Jacobian and of M_i is the
component of v_A (of vdot_A for M_i) it multiplies; ``actuator`` indices (M, S,
tau, M_CI, lambda, MCI) number the driven legs 1..3. So ``J_Cri_2_3_1`` is leg 2,
row z (component of the rod-centroid velocity), column x (of v_A); ``M_CI_1_2`` is
row 1, column 2 of the joint-space inertia. Term meanings and Eq. numbers:
:data:`compare.registry.TERMS`.

Units and dependencies are the registry's (:data:`compare.registry.TERMS`, ``units``
and ``depends``: "is computed from", the chain of the paper's Newton-Euler derivation,
Eqs. 2-33, used to find the lowest differing term):

- pose maps: ``L`` and ``J_w`` (Eq. 4: e4, l4) and ``J_Cr4`` (Eq. 5: e4, l4) from the pose only;
  ``J`` from L and J_w (J_i = e_i^T (E3 - a_i x J_w)); ``J_wi`` from L and J_w (Eq. 4);
  ``J_Cri`` from L, J, J_wi; ``J_Cui`` from J_wi (Eq. 5);
- each ``Jdot_X_v`` from its Jacobian X and the Jdot terms of X's own dependencies (Eq. 6);
- per-leg dynamics (Eqs. 16-24): ``M_i`` from J and J_wi, the maps the printed Eq. 23 is
  written in; ``C_i`` from those and their Jdot terms; ``G_i`` from L; ``tau_fi`` from J and J_wi
  (joint rates; the reaction-force magnitudes of the Coulomb terms are left out so
  that the graph stays acyclic); ``tau_i`` from M_i, C_i, G_i, tau_fi; ``F_a_normal``
  from tau_i (Eq. 23, the normal part of tau_i); ``F_a`` from tau_i and tau
  (F_ai = F_i e_i - tau_i); ``F_b`` and ``F_n`` from F_a and the leg centroid maps;
- assembly (Eqs. 25-27): ``M`` (canonical A) from M_i, J, J_w, J_Cr4 (legs + platform
  and UP leg); ``S`` (canonical b) from C_i, G_i, tau_fi and the platform's Jacobians
  and Jdot terms; ``tau`` from M and S (F = A vdot_A + b);
- ``J_Cr4`` (Eq. 5), ``Jdot_Cr4_v`` from J_Cr4 and Jdot_w_v;
- joint space (Eqs. 32-33): ``M_CI`` from M and J; ``lambda`` from M_CI; ``MCI`` from lambda.
"""

from __future__ import annotations

import numpy as np

from compare.mechanisms.base import States
from urdf.errors import PkmXvalError
from urdf.pkm_3ups_up.params import MechanismParams

__all__ = ["AXES", "STEP_RANGE", "grid_states"]

_LEG = ("leg", 3)
_C = ("component in {B}", 3)  # x, y, z
_V = ("v_A component", 3)
_ACT = ("actuator", 3)
AXES: dict[str, tuple[tuple[str, int], ...]] = {
    "L": (_LEG,), "J": (_LEG, _V), "Jdot_v": (_LEG,),
    "J_w": (_C, _V), "Jdot_w_v": (_C,),
    "J_wi": (_LEG, _C, _V), "Jdot_wi_v": (_LEG, _C),
    "J_Cri": (_LEG, _C, _V), "Jdot_Cri_v": (_LEG, _C),
    "J_Cui": (_LEG, _C, _V), "Jdot_Cui_v": (_LEG, _C),
    "J_Cr4": (_C, _V), "Jdot_Cr4_v": (_C,),
    "M_i": (_LEG, _C, ("vdot_A component", 3)), "C_i": (_LEG, _C), "G_i": (_LEG, _C), "tau_fi": (_LEG, _C),
    "tau_i": (_LEG, _C), "F_a": (_LEG, _C), "F_a_normal": (_LEG, _C), "F_b": (_LEG, _C), "F_n": (_LEG, _C),
    "M": (_ACT, ("vdot_A component", 3)), "S": (_ACT,), "tau": (_ACT,),
    "M_CI": (("actuator row", 3), ("actuator column", 3)), "lambda": (_ACT,), "MCI": (_ACT,),
}
"""Per-state axes (meaning, length) of every term, C order."""

STEP_RANGE = (0.005, 0.5)  # m, spacing of the grid of ``states --grid``


def grid_states(params: MechanismParams, planes: tuple[float, ...], step: float) -> States:
    """States at rest (v_A = vdot_A = 0) on the Z planes ``planes`` (m, {B}; default the circle's
    Z = 1.3 m), X and Y spaced ``step`` m, the poses of Eq. (34) only."""
    from compare.mechanisms.pkm_3ups_up.hints import plane_hint
    from compare.mechanisms.pkm_3ups_up.studies import CIRCLE_Z, plane_grid

    lo, hi = STEP_RANGE
    if not lo <= step <= hi:
        raise PkmXvalError(f"--step {step} m: must lie in [{lo}, {hi}] m")
    planes = tuple(planes) or (CIRCLE_Z,)
    if not all(np.isfinite(z) and z > 0 for z in planes):
        raise PkmXvalError(f"--planes {list(planes)}: Z values must be finite and > 0 (m)")
    r = np.vstack([plane_grid(z, step, params).r for z in planes])
    if len(r) == 0:
        hint = next((h for h in (plane_hint(params, z) for z in planes) if h), "")
        raise PkmXvalError(f"--grid: no workspace point (Eq. 34) on the planes Z = {list(planes)} m{hint}")
    zero = np.zeros_like(r)
    return States(r, zero, zero.copy(), np.full(len(r), np.nan),
                  f"grid step {step} m on Z = {', '.join(f'{z:g}' for z in planes)} m, Eq. 34 poses only, at rest "
                  "(v = a = 0)")
