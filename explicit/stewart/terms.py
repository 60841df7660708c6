"""The named terms every Stewart-platform model returns (explicit variants and reference).

One table, :data:`TERMS`: key, shape per state, unit, meaning. Frames: {B} for every
vector; Jacobians map the task rates xdot = (v_P, rolldot, pitchdot, yawdot) (their
6 columns are last); "Jdot_*_v" are accelerations at xddot = 0 (the Jdot xdot terms).
Leg j = L1..L6 is axis 1 of per-leg arrays. "x6" in a unit means "per task
coordinate" (a column in m/s for v_P, in rad/s for the angle rates).

Force convention: F_j is the actuator force on the leg coordinate l_j (> 0 pushes
A_j away from B_j) including the reflected drive inertia M_s lddot_j; the per-leg
resultant tau_j = (F_j - M_s lddot_j) e_j - F_aj is what leg j's own inertia and
weight take (zero for a massless leg), F_aj the force of leg j on the platform.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

__all__ = ["TERMS", "Term", "StewartTerms"]


@dataclass(frozen=True)
class Term:
    """One output: key, shape of one state's value, SI unit, meaning."""

    key: str
    shape: tuple[int, ...]
    unit: str
    meaning: str


TERMS: tuple[Term, ...] = (
    Term("L", (6,), "m", "leg lengths l_j = |A_j - B_j|"),
    Term("Ldot", (6,), "m/s", "leg rates"),
    Term("Lddot", (6,), "m/s^2", "leg accelerations"),
    Term("J", (6, 6), "m/s per x6", "actuator Jacobian, Ldot = J xdot"),
    Term("Jdot_v", (6,), "m/s^2", "Jdot xdot: leg accelerations at xddot = 0"),
    Term("J_tw", (6, 6), "1 | m", "twist Jacobian, Ldot = J_tw [v_P; omega], rows [e_j, r_j x e_j]"),
    Term("J_w", (3, 6), "rad/s per x6", "platform angular velocity omega = J_w xdot"),
    Term("Jdot_w_v", (3,), "rad/s^2", "platform angular acceleration at xddot = 0"),
    Term("J_wi", (6, 3, 6), "rad/s per x6", "leg j angular velocity (cylinder and rod)"),
    Term("Jdot_wi_v", (6, 3), "rad/s^2", "leg j angular acceleration at xddot = 0"),
    Term("J_Cri", (6, 3, 6), "m/s per x6", "rod j centroid velocity Jacobian"),
    Term("Jdot_Cri_v", (6, 3), "m/s^2", "rod j centroid acceleration at xddot = 0"),
    Term("J_Cui", (6, 3, 6), "m/s per x6", "cylinder j centroid velocity Jacobian"),
    Term("Jdot_Cui_v", (6, 3), "m/s^2", "cylinder j centroid acceleration at xddot = 0"),
    Term("J_Cp", (3, 6), "m/s per x6", "platform centroid velocity Jacobian"),
    Term("Jdot_Cp_v", (3,), "m/s^2", "platform centroid acceleration at xddot = 0"),
    Term("tau_i", (6, 3), "N", "per-leg resultant tau_j = (F_j - M_s lddot_j) e_j - F_aj"),
    Term("F_a", (6, 3), "N", "force of leg j on the platform at A_j"),
    Term("F_b", (6, 3), "N", "force of the base on leg j through its universal joint"),
    Term("F_n", (6, 3), "N", "force of cylinder j on its rod through the prismatic pair, normal to e_j"),
    Term("F", (6,), "N", "actuator forces (driving forces) on the leg coordinates"),
    Term("M_red", (6, 6), "kg | kg m | kg m^2", "task-space inertia, J^T F = M_red xddot + h + g"),
    Term("h", (6,), "N | N m", "task-space velocity-product terms"),
    Term("g", (6,), "N | N m", "task-space gravity terms"),
    Term("M_CI", (6, 6), "kg", "joint-space inertia J^-T M_red J^-1"),
    Term("lam", (6,), "1", "coupling ratios lambda_j = sum_k!=j |M_CI,jk| / (2 |M_CI,jj|)"),
    Term("MCI", (6,), "1", "coupling indices ln(1 + lambda_j)"),
    Term("M_i", (6, 3, 6), "kg per x6", "d tau_j / d xddot"),
    Term("C_i", (6, 3), "N", "tau_j at xddot = 0 without gravity"),
    Term("G_i", (6, 3), "N", "tau_j at rest (gravity part)"),
)
TERM_KEYS = tuple(t.key for t in TERMS)


@dataclass(frozen=True)
class StewartTerms:
    """The terms of :data:`TERMS` at N states (axis 0), plus the states themselves.

    ``variant`` names the model ("exact", "massless_legs").
    """

    variant: str
    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray
    L: np.ndarray
    Ldot: np.ndarray
    Lddot: np.ndarray
    J: np.ndarray
    Jdot_v: np.ndarray
    J_tw: np.ndarray
    J_w: np.ndarray
    Jdot_w_v: np.ndarray
    J_wi: np.ndarray
    Jdot_wi_v: np.ndarray
    J_Cri: np.ndarray
    Jdot_Cri_v: np.ndarray
    J_Cui: np.ndarray
    Jdot_Cui_v: np.ndarray
    J_Cp: np.ndarray
    Jdot_Cp_v: np.ndarray
    tau_i: np.ndarray
    F_a: np.ndarray
    F_b: np.ndarray
    F_n: np.ndarray
    F: np.ndarray
    M_red: np.ndarray
    h: np.ndarray
    g: np.ndarray
    M_CI: np.ndarray
    lam: np.ndarray
    MCI: np.ndarray
    M_i: np.ndarray
    C_i: np.ndarray
    G_i: np.ndarray

    @property
    def n(self) -> int:
        """Number of states N."""
        return self.x.shape[0]

    def as_dict(self) -> dict[str, np.ndarray]:
        """The :data:`TERMS` keys -> (N, ...) arrays."""
        return {k: getattr(self, k) for k in TERM_KEYS}

    def take(self, k) -> StewartTerms:
        """The terms restricted to states ``k`` (index, slice or index array; keeps axis 0)."""
        idx = np.atleast_1d(np.arange(self.n)[k])
        return StewartTerms(**{f.name: (getattr(self, f.name)[idx] if f.name != "variant" else self.variant)
                               for f in fields(self)})
