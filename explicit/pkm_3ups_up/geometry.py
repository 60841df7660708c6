"""Exact position maps of the 3UPS/UP manipulator, batched (numpy only).

Shared by every explicit variant (``published``, ``exact``). Frames as fixed in
``docs/mechanism.md`` section 2 [Guo2022 Eqs. 1-2]:

- {B-XYZ}: base frame, origin at the static-platform centre B. Every vector
  returned here is expressed in {B} unless stated otherwise; lengths in m,
  angles in rad.
- {A-uvw}: platform frame = UP universal-joint frame, R = Rx(alpha) Ry(beta),
  w = e4 = R e_z, r_A = l4 e4 (Eq. 2).
- {B_i-u_i v_i w_i}: joint frame of UPS leg i (shared by cylinder block and rod),
  R_i = Rz(psi_i) Rx(theta1_i) Ry(theta2_i), w_i = e_i.

Batching: a state array has shape (N, 3) (N states, one row each). Per-leg
arrays carry the leg index in axis 1: ``a[:, i]`` is a_(i+1) of every state.

The public functions of this module are a stable API (``explicit.pkm_3ups_up.exact`` uses
them): :func:`as_states`, :func:`skew`, :func:`rot_x`, :func:`rot_y`,
:func:`rot_z`, :func:`pose`, :func:`workspace_values`, :func:`check_workspace`,
and the dataclass :class:`Pose`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from urdf.errors import SingularPoseError, WorkspaceError
from urdf.pkm_3ups_up.params import MechanismParams
from urdf.states import as_batch
from urdf.workspace import outside, within

__all__ = [
    "LEG_NAMES",
    "Pose",
    "as_states",
    "check_workspace",
    "pose",
    "rot_x",
    "rot_y",
    "rot_z",
    "skew",
    "workspace_values",
]

LEG_NAMES = ("L1", "L2", "L3")
_TINY_LENGTH = 1e-9  # m; a leg or UP length below this is a degenerate (singular) pose


def as_states(name: str, x, n: int | None = None) -> np.ndarray:
    """Validate a batch of 3-vectors: return ``x`` as a float array of shape (N, 3).

    Raises :class:`InputShapeError` naming ``name`` if the shape is not (N, 3) with
    N >= 1 (a single state must be passed as shape (1, 3)), if ``n`` is given and
    N != n, or if any entry is not finite (:func:`urdf.states.as_batch`).
    """
    return as_batch(name, x, 3, n)


def skew(v: np.ndarray) -> np.ndarray:
    """Skew matrix x_cross of vectors ``v`` (..., 3) -> (..., 3, 3), x_cross y = x X y."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _rot(angle: np.ndarray, axis: int) -> np.ndarray:
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    j, k = [(1, 2), (2, 0), (0, 1)][axis]
    out = np.zeros(angle.shape + (3, 3))
    out[..., axis, axis] = 1.0
    out[..., j, j], out[..., j, k] = c, -s
    out[..., k, j], out[..., k, k] = s, c
    return out


def rot_x(angle) -> np.ndarray:
    """Rotation matrices about x, angle (...) rad -> (..., 3, 3)."""
    return _rot(angle, 0)


def rot_y(angle) -> np.ndarray:
    """Rotation matrices about y, angle (...) rad -> (..., 3, 3)."""
    return _rot(angle, 1)


def rot_z(angle) -> np.ndarray:
    """Rotation matrices about z, angle (...) rad -> (..., 3, 3)."""
    return _rot(angle, 2)


