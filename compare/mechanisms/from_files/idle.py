"""The terms of a robot from files with idle DOFs (rods spinning between two ball joints).

:class:`pinmodel.redundancy.RedundantModel` adds one joint per idle DOF to the
coordinates and the actuated joints of its model, whose task vector is then [x; s]
(s: the idle joints' coordinates); :mod:`pinmodel.idle` solves the idle accelerations
from the dynamics with no generalised force along the idle DOFs. The state: x, xdot,
xddot (the description's coordinates, the actuated joints), the idle rates sdot (zero
by default; ``<idle joint>_dot`` columns of a states file), the idle positions at the
assembled home (F does not depend on them). Terms (SI, world frame):

- ``q``: the tree's joint coordinates (the branch); ``idle_accel``: sddot of the dynamics;
- per link with mass ``J_w_<link>`` / ``J_C_<link>`` (3, na + ni): angular velocity and
  centre-of-mass velocity = J [xdot; sdot], coordinates then idle joints;
  ``Jdot_w_v_<link>`` / ``Jdot_C_v_<link>``: their accelerations at [xddot; sddot] = 0;
- ``F``: the driving forces; ``M_CI``: dF/dxddot with the idle DOFs free (the Schur
  complement eliminating the idle accelerations, :func:`pinmodel.idle.free_idle_inertia`),
  ``M_red`` the same (J = I), ``lambda`` and ``MCI`` of it (Eq. 33);
- the closure forces of :func:`compare.mechanisms.from_files.terms.closure_terms`.

Both backends: the Python reference (:func:`pinmodel.idle.solve_idle` state by state)
and the compiled core (``CompiledModel.evaluate(..., idle=ni)``), equal to rounding.
"""

from __future__ import annotations

import numpy as np

from compare.models import Batch
from compare.registry import Term


def _reduced_inertia(s, na: int) -> np.ndarray:
    """M_red: the free-idle inertia, in the task coordinates Jx^T M_CI Jx (J^T F = M_red
    xddot + ...) when the coordinates are a point (:class:`_TaskView`)."""
    M = _free_inertia(s, na)
    Jx = getattr(s, "Jx", None)
    return M if Jx is None else Jx.T @ M @ Jx


def _free_inertia(s, na: int) -> np.ndarray:
    from pinmodel.idle import free_idle_inertia

    red = s.reduced()
    return free_idle_inertia(np.linalg.solve(red.J.T, red.M_red), na)


def _coupling(s, na: int, which: int) -> np.ndarray:
    from pinmodel.dynamics import coupling_index

    return coupling_index(_free_inertia(s, na))[which]


def idle_terms(mech) -> tuple[Term, ...]:
    from compare.mechanisms.from_files.terms import _ident, closure_terms, link_terms

    force, act_inertia = mech._si("N*m", "N", actuators=True), mech._si("kg*m^2", "kg", actuators=True)
    inertia = mech._si("kg*m^2", "kg")  # M_red: per coordinate
    rm = mech.redundant
    na, idle = rm.na, ", ".join(rm.idle_joints)
    links = sorted(rm.model.com_points)
    jw = tuple(f"J_{a}_{_ident(k)}" for a in ("w", "C") for k in links)
    out = [Term("q", "q", f"tree joint coordinates ({', '.join(mech.joint_names)}), the assembly branch",
                "pinmodel.kinematics", unit="rad or m", ref=lambda s: s.st.q, periods=mech.q_periods),
           Term("idle_accel", "idle_accel", f"accelerations of the idle joints ({idle}) from the dynamics",
                "pinmodel.idle", unit="rad/s^2", depends=jw, ref=lambda s: s.st.xddot[na:])]
    if rm.task:
        out.append(Term("J", "J", "actuated joint rates = J xdot (the idle motions move no actuator)",
                        "pinmodel.idle", unit="rad/s per m/s", ref=lambda s: s.Jx))
    out += link_terms(links, "[xdot; sdot]")  # sdot: the idle rates, columns after the coordinates
    out += [
        Term("M_red", "M_red", "J^T (dF/dxddot) with the idle DOFs free, in the coordinates" if rm.task else
             "dF/dxddot with the idle DOFs free (coordinates = actuated joints)", "pinmodel.idle",
             unit=inertia, depends=jw, ref=lambda s: _reduced_inertia(s, na)),
        Term("F", "F", "driving forces of the actuated joints (no force along the idle DOFs)", "pinmodel.idle",
             unit=force, depends=("M_red", "idle_accel"), ref=lambda s: s.actuator_forces()[:na]),
        Term("M_CI", "M_CI", "joint-space inertia of the actuators with the idle DOFs free", "Eq. 32",
             unit=act_inertia, depends=("M_red",), ref=lambda s: _free_inertia(s, na)),
        Term("lambda", "lam_ci", "coupling ratios lambda_i", "Eq. 33", unit="1", depends=("M_CI",),
             ref=lambda s: _coupling(s, na, 0)),
        Term("MCI", "MCI", "coupling indices ln(1 + lambda_i)", "Eq. 33", unit="1", depends=("lambda",),
             ref=lambda s: _coupling(s, na, 1)),
    ]
    return tuple(out) + closure_terms(mech)


