"""Idle DOFs: motions that move no motor and carry no load, with their own dynamics.

Rods between two ball joints spin about their axis, frame spheres turn in their sockets:
the mobility exceeds the number of motors. The driving forces F do not depend on the
idle angles, but they do on the idle *rates*, through gyroscopic terms, and on the idle
accelerations, which are not free: they follow from the dynamics with no generalised
force along the idle DOFs. Taking them as zero or as a minimum-norm choice puts F off.

:class:`pinmodel.redundancy.RedundantModel` adds one joint per idle DOF (``idle_joints``)
to the coordinates and the "actuated" joints of its model, so that the model's task
vector is ``[x; s]`` (s: the idle joints' coordinates) and its force vector
``[F; F_s]``. Here ``F_s = 0`` is imposed: with the model's reduced terms (Eq. of
:class:`pinmodel.dynamics.ReducedTerms`),

    J^T [F; F_s] = M_red [xddot; sddot] + h + g
    =>  [F; F_s] = J^-T M_red [xddot; sddot] + J^-T (h + g),

linear in sddot, so ``sddot`` solves ``B_ss sddot = -F_s(sddot = 0)`` with ``B = J^-T
M_red``. State: the idle positions (default: the assembled home's) and rates (default
0) are inputs, the idle accelerations outputs. Friction is not modelled on idle DOFs.

The compiled core solves the same equations in its per-state loop
(:meth:`pinmodel.compiled.CompiledModel.evaluate` with ``idle``). :func:`task_state` maps
states of a task point onto the model's joint coordinates when the point's position is
the description's coordinates.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pinmodel.dynamics import Dynamics, InverseDynamicsResult
from pinmodel.kinematics import ClosedLoopState, _as_vec, solve_state
from pinmodel.redundancy import RedundantModel


@dataclass(frozen=True)
class IdleSolution:
    """One state of a description with idle DOFs.

    Attributes
    ----------
    state : the model's state, task vector [x; s] (coordinates then idle joints).
    F : (na,) driving forces of the description's actuated joints.
    idle_accel : (ni,) accelerations of the idle joints (from the dynamics).
    inverse : the model's inverse dynamics at ``state`` (its F[na:] is the idle
        generalised force, zero to rounding).
    M_CI : (na, na) the actuators' inertia with the idle DOFs free: dF/dxddot =
        B_xx - B_xs B_ss^+ B_sx with B = J^-T M_red of the model (the Schur complement
        that eliminates the idle accelerations), kg or kg*m^2.
    """

    state: ClosedLoopState
    F: np.ndarray
    idle_accel: np.ndarray
    inverse: InverseDynamicsResult
    M_CI: np.ndarray


def solve_idle(rm: RedundantModel, x, xdot=None, xddot=None, *, idle_positions=None, idle_rates=None,
               gravity: bool = True, dyn: Dynamics | None = None,
               previous: IdleSolution | None = None, check: bool = True) -> IdleSolution:
    """Closed-loop state and driving forces with the idle accelerations from the dynamics.

    Parameters
    ----------
    x, xdot, xddot : (na,) the description's coordinates and their rates (SI).
    idle_positions : (ni,) idle joint coordinates (default: the assembled home).
    idle_rates : (ni,) idle joint rates (default 0).
    previous : a nearby solution (a path, a continuation): Newton starts from it.
    check : the limit checks of :func:`pinmodel.kinematics.check_limits` at the solution.
    """
    m = rm.model
    na, ni = rm.na, len(rm.idle_joints)
    dyn = dyn or Dynamics(m)
    x, xdot, xddot = _as_vec("x", x, na, required=True), _as_vec("xdot", xdot, na), _as_vec("xddot", xddot, na)
    s = (np.array([rm.spec.home[j] for j in rm.idle_joints]) if idle_positions is None
         else _as_vec("idle_positions", idle_positions, ni))
    sd = _as_vec("idle_rates", idle_rates, ni)
    st0 = solve_state(m, np.concatenate([x, s]), np.concatenate([xdot, sd]), np.concatenate([xddot, np.zeros(ni)]),
                      previous=None if previous is None else previous.state, check=check)
    res0 = dyn.inverse(st0, gravity=gravity)
    red = dyn.reduced(st0)
    B = np.linalg.solve(red.J.T, red.M_red)
    # a massless idle DOF has no acceleration of its own (B_ss = 0): least squares then
    # gives the minimum-norm one, which no force depends on
    sdd = np.linalg.lstsq(B[na:, na:], -res0.F[na:], rcond=None)[0]
    xdd = np.concatenate([xddot, sdd])
    st = dataclasses.replace(st0, xddot=xdd, qddot=st0.G @ xdd + st0.gamma)
    object.__setattr__(st, "_act_v", m.act_v)
    res = dyn.inverse(st, gravity=gravity)
    return IdleSolution(state=st, F=res.F[:na].copy(), idle_accel=sdd, inverse=res, M_CI=free_idle_inertia(B, na))


def free_idle_inertia(B: np.ndarray, na: int) -> np.ndarray:
    """dF/dxddot of the first ``na`` forces with the idle accelerations following the
    dynamics: ``B_xx - B_xs B_ss^+ B_sx`` (symmetrised), B = J^-T M_red of the model with
    the idle joints as the last coordinates (kg or kg*m^2). Works on (..., n, n) arrays."""
    B = np.asarray(B, dtype=float)
    M = B[..., :na, :na] - B[..., :na, na:] @ np.linalg.pinv(B[..., na:, na:]) @ B[..., na:, :na]
    return 0.5 * (M + np.swapaxes(M, -1, -2))


@dataclass(frozen=True)
class TaskState:
    """A state given in the world position of a task point, on the model's joint coordinates.

    Attributes
    ----------
    xa, xad, xadd : (na,) the actuated joints' coordinates, rates and accelerations
        (the model's first na coordinates; the idle ones: positions of the home, the
        given rates, accelerations from the dynamics, :func:`solve_idle`).
    Jx : (na, na) dxa/dx = (dp/dxa)^-1: the actuated joint rates of unit task rates.
    xadd0 : (na,) the actuated joints' accelerations at zero task and idle accelerations.
    state : the model's state at (xa, xad, xadd) with zero idle accelerations.
    """

    xa: np.ndarray
    xad: np.ndarray
    xadd: np.ndarray
    Jx: np.ndarray
    xadd0: np.ndarray
    state: ClosedLoopState


def _point(m, st: ClosedLoopState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p, dp/d[xa; s], classical acceleration at zero coordinate accelerations) of the
    model's reference point, its task axes, world frame."""
    import pinocchio as pin

    from pinmodel.model import LWA

    pin.computeJointJacobians(m.model, m.data, st.q)
    pin.forwardKinematics(m.model, m.data, st.q, st.qdot, st.gamma)
    pin.updateFramePlacements(m.model, m.data)
    f, ax = m.ref.frame_id, m.ref_axes
    Jp = pin.getFrameJacobian(m.model, m.data, f, LWA)[:3][ax] @ st.G
    acc = pin.getFrameClassicalAcceleration(m.model, m.data, f, LWA).linear[ax]
    return m.data.oMf[f].translation[ax].copy(), Jp, acc