@dataclass(frozen=True)
class Pose:
    """Exact closed-loop position of N poses; all vectors in {B}, lengths m, angles rad.

    Fields (leg index i = 0, 1, 2 for L1..L3 in axis 1 where present):

    - ``r_A`` (N, 3): platform centre A.
    - ``R`` (N, 3, 3): platform orientation {A-uvw} in {B}, Rx(alpha) Ry(beta).
    - ``alpha``, ``beta`` (N,): UP universal-joint angles (about X, then about v).
    - ``l4`` (N,): UP leg length |r_A|; ``e4`` (N, 3): its unit axis = platform normal w.
    - ``a`` (N, 3, 3): a_i = R a0i, platform joint points relative to A (Eq. 2).
    - ``A_pts`` (N, 3, 3): spherical-joint centres A_i = r_A + a_i.
    - ``b`` (3, 3): universal-joint centres b_i (Eq. 1), same for every state.
    - ``L`` (N, 3): UPS leg lengths l_i; ``e`` (N, 3, 3): unit leg axes e_i, with
      l_i e_i = r_A + a_i - b_i (Eq. 2).
    - ``R_leg`` (N, 3, 3, 3): leg joint frames R_i = Rz(psi_i) Rx(theta1_i) Ry(theta2_i),
      third column = e_i.
    - ``theta1``, ``theta2`` (N, 3): UPS universal-joint angles (far axis x_i, near axis v_i).
    - ``c_rod`` (N, 3, 3): rod centroids b_i + (l_i - l_r1) e_i.
    - ``c_cyl`` (N, 3, 3): cylinder-block centroids b_i + l_u2 e_i.
    - ``c_up`` (N, 3): UP-leg centroid r_A - (l_m + l_c1) e4.
    """

    r_A: np.ndarray
    R: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    l4: np.ndarray
    e4: np.ndarray
    a: np.ndarray
    A_pts: np.ndarray
    b: np.ndarray
    L: np.ndarray
    e: np.ndarray
    R_leg: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    c_rod: np.ndarray
    c_cyl: np.ndarray
    c_up: np.ndarray

    @property
    def n(self) -> int:
        """Number of states N."""
        return self.r_A.shape[0]


def pose(params: MechanismParams, r_A, *, check_workspace: bool = True) -> Pose:
    """Inverse position map r_A (N, 3) in {B}, m -> :class:`Pose`.

    Platform orientation (docs/mechanism.md section 2): l4 = |r_A|, e4 = r_A / l4,
    beta = asin(e4.x), alpha = atan2(-e4.y, e4.z), R = Rx(alpha) Ry(beta).
    Legs (Eq. 2): a_i = R a0i, l_i e_i = r_A + a_i - b_i. Leg angles from
    Rz(psi_i)^T e_i = (sin t2, -sin t1 cos t2, cos t1 cos t2).

    Raises :class:`InputShapeError` on a bad shape or non-finite entry,
    :class:`SingularPoseError` if r_A or a leg vector has (near) zero length, and,
    with ``check_workspace`` (default), :class:`WorkspaceError` when a limit of
    Eq. (34) is violated (see :func:`check_workspace`).
    """
    r_A = as_states("r_A", r_A)
    p = params
    l4 = np.linalg.norm(r_A, axis=1)
    if np.any(l4 < _TINY_LENGTH):
        k = int(np.argmin(l4))
        raise SingularPoseError(
            f"r_A[{k}] = {r_A[k].tolist()} m: |r_A| = {l4[k]:.3g} m, the UP leg axis is undefined "
            "(need |r_A| > 0)"
        )
    e4 = r_A / l4[:, None]
    beta = np.arcsin(np.clip(e4[:, 0], -1.0, 1.0))
    alpha = np.arctan2(-e4[:, 1], e4[:, 2])
    R = rot_x(alpha) @ rot_y(beta)
    a = np.einsum("njk,ik->nij", R, p.a0_points)  # a[n, i] = R_n a0i
    A_pts = r_A[:, None, :] + a
    b = p.b_points
    d = A_pts - b[None, :, :]
    L = np.linalg.norm(d, axis=2)
    if np.any(L < _TINY_LENGTH):
        k, i = np.unravel_index(int(np.argmin(L)), L.shape)
        raise SingularPoseError(
            f"state {k}: leg {LEG_NAMES[i]} has length {L[k, i]:.3g} m, its axis is undefined"
        )
    e = d / L[:, :, None]
    Rz = rot_z(p.psi)  # (3, 3, 3)
    e_loc = np.einsum("ikj,nik->nij", Rz, e)  # Rz(psi_i)^T e_i
    theta2 = np.arcsin(np.clip(e_loc[..., 0], -1.0, 1.0))
    theta1 = np.arctan2(-e_loc[..., 1], e_loc[..., 2])
    R_leg = Rz[None] @ rot_x(theta1) @ rot_y(theta2)
    c_rod = b[None] + (L - p.l_r1)[..., None] * e
    c_cyl = b[None] + p.l_u2 * e
    c_up = r_A - p.l_c2_offset * e4
    out = Pose(r_A=r_A, R=R, alpha=alpha, beta=beta, l4=l4, e4=e4, a=a, A_pts=A_pts, b=b,
               L=L, e=e, R_leg=R_leg, theta1=theta1, theta2=theta2, c_rod=c_rod,
               c_cyl=c_cyl, c_up=c_up)
    if check_workspace:
        globals()["check_workspace"](p, out)
    return out


