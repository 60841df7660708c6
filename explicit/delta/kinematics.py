"""Closed-form kinematics of the Delta robot, batched (numpy only).

Shared by both explicit variants (``exact``, ``lumped``): they differ only in the
dynamics. Conventions (``docs/delta.md``): {B} is the base frame (origin at the
centre of the shoulder circle, Z up), every vector is in {B}, SI units. Task
coordinates x = P = (x, y, z), the platform centre (it only translates). Arm i:
e_ri radial, u_i tangential (its shoulder axis), A_i = R e_ri; its angle theta_i > 0
turns the elbow down.

Inverse kinematics (K1). With C_i = P + r e_ri and q_i = C_i - A_i, the elbow
B_i = A_i + L_A (cos theta_i e_ri - sin theta_i Z) satisfies |C_i - B_i| = L_B, i.e.

    qx cos theta - qz sin theta = K,   K = (|q|^2 + L_A^2 - L_B^2) / (2 L_A),
    theta_i = -atan2(qz, qx) - acos(K / rho),   rho = hypot(qx, qz),           (K1)

(qx = q . e_ri, qz = q . Z), the "elbow out" branch (the other sign folds the arm
inward, through the forearm). Both rods of a forearm have the axis e_i = d_i / L_B,
d_i = C_i - B_i.

Velocities (K2). With t_i = dB_i/dtheta_i = u_i x (B_i - A_i) = -L_A (sin theta e_ri
+ cos theta Z), the closure d_i . (v_P - thetadot_i t_i) = 0 gives

    thetadot_i = J_i xdot,   J_i = d_i^T / (d_i . t_i)                          (K2)

and, differentiated once more, at xddot = 0 (dt_i/dt = -thetadot_i (B_i - A_i)):

    (Jdot xdot)_i = (|ddot_i|^2 + thetadot_i^2 d_i . (B_i - A_i)) / (d_i . t_i),  (K3)

ddot_i = xdot - thetadot_i t_i. Bodies (K4): arm i turns at omega = thetadot_i u_i, its
centroid at a_c = arm_com along B_i - A_i; rod (both of arm i, identical) with
edot = ddot / L_B, centroid velocity v_E + c_r edot (v_E = thetadot t_i at the elbow
pivot, c_r = rod_com), and angular velocity

    omega_rod = e x edot + s e,   s = (u . e) ((u x e) . edot) / (1 - (u . e)^2)    (K5)

the spin s imposed by the elbow's universal joint (first axis along u_i, the second
normal to u_i and to the rod: omega_rod lies in their span), and its drift

    omegadot_rod = e x eddot + sdot e + s edot,
    sdot = (u . edot) (1 + p^2) / (1 - p^2)^2 ((u x e) . edot) + p / (1 - p^2) (u x e) . eddot,
    p = u . e.                                                                    (K6)

Batching: state arrays (N, 3); per-arm arrays carry the arm in axis 1; Jacobians
have the 3 task-rate columns last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from urdf.delta import ARM_NAMES, DeltaParams
from urdf.errors import SingularPoseError, WorkspaceError
from urdf.states import as_batch
from urdf.workspace import LIMIT_TOL, cond1_of, cone_cos_min, is_singular

__all__ = ["Kinematics", "as_task_states", "check_workspace", "kinematics", "workspace_values"]

TASK_COORDS = "(x, y, z)"
_Z = np.array([0.0, 0.0, 1.0])


def as_task_states(name: str, x, n: int | None = None) -> np.ndarray:
    """Validate a batch of task vectors: (N, 3) floats (InputShapeError naming ``name``)."""
    return as_batch(name, x, 3, n, TASK_COORDS)


def _dot(a, b):
    return np.einsum("...k,...k->...", a, b)


def _outer(a, b):
    return a[..., :, None] * b[..., None, :]


def _skew(v):
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _mv(A, x):
    return np.einsum("...ij,...j->...i", A, x)


@dataclass(frozen=True)
class Kinematics:
    """Exact kinematics at N states, {B}, SI; drifts at xddot = 0.

    ``x, xdot`` (N, 3); per arm (axis 1): ``theta``, ``thetadot`` (N, 3); ``B`` elbows,
    ``BA`` = B - A, ``t`` dB/dtheta, ``d`` = C - B, ``e`` rod axes, ``normal`` arm
    normals n_i (N, 3, 3); ``J`` (N, 3, 3); ``Jdot_v`` (N, 3); ``J_e`` (N, 3, 3, 3)
    edot = J_e xdot; ``eddot_v`` (N, 3, 3); arm bodies ``J_w_arm``, ``J_C_arm``
    (N, 3, 3, 3) and drifts (N, 3, 3); rod bodies (one per arm: both rods share them)
    ``J_w_rod``, ``J_C_rod``, ``J_perp`` (omega_rod without its spin) and drifts.
    """

    x: np.ndarray
    xdot: np.ndarray
    theta: np.ndarray
    thetadot: np.ndarray
    B: np.ndarray
    BA: np.ndarray
    t: np.ndarray
    d: np.ndarray
    e: np.ndarray
    normal: np.ndarray
    J: np.ndarray
    Jdot_v: np.ndarray
    J_e: np.ndarray
    eddot_v: np.ndarray
    J_w_arm: np.ndarray
    Jdot_w_arm_v: np.ndarray
    J_C_arm: np.ndarray
    Jdot_C_arm_v: np.ndarray
    J_w_rod: np.ndarray
    Jdot_w_rod_v: np.ndarray
    J_perp: np.ndarray
    Jdot_perp_v: np.ndarray
    J_C_rod: np.ndarray
    Jdot_C_rod_v: np.ndarray

    @property
    def n(self) -> int:
        return self.x.shape[0]


def _arm_angles(p: DeltaParams, x: np.ndarray):
    """theta (N, 3) by (K1), and rho - |K| (N, 3) (< 0: out of reach), q (N, 3, 3)."""
    q = x[:, None, :] + p.platform_radius * p.radial - p.shoulders
    qx, qz = _dot(q, p.radial), q[..., 2]
    rho = np.hypot(qx, qz)
    K = (_dot(q, q) + p.arm_length ** 2 - p.forearm_length ** 2) / (2.0 * p.arm_length)
    with np.errstate(invalid="ignore"):
        theta = -np.arctan2(qz, qx) - np.arccos(np.clip(K / rho, -1.0, 1.0))
    return theta, rho - np.abs(K), q


def _elbows(p: DeltaParams, theta: np.ndarray):
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    BA = p.arm_length * (c * p.radial - s * _Z)
    t = -p.arm_length * (s * p.radial + c * _Z)
    normal = -(s * p.radial + c * _Z)  # -z of the arm frame Rz(phi) Ry(theta): the elbow seat axis
    return BA, t, normal


def workspace_values(p: DeltaParams, x) -> dict[str, np.ndarray]:
    """Arm angles (N, 3) rad, elbow and platform cone angles (N, 3) rad (both rods of an arm
    share them), and the reach margin rho - |K| (N, 3) m (< 0: the arm cannot reach)."""
    x = as_task_states("x", x)
    theta, reach, q = _arm_angles(p, x)
    BA, _, normal = _elbows(p, theta)
    e = (q - BA) / p.forearm_length
    return {"theta": theta, "reach": reach,
            "elbow": np.arccos(np.clip(_dot(e, normal), -1, 1)), "platform": np.arccos(np.clip(-e[..., 2], -1, 1))}


def workspace_mask(p: DeltaParams, x) -> np.ndarray:
    """(N,) True where every limit of the workspace rule (:mod:`urdf.workspace`) holds and J is
    regular: the reference's test, in closed form."""
    x = as_task_states("x", x)
    w = workspace_values(p, x)
    ok = np.all(w["reach"] >= 0, axis=1)
    ok &= np.all((w["theta"] >= p.theta_min - LIMIT_TOL) & (w["theta"] <= p.theta_max + LIMIT_TOL), axis=1)
    for key, lim in (("elbow", p.elbow_cone_max), ("platform", p.platform_cone_max)):
        ok &= np.all(np.cos(w[key]) >= cone_cos_min(lim), axis=1)
    if ok.any():
        J = _jacobian(p, x[ok], w["theta"][ok])
        ok[np.flatnonzero(ok)] = ~is_singular(cond1_of(J))
    return ok


