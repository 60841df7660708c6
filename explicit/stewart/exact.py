"""The "exact" explicit Newton-Euler model of the 6-UPS Gough-Stewart platform (numpy only).

Every body is rigid and massive: six cylinders (mass m_u, centroid c_u from B_j on
e_j), six rods (m_r, centroid c_r behind A_j), the platform; plus the drive's
reflected inertia M_s on each leg coordinate and gravity. Kinematics, including the
universal joint's exact spin, in :mod:`explicit.stewart.kinematics` (K1-K6);
platform and assembly in :mod:`explicit.stewart.platform` (P1-P4).

Leg j (cylinder + rod + massless cross link). Both bodies turn with omega_j (the rod
slides without turning). Unknowns: the force of the platform on the rod at A_j,
-F_aj, and the nut force F_nut,j along e_j. Three reaction-free equations:

- moments about B_j along the two U-joint axes x_j and v_j (the U joint transmits a
  moment only along x_j x v_j) of the whole leg:

      x_j . (Hdot_Bj - N_gj) = x_j . (l_j e_j x (-F_aj)),  likewise for v_j,        (E1)
      Hdot_Bj = I_j alpha_j + omega_j x I_j omega_j
                + m_u s_u x a_Cu + m_r s_r x a_Cr,
      N_gj    = (m_u s_u + m_r s_r) x g,   s_u = c_u e_j,  s_r = (l_j - c_r) e_j,
      I_j = R_j (I_cyl + I_rod) R_j^T  (both about their centroids, leg frame R_j);

- the rod along e_j (the prismatic pair transmits no axial force but the nut's):

      F_nut,j + e_j . (-F_aj) = m_r e_j . (a_Cr - g).                            (E2)

Since x_j . (l e x f) = -l cos(theta2) v_j . f and v_j . (l e x f) = l u_j . f, the
left-hand sides are G_j^-T (F_nut e_j - F_aj) with the G_j of (K4), hence

      tau_j = F_nut,j e_j - F_aj = G_j^T Q_j,
      Q_j = [x_j . (Hdot - N_g); v_j . (Hdot - N_g); m_r e_j . (a_Cr - g)],         (E3)

linear in the accelerations: tau_j = M_j xddot + C_j + G_j (E4). Reactions: Newton
for leg j gives the U-joint force F_bj = F_aj + m_u a_Cu + m_r a_Cr - (m_u + m_r) g
(E5); Newton for rod j the normal cylinder-on-rod force
F_nj = m_r (a_Cr - g) - tau_j (E6), normal to e_j by the third row of (E3).
(P3-P4) then give F, and the task-space inertia M_red = T^T (W_M + sum_j P_j M_j)
+ M_s J^T J with P_j = [I; [r_j]x] (E7), h and g likewise.

All arrays are batched over N states (axis 0); per-leg arrays carry the leg in
axis 1. Frames: every vector is in the base frame {B}, SI units.
"""

from __future__ import annotations

import numpy as np

from explicit.coupling import joint_space_terms
from explicit.stewart.kinematics import Kinematics, as_task_states, cross, kinematics, skew
from explicit.stewart.platform import as_wrench, platform_terms, solve_actuators, to_task
from explicit.stewart.terms import StewartTerms
from urdf.stewart import StewartParams

__all__ = ["evaluate_exact", "kinetic_energy", "potential_energy"]


def _leg_frames(k: Kinematics) -> np.ndarray:
    """R_j = [u_j v_j e_j] (N, 6, 3, 3)."""
    return np.stack([k.u, k.v, k.e], axis=-1)


def _leg_inertia(p: StewartParams, k: Kinematics) -> np.ndarray:
    """I_j = R_j (I_cyl + I_rod) R_j^T in {B} (N, 6, 3, 3), about each body's own centroid."""
    Rl = _leg_frames(k)
    return Rl @ (p.inertia("I_cylinder") + p.inertia("I_rod")) @ np.swapaxes(Rl, -1, -2)


