"""Explicit (hand-derived, numpy-only) models of the 6-UPS Gough-Stewart platform.

``kinematics``: closed-form position, velocity and acceleration maps (both variants).
``platform``: Newton-Euler of the platform and the actuator solve (both variants).
``exact``: full Newton-Euler with leg inertia (:func:`evaluate_exact`).
``massless_legs``: the controllers' simplification (:func:`evaluate_massless_legs`).
``terms``: the named outputs (:data:`TERMS`, :class:`StewartTerms`).
"""

from explicit.stewart.exact import evaluate_exact
from explicit.stewart.kinematics import Kinematics, check_workspace, kinematics, workspace_values
from explicit.stewart.massless_legs import evaluate_massless_legs
from explicit.stewart.terms import TERM_KEYS, TERMS, StewartTerms, Term

__all__ = ["TERMS", "TERM_KEYS", "Kinematics", "StewartTerms", "Term", "check_workspace", "evaluate_exact",
           "evaluate_massless_legs", "kinematics", "workspace_values"]
