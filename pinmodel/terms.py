"""Generic reference terms of any closed-loop mechanism at one state.

A mechanism declares *which* bodies, joints and points its hand-derived model talks
about; these builders compute the matching exact quantities from the Pinocchio model
of :class:`~pinmodel.model.ClosedLoopModel`, so a mechanism needs no Pinocchio code
of its own. Everything is in the world (base) frame, SI, with respect to the task
coordinates x of the closure file (``nt`` of them): a velocity Jacobian ``J_X`` maps
xdot to the body quantity, and its drift ``Jdot_X_v`` is the body acceleration at
xddot = 0, i.e. Jdot xdot.

Per state, call :meth:`StateTerms.at` once; each builder then reads the shared
Pinocchio data (one forward-kinematics pass with (q, qdot, gamma), one inverse
dynamics solve and one reduced-terms evaluation at most, each computed on first use).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from pinmodel.dynamics import Dynamics, InverseDynamicsResult, ReducedTerms
from pinmodel.kinematics import ClosedLoopState
from pinmodel.model import LWA, ClosedLoopModel
from urdf.errors import DescriptionError


@dataclass
class StateTerms:
    """Lazily evaluated reference quantities of one closed-loop state.

    Attributes
    ----------
    m : the closed-loop model.   dyn : its :class:`Dynamics`.   st : the state.
    friction, wrench, gravity : inverse-dynamics options (as :meth:`Dynamics.inverse`).
    """

    m: ClosedLoopModel
    dyn: Dynamics
    st: ClosedLoopState
    friction: bool = False
    wrench: np.ndarray | None = None
    gravity: bool = True
    _kin: bool = field(default=False, repr=False)
    _inv: InverseDynamicsResult | None = field(default=None, repr=False)
    _red: ReducedTerms | None = field(default=None, repr=False)

    @classmethod
    def at(cls, dyn: Dynamics, st: ClosedLoopState, **options) -> StateTerms:
        return cls(dyn.m, dyn, st, **options)

    # ------------------------------------------------------------ shared passes
    def _kinematics(self) -> None:
        # velocity-level pass: qddot = gamma makes every frame acceleration a Jdot xdot term
        if not self._kin:
            m, st = self.m, self.st
            pin.computeJointJacobians(m.model, m.data, st.q)
            pin.forwardKinematics(m.model, m.data, st.q, st.qdot, st.gamma)
            pin.updateFramePlacements(m.model, m.data)
            self._kin = True

    def inverse(self) -> InverseDynamicsResult:
        """Actuator, closure and joint reaction forces (one solve per state)."""
        if self._inv is None:
            self._inv = self.dyn.inverse(self.st, friction=self.friction, wrench=self.wrench, gravity=self.gravity)
            self._kin = False  # inverse() leaves the data at (q, qdot, qddot)
        return self._inv

    def reduced(self) -> ReducedTerms:
        """M_red, h, g, M_CI, lambda, MCI (see :class:`ReducedTerms`)."""
        if self._red is None:
            self._red = self.dyn.reduced(self.st)
        return self._red

    # ------------------------------------------------------------ builders
    def actuator_jacobian(self) -> np.ndarray:
        """J: actuated joint rates = J xdot, (na, nt)."""
        return self.st.J

    def actuator_drift(self) -> np.ndarray:
        """Jdot xdot: actuated joint accelerations at xddot = 0, (na,)."""
        return self.st.gamma[self.m.act_v]

    def actuator_forces(self) -> np.ndarray:
        """Actuator forces/torques F (na,), N or N*m."""
        return self.inverse().F

    def _frame(self, table: dict, name: str, what: str) -> int:
        try:
            return table[name].frame_id
        except KeyError:
            raise DescriptionError(f"{what} {name!r} is not a link of the URDF (links: {sorted(table)})") from None

    def angular_jacobian(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """omega_link = J_w xdot: (3, nt) rad per unit of x, and Jdot_w xdot (3,), rad/s^2."""
        self._kinematics()
        m, st = self.m, self.st
        fid = self._frame(m.body_frames, link, "link")
        J = pin.getFrameJacobian(m.model, m.data, fid, LWA)[3:] @ st.G
        return J, pin.getFrameAcceleration(m.model, m.data, fid, LWA).angular.copy()

    def centroid_jacobian(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """v_C = J_C xdot of the link's centre of mass: (3, nt), and Jdot_C xdot (3,), m/s^2."""
        self._kinematics()
        m, st = self.m, self.st
        fid = self._frame(m.com_points, link, "link with an inertial")
        J = pin.getFrameJacobian(m.model, m.data, fid, LWA)[:3] @ st.G
        return J, pin.getFrameClassicalAcceleration(m.model, m.data, fid, LWA).linear.copy()

    def origin_jacobian(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """v_O = J_O xdot of the link frame's origin: (3, nt), and Jdot_O xdot (3,), m/s^2."""
        self._kinematics()
        m, st = self.m, self.st
        fid = self._frame(m.body_frames, link, "link")
        J = pin.getFrameJacobian(m.model, m.data, fid, LWA)[:3] @ st.G
        return J, pin.getFrameClassicalAcceleration(m.model, m.data, fid, LWA).linear.copy()

    def joint_reaction(self, joint: str) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and moment about the joint origin (N*m) the parent exerts on the
        child through ``joint``, world frame (closure forces, friction and wrench included)."""
        inv = self.inverse()
        if joint not in inv.joint_force:
            raise DescriptionError(f"joint {joint!r} is not a joint of the URDF (joints: {sorted(inv.joint_force)})")
        return inv.joint_force[joint], inv.joint_moment[joint]

    def closure_force(self, closure: str) -> np.ndarray:
        """Rows of the closure force on ``link1`` of closure ``closure`` (world frame, N / N*m)."""
        inv = self.inverse()
        k = self.dyn._cid.get(closure)
        if k is None:
            raise DescriptionError(f"closure {closure!r} is not in the closure file "
                                   f"(closures: {sorted(self.dyn._cid)})")
        return inv.lam[self.dyn._rows[k]].copy()


def batch_terms(dyn: Dynamics, states, builders: dict, **options) -> dict[str, np.ndarray]:
    """Evaluate ``builders`` (key -> callable(StateTerms) -> array) at every state.

    Returns key -> array of shape (N, *per-state shape).
    """
    out: dict[str, list] = {k: [] for k in builders}
    for st in states:
        s = StateTerms.at(dyn, st, **options)
        for key, fn in builders.items():
            out[key].append(np.asarray(fn(s), dtype=float))
    return {k: np.array(v) for k, v in out.items()}
