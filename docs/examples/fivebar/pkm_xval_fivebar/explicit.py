"""The five-bar's hand-derived model, numpy only, batched over N states.

Plane coordinates: world x (right) and y (up), angles counter-clockwise about z,
gravity g along -y. Arm i has its crank pivot at B_i, crank angle theta_i, distal
angle phi_i (absolute), unit vectors u_i = (cos theta_i, sin theta_i),
w_i = (cos phi_i, sin phi_i), and their left normals u_i', w_i'.

Position (elbows out): with D_i = P - B_i, rho_i = |D_i|, beta_i = atan2(D_i),
cos alpha_i = (a^2 + rho_i^2 - b^2) / (2 a rho_i):
theta_1 = beta_1 + alpha_1, theta_2 = beta_2 - alpha_2, and e_i = D_i - a u_i = b w_i.   (1)
Velocity: from e_i . e_i = b^2,
thetadot_i = e_i . Pdot / (a e_i . u_i')          -> J (rows e_i^T / (a e_i . u_i'))  (2)
phidot_i = w_i' . (Pdot - a u_i' thetadot_i) / b                                      (3)
Acceleration at Pddot = 0 (the Jdot v terms), edot_i = Pdot - a u_i' thetadot_i:
thetaddot_i = (|edot_i|^2 + a thetadot_i^2 e_i . u_i) / (a e_i . u_i')               (4)
phiddot_i = w_i' . (a u_i thetadot_i^2 - a u_i' thetaddot_i) / b                      (5)
Centroids C_ai = B_i + c_a u_i, C_bi = B_i + a u_i + c_b w_i, differentiated twice.   (6)
Dynamics by virtual power over the four bodies (planar: omega x I omega = 0):
M_red = sum m J_C^T J_C + I_zz J_w^T J_w,  h = sum m J_C^T (Jdot_C v) + I_zz J_w^T (Jdot_w v),
g = -sum m J_C^T g_vec,  J^T F = M_red Pddot + h + g,  M_CI = J^-T M_red J^-1.      (7)

Body order everywhere: crank1, distal1, crank2, distal2. Jacobians are 3 x 2 (rows:
world x, y, z) so that they compare with the reference's 3-D quantities directly.
"""

from __future__ import annotations

import numpy as np

from pkm_xval_fivebar.params import FiveBarParams
from urdf.errors import SingularPoseError, WorkspaceError

BODIES = ("crank1", "distal1", "crank2", "distal2")
SINGULAR_COND = 1e8  # the same bound as the reference's closed-loop Jacobian


def _perp(v: np.ndarray) -> np.ndarray:
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def arm_angles(p: FiveBarParams, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """theta (N, 2) and phi (N, 2), rad, of both arms at end-effector positions P (N, 2), Eq. (1)."""
    B = np.array([[-p.d / 2, 0.0], [p.d / 2, 0.0]])
    D = P[:, None, :] - B[None]
    rho = np.linalg.norm(D, axis=-1)
    c = (p.a**2 + rho**2 - p.b**2) / (2 * p.a * rho)
    if np.any(~(np.abs(c) <= 1.0)):
        k = int(np.flatnonzero(~(np.abs(c) <= 1.0).all(axis=1))[0])
        raise WorkspaceError(f"P = {P[k].tolist()}", "reach |P - B_i| (m)", float(rho[k].max()),
                             (abs(p.a - p.b), p.a + p.b))
    beta = np.arctan2(D[..., 1], D[..., 0])
    alpha = np.arccos(c)
    theta = beta + np.array([1.0, -1.0]) * alpha
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    e = D - p.a * u
    return theta, np.arctan2(e[..., 1], e[..., 0])


def _pad(v: np.ndarray) -> np.ndarray:
    """(..., 2) plane vectors -> (..., 3) with a zero z component."""
    return np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)


