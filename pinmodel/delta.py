"""The Delta-robot reference: the generic closed-loop solver on its description.

This module only names things (which links are the arms, the rods and the platform,
in the order of the explicit model's per-body terms) and assembles the named terms
from the generic builders of :mod:`pinmodel.terms`; all mechanics is in
:mod:`pinmodel.kinematics` and :mod:`pinmodel.dynamics`, unchanged.

Task coordinates x = P = (x, y, z), the platform centre in the base frame {B} (m);
every vector in {B}, SI.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pinmodel.dynamics import Dynamics
from pinmodel.kinematics import ClosedLoopState, solve_state
from pinmodel.model import ClosedLoopModel
from urdf.delta import ARM_NAMES, DeltaParams, make_delta_closure_spec, make_delta_urdf, rod_names

#: bodies of the per-body terms, in order: J_w over ANGULAR_BODIES, J_C over CENTROID_BODIES
ARM_LINKS = tuple(f"{a}_arm" for a in ARM_NAMES)
ROD_LINKS = tuple(r for i in range(len(ARM_NAMES)) for r in rod_names(i))
ANGULAR_BODIES = ARM_LINKS + ROD_LINKS
CENTROID_BODIES = ARM_LINKS + ROD_LINKS + ("platform",)


def per_body(s, kind: str, drift: bool) -> np.ndarray:
    """The reference's J_w (``kind="angular"``) or J_C (``"centroid"``) of every body, or their
    drifts, from a :class:`pinmodel.terms.StateTerms` (or its compiled view): (n_bodies, 3, ...)."""
    fn, bodies = ((s.angular_jacobian, ANGULAR_BODIES) if kind == "angular" else
                  (s.centroid_jacobian, CENTROID_BODIES))
    return np.array([fn(b)[1 if drift else 0] for b in bodies])


class DeltaReference:
    """Exact closed-loop reference of the Delta robot (Pinocchio), for the tests' independent
    routes: state solve, kinetic energy, constrained forward dynamics."""

    def __init__(self, params: DeltaParams):
        self.params = params
        self.model = ClosedLoopModel(make_delta_urdf(params), make_delta_closure_spec(params))
        self.dyn = Dynamics(self.model)

    def state(self, x, xdot=None, xddot=None, **kw) -> ClosedLoopState:
        """Closed-loop state at P = x (3,) with rates (WorkspaceError, AssemblyError, ...)."""
        return solve_state(self.model, x, xdot, xddot, **kw)

    def kinetic_energy(self, st: ClosedLoopState) -> float:
        """0.5 qdot^T M(q) qdot with the drives' armature, J."""
        return 0.5 * float(st.qdot @ self.dyn.mass_matrix(st.q) @ st.qdot)

    def potential_energy(self, st: ClosedLoopState) -> float:
        """-sum_b m_b g . c_b, J (zero at the base plane for g along -Z)."""
        return float(pin.computePotentialEnergy(self.model.model, self.model.data, st.q))

    def forward_dynamics(self, st: ClosedLoopState, tau) -> np.ndarray:
        """Task accelerations xddot (3,) under shoulder torques tau (N*m), by Pinocchio's
        constrained dynamics (``pinocchio.constraintDynamics``)."""
        qdd = self.dyn.forward(st, np.asarray(tau, float))
        return self.dyn.task_acceleration(st, qdd)