def workspace_values(params: MechanismParams, ps: Pose) -> dict[str, np.ndarray]:
    """The quantities limited by Eq. (34), each (N, 3) (leg in axis 1).

    ``"stroke"``: l_i, m; ``"alpha_A"``: spherical-joint angle, the angle between e_i
    and the platform normal w = e4, rad; ``"beta_B"``: universal-joint angle, the
    angle between e_i and the base normal Z, rad.
    """
    cos_a = np.clip(np.einsum("nij,nj->ni", ps.e, ps.e4), -1.0, 1.0)
    cos_b = np.clip(ps.e[..., 2], -1.0, 1.0)
    return {"stroke": ps.L, "alpha_A": np.arccos(cos_a), "beta_B": np.arccos(cos_b)}


def _limits(p: MechanismParams):
    return (
        ("stroke", "stroke l_i [m]", (p.l_min, p.l_max)),
        ("alpha_A", "spherical-joint angle alpha_A [rad]", (0.0, p.alpha_A_max)),
        ("beta_B", "universal-joint angle beta_B [rad]", (0.0, p.beta_B_max)),
    )


def workspace_mask(params: MechanismParams, ps: Pose) -> np.ndarray:
    """(N,) bool: state satisfies every limit of Eq. (34) (the rule of :func:`check_workspace`)."""
    vals = workspace_values(params, ps)
    ok = np.ones(ps.n, bool)
    for key, _, (lo, hi) in _limits(params):
        ok &= np.all(within(vals[key], lo, hi), axis=1)
    return ok


def check_workspace(params: MechanismParams, ps: Pose) -> None:
    """Raise :class:`WorkspaceError` at the first state and leg violating Eq. (34).

    Limits: l_min <= l_i <= l_max (``"stroke l_i"``, m); spherical-joint angle
    <= alpha_A_max (``"spherical-joint angle alpha_A"``, rad); universal-joint
    angle <= beta_B_max (``"universal-joint angle beta_B"``, rad); inclusive, with
    the tolerance of :func:`urdf.workspace.within` that the reference applies too. The error's
    ``element`` is the leg name ("L1".."L3"); ``state_index`` the offending state.
    """
    vals = workspace_values(params, ps)
    for key, label, (lo, hi) in _limits(params):
        v = vals[key]
        bad = outside(v, lo, hi)
        if np.any(bad):
            k, i = (int(x) for x in np.argwhere(bad)[0])
            err = WorkspaceError(LEG_NAMES[i], label, v[k, i], (lo, hi))
            err.state_index = k
            err.args = (f"{err.args[0]} (state {k} of {ps.n}, r_A = {ps.r_A[k].tolist()} m)",)
            raise err
