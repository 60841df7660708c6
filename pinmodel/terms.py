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


class CompiledTerms:
    """The :class:`StateTerms` builders at N states from one run of the compiled core.

    The core evaluates every state once with every link's angular rows, centroid and
    origin points and the reduced terms (:class:`pinmodel.compiled.CompiledModel`);
    :meth:`at` then gives a per-state view with the builder API of :class:`StateTerms`
    (``actuator_jacobian``, ``angular_jacobian``, ``centroid_jacobian``,
    ``origin_jacobian``, ``joint_reaction``, ``closure_force``, ``inverse()``,
    ``reduced()``, ``st``), so a mechanism's declared ``ref`` builders run unchanged on
    either backend. Same frames, units and signs as :class:`StateTerms`. ``idle``: the
    last ``idle`` coordinates are idle DOFs (:meth:`pinmodel.compiled.CompiledModel.evaluate`;
    the states' ``xddot`` then holds the idle accelerations of the dynamics).
    """

    def __init__(self, dyn: Dynamics, x, xdot, xddot, *, friction: bool = False, wrench=None,
                 gravity: bool = True, core=None, idle: int = 0, check: bool = True):
        from pinmodel.compiled import compiled_of

        m = dyn.m
        self.m, self.dyn = m, dyn
        links = [m.body_frames[b].frame_id for b in sorted(m.body_frames)]
        points = [m.com_points[c].frame_id for c in sorted(m.com_points)] + links  # centroids, link origins
        self.angular = {fid: k for k, fid in enumerate(links)}  # frame id -> index of the outputs
        self.point = {fid: k for k, fid in enumerate(points)}
        core = core if core is not None else compiled_of(dyn, m, dyn)
        self.batch = core.evaluate(x, xdot, xddot, friction=friction, wrench=wrench, gravity=gravity,
                                   angular_frames=links, point_frames=points, idle=idle, check=check)
        self.n = self.batch.n
        self.x, self.xdot, self.xddot = (np.asarray(v, dtype=float).reshape(self.n, -1) for v in (x, xdot, xddot))
        if idle:  # the idle accelerations are the dynamics' (CompiledModel.evaluate)
            self.xddot = self.batch["xddot"]

    def at(self, k: int) -> _CompiledState:
        return _CompiledState(self, k)


class _CompiledState(StateTerms):
    """One state of :class:`CompiledTerms`: :class:`StateTerms` whose shared passes read
    the compiled core's outputs instead of running Pinocchio."""

    def __init__(self, terms: CompiledTerms, k: int):
        V = terms.batch.values
        st = ClosedLoopState(x=terms.x[k], xdot=terms.xdot[k], xddot=terms.xddot[k], q=V["q"][k],
                             qdot=V["qdot"][k], qddot=V["qddot"][k], G=V["G"][k], gamma=V["gamma"][k],
                             J=V["J"][k], closure_residual=float(V["closure_residual"][k]),
                             cond_K=float(V["cond_K"][k]))
        object.__setattr__(st, "_act_v", terms.m.act_v)
        super().__init__(terms.m, terms.dyn, st)
        self._terms, self._k, self._V = terms, k, V

    def inverse(self) -> InverseDynamicsResult:
        if self._inv is None:
            V, k, names = self._V, self._k, self.m.joint_names
            self._inv = InverseDynamicsResult(
                F=V["F"][k], lam=V["lam"][k], tau_f=V["tau_f"][k],
                joint_force={names[j + 1]: V["joint_force"][k, j] for j in range(len(names) - 1)},
                joint_moment={names[j + 1]: V["joint_moment"][k, j] for j in range(len(names) - 1)},
                friction_iterations=int(V["friction_iterations"][k]),
                friction_change=float(V["friction_change"][k]))
        return self._inv

    def reduced(self) -> ReducedTerms:
        if self._red is None:
            V, k = self._V, self._k
            self._red = ReducedTerms(J=V["J"][k], G=V["G"][k], M_red=V["M_red"][k], h=V["h"][k], g=V["g"][k],
                                     M_CI=V["M_CI"][k], lam=V["lam_ci"][k], MCI=V["MCI"][k])
        return self._red

    def angular_jacobian(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        i = self._terms.angular[self._frame(self.m.body_frames, link, "link")]
        return self._V["angular_J"][self._k, i], self._V["angular_acc"][self._k, i]

    def centroid_jacobian(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        i = self._terms.point[self._frame(self.m.com_points, link, "link with an inertial")]
        return self._V["point_J"][self._k, i], self._V["point_acc"][self._k, i]

    def origin_jacobian(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        i = self._terms.point[self._frame(self.m.body_frames, link, "link")]
        return self._V["point_J"][self._k, i], self._V["point_acc"][self._k, i]