def _jacobian(p, x, theta):
    BA, t, _ = _elbows(p, theta)
    d = x[:, None, :] + p.platform_radius * p.radial - p.shoulders - BA
    return d / _dot(d, t)[..., None]


def check_workspace(p: DeltaParams, x) -> None:
    """Raise :class:`WorkspaceError` (naming the arm, the value and the range) for the first
    state outside the reach, the arm-angle limits or a ball-joint cone."""
    x = as_task_states("x", x)
    w = workspace_values(p, x)
    bad = np.argwhere(w["reach"] < 0)
    if len(bad):
        k, i = bad[0]
        raise WorkspaceError(f"state {k}: arm {ARM_NAMES[i]}", "reach margin rho - |K| (m)", w["reach"][k, i],
                             (0.0, np.inf))
    tests = (("theta", "arm angle (rad)", p.theta_min, p.theta_max),
             ("elbow", "elbow ball-joint cone (rad)", 0.0, p.elbow_cone_max),
             ("platform", "platform ball-joint cone (rad)", 0.0, p.platform_cone_max))
    for key, what, lo, hi in tests:
        bad = np.argwhere((w[key] < lo - LIMIT_TOL) | (w[key] > hi + LIMIT_TOL))
        if len(bad):
            k, i = bad[0]
            raise WorkspaceError(f"state {k}: arm {ARM_NAMES[i]}", what, w[key][k, i], (lo, hi))


