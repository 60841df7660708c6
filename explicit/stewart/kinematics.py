"""Closed-form kinematics of the 6-UPS Gough-Stewart platform, batched (numpy only).

Shared by both explicit variants (``exact``, ``massless_legs``): they differ only in
the dynamics. Conventions (``docs/stewart.md``):

- {B}: base frame, origin at the centre of the base joint circle, Z up. Every vector
  returned here is expressed in {B}; lengths in m, angles in rad.
- {P}: platform frame, origin P at the centre of the platform joint circle,
  R = Rz(yaw) Ry(pitch) Rx(roll).
- Task coordinates x = (p, eta), p = P in {B}, eta = (roll, pitch, yaw); the rates
  xdot = (v_P, etadot) are their time derivatives. The platform angular velocity is

      omega = E(eta) etadot,   E = [Rz Ry X, Rz Y, Z]                        (K1)

  and the twist t = (v_P, omega) = T xdot, T = diag(I, E).
- Leg j: A_j = p + r_j, r_j = R a_j; l_j e_j = A_j - B_j (K2). The U joint turns
  about x_j (fixed in {B}, tangential) then about v_j; the leg frame is
  [u_j v_j e_j] = Rz(psi_j) Rx(theta1_j) Ry(theta2_j), so that

      v_j = (e_j x x_j) / |e_j x x_j|,  u_j = v_j x e_j,  cos(theta2_j) = |e_j x x_j|. (K3)

Velocities. With qdot_j = (theta1dot, theta2dot, ldot) and the sphere-centre
velocity v_Aj = v_P + omega x r_j = J_Aj xdot, J_Aj = [I, -[r_j]x E],

    v_Aj = ldot e + l omega_j x e,   omega_j = theta1dot x_j + theta2dot v_j,
    x_j x e_j = -cos(theta2) v_j,    v_j x e_j = u_j                             (K4)

so qdot_j = G_j v_Aj with rows G_j = [-v_j^T / (l cos theta2); u_j^T / l; e_j^T]:
the leg rates, the actuator Jacobian (ldot = e_j^T J_Aj xdot, the third row), and
the exact U-joint angular velocity, including its spin e_j . omega_j =
theta1dot sin(theta2). Accelerations at xddot = 0 ("Jdot xdot" terms) follow from

    a_Aj = lddot e + 2 ldot omega_j x e + l omegadot_j x e + l omega_j x (omega_j x e),
    omegadot_j = theta1ddot x_j + theta2ddot v_j + theta1dot theta2dot (x_j x v_j), (K5)

solved for qddot_j with the same G_j, and omegadot = E etaddot + Edot etadot with
Edot etadot = (yawdot Z) x (pitchdot Rz Y) + (yawdot Z + pitchdot Rz Y) x (rolldot Rz Ry X)
(each axis of (K1) turns with the rates of the axes before it)                   (K6)

Centroids: cylinder C_uj = B_j + c_u e_j, rod C_rj = A_j - c_r e_j (c_u, c_r the
``cylinder_com``, ``rod_com`` parameters), platform C_p = p + R c_p.

Batching: state arrays are (N, 6); per-leg arrays carry the leg in axis 1; Jacobians
have the 6 task-rate columns last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from urdf.errors import SingularPoseError, WorkspaceError
from urdf.states import as_batch
from urdf.stewart import LEG_NAMES, StewartParams

__all__ = ["SINGULAR_COND", "SINGULAR_COS", "Kinematics", "as_task_states", "cross", "kinematics",
           "rpy_matrix", "skew", "workspace_values"]

TASK_COORDS = "(x, y, z, roll, pitch, yaw)"  # the columns of a task batch
SINGULAR_COS = 1e-8  # cos(theta2_j) or cos(pitch) below this: gimbal lock of a U joint / of the angles
SINGULAR_COND = 1e9  # 2-norm condition number of J above this: singular pose (the reference's bound)


def as_task_states(name: str, x, n: int | None = None) -> np.ndarray:
    """Validate a batch of task vectors: return ``x`` as a float array of shape (N, 6).

    Raises :class:`InputShapeError` naming ``name`` for another shape (a single state
    is shape (1, 6)), a wrong N, or a non-finite entry (:func:`urdf.states.as_batch`).
    """
    return as_batch(name, x, 6, n, TASK_COORDS)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, with broadcasting."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x of vectors (..., 3) -> (..., 3, 3), [v]x y = v x y."""
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _dot(a, b):
    return np.einsum("...k,...k->...", a, b)


