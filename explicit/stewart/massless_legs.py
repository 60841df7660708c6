"""The "massless legs" model of the 6-UPS Gough-Stewart platform (numpy only).

The simplification most Stewart-platform controllers use: each leg is a massless
two-force member, so it carries only an axial force, and the dynamics are those of
the platform alone plus the drives' reflected inertia:

    tau_j = 0,   F_aj = F_nut,j e_j,                                             (S1)
    J_tw^T F_nut = W_M xddot + W_v + W_g + W_ext   (platform Newton-Euler, P1-P3)  (S2)
    F = F_nut + M_s lddot                                                        (S3)
    M_red = T^T W_M + M_s J^T J,  h = T^T W_v + M_s J^T Jdot xdot,  g = T^T W_g    (S4)

What is dropped: the cylinders' and rods' masses and inertias (their weight, their
inertia forces, their gyroscopic moments). What is kept: the exact kinematics
(:mod:`explicit.stewart.kinematics`, identical to the exact variant), the platform's
full rigid-body dynamics and the rotor/screw inertia M_s on each leg coordinate,
which for a ball-screw drive is usually the largest leg-side inertia (39.5 kg per
leg in the default file, against 4.5 kg of leg mass). Nothing is lumped onto the
platform: the point of the variant is to measure what ignoring the legs costs.

Reactions follow from (S1): the base force on leg j is F_bj = F_aj (the leg is in
equilibrium without inertia), and the cylinder-on-rod normal force is F_nj = 0.
"""

from __future__ import annotations

import numpy as np

from explicit.coupling import joint_space_terms
from explicit.stewart.kinematics import as_task_states, kinematics
from explicit.stewart.platform import as_wrench, platform_terms, solve_actuators, to_task
from explicit.stewart.terms import StewartTerms
from urdf.stewart import StewartParams

__all__ = ["evaluate_massless_legs"]


def evaluate_massless_legs(params: StewartParams, x, xdot, xddot, *, wrench=None,
                           check_workspace: bool = True) -> StewartTerms:
    """Every term of :data:`explicit.stewart.terms.TERMS` at N states, legs massless.

    Same arguments, frames and errors as :func:`explicit.stewart.exact.evaluate_exact`;
    the per-leg terms tau_i, M_i, C_i, G_i and F_n are zero by (S1).
    """
    p = params
    k = kinematics(p, x, xdot, check=check_workspace)
    n = k.n
    xdd = as_task_states("xddot", xddot, n)
    pl = platform_terms(p, k, as_wrench(wrench, n))
    F_nut = solve_actuators(k, np.einsum("nij,nj->ni", pl.W_M, xdd) + pl.W_v + pl.W_g + pl.W_ext)
    Lddot = np.einsum("nij,nj->ni", k.J, xdd) + k.Jdot_v
    F = F_nut + p.M_s * Lddot
    F_a = F_nut[..., None] * k.e
    zero3 = np.zeros((n, 6, 3))
    M_red = to_task(k, pl.W_M) + p.M_s * np.swapaxes(k.J, -1, -2) @ k.J
    h = to_task(k, pl.W_v) + p.M_s * np.einsum("nji,nj->ni", k.J, k.Jdot_v)
    g = to_task(k, pl.W_g)
    M_CI, lam, MCI = joint_space_terms(k.J, M_red)
    return StewartTerms(
        variant="massless_legs", x=k.x, xdot=k.xdot, xddot=xdd, L=k.L, Ldot=k.Ldot, Lddot=Lddot, J=k.J,
        Jdot_v=k.Jdot_v, J_tw=k.J_tw, J_w=k.J_w, Jdot_w_v=k.Jdot_w_v, J_wi=k.J_wi, Jdot_wi_v=k.Jdot_wi_v,
        J_Cri=k.J_Cri, Jdot_Cri_v=k.Jdot_Cri_v, J_Cui=k.J_Cui, Jdot_Cui_v=k.Jdot_Cui_v, J_Cp=k.J_Cp,
        Jdot_Cp_v=k.Jdot_Cp_v, tau_i=zero3, F_a=F_a, F_b=F_a.copy(), F_n=zero3.copy(), F=F, M_red=M_red,
        h=h, g=g, M_CI=M_CI, lam=lam, MCI=MCI, M_i=np.zeros((n, 6, 3, 6)), C_i=zero3.copy(), G_i=zero3.copy(),
    )