def _python_views(mech, X, XD, XDD, SD, check: bool = True):
    """StateTerms at each row, solve_idle from the row before (the continuation's path)."""
    from pinmodel.idle import solve_idle
    from pinmodel.terms import StateTerms

    rm, dyn, prev = mech.redundant, mech.dynamics(), None
    for k in range(len(X)):
        prev = solve_idle(rm, X[k], XD[k], XDD[k], idle_rates=SD[k], dyn=dyn, previous=prev, check=check)
        s = StateTerms.at(dyn, prev.state)
        s._inv = prev.inverse
        yield s


def _compiled_views(mech, X, XD, XDD, SD, check: bool = True):
    """The compiled core's views (pinmodel.terms.CompiledTerms with ``idle``): the task
    vector [x; s] with the idle positions of the assembled home."""
    from pinmodel.terms import CompiledTerms

    rm, dyn = mech.redundant, mech.dynamics()
    s0 = np.array([rm.spec.home[j] for j in rm.idle_joints])
    n, ni = len(X), len(rm.idle_joints)
    ct = CompiledTerms(dyn, np.hstack([X, np.tile(s0, (n, 1))]), np.hstack([XD, SD]),
                       np.hstack([XDD, np.zeros((n, ni))]), idle=ni, check=check)
    return (ct.at(k) for k in range(n))


class _TaskView:
    """A joint-coordinate view (StateTerms or its compiled twin) seen in the task
    coordinates of :func:`pinmodel.idle.task_state`: link Jacobians J [xdot_a; sdot] become
    [J_a Jx, J_s] and their drifts gain J_a xadd0."""

    def __init__(self, s, ts):
        self._s, self.Jx, self._xadd0 = s, ts.Jx, ts.xadd0

    def __getattr__(self, name):
        return getattr(self._s, name)

    def _task(self, J, acc):
        na = len(self.Jx)
        return np.hstack([J[:, :na] @ self.Jx, J[:, na:]]), acc + J[:, :na] @ self._xadd0

    def angular_jacobian(self, link):
        return self._task(*self._s.angular_jacobian(link))

    def centroid_jacobian(self, link):
        return self._task(*self._s.centroid_jacobian(link))


def task_states(mech, X, XD, XDD, SD, check: bool = True):
    """pinmodel.idle.task_state along the rows (each from the one before)."""
    from pinmodel.idle import task_state

    prev, out = None, []
    for k in range(len(X)):
        prev = task_state(mech.redundant, X[k], XD[k], XDD[k], idle_rates=SD[k], previous=prev, check=check)
        out.append(prev)
    return out


def idle_batch(mech, X, XD, XDD, SD, backend: str, check: bool = True) -> Batch:
    """Every idle term at the rows (X, XD, XDD: (N, na); SD: (N, ni) idle rates);
    ``check=False``: no limit checks (the caller checks the rows it keeps)."""
    from pinmodel.compiled import check_backend

    build = _compiled_views if check_backend(backend) == "compiled" else _python_views
    if mech.redundant.task:  # the point's states on the joint coordinates, then the terms in the point's
        ts = task_states(mech, X, XD, XDD, SD, check)
        joint = build(mech, *(np.array([getattr(t, a) for t in ts]) for a in ("xa", "xad", "xadd")), SD, check)
        views = (_TaskView(s, t) for s, t in zip(joint, ts, strict=True))
    else:
        views = build(mech, X, XD, XDD, SD, check)
    keys = {t.key: t.ref for t in mech.terms if t.ref is not None}
    out: dict[str, list] = {k: [] for k in keys}
    for s in views:
        for key, build in keys.items():
            out[key].append(np.asarray(build(s), dtype=float))
    return Batch("reference", X, XD, XDD, {k: np.array(v) for k, v in out.items()})


def solutions(mech, X, XD, XDD, SD=None, check: bool = True):
    """solve_idle along the rows (each from the one before: the continuation's path)."""
    from pinmodel.idle import solve_idle

    rm, prev, out = mech.redundant, None, []
    dyn = mech.dynamics()
    SD = np.zeros((len(X), len(rm.idle_joints))) if SD is None else SD
    if rm.task:
        ts = task_states(mech, X, XD, XDD, SD, check)
        X, XD, XDD = (np.array([getattr(t, a) for t in ts]) for a in ("xa", "xad", "xadd"))
    for k in range(len(X)):
        prev = solve_idle(rm, X[k], XD[k], XDD[k], idle_rates=SD[k], dyn=dyn, previous=prev, check=check)
        out.append(prev)
    return out


def in_workspace(mech, x) -> np.ndarray:
    from pinmodel.idle import solve_idle, task_state
    from urdf.errors import PoseError

    ok = np.zeros(len(x), bool)
    for k, xk in enumerate(np.asarray(x, float).reshape(-1, mech.nt)):
        try:
            if mech.redundant.task:
                task_state(mech.redundant, xk)
            else:
                solve_idle(mech.redundant, xk, dyn=mech.dynamics())
        except PoseError:
            continue
        ok[k] = True
    return ok
