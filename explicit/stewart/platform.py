"""Newton-Euler of the moving platform and the final assembly, shared by both variants.

The platform (mass m_p, centroid c = R c_p from P, inertia I_p about the centroid in
{P}) is loaded by the legs through the spherical joints, F_aj at A_j (force of leg j
on the platform), by gravity and by an external wrench (F_w, M_w) at P. Newton and
Euler about P, frame {B}:

    sum_j F_aj            = m (a_C - g) - F_w
    sum_j r_j x F_aj      = I_w alpha + omega x I_w omega + m c x (a_C - g) - M_w   (P1)

with I_w = R I_p R^T and a_C = a_P + alpha x c + omega x (omega x c). Written with the
task accelerations, the right-hand side is W = W_M xddot + W_v + W_g + W_ext (P2).
With F_aj = F_nut,j e_j - tau_j (tau_j the per-leg resultant of the leg model) and
J_tw rows [e_j, r_j x e_j]:

    J_tw^T F_nut = W + sum_j [tau_j; r_j x tau_j]                                   (P3)
    F = F_nut + M_s lddot                                                          (P4)

(P4): the drive's rotor turns at 2 pi ldot / lead, so its inertia appears on the leg
coordinate as M_s = (2 pi / lead)^2 I_rotor (rotor gyroscopics neglected, as in the
multibody reference's armature model). The task-space form follows by T^T (twist
to task rates): J^T F = T^T (P3 right-hand side) + M_s J^T lddot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from explicit.stewart.kinematics import Kinematics, cross, skew
from urdf.errors import InputShapeError
from urdf.stewart import StewartParams

__all__ = ["PlatformTerms", "as_wrench", "platform_terms", "solve_actuators"]


def as_wrench(wrench, n: int) -> np.ndarray:
    """(N, 6) [F_w (N), M_w (N*m)] at P in {B} from None, (6,) or (N, 6)."""
    if wrench is None:
        return np.zeros((n, 6))
    try:
        w = np.asarray(wrench, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputShapeError(f"wrench: not a numeric array ({exc})") from exc
    if w.shape == (6,):
        w = np.broadcast_to(w, (n, 6))
    if w.shape != (n, 6):
        raise InputShapeError(f"wrench: shape {w.shape} is neither (6,) nor (N, 6) = ({n}, 6); "
                              "layout [F_w (N), M_w (N*m)] at P, frame {B}")
    if not np.all(np.isfinite(w)):
        raise InputShapeError("wrench: entries must be finite")
    return w


@dataclass(frozen=True)
class PlatformTerms:
    """(P2) at N states: W_M (N, 6, 6), W_v, W_g, W_ext (N, 6); rows (force; moment about P)."""

    W_M: np.ndarray
    W_v: np.ndarray
    W_g: np.ndarray
    W_ext: np.ndarray


def platform_terms(p: StewartParams, k: Kinematics, wrench: np.ndarray) -> PlatformTerms:
    """The platform's Newton-Euler right-hand side (P1-P2), split by linearity."""
    m = p.m_platform
    g = p.g
    I_w = k.R @ p.inertia("I_platform") @ np.swapaxes(k.R, -1, -2)
    c_x = skew(k.c)
    W_M = np.concatenate([m * k.J_Cp, I_w @ k.J_w + m * c_x @ k.J_Cp], axis=-2)
    om = k.omega
    W_v = np.concatenate([m * k.Jdot_Cp_v,
                          np.einsum("nij,nj->ni", I_w, k.Jdot_w_v) + cross(om, np.einsum("nij,nj->ni", I_w, om))
                          + m * cross(k.c, k.Jdot_Cp_v)], axis=-1)
    W_g = np.concatenate([np.broadcast_to(-m * g, (k.n, 3)), -m * cross(k.c, g)], axis=-1)
    return PlatformTerms(W_M=W_M, W_v=W_v, W_g=W_g, W_ext=-wrench)


def solve_actuators(k: Kinematics, rhs: np.ndarray) -> np.ndarray:
    """F_nut (N, 6) from J_tw^T F_nut = rhs (P3)."""
    return np.linalg.solve(np.swapaxes(k.J_tw, -1, -2), rhs[..., None])[..., 0]


def to_task(k: Kinematics, wrench_like: np.ndarray) -> np.ndarray:
    """T^T applied to (N, 6) or (N, 6, 6) wrench-like arrays (twist -> task rates)."""
    Tt = np.swapaxes(k.T, -1, -2)
    return np.einsum("nij,nj->ni", Tt, wrench_like) if wrench_like.ndim == 2 else Tt @ wrench_like
