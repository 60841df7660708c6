"""Normalised parameter sensitivities of any mechanism's reference (``sensitivity --mechanism``).

Outputs y (the generic reference of :class:`compare.mechanisms.Mechanism`, friction off):

- ``peak_abs_F<i>``: max over the mechanism's trajectory of |F_i| (actuator i);
- ``mean_MCI<i>``: mean coupling index over a fixed set of random workspace states of
  the nominal parameters (the set is held fixed under perturbation);
- ``F<i>`` and ``Mci_<r><c>`` (r <= c) at the trajectory's first state.

Parameters: every numeric field of the mechanism's parameter dataclass, and the
diagonal entries of 3 x 3 inertia fields (``<field>_xx/_yy/_zz``). S = (dy/dp)(p/y).

Routes:

- ``regressor`` (exact) for the *inertial* parameters, found by the model itself: a
  parameter is inertial when changing it leaves the kinematics (joint placements,
  closures, limits, gravity, URDF joint axes) unchanged and moves Pinocchio's stacked
  standard inertial parameters pi (and the armature) linearly (second difference at
  +-10 % of the parameter below 1e-12 of pi). Then tau_tree = Y(q, qdot, qddot) pi + armature qddot is linear in the
  parameter; F and the closure forces solve [S^T J_c^T] [F; lambda] = tau_tree, so
  dF/dp = rows of [S^T J_c^T]^-1 (Y dpi/dp + darm/dp qddot), with
  Y = ``pinocchio.computeJointTorqueRegressor``. dpi/dp itself is the central difference
  of the generated models' pi at that step, exact for a linear map up to rounding. M_red = G^T M G
  is linear in pi in the same way (columns Y(q, 0, G e_j) pi at zero gravity), M_CI =
  J^-T M_red J^-1, and MCI is differentiated analytically.
- ``central-difference`` for every other parameter: the model is rebuilt at p (1 +- h)
  (h = 1e-4) and every state solved again.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from urdf.errors import PkmXvalError

_AX = {"xx": 0, "yy": 1, "zz": 2}
REL_STEP = 1e-4  # central differences of the other parameters
LINEARITY_STEP = 0.1
LINEAR_TOL = 1e-12


class GenericSensitivityError(PkmXvalError, ValueError):
    """Bad arguments of ``sensitivity --mechanism``."""


# ------------------------------------------------------------------ parameters
def parameter_names(params) -> tuple[str, ...]:
    """Numeric scalar fields and diagonal entries of 3 x 3 inertia fields, in field order."""
    names = []
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if isinstance(v, bool):
            continue
        if isinstance(v, (int, float)):
            names.append(f.name)
        elif np.shape(v) == (3, 3):
            names += [f"{f.name}_{ax}" for ax in _AX]
    return tuple(names)


def param_value(params, name: str) -> float:
    if name[-3:] in ("_xx", "_yy", "_zz") and hasattr(params, name[:-3]):
        k = _AX[name[-2:]]
        return float(np.asarray(getattr(params, name[:-3]), float)[k, k])
    return float(getattr(params, name))


def with_param(params, name: str, value: float):
    if name[-3:] in ("_xx", "_yy", "_zz") and hasattr(params, name[:-3]):
        k = _AX[name[-2:]]
        I = np.array(getattr(params, name[:-3]), float)
        I[k, k] = value
        return dataclasses.replace(params, **{name[:-3]: tuple(map(tuple, I))})
    return dataclasses.replace(params, **{name: value})


# ------------------------------------------------------------------ model structure
def _pi(model) -> np.ndarray:
    return np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])


def _kinematic_signature(dyn) -> tuple:
    """Everything but inertia: joint placements, axes (via the model), closures, limits, gravity."""
    m = dyn.m
    spec = dataclasses.replace(m.spec, armature={})
    placements = np.array([p.homogeneous for p in m.model.jointPlacements])
    return spec, placements.round(15).tobytes(), tuple(m.model.gravity.linear.round(15))


def inertial_direction(mech, params, name: str, dyn0) -> tuple[np.ndarray, np.ndarray] | None:
    """(dpi/dp, darmature/dp) when ``name`` is inertial (see the module docstring), else None.

    Linearity is tested at +-10 % of the parameter (a step that shows a quadratic
    dependence, e.g. of pi on a centroid offset, far above rounding); the derivative
    is the central difference at that step, exact for a linear map.
    """
    p0 = param_value(params, name)
    h = LINEARITY_STEP * (abs(p0) if p0 != 0 else 1.0)
    try:
        plus = mech.dynamics(with_param(params, name, p0 + h))
        minus = mech.dynamics(with_param(params, name, p0 - h))
    except PkmXvalError:
        return None
    sig0 = _kinematic_signature(dyn0)
    if _kinematic_signature(plus) != sig0 or _kinematic_signature(minus) != sig0:
        return None
    pi0, pip, pim = _pi(dyn0.m.model), _pi(plus.m.model), _pi(minus.m.model)
    a0, ap, am = dyn0.m.model.armature, plus.m.model.armature, minus.m.model.armature
    scale = max(np.abs(pi0).max(), np.abs(a0).max(), 1e-300)
    if (np.abs(pip + pim - 2 * pi0).max() > LINEAR_TOL * scale
            or np.abs(ap + am - 2 * a0).max() > LINEAR_TOL * scale):
        return None
    return (pip - pim) / (2 * h), (ap - am) / (2 * h)


# ------------------------------------------------------------------ per state
def _forces(dyn, st, dpi=None, darm=None):
    """F and (with directions) dF/dp for each direction (columns)."""
    import pinocchio as pin

    m = dyn.m
    out = dyn.inverse(st)
    if dpi is None:
        return out.F, None
    Jc = dyn.constraint_jacobian()
    A = np.zeros((dyn.nv, dyn.nv))
    A[m.act_v, np.arange(dyn.na)] = 1.0
    A[:, dyn.na:] = Jc.T
    Y = pin.computeJointTorqueRegressor(m.model, m.data, st.q, st.qdot, st.qddot)
    dtau = Y @ dpi + darm * st.qddot[:, None]
    return out.F, np.linalg.solve(A, dtau)[: dyn.na]


def _mci(dyn, st, dpi=None, darm=None):
    """M_CI, MCI and (with directions) their derivatives (..., k)."""
    import pinocchio as pin

    red = dyn.reduced(st)
    if dpi is None:
        return red.M_CI, red.MCI, None, None
    m = dyn.m
    model, data = m.model, m.data
    G, J = st.G, st.J
    g_saved = model.gravity.linear.copy()
    model.gravity.linear = np.zeros(3)
    try:
        zero = np.zeros(model.nv)
        MG = np.stack([pin.computeJointTorqueRegressor(model, data, st.q, zero, G[:, j]) @ dpi
                       for j in range(G.shape[1])], axis=1)  # (nv, nt, k)
    finally:
        model.gravity.linear = g_saved
    MG += np.einsum("v,vj,vk->vjk", np.ones(model.nv), G, darm)  # armature: diag(arm) G
    dMred = np.einsum("vi,vjk->ijk", G, MG)
    Jinv = np.linalg.inv(J)
    dM = np.einsum("ai,ijk,jb->abk", Jinv.T, dMred, Jinv)
    dM = 0.5 * (dM + np.swapaxes(dM, 0, 1))
    M, lam = red.M_CI, red.lam
    n = M.shape[0]
    dlam = np.zeros((n, dpi.shape[1]))
    for i in range(n):
        d = abs(M[i, i])
        for k in range(n):
            if k != i:
                dlam[i] += np.sign(M[i, k]) * dM[i, k] / (2.0 * d)
        dlam[i] -= lam[i] * np.sign(M[i, i]) * dM[i, i] / d
    return M, red.MCI, dM, dlam / (1.0 + lam)[:, None]


def _outputs(mech, dyn, traj, pts, dpi=None, darm=None):
    """y (n_out,) and dy (n_out, k) in the order of :func:`output_names`."""
    from pinmodel import solve_state

    Fs, dFs, prev = [], [], None
    for k in range(traj.n):
        prev = solve_state(dyn.m, traj.x[k], traj.xdot[k], traj.xddot[k], previous=prev, check=False)
        F, dF = _forces(dyn, prev, dpi, darm)
        Fs.append(F)
        dFs.append(dF)
    Fs = np.array(Fs)
    kmax = np.argmax(np.abs(Fs), axis=0)
    na = Fs.shape[1]
    y = [abs(Fs[kmax[i], i]) for i in range(na)]
    dy = [np.sign(Fs[kmax[i], i]) * dFs[kmax[i]][i] for i in range(na)] if dpi is not None else []
    mcis, dmcis, prev = [], [], None
    for x in pts:
        prev = solve_state(dyn.m, x, check=False)
        _, mci, _, dmci = _mci(dyn, prev, dpi, darm)
        mcis.append(mci)
        dmcis.append(dmci)
    y += list(np.mean(mcis, axis=0))
    if dpi is not None:
        dy += list(np.mean(dmcis, axis=0))
    st0 = solve_state(dyn.m, traj.x[0], traj.xdot[0], traj.xddot[0], check=False)
    F0, dF0 = _forces(dyn, st0, dpi, darm)
    M0, _, dM0, _ = _mci(dyn, st0, dpi, darm)
    y += list(F0)
    pairs = [(r, c) for r in range(na) for c in range(na) if r <= c]
    y += [M0[r, c] for r, c in pairs]
    if dpi is not None:
        dy += list(dF0) + [dM0[r, c] for r, c in pairs]
    return np.array(y, float), (np.array(dy, float) if dpi is not None else None)


def output_names(na: int) -> list[tuple[str, str]]:
    pairs = [(r, c) for r in range(na) for c in range(na) if r <= c]
    return ([(f"peak_abs_F{i + 1}", "max over the trajectory of |F_i|") for i in range(na)]
            + [(f"mean_MCI{i + 1}", "mean MCI_i over the workspace states") for i in range(na)]
            + [(f"F{i + 1}", "F_i at the trajectory's first state") for i in range(na)]
            + [(f"Mci_{r + 1}{c + 1}", "M_CI(r,c) at the trajectory's first state") for r, c in pairs])


def sensitivity_table(mech, params, *, names=None, circle_samples: int = 50, workspace_states: int = 20,
                      seed: int = 0, progress=None) -> dict[str, Any]:
    """Rows {output, parameter, kind, p, y, dy_dp, S, route} for every output x parameter."""
    t0 = time.perf_counter()
    dyn0 = mech.dynamics(params)
    traj = mech.trajectory(circle_samples, params)
    pts = mech.random_states(params, workspace_states, seed, dyn0).x
    allowed = parameter_names(params)
    names = allowed if names is None else tuple(names)
    bad = [n for n in names if n not in allowed]
    if bad:
        raise GenericSensitivityError(f"--only: unknown parameter(s) {bad} of {mech.name}; "
                                      f"choose from {', '.join(allowed)}")
    dirs = {n: inertial_direction(mech, params, n, dyn0) for n in names}
    inertial = [n for n in names if dirs[n] is not None]
    if inertial:
        dpi = np.stack([dirs[n][0] for n in inertial], axis=1)
        darm = np.stack([dirs[n][1] for n in inertial], axis=1)
        y0, dy = _outputs(mech, dyn0, traj, pts, dpi, darm)
    else:
        y0, dy = _outputs(mech, dyn0, traj, pts)
    outs = output_names(dyn0.na)
    rows = []
    for name in names:
        p0 = param_value(params, name)
        if name in inertial:
            d = dy[:, inertial.index(name)]
            route, kind = "regressor", "inertial"
        else:
            h = REL_STEP * (abs(p0) if p0 != 0 else 1.0)
            yp, _ = _outputs(mech, mech.dynamics(with_param(params, name, p0 + h)), traj, pts)
            ym, _ = _outputs(mech, mech.dynamics(with_param(params, name, p0 - h)), traj, pts)
            d = (yp - ym) / (2 * h)
            route, kind = "central-difference", "other"
        for j, (out, _) in enumerate(outs):
            S = float(d[j]) * p0 / y0[j] if y0[j] != 0 else float("nan")
            rows.append({"output": out, "parameter": name, "kind": kind, "p": p0, "y": float(y0[j]),
                         "dy_dp": float(d[j]), "S": S, "route": route})
        if progress is not None:
            progress(name)
    return {"mechanism": mech.name, "rows": rows,
            "outputs": [{"name": o, "description": dsc} for o, dsc in outs],
            "setup": {"trajectory_samples": circle_samples, "workspace_states": workspace_states, "seed": seed},
            "parameters": mech.params_dict(params), "seconds": time.perf_counter() - t0}


def format_table(result: dict[str, Any]) -> str:
    """Markdown table of :func:`sensitivity_table`."""
    cols = ("output", "parameter", "kind", "p", "y", "dy_dp", "S", "route")
    s = result["setup"]
    lines = [f"# Normalised sensitivities S = (dy/dp)(p/y) of the {result['mechanism']} reference", "",
             f"Trajectory: {s['trajectory_samples']} samples; mean MCI over {s['workspace_states']} random "
             f"workspace states (seed {s['seed']}); friction off.", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in result["rows"]:
        lines.append("| " + " | ".join(f"{r[c]:.6g}" if isinstance(r[c], float) and math.isfinite(r[c])
                                       else str(r[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"
