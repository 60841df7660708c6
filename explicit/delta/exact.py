"""The "exact" explicit model of the Delta robot: dynamics by virtual power (numpy only).

Every body is rigid and massive: three arms (each turning about its shoulder axis,
moment I_arm about it, centroid at arm_com), six rods (mass m_rod, centroid at
rod_com from the elbow pivot, moment I_rod about the normals through the centroid,
zero about the rod's axis), the platform with its payload (mass m_platform, it only
translates), the drives' reflected inertia I_motor = n^2 I_rotor on each arm angle,
and gravity g. Kinematics in :mod:`explicit.delta.kinematics` (K1-K6).

Virtual power with the task rates as generalised speeds (Kane's form): the actuator
torques tau satisfy

    J^T tau = M_red xddot + h + g                                                  (D1)
    M_red = sum_i (I_arm + I_motor) J_i^T J_i                                       (arms)
          + 2 sum_i [m_rod J_Cr,i^T J_Cr,i + I_rod J_perp,i^T J_perp,i]          (rods, two per arm)
          + m_platform I_3                                                        (D2)
    h     = sum_i (I_arm + I_motor) J_i^T (Jdot xdot)_i
          + 2 sum_i [m_rod J_Cr,i^T (Jdot_Cr xdot)_i + I_rod J_perp,i^T (e_i x eddot_i)]   (D3)
    g     = -sum_i m_arm (arm_com / L_A) J_i^T (t_i . g) - 2 sum_i m_rod J_Cr,i^T g
          - m_platform g                                                           (D4)

For a rod, the angular momentum about its centroid is H = I_rod (omega - (e . omega) e)
= I_rod e x edot (the thin line: its spin s carries none), so dH/dt = I_rod e x eddot,
normal to e: the spin's virtual velocity does no work on it, and the rod's rotational
terms use J_perp (omega without the spin) in (D2-D3); the full J_w of (K5) is what the
reference's angular velocity is compared with. Joint-space terms: M_CI = J^-T M_red J^-1,
lambda_i = sum_{k != i} |M_CI,ik| / (2 |M_CI,ii|), MCI_i = ln(1 + lambda_i).
"""

from __future__ import annotations

import numpy as np

from explicit.coupling import joint_space_terms
from explicit.delta.kinematics import Kinematics, as_task_states, kinematics
from urdf.delta import DeltaParams

__all__ = ["arm_terms", "evaluate_exact", "platform_terms", "rod_terms", "torques"]


def _JtJ(A, B=None):
    """sum over the arm axis of A_i^T B_i, A, B (N, 3, r, 3) -> (N, 3, 3)."""
    B = A if B is None else B
    return np.einsum("nari,narj->nij", A, B)


def _Jtv(A, v):
    return np.einsum("nari,nar->ni", A, v)


def arm_terms(p: DeltaParams, k: Kinematics, inertia: float, moment: float):
    """(M, h, g) of three bodies turning about the shoulder axes with moment of inertia
    ``inertia`` and first moment ``moment`` (mass times centroid distance, kg*m), Eqs. (D2-D4)."""
    J = k.J
    M = inertia * np.einsum("nai,naj->nij", J, J)
    h = inertia * np.einsum("nai,na->ni", J, k.Jdot_v)
    g = -moment / p.arm_length * np.einsum("nai,na->ni", J, k.t @ p.g)
    return M, h, g


def rod_terms(p: DeltaParams, k: Kinematics, *, translation: bool = True, rotation: bool = True):
    """(M, h, g) of the six rods (two per arm): their translation (mass at the centroid) and
    their rotation (I_rod about the normals), Eqs. (D2-D4)."""
    n = k.n
    M, h, g = np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    if translation:
        M += 2 * p.m_rod * _JtJ(k.J_C_rod)
        h += 2 * p.m_rod * _Jtv(k.J_C_rod, k.Jdot_C_rod_v)
        g += -2 * p.m_rod * np.einsum("nari,r->ni", k.J_C_rod, p.g)
    if rotation:
        M += 2 * p.I_rod * _JtJ(k.J_perp)
        h += 2 * p.I_rod * _Jtv(k.J_perp, k.Jdot_perp_v)
    return M, h, g


