"""States of the Stewart-platform tests, built independently of the models under test.

- :func:`rpy_matrix`: R = Rz(yaw) Ry(pitch) Rx(roll) from first principles;
- :func:`leg_vectors`: A_j - B_j = p + R a_j - b_j (the inverse kinematics);
- :func:`workspace_states`: random poses around home, kept only where every leg is
  inside its stroke and both joint cones by these formulas (not by a model);
- :func:`trajectory`: a smooth multi-sine path with analytic rates.
"""

from __future__ import annotations

import math

import numpy as np

from urdf.stewart import StewartParams


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def leg_vectors(p: StewartParams, x: np.ndarray) -> np.ndarray:
    """(6, 3) A_j - B_j in {B} at task coordinates x (6,)."""
    R = rpy_matrix(*x[3:])
    return x[:3] + p.a_points @ R.T - p.b_points


def in_workspace(p: StewartParams, x: np.ndarray, margin: float = 0.02) -> bool:
    """Stroke and joint cones with a margin (m and rad), by the formulas above."""
    d = leg_vectors(p, x)
    L = np.linalg.norm(d, axis=1)
    e = d / L[:, None]
    zp = rpy_matrix(*x[3:])[:, 2]
    return bool(np.all(L > p.l_min + margin) and np.all(L < p.l_max - margin)
                and np.all(np.arccos(e[:, 2]) < p.u_joint_max - margin)
                and np.all(np.arccos(e @ zp) < p.s_joint_max - margin))


def workspace_states(p: StewartParams, n: int, seed: int = 0, *, reach=(0.12, 0.12, 0.12, 0.25, 0.25, 0.35),
                     rate=(0.3, 0.3, 0.3, 1.0, 1.0, 1.0), acc=(3.0, 3.0, 3.0, 8.0, 8.0, 8.0)):
    """n random (x, xdot, xddot), each (n, 6), poses uniform in home +- ``reach``."""
    rng = np.random.default_rng(seed)
    xs = []
    while len(xs) < n:
        x = p.home_pose + rng.uniform(-1, 1, 6) * np.asarray(reach)
        if in_workspace(p, x):
            xs.append(x)
    x = np.array(xs)
    return x, rng.uniform(-1, 1, (n, 6)) * np.asarray(rate), rng.uniform(-1, 1, (n, 6)) * np.asarray(acc)


AMP = np.array([0.05, 0.04, 0.06, 0.12, 0.10, 0.15])  # m, rad
OMEGA = np.array([1.3, 1.7, 2.1, 1.1, 1.9, 1.5])  # rad/s
PHASE = np.array([0.3, 1.1, 0.0, 2.0, 0.7, 1.4])


def trajectory(p: StewartParams, t: np.ndarray):
    """Smooth path x(t) = home + AMP sin(OMEGA t + PHASE); returns x, xdot, xddot (len(t), 6)."""
    t = np.asarray(t, dtype=float)[:, None]
    arg = OMEGA * t + PHASE
    return (p.home_pose + AMP * np.sin(arg), AMP * OMEGA * np.cos(arg), -AMP * OMEGA**2 * np.sin(arg))


def _rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def bodies(p: StewartParams, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (13, 3) and rotations (13, 3, 3) of cylinders 1-6, rods 1-6 and the platform.

    Leg frame Rz(psi_j) Rx(t1) Ry(t2) with Rz(psi_j)^T e = (sin t2, -sin t1 cos t2, cos t1 cos t2).
    """
    d = leg_vectors(p, x)
    L = np.linalg.norm(d, axis=1)
    e = d / L[:, None]
    R = rpy_matrix(*x[3:])
    cyl, rod, rots = [], [], []
    for j in range(6):
        psi = p.base_angles[j] + math.pi / 2
        el = _rz(psi).T @ e[j]
        t2, t1 = math.asin(el[0]), math.atan2(-el[1], el[2])
        rots.append(_rz(psi) @ _rx(t1) @ _ry(t2))
        cyl.append(p.b_points[j] + p.cylinder_com * e[j])
        rod.append(p.b_points[j] + (L[j] - p.rod_com) * e[j])
    coms = np.array(cyl + rod + [x[:3] + R @ np.asarray(p.platform_com)])
    return coms, np.array(rots + rots + [R])


def masses_inertias(p: StewartParams) -> tuple[np.ndarray, list[np.ndarray]]:
    """(13,) masses and body-frame inertias about the centroids, order of :func:`bodies`."""
    m = np.array([p.m_cylinder] * 6 + [p.m_rod] * 6 + [p.m_platform])
    inertia = [p.inertia("I_cylinder")] * 6 + [p.inertia("I_rod")] * 6 + [p.inertia("I_platform")]
    return m, inertia


def vee(W: np.ndarray) -> np.ndarray:
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2.0


STENCIL = ((-2, 1.0 / 12), (-1, -8.0 / 12), (1, 8.0 / 12), (2, -1.0 / 12))  # 4th-order first derivative


def d_dt(f, h: float):
    """4th-order central difference of f(t) at t = 0 (arrays)."""
    return sum(w * f(k * h) for k, w in STENCIL) / h


def body_velocities(p: StewartParams, x: np.ndarray, xdot: np.ndarray, h: float = 1e-4):
    """Centroid velocities (13, 3), angular velocities (13, 3) and leg rates (6,) along x + t xdot."""
    vc = d_dt(lambda t: bodies(p, x + t * xdot)[0], h)
    _, R0 = bodies(p, x)
    Rd = d_dt(lambda t: bodies(p, x + t * xdot)[1], h)
    w = np.array([vee(Rd[b] @ R0[b].T) for b in range(13)])
    Ld = d_dt(lambda t: np.linalg.norm(leg_vectors(p, x + t * xdot), axis=1), h)
    return vc, w, Ld


def kinetic_energy(p: StewartParams, x: np.ndarray, xdot: np.ndarray) -> float:
    """T body by body, 0.5 m |v_c|^2 + 0.5 w . (R I R^T) w, plus 0.5 M_s sum ldot_j^2."""
    m, inertia = masses_inertias(p)
    vc, w, Ld = body_velocities(p, x, xdot)
    _, R = bodies(p, x)
    T = 0.5 * p.M_s * float(Ld @ Ld)
    for b in range(13):
        T += 0.5 * m[b] * vc[b] @ vc[b] + 0.5 * w[b] @ (R[b] @ inertia[b] @ R[b].T) @ w[b]
    return float(T)


def potential_energy(p: StewartParams, x: np.ndarray) -> float:
    m, _ = masses_inertias(p)
    return -float(np.sum(m * (bodies(p, x)[0] @ p.g)))