def _mv(A, x):
    return np.einsum("...ij,...j->...i", A, x)


def _outer(a, b):
    return a[..., :, None] * b[..., None, :]


def rpy_matrix(eta: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for angles eta (..., 3) = (roll, pitch, yaw)."""
    cr, sr = np.cos(eta[..., 0]), np.sin(eta[..., 0])
    cp, sp = np.cos(eta[..., 1]), np.sin(eta[..., 1])
    cy, sy = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    return np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], axis=-1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], axis=-1),
        np.stack([-sp, cp * sr, cp * cr], axis=-1),
    ], axis=-2)


@dataclass(frozen=True)
class Kinematics:
    """Exact closed-loop kinematics at N states, frame {B}, SI. Bias terms at xddot = 0.

    Platform: ``x, xdot`` (N, 6); ``R`` (N, 3, 3); ``E`` (N, 3, 3) omega = E etadot;
    ``T`` (N, 6, 6) twist = T xdot; ``omega`` (N, 3); ``J_w`` (N, 3, 6);
    ``Jdot_w_v`` (N, 3); ``c`` (N, 3) R c_p; ``J_Cp`` (N, 3, 6); ``Jdot_Cp_v`` (N, 3).
    Legs (axis 1 = leg): ``r`` (N, 6, 3) R a_j; ``A`` (N, 6, 3) sphere centres;
    ``L`` (N, 6); ``e, u, v`` (N, 6, 3) leg frame axes; ``cos_t2`` (N, 6);
    ``x_axes`` (6, 3) first U-joint axes; ``G`` (N, 6, 3, 3) qdot_j = G_j v_Aj;
    ``J_A`` (N, 6, 3, 6); ``H`` (N, 6, 3, 6) qdot_j = H_j xdot; ``qd`` (N, 6, 3)
    (theta1dot, theta2dot, ldot); ``J`` (N, 6, 6) Ldot = J xdot; ``Jdot_v`` (N, 6);
    ``J_tw`` (N, 6, 6) Ldot = J_tw [v_P; omega] (rows [e_j, r_j x e_j]);
    ``omega_i``, ``Jdot_wi_v`` (N, 6, 3); ``J_wi`` (N, 6, 3, 6);
    ``a_A_b`` (N, 6, 3); ``J_Cui``, ``J_Cri`` (N, 6, 3, 6); ``Jdot_Cui_v``,
    ``Jdot_Cri_v`` (N, 6, 3).
    """

    x: np.ndarray
    xdot: np.ndarray
    R: np.ndarray
    E: np.ndarray
    T: np.ndarray
    omega: np.ndarray
    J_w: np.ndarray
    Jdot_w_v: np.ndarray
    c: np.ndarray
    J_Cp: np.ndarray
    Jdot_Cp_v: np.ndarray
    r: np.ndarray
    A: np.ndarray
    L: np.ndarray
    e: np.ndarray
    u: np.ndarray
    v: np.ndarray
    cos_t2: np.ndarray
    x_axes: np.ndarray
    G: np.ndarray
    J_A: np.ndarray
    H: np.ndarray
    qd: np.ndarray
    J: np.ndarray
    Jdot_v: np.ndarray
    J_tw: np.ndarray
    omega_i: np.ndarray
    J_wi: np.ndarray
    Jdot_wi_v: np.ndarray
    a_A_b: np.ndarray
    J_Cui: np.ndarray
    Jdot_Cui_v: np.ndarray
    J_Cri: np.ndarray
    Jdot_Cri_v: np.ndarray

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @property
    def Ldot(self) -> np.ndarray:
        """Leg rates (N, 6), m/s."""
        return self.qd[..., 2]


def workspace_values(p: StewartParams, x) -> dict[str, np.ndarray]:
    """Leg lengths (N, 6) m, U-joint and spherical-joint cone angles (N, 6) rad at poses x (N, 6)."""
    x = as_task_states("x", x)
    R = rpy_matrix(x[:, 3:])
    d = x[:, None, :3] + np.einsum("nij,kj->nki", R, p.a_points) - p.b_points
    L = np.linalg.norm(d, axis=-1)
    e = d / L[..., None]
    return {"L": L, "u_angle": np.arccos(np.clip(e[..., 2], -1, 1)),
            "s_angle": np.arccos(np.clip(np.einsum("nkj,nj->nk", e, R[:, :, 2]), -1, 1))}


def check_workspace(p: StewartParams, x) -> None:
    """Raise :class:`WorkspaceError` (naming the leg) for the first state outside the
    stroke, the joint cones or the angle ranges (|pitch| < pi/2, |roll|, |yaw| <= pi)."""
    x = as_task_states("x", x)
    for k, (name, lim) in enumerate((("roll", np.pi), ("pitch", np.pi / 2), ("yaw", np.pi))):
        bad = np.flatnonzero(np.abs(x[:, 3 + k]) > lim if name != "pitch" else np.abs(x[:, 4]) >= lim)
        if len(bad):
            raise WorkspaceError(f"state {bad[0]}: platform", f"{name} (rad)", x[bad[0], 3 + k], (-lim, lim))
    w = workspace_values(p, x)
    tests = (("L", "stroke l_j (m)", p.l_min, p.l_max), ("u_angle", "universal-joint angle (rad)", 0.0, p.u_joint_max),
             ("s_angle", "spherical-joint angle (rad)", 0.0, p.s_joint_max))
    for key, what, lo, hi in tests:
        bad = np.argwhere((w[key] < lo) | (w[key] > hi))
        if len(bad):
            k, j = bad[0]
            raise WorkspaceError(f"state {k}: {LEG_NAMES[j]}", what, w[key][k, j], (lo, hi))


def kinematics(p: StewartParams, x, xdot, *, check: bool = True) -> Kinematics:
    """Every kinematic term at N states (see :class:`Kinematics` and the module docstring).

    Raises InputShapeError, WorkspaceError (``check``), SingularPoseError (U-joint or
    angle gimbal lock, singular J).
    """
    x = as_task_states("x", x)
    n = x.shape[0]
    xdot = as_task_states("xdot", xdot, n)
    if check:
        check_workspace(p, x)
    eta, etad = x[:, 3:], xdot[:, 3:]
    cp = np.cos(eta[:, 1])
    if np.any(np.abs(cp) < SINGULAR_COS):
        k = int(np.argmin(np.abs(cp)))
        raise SingularPoseError(f"state {k}: pitch = {eta[k, 1]!r} rad is the gimbal lock of the ZYX angles")
    R = rpy_matrix(eta)
    Z = np.array([0.0, 0.0, 1.0])
    cy, sy = np.cos(eta[:, 2]), np.sin(eta[:, 2])
    zero = np.zeros(n)
    y_ax = np.stack([-sy, cy, zero], axis=-1)          # Rz Y
    x_ax = R[:, :, 0]                                  # Rz Ry X = R X (Rx leaves X)
    E = np.stack([x_ax, y_ax, np.broadcast_to(Z, (n, 3))], axis=-1)   # (K1)
    omega = _mv(E, etad)
    w_z = etad[:, 2, None] * Z
    w_zy = w_z + etad[:, 1, None] * y_ax
    omd_b = cross(w_z, etad[:, 1, None] * y_ax) + cross(w_zy, etad[:, 0, None] * x_ax)  # (K6)
    T = np.zeros((n, 6, 6))
    T[:, :3, :3] = np.eye(3)
    T[:, 3:, 3:] = E
    J_w = T[:, 3:, :]
    # platform centroid
    c = _mv(R, np.asarray(p.platform_com))
    J_Cp = np.concatenate([np.broadcast_to(np.eye(3), (n, 3, 3)), -skew(c) @ E], axis=-1)
    a_Cp_b = cross(omd_b, c) + cross(omega, cross(omega, c))

    # legs (K2-K4)
    r = np.einsum("nij,kj->nki", R, p.a_points)
    A = x[:, None, :3] + r
    d = A - p.b_points
    L = np.linalg.norm(d, axis=-1)
    e = d / L[..., None]
    xa = p.u_axes                                      # (6, 3)
    exx = cross(e, xa)
    c2 = np.linalg.norm(exx, axis=-1)
    if np.any(c2 < SINGULAR_COS):
        k, j = np.unravel_index(int(np.argmin(c2)), c2.shape)
        raise SingularPoseError(
            f"state {k}: universal joint of leg {LEG_NAMES[j]} in gimbal lock, cos(theta2) = {c2[k, j]:.3g}"
        )
    v = exx / c2[..., None]
    u = cross(v, e)
    G = np.stack([-v / (L * c2)[..., None], u / L[..., None], e], axis=-2)   # (N, 6, 3, 3)
    E6 = np.broadcast_to(E[:, None], (n, 6, 3, 3))
    J_A = np.concatenate([np.broadcast_to(np.eye(3), (n, 6, 3, 3)), -skew(r) @ E6], axis=-1)
    H = G @ J_A
    qd = _mv(H, xdot[:, None, :])
    J = H[..., 2, :]
    J_tw = np.concatenate([e, cross(r, e)], axis=-1)
    cond = np.linalg.cond(J)
    if np.any(~(cond < SINGULAR_COND)):
        k = int(np.argmax(np.where(np.isfinite(cond), cond, np.inf)))
        raise SingularPoseError(
            f"state {k}: actuator Jacobian J has condition number {cond[k]:.3g} (singular above "
            f"{SINGULAR_COND:g}) at x = {x[k].tolist()}"
        )
    t1d, t2d, ld = qd[..., 0], qd[..., 1], qd[..., 2]
    omega_i = t1d[..., None] * xa + t2d[..., None] * v
    J_wi = _outer(np.broadcast_to(xa, (n, 6, 3)), H[..., 0, :]) + _outer(v, H[..., 1, :])
    # accelerations at xddot = 0 (K5)
    om = omega[:, None, :]
    a_A_b = cross(omd_b[:, None, :], r) + cross(om, cross(om, r))
    xv = cross(xa, v)
    wi_e = cross(omega_i, e)
    bias = (2.0 * ld[..., None] * wi_e + L[..., None] * cross(omega_i, wi_e)
            + (L * t1d * t2d)[..., None] * cross(xv, e))
    qdd_b = _mv(G, a_A_b - bias)
    omd_i_b = qdd_b[..., 0, None] * xa + qdd_b[..., 1, None] * v + (t1d * t2d)[..., None] * xv
    # edot = omega_j x e = J_e xdot; eddot at xddot = 0
    J_e = -skew(e) @ J_wi
    edd_b = cross(omd_i_b, e) + cross(omega_i, wi_e)
    return Kinematics(
        x=x, xdot=xdot, R=R, E=E, T=T, omega=omega, J_w=J_w, Jdot_w_v=omd_b, c=c, J_Cp=J_Cp,
        Jdot_Cp_v=a_Cp_b, r=r, A=A, L=L, e=e, u=u, v=v, cos_t2=c2, x_axes=xa, G=G, J_A=J_A, H=H, qd=qd,
        J=J, Jdot_v=qdd_b[..., 2], J_tw=J_tw, omega_i=omega_i, J_wi=J_wi, Jdot_wi_v=omd_i_b, a_A_b=a_A_b,
        J_Cui=p.cylinder_com * J_e, Jdot_Cui_v=p.cylinder_com * edd_b,
        J_Cri=J_A - p.rod_com * J_e, Jdot_Cri_v=a_A_b - p.rod_com * edd_b,
    )