def platform_terms(p: DeltaParams, k: Kinematics, mass: float):
    """(M, h, g) of a translating body of mass ``mass`` at P (Eqs. D2-D4)."""
    n = k.n
    return np.broadcast_to(mass * np.eye(3), (n, 3, 3)).copy(), np.zeros((n, 3)), np.tile(-mass * p.g, (n, 1))


def torques(J, M_red, h, g, xddot) -> np.ndarray:
    """tau (N, 3) from J^T tau = M_red xddot + h + g (D1), N*m."""
    rhs = np.einsum("nij,nj->ni", M_red, xddot) + h + g
    return np.linalg.solve(np.swapaxes(J, -1, -2), rhs[..., None])[..., 0]


def body_jacobians(k: Kinematics) -> dict[str, np.ndarray]:
    """Per-body Jacobians in the order of the terms (``docs/delta.md``): J_w of the arms A1..A3
    and the rods A1_a, A1_b, ..., A3_b (N, 9, 3, 3); J_C of the same bodies and the platform
    (N, 10, 3, 3); and their drifts."""
    n = k.n
    rep = [0, 0, 1, 1, 2, 2]
    J_w = np.concatenate([k.J_w_arm, k.J_w_rod[:, rep]], axis=1)
    Jw_v = np.concatenate([k.Jdot_w_arm_v, k.Jdot_w_rod_v[:, rep]], axis=1)
    J_C = np.concatenate([k.J_C_arm, k.J_C_rod[:, rep], np.broadcast_to(np.eye(3), (n, 1, 3, 3))], axis=1)
    JC_v = np.concatenate([k.Jdot_C_arm_v, k.Jdot_C_rod_v[:, rep], np.zeros((n, 1, 3))], axis=1)
    return {"J_w": J_w, "Jdot_w_v": Jw_v, "J_C": J_C, "Jdot_C_v": JC_v}


def evaluate_exact(p: DeltaParams, x, xdot, xddot, *, check_workspace: bool = True) -> dict[str, np.ndarray]:
    """Every term of the exact model at N states: J, Jdot_v, J_w, Jdot_w_v, J_C, Jdot_C_v,
    M_red, h, g, tau, M_CI, lam, MCI (arrays with the state in axis 0; ``docs/delta.md``)."""
    k = kinematics(p, x, xdot, check=check_workspace)
    xdd = as_task_states("xddot", xddot, k.n)
    parts = [arm_terms(p, k, p.I_arm + p.I_motor, p.m_arm * p.arm_com), rod_terms(p, k),
             platform_terms(p, k, p.m_platform)]
    M_red, h, g = (sum(part[j] for part in parts) for j in range(3))
    M_CI, lam, MCI = joint_space_terms(k.J, M_red)
    return {"J": k.J, "Jdot_v": k.Jdot_v, **body_jacobians(k), "M_red": M_red, "h": h, "g": g,
            "tau": torques(k.J, M_red, h, g, xdd), "M_CI": M_CI, "lam": lam, "MCI": MCI, "theta": k.theta}


def kinetic_energy(p: DeltaParams, x, xdot) -> np.ndarray:
    """T (N,) in J from the body velocities of (K4-K5): arms and drives 0.5 (I_arm + I_motor)
    thetadot^2, rods 0.5 m |v_C|^2 + 0.5 omega . I omega with I = I_rod (1 - e e^T) (the full
    omega, spin included), platform 0.5 m |xdot|^2."""
    k = kinematics(p, x, xdot, check=False)
    xd = k.xdot
    v_r = np.einsum("naij,nj->nai", k.J_C_rod, xd)
    w_r = np.einsum("naij,nj->nai", k.J_w_rod, xd)
    w_perp2 = (w_r * w_r).sum(-1) - np.einsum("nai,nai->na", w_r, k.e) ** 2
    T = 0.5 * (p.I_arm + p.I_motor) * (k.thetadot ** 2).sum(1)
    T += 2 * 0.5 * (p.m_rod * (v_r * v_r).sum(-1) + p.I_rod * w_perp2).sum(1)
    return T + 0.5 * p.m_platform * (xd * xd).sum(1)