def _leg_Q(p: StewartParams, k: Kinematics, I_j, alpha, a_u, a_r) -> np.ndarray:
    """(E3) rows for acceleration-like inputs with a trailing column axis (N, 6, 3, K)."""
    s_u = p.cylinder_com * k.e
    s_r = (k.L - p.rod_com)[..., None] * k.e
    Hd = I_j @ alpha + p.m_cylinder * skew(s_u) @ a_u + p.m_rod * skew(s_r) @ a_r
    return np.stack([np.einsum("ji,njik->njk", k.x_axes, Hd), np.einsum("nji,njik->njk", k.v, Hd),
                     p.m_rod * np.einsum("nji,njik->njk", k.e, a_r)], axis=-2)


def evaluate_exact(params: StewartParams, x, xdot, xddot, *, wrench=None, check_workspace: bool = True
                   ) -> StewartTerms:
    """Every term of :data:`explicit.stewart.terms.TERMS` at N states, full leg inertia.

    Parameters
    ----------
    params : platform parameters (SI).
    x, xdot, xddot : (N, 6) task coordinates (x, y, z [m], roll, pitch, yaw [rad]) of
        the platform frame {P} in {B}, and their first and second time derivatives.
    wrench : None, (6,) or (N, 6): external force (N) and moment (N*m) on the platform
        at P, frame {B}.
    check_workspace : raise :class:`~urdf.errors.WorkspaceError` (naming the leg) for
        poses outside the stroke or the joint cones.

    Raises
    ------
    InputShapeError, WorkspaceError, SingularPoseError
    """
    p = params
    k = kinematics(p, x, xdot, check=check_workspace)
    n = k.n
    xdd = as_task_states("xddot", xddot, n)
    w = as_wrench(wrench, n)
    I_j = _leg_inertia(p, k)
    G_T = np.swapaxes(k.G, -1, -2)
    # (E4): M_j from the Jacobians, C_j from the drift terms + gyroscopic moment, G_j from gravity
    Q_M = _leg_Q(p, k, I_j, k.J_wi, k.J_Cui, k.J_Cri)
    gyro = cross(k.omega_i, np.einsum("njab,njb->nja", I_j, k.omega_i))
    Q_v = _leg_Q(p, k, I_j, k.Jdot_wi_v[..., None], k.Jdot_Cui_v[..., None], k.Jdot_Cri_v[..., None])[..., 0]
    Q_v = Q_v + np.stack([np.einsum("ji,nji->nj", k.x_axes, gyro), np.einsum("nji,nji->nj", k.v, gyro),
                          np.zeros(k.L.shape)], axis=-1)
    minus_g = np.broadcast_to(-p.g, (n, 6, 3))[..., None]
    Q_g = _leg_Q(p, k, I_j, np.zeros((n, 6, 3, 1)), minus_g, minus_g)[..., 0]
    M_i = G_T @ Q_M
    C_i = np.einsum("njab,njb->nja", G_T, Q_v)
    G_i = np.einsum("njab,njb->nja", G_T, Q_g)
    tau = np.einsum("njak,nk->nja", M_i, xdd) + C_i + G_i

    # platform (P1-P3)
    pl = platform_terms(p, k, w)

    def legs_on_platform(t):  # sum_j P_j t_j for (N, 6, 3[, K])
        if t.ndim == 3:
            return np.concatenate([t.sum(axis=1), cross(k.r, t).sum(axis=1)], axis=-1)
        return np.concatenate([t.sum(axis=1), (skew(k.r) @ t).sum(axis=1)], axis=-2)

    rhs = np.einsum("nij,nj->ni", pl.W_M, xdd) + pl.W_v + pl.W_g + pl.W_ext + legs_on_platform(tau)
    F_nut = solve_actuators(k, rhs)
    Lddot = np.einsum("nij,nj->ni", k.J, xdd) + k.Jdot_v
    F = F_nut + p.M_s * Lddot                                                      # (P4)
    F_a = F_nut[..., None] * k.e - tau
    a_Cu = np.einsum("njak,nk->nja", k.J_Cui, xdd) + k.Jdot_Cui_v
    a_Cr = np.einsum("njak,nk->nja", k.J_Cri, xdd) + k.Jdot_Cri_v
    F_b = F_a + p.m_cylinder * a_Cu + p.m_rod * a_Cr - (p.m_cylinder + p.m_rod) * p.g   # (E5)
    F_n = p.m_rod * (a_Cr - p.g) - tau                                              # (E6)
    F_n = F_n - np.einsum("nja,nja->nj", F_n, k.e)[..., None] * k.e  # removes round-off only

    # task space (E7)
    JtJ = np.swapaxes(k.J, -1, -2) @ k.J
    M_red = to_task(k, pl.W_M + legs_on_platform(M_i)) + p.M_s * JtJ
    h = to_task(k, pl.W_v + legs_on_platform(C_i)) + p.M_s * np.einsum("nji,nj->ni", k.J, k.Jdot_v)
    g = to_task(k, pl.W_g + legs_on_platform(G_i))
    M_CI, lam, MCI = joint_space_terms(k.J, M_red)
    return StewartTerms(
        variant="exact", x=k.x, xdot=k.xdot, xddot=xdd, L=k.L, Ldot=k.Ldot, Lddot=Lddot, J=k.J,
        Jdot_v=k.Jdot_v, J_tw=k.J_tw, J_w=k.J_w, Jdot_w_v=k.Jdot_w_v, J_wi=k.J_wi, Jdot_wi_v=k.Jdot_wi_v,
        J_Cri=k.J_Cri, Jdot_Cri_v=k.Jdot_Cri_v, J_Cui=k.J_Cui, Jdot_Cui_v=k.Jdot_Cui_v, J_Cp=k.J_Cp,
        Jdot_Cp_v=k.Jdot_Cp_v, tau_i=tau, F_a=F_a, F_b=F_b, F_n=F_n, F=F, M_red=M_red, h=h, g=g,
        M_CI=M_CI, lam=lam, MCI=MCI, M_i=M_i, C_i=C_i, G_i=G_i,
    )


