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
               previous: IdleSolution | None = None) -> IdleSolution:
    """Closed-loop state and driving forces with the idle accelerations from the dynamics.

    Parameters
    ----------
    x, xdot, xddot : (na,) the description's coordinates and their rates (SI).
    idle_positions : (ni,) idle joint coordinates (default: the assembled home).
    idle_rates : (ni,) idle joint rates (default 0).
    previous : a nearby solution (a path, a continuation): Newton starts from it.
    """
    m = rm.model
    na, ni = rm.na, len(rm.idle_joints)
    dyn = dyn or Dynamics(m)
    x, xdot, xddot = _as_vec("x", x, na, required=True), _as_vec("xdot", xdot, na), _as_vec("xddot", xddot, na)
    s = (np.array([rm.spec.home[j] for j in rm.idle_joints]) if idle_positions is None
         else _as_vec("idle_positions", idle_positions, ni))
    sd = _as_vec("idle_rates", idle_rates, ni)
    st0 = solve_state(m, np.concatenate([x, s]), np.concatenate([xdot, sd]), np.concatenate([xddot, np.zeros(ni)]),
                      previous=None if previous is None else previous.state)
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
