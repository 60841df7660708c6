"""The lumped-mass model of the Delta robot (Codourey's simplification, numpy only).

The model used for computed-torque control of Delta robots, after R. Codourey,
"Dynamic modeling of parallel robots for computed-torque control implementation",
Int. J. Robotics Research 17(12), 1998, 1325-1336: each forearm rod's mass is split
into two point masses, a fraction ``split`` (default 2/3) at its elbow and the rest
at the platform, and the rods' rotational inertia is neglected. The arms and the
platform are then rigid bodies of the exact model, with

    I_b = I_arm + I_motor + 2 split m_rod L_A^2         (arm i with its elbow masses)
    m_n = m_platform + 6 (1 - split) m_rod              (platform with the rod ends)
    J^T tau = (I_b J^T J + m_n I_3) xddot + I_b J^T (Jdot xdot)
              - J^T (m_arm arm_com + 2 split m_rod L_A) / L_A (t . g) - m_n g       (L1)

i.e. tau = I_b thetaddot + tau_G,b + J^-T m_n (xddot - g) (the form of Codourey's
paper, with thetaddot = J xddot + Jdot xdot). The kinematics are exact
(:mod:`explicit.delta.kinematics`); only the rods' dynamics are simplified. The elbow
masses sit at the rod pivots B_i -+ (w/2) u_i, which move like B_i (u_i is the
shoulder axis): their velocity is thetadot_i t_i and their height that of B_i.

Both simplifications are exact for a rod made of two point masses at its ends,
m_rod split at the elbow and m_rod (1 - split) at the platform: its centroid is at
(1 - split) L_B from the elbow and its moment about the normals is
m_rod split (1 - split) L_B^2, which the two lumped points carry by themselves (for
rigid distance L_B: 0.5 m1 |v1|^2 + 0.5 m2 |v2|^2 = 0.5 m |v_C|^2 + 0.5 (m1 m2 / m)
L_B^2 |edot|^2). For any other rod the model errs; ``docs/delta.md`` measures by how
much.
"""

from __future__ import annotations

import numpy as np

from explicit.coupling import joint_space_terms
from explicit.delta.exact import arm_terms, platform_terms, torques
from explicit.delta.kinematics import as_task_states, kinematics
from urdf.delta import DeltaParams
from urdf.errors import ParameterError

__all__ = ["DEFAULT_SPLIT", "evaluate_lumped", "lumped_parts"]

DEFAULT_SPLIT = 2.0 / 3.0  # fraction of each rod's mass lumped at the elbow (Codourey)


def check_split(split: float) -> float:
    """The split ratio as a float in [0, 1] (ParameterError naming the value and the range)."""
    if isinstance(split, bool) or not isinstance(split, (int, float)) or not 0.0 <= float(split) <= 1.0:
        raise ParameterError(f"split = {split!r}: the fraction of a rod's mass at the elbow must lie in [0, 1]")
    return float(split)


def lumped_parts(p: DeltaParams, k, split: float):
    """(M, h, g) of the arms with their elbow masses and of the platform with the rod ends (L1),
    as two triples (arms, platform)."""
    split = check_split(split)
    arms = arm_terms(p, k, p.I_arm + p.I_motor + 2 * split * p.m_rod * p.arm_length ** 2,
                     p.m_arm * p.arm_com + 2 * split * p.m_rod * p.arm_length)
    plat = platform_terms(p, k, p.m_platform + 6 * (1.0 - split) * p.m_rod)
    return arms, plat


def evaluate_lumped(p: DeltaParams, x, xdot, xddot, *, split: float = DEFAULT_SPLIT,
                    check_workspace: bool = True) -> dict[str, np.ndarray]:
    """The lumped model's terms at N states: J, Jdot_v (exact kinematics), M_red, h, g, tau,
    M_CI, lam, MCI (the same keys as :func:`explicit.delta.exact.evaluate_exact`; it has no
    rod bodies, hence no J_w, J_C)."""
    k = kinematics(p, x, xdot, check=check_workspace)
    xdd = as_task_states("xddot", xddot, k.n)
    arms, plat = lumped_parts(p, k, split)
    M_red, h, g = (arms[j] + plat[j] for j in range(3))
    M_CI, lam, MCI = joint_space_terms(k.J, M_red)
    return {"J": k.J, "Jdot_v": k.Jdot_v, "M_red": M_red, "h": h, "g": g, "tau": torques(k.J, M_red, h, g, xdd),
            "M_CI": M_CI, "lam": lam, "MCI": MCI}