def kinetic_energy(params: StewartParams, x, xdot, *, check_workspace: bool = False) -> np.ndarray:
    """T (N,) in J: sum over the 13 bodies of 0.5 m |v_C|^2 + 0.5 omega . I_w omega,
    plus 0.5 M_s |ldot|^2 (the drives), from the velocity Jacobians of (K1-K6)."""
    p = params
    k = kinematics(p, x, xdot, check=check_workspace)
    xd = k.xdot
    v_u = np.einsum("njak,nk->nja", k.J_Cui, xd)
    v_r = np.einsum("njak,nk->nja", k.J_Cri, xd)
    v_p = np.einsum("nak,nk->na", k.J_Cp, xd)
    I_j = _leg_inertia(p, k)
    I_p = k.R @ p.inertia("I_platform") @ np.swapaxes(k.R, -1, -2)
    T = 0.5 * (p.m_cylinder * (v_u * v_u).sum(axis=(1, 2)) + p.m_rod * (v_r * v_r).sum(axis=(1, 2))
               + p.m_platform * (v_p * v_p).sum(axis=1))
    T += 0.5 * np.einsum("nja,njab,njb->n", k.omega_i, I_j, k.omega_i)
    T += 0.5 * np.einsum("na,nab,nb->n", k.omega, I_p, k.omega)
    return T + 0.5 * p.M_s * (k.Ldot * k.Ldot).sum(axis=1)


def potential_energy(params: StewartParams, x, *, check_workspace: bool = False) -> np.ndarray:
    """V (N,) in J: -sum_b m_b g . C_b (zero at the base plane for g along -Z)."""
    p = params
    k = kinematics(p, x, np.zeros_like(np.asarray(x, dtype=float)), check=check_workspace)
    C_u = p.b_points + p.cylinder_com * k.e
    C_r = k.A - p.rod_com * k.e
    C_p = k.x[:, :3] + k.c
    return -(p.m_cylinder * (C_u @ p.g).sum(axis=1) + p.m_rod * (C_r @ p.g).sum(axis=1)
             + p.m_platform * (C_p @ p.g))