def task_state(rm: RedundantModel, x, xdot=None, xddot=None, *, idle_rates=None,
               previous: TaskState | None = None, check: bool = True) -> TaskState:
    """Map a state of the task point (``rm.task``: the description's coordinates are the
    world position of its reference point, m) onto the model's joint coordinates [xa; s].

    Newton on p(xa) = x (each step a closed-loop solve with the idle joints at the
    home's positions, to the model's position tolerance plus one step), then
    xad = Jp_a^-1 (xdot - Jp_s sdot) and xadd = Jp_a^-1 (xddot - pdot_0), pdot_0 the
    point's acceleration at zero coordinate accelerations. The idle motions do not move
    the point (Jp_s sddot = 0: the rank test of :class:`RedundantModel`), so the idle
    accelerations the dynamics then choose leave xddot as given.
    """
    from urdf.errors import AssemblyError

    m, na, ni = rm.model, rm.na, len(rm.idle_joints)
    x, xdot, xddot = _as_vec("x", x, na, required=True), _as_vec("xdot", xdot, na), _as_vec("xddot", xddot, na)
    sd = _as_vec("idle_rates", idle_rates, ni)
    s0 = np.array([rm.spec.home[j] for j in rm.idle_joints])
    xa = (np.array([rm.spec.home[j] for j in rm.spec.actuated_joints[:na]]) if previous is None
          else previous.xa.copy())
    st, done = None if previous is None else previous.state, False
    for _ in range(60):  # Newton's iterates are not states of the robot: limits at the solution only
        st = solve_state(m, np.concatenate([xa, s0]), previous=st, check=False)
        p, Jp, _ = _point(m, st)
        r = p - x
        converged = np.abs(r).max() < m.position_tol
        xa = xa - np.linalg.solve(Jp[:, :na], r)
        if done:
            break
        done = converged
    else:
        raise AssemblyError(f"task point at x = {x.tolist()} cannot be reached: residual {np.abs(r).max():.3g} m "
                            f"after 60 Newton steps on the actuated joints (tolerance {m.position_tol:g} m)")
    st = solve_state(m, np.concatenate([xa, s0]), previous=st, check=check)
    _, Jp, _ = _point(m, st)
    Jx = np.linalg.inv(Jp[:, :na])
    xad = Jx @ (xdot - Jp[:, na:] @ sd)
    st = solve_state(m, np.concatenate([xa, s0]), np.concatenate([xad, sd]), previous=st, check=check)
    _, _, acc0 = _point(m, st)
    return TaskState(xa=xa, xad=xad, xadd=Jx @ (xddot - acc0), Jx=Jx, xadd0=-Jx @ acc0, state=st)
