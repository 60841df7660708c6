"""The reference: open tree (URDF) + loop-closure constraint dynamics in Pinocchio.

:class:`ClosedLoopModel`, :mod:`pinmodel.kinematics` and :mod:`pinmodel.dynamics`
are generic (any URDF + closure file); :class:`ReferenceModel` names the parts of
the 3UPS/UP manipulator.
"""

from pinmodel.dynamics import (
    Dynamics,
    FrictionDivergedError,
    FrictionOptions,
    InverseDynamicsResult,
    ReducedTerms,
    coupling_index,
)
from pinmodel.kinematics import ClosedLoopState, check_limits, solve_position, solve_state
from pinmodel.model import ClosedLoopModel
from pinmodel.pkm_3ups_up import LEGS, PkmInverseResult, PkmKinematics, ReferenceModel

__all__ = [
    "LEGS", "ClosedLoopModel", "ClosedLoopState", "Dynamics", "FrictionDivergedError", "FrictionOptions",
    "InverseDynamicsResult", "PkmInverseResult", "PkmKinematics", "ReducedTerms", "ReferenceModel",
    "check_limits", "coupling_index", "solve_position", "solve_state",
]