def evaluate(p: FiveBarParams, x: np.ndarray, xdot: np.ndarray, xddot: np.ndarray, *,
             sign_error: bool = False) -> dict[str, np.ndarray]:
    """Every term of the model at N states (x, xdot, xddot: (N, 2), m, m/s, m/s^2).

    ``sign_error``: the deliberate mistake of the tutorial: the distal centroid Jacobian
    with -c_b instead of +c_b (Eq. 6), everything downstream computed from it.
    """
    n = len(x)
    theta, phi = arm_angles(p, x)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)  # (N, 2 arms, 2)
    w = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    up, wp = _perp(u), _perp(w)
    e = p.b * w
    den = p.a * np.einsum("nik,nik->ni", e, up)  # (N, 2)
    J = e / den[..., None]  # Eq. (2), rows per arm
    cond = np.linalg.cond(J)
    if np.any(~(cond < SINGULAR_COND)):
        k = int(np.flatnonzero(~(cond < SINGULAR_COND))[0])
        raise SingularPoseError(f"five-bar actuator Jacobian has condition number {cond[k]:.3g} at x = "
                                f"{x[k].tolist()} (singular above {SINGULAR_COND:g})")
    thd = np.einsum("nij,nj->ni", J, xdot)
    I2 = np.eye(2)
    Jphi = np.einsum("nik,nikj->nij", wp, I2 - p.a * up[..., :, None] * J[..., None, :]) / p.b  # Eq. (3)
    phd = np.einsum("nij,nj->ni", Jphi, xdot)
    edot = xdot[:, None, :] - p.a * up * thd[..., None]
    thdd0 = (np.einsum("nik,nik->ni", edot, edot) + p.a * thd**2 * np.einsum("nik,nik->ni", e, u)) / den  # Eq. (4)
    phdd0 = np.einsum("nik,nik->ni", wp, p.a * u * thd[..., None] ** 2 - p.a * up * thdd0[..., None]) / p.b  # (5)

    cb = -p.c_b if sign_error else p.c_b
    # Eq. (6): centroid Jacobians (N, arm, 2, 2) and drifts (N, arm, 2)
    J_ca = p.c_a * up[..., :, None] * J[..., None, :]
    J_cb = p.a * up[..., :, None] * J[..., None, :] + cb * wp[..., :, None] * Jphi[..., None, :]
    a_ca = p.c_a * (up * thdd0[..., None] - u * thd[..., None] ** 2)
    a_cb = (p.a * (up * thdd0[..., None] - u * thd[..., None] ** 2)
            + cb * (wp * phdd0[..., None] - w * phd[..., None] ** 2))
    # body order crank1, distal1, crank2, distal2
    J_C = np.stack([J_ca[:, 0], J_cb[:, 0], J_ca[:, 1], J_cb[:, 1]], axis=1)  # (N, 4, 2, 2)
    a_C = np.stack([a_ca[:, 0], a_cb[:, 0], a_ca[:, 1], a_cb[:, 1]], axis=1)
    J_w = np.stack([J[:, 0], Jphi[:, 0], J[:, 1], Jphi[:, 1]], axis=1)  # (N, 4, 2): omega_z rows
    a_w = np.stack([thdd0[:, 0], phdd0[:, 0], thdd0[:, 1], phdd0[:, 1]], axis=1)

    vals = {
        "J": J, "Jdot_v": thdd0,
        "J_w": np.concatenate([np.zeros((n, 4, 2, 2)), J_w[:, :, None, :]], axis=2),
        "Jdot_w_v": np.concatenate([np.zeros((n, 4, 2)), a_w[..., None]], axis=2),
        "J_C": np.concatenate([J_C, np.zeros((n, 4, 1, 2))], axis=2), "Jdot_C_v": _pad(a_C),
    }
    vals.update(dynamics(p, vals, x, xddot))
    return vals


MASSES = ("m_a", "m_b", "m_a", "m_b")
INERTIAS = ("I_a", "I_b", "I_a", "I_b")


def reduced_inertia(p: FiveBarParams, J_C: np.ndarray, J_w: np.ndarray) -> np.ndarray:
    """M_red (N, 2, 2), kg, from the centroid and angular-velocity Jacobians, Eq. (7)."""
    m = np.array([getattr(p, k) for k in MASSES])
    inertia = np.array([getattr(p, k) for k in INERTIAS])
    return (np.einsum("b,nbki,nbkj->nij", m, J_C, J_C) + np.einsum("b,nbki,nbkj->nij", inertia, J_w, J_w))


def bias(p: FiveBarParams, J_C, a_C, J_w, a_w) -> np.ndarray:
    """h (N, 2), N: velocity products, Eq. (7)."""
    m = np.array([getattr(p, k) for k in MASSES])
    inertia = np.array([getattr(p, k) for k in INERTIAS])
    return np.einsum("b,nbki,nbk->ni", m, J_C, a_C) + np.einsum("b,nbki,nbk->ni", inertia, J_w, a_w)


def gravity(p: FiveBarParams, J_C) -> np.ndarray:
    """g (N, 2), N: generalised gravity, Eq. (7)."""
    m = np.array([getattr(p, k) for k in MASSES])
    return -np.einsum("b,nbki,k->ni", m, J_C, np.array([0.0, -p.g, 0.0]))


def forces(J, M_red, h, g, xddot) -> np.ndarray:
    """Crank torques F (N, 2), N*m: J^T F = M_red xddot + h + g, Eq. (7)."""
    rhs = np.einsum("nij,nj->ni", M_red, xddot) + h + g
    return np.linalg.solve(np.swapaxes(J, 1, 2), rhs[..., None])[..., 0]


def joint_space_inertia(J, M_red) -> np.ndarray:
    """M_CI = J^-T M_red J^-1 (N, 2, 2), kg m^2."""
    Jinv = np.linalg.inv(J)
    return np.swapaxes(Jinv, 1, 2) @ M_red @ Jinv


def coupling(M_CI) -> np.ndarray:
    """MCI_i = ln(1 + sum_{k != i} |M_CI(i,k)| / (2 |M_CI(i,i)|))."""
    A = np.abs(M_CI)
    d = np.diagonal(A, axis1=-2, axis2=-1)
    return np.log1p((A.sum(axis=-1) - d) / (2 * d))


def dynamics(p: FiveBarParams, v: dict, x, xddot) -> dict[str, np.ndarray]:
    M_red = reduced_inertia(p, v["J_C"], v["J_w"])
    h = bias(p, v["J_C"], v["Jdot_C_v"], v["J_w"], v["Jdot_w_v"])
    g = gravity(p, v["J_C"])
    M_CI = joint_space_inertia(v["J"], M_red)
    return {"M_red": M_red, "h": h, "g": g, "F": forces(v["J"], M_red, h, g, xddot), "M_CI": M_CI,
            "MCI": coupling(M_CI)}