def kinematics(p: DeltaParams, x, xdot, *, check: bool = True) -> Kinematics:
    """Every kinematic term at N states (see the module docstring, Eqs. K1-K6).

    Raises InputShapeError, WorkspaceError (``check``), SingularPoseError (J singular by
    the rule of :mod:`urdf.workspace`, or a rod along its shoulder axis).
    """
    x = as_task_states("x", x)
    n = x.shape[0]
    xdot = as_task_states("xdot", xdot, n)
    if check:
        check_workspace(p, x)
    theta, _, q = _arm_angles(p, x)
    BA, t, normal = _elbows(p, theta)
    d = q - BA
    LB = p.forearm_length
    e = d / LB
    dt = _dot(d, t)
    J = d / dt[..., None]                                       # (K2), rows J_i
    cond = cond1_of(J)
    if np.any(is_singular(cond)):
        k = int(np.flatnonzero(is_singular(cond))[0])
        raise SingularPoseError(f"state {k}: actuator Jacobian J has condition number {cond[k]:.3g} "
                                f"(singular at 1e9 and above); x = {x[k].tolist()} m")
    thd = _mv(J, xdot)
    ddot = xdot[:, None, :] - thd[..., None] * t
    Jdot_v = (_dot(ddot, ddot) + thd ** 2 * _dot(d, BA)) / dt    # (K3)
    eye = np.broadcast_to(np.eye(3), (n, 3, 3, 3))
    tJ = _outer(t, J)                                            # (N, arm, 3, 3): v_E = t J xdot
    J_e = (eye - tJ) / LB
    a_E = Jdot_v[..., None] * t - (thd ** 2)[..., None] * BA     # elbow acceleration at xddot = 0
    eddot = -a_E / LB
    edot = ddot / LB
    u = np.broadcast_to(p.tangent, (n, 3, 3))
    # arms (K4)
    mu_a = p.arm_com / p.arm_length
    J_w_arm = _outer(u, J)
    Jdot_w_arm = Jdot_v[..., None] * u
    # rods (K4-K6)
    ex = _skew(e)
    J_perp = ex @ J_e
    Jdot_perp = np.cross(e, eddot)
    pe = _dot(u, e)
    uxe = np.cross(u, e)
    k_s = pe / (1.0 - pe ** 2)
    if np.any(1.0 - pe ** 2 < 1e-12):
        raise SingularPoseError("a rod lies along its shoulder axis: gimbal lock of its elbow universal joint")
    row = np.einsum("nak,nakj->naj", uxe, J_e)                 # (u x e)^T J_e
    J_w_rod = J_perp + _outer(e, k_s[..., None] * row)
    s = k_s * _dot(uxe, edot)
    pdot = _dot(u, edot)
    sdot = pdot * (1 + pe ** 2) / (1 - pe ** 2) ** 2 * _dot(uxe, edot) + k_s * _dot(uxe, eddot)
    Jdot_w_rod = Jdot_perp + sdot[..., None] * e + s[..., None] * edot
    mu_r = p.rod_com / LB
    J_C_rod = mu_r * eye + (1.0 - mu_r) * tJ
    return Kinematics(
        x=x, xdot=xdot, theta=theta, thetadot=thd, B=p.shoulders + BA, BA=BA, t=t, d=d, e=e, normal=normal,
        J=J, Jdot_v=Jdot_v, J_e=J_e, eddot_v=eddot, J_w_arm=J_w_arm, Jdot_w_arm_v=Jdot_w_arm,
        J_C_arm=mu_a * tJ, Jdot_C_arm_v=mu_a * a_E, J_w_rod=J_w_rod, Jdot_w_rod_v=Jdot_w_rod,
        J_perp=J_perp, Jdot_perp_v=Jdot_perp, J_C_rod=J_C_rod, Jdot_C_rod_v=(1.0 - mu_r) * a_E,
    )
