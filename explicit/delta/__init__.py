"""Explicit (hand-derived, numpy-only) models of the Delta robot.

``kinematics``: closed-form inverse kinematics, J, Jdot xdot, per-body maps (both variants).
``exact``: dynamics by virtual power with every body's inertia (:func:`evaluate_exact`).
``lumped``: Codourey's lumped-mass model (:func:`evaluate_lumped`).
"""

from explicit.delta.exact import evaluate_exact, kinetic_energy
from explicit.delta.kinematics import Kinematics, check_workspace, kinematics, workspace_mask, workspace_values
from explicit.delta.lumped import DEFAULT_SPLIT, evaluate_lumped

__all__ = ["DEFAULT_SPLIT", "Kinematics", "check_workspace", "evaluate_exact", "evaluate_lumped", "kinematics",
           "kinetic_energy", "workspace_mask", "workspace_values"]
