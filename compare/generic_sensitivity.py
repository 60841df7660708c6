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
  steps of 10 % of the parameter below 1e-12 of pi; central, or one-sided away from a
  bound of the parameter's range, so a rotor inertia of 0 is still inertial). Then
  tau_tree = Y(q, qdot, qddot) pi + armature qddot is linear in the parameter; F and
  the closure forces solve [S^T J_c^T] [F; lambda] = tau_tree, so
  dF/dp = rows of [S^T J_c^T]^-1 (Y dpi/dp + darm/dp qddot), with
  Y = ``pinocchio.computeJointTorqueRegressor``. dpi/dp itself is the difference
  of the generated models' pi over that stencil, exact for a linear map up to rounding. M_red = G^T M G
  is linear in pi in the same way (columns Y(q, 0, G e_j) pi at zero gravity), M_CI =
  J^-T M_red J^-1, and MCI is differentiated analytically.
- ``central-difference`` for every other parameter: the model is rebuilt at p (1 +- h)
  for two relative steps h1 > h2 (``--rel-steps``, default 1e-3 1e-4; absolute steps
  where p = 0) and every state solved again; S is reported at h2 and ``step_diff`` =
  |S(h1) - S(h2)| / max(|S(h2)|, 1e-3) is flagged above ``--step-tol``. Where p - h or
  p + h is invalid (p at a bound of its range, e.g. a rotor inertia of 0) or a state is
  unreachable there, the second-order one-sided difference away from it is used
  (``forward-difference`` / ``backward-difference``); where neither side can be used, the
  route says ``not differentiable (...)`` and dy_dp and S are left empty.

``check`` (``--check``) also differences the inertial parameters (step h2) and reports
``check_diff`` = |S_regressor - S_cd| / max(|S_cd|, 1e-3).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import time
from typing import Any

import numpy as np

from urdf.errors import PkmXvalError

_AX = {"xx": 0, "yy": 1, "zz": 2}
S_FLOOR = 1e-3  # |S| below this is compared in absolute terms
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


def _stencil(build, p0: float, h: float) -> tuple[str, list]:
    """(route, [f(a), f(b), f(c)]) of ``build`` at three points a < b < c spaced ``h`` apart,
    one of them ``p0``: central (route ``central-difference``) where both sides are valid,
    else one-sided away from the invalid side (``forward-difference``: a = p0,
    ``backward-difference``: c = p0; a parameter at a bound of its valid range, e.g. a rotor
    inertia of 0, or a state unreachable on one side); ("not differentiable (why)", []) when
    neither side admits two steps. A point is built at most once.
    """
    cache: dict[float, Any] = {p0: build(p0)}
    errors: list[Exception] = []

    def at(v: float):
        if v not in cache:
            try:
                cache[v] = build(v)
            except PkmXvalError as exc:
                cache[v] = None
                errors.append(exc)
        return cache[v]

    for route, pts in (("central-difference", (p0 - h, p0, p0 + h)), ("forward-difference", (p0, p0 + h, p0 + 2 * h)),
                       ("backward-difference", (p0 - 2 * h, p0 - h, p0))):
        vals = []
        for v in pts:  # stop at the first invalid point: no point beyond it is built
            y = at(v)
            if y is None:
                break
            vals.append(y)
        else:
            return route, vals
    return f"not differentiable ({' '.join(str(errors[0]).split())})", []


def inertial_direction(mech, params, name: str, dyn0) -> tuple[np.ndarray, np.ndarray] | None:
    """(dpi/dp, darmature/dp) when ``name`` is inertial (see the module docstring), else None.

    Linearity is tested at steps of 10 % of the parameter (0.1 where it is 0; a step that
    shows a quadratic dependence, e.g. of pi on a centroid offset, far above rounding),
    central where the parameter may move both ways, else one-sided away from its bound,
    and at 10, 100 or 1000 times smaller steps where the valid range is narrower; the
    derivative is the difference over that stencil, exact for a linear map.
    """
    p0 = param_value(params, name)
    h = LINEARITY_STEP * (abs(p0) if p0 != 0 else 1.0)

    def build(v: float):
        return dyn0 if v == p0 else mech.dynamics(with_param(params, name, v))

    # a nominal 0 has no scale of its own: shrink the step until the range admits it
    for step in (h, h / 10, h / 100, h / 1000):
        _, dyns = _stencil(build, p0, step)
        if dyns:
            break
    else:
        return None
    h = step
    sig0 = _kinematic_signature(dyn0)
    if any(_kinematic_signature(d) != sig0 for d in dyns):
        return None
    # the stencil's three points in order (one of them p0): the second difference tests
    # linearity, the outer difference is then the derivative wherever p0 lies
    (pa, pb, pc), (aa, ab, ac) = ([_pi(d.m.model) for d in dyns], [d.m.model.armature for d in dyns])
    scale = max(np.abs(pb).max(), np.abs(ab).max(), 1e-300)
    if (np.abs(pa + pc - 2 * pb).max() > LINEAR_TOL * scale
            or np.abs(aa + ac - 2 * ab).max() > LINEAR_TOL * scale):
        return None
    return (pc - pa) / (2 * h), (ac - aa) / (2 * h)


def difference(evaluate, p0: float, h: float, y0: np.ndarray) -> tuple[np.ndarray | None, str]:
    """dy/dp at ``p0`` by a second-order difference of ``evaluate(p) -> y`` (``y0`` at p0) with
    step ``h``, on the stencil of :func:`_stencil`: central, or the one-sided three-point
    formula away from a bound. Returns (derivative, route) or (None, reason)."""
    route, vals = _stencil(lambda v: y0 if v == p0 else evaluate(v), p0, h)
    if not vals:
        return None, route
    a, b, c = vals
    d = {"central-difference": c - a, "forward-difference": -3 * a + 4 * b - c,
         "backward-difference": 3 * c - 4 * b + a}[route]
    return d / (2 * h), route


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
    dy = [np.sign(Fs[kmax[i], i]) * dFs[kmax[i]][i] for i in range(na)] if dpi is not None else []
    mcis, dmcis, prev = [], [], None
    for x in pts:
        prev = solve_state(dyn.m, x, check=False)
        _, mci, _, dmci = _mci(dyn, prev, dpi, darm)
        mcis.append(mci)
        dmcis.append(dmci)
    if dpi is not None:
        dy += list(np.mean(dmcis, axis=0))
    st0 = solve_state(dyn.m, traj.x[0], traj.xdot[0], traj.xddot[0], check=False)
    F0, dF0 = _forces(dyn, st0, dpi, darm)
    M0, _, dM0, _ = _mci(dyn, st0, dpi, darm)
    if dpi is not None:
        dy += list(dF0) + [dM0[r, c] for r, c in _pairs(na)]
    return _values(Fs, mcis, F0, M0), (np.array(dy, float) if dpi is not None else None)


def _outputs_compiled(dyn, traj, pts) -> np.ndarray:
    """y of :func:`_outputs` by the compiled core (no derivatives): the trajectory warm
    along its path from home, each workspace state from home, no limit checks, as the
    Python route solves them; the two agree to rounding (tests)."""
    from pinmodel.compiled import CompiledModel

    cm = CompiledModel(dyn.m, dyn)
    bt = cm.evaluate(traj.x, traj.xdot, traj.xddot, check=False, warm="path")
    zero = np.zeros_like(pts)
    bp = cm.evaluate(pts, zero, zero, check=False, warm="cold")
    # the trajectory's first state is solved from home, like the Python route's st0
    return _values(bt["F"], bp["MCI"], bt["F"][0], bt["M_CI"][0])


def _pairs(na: int) -> list[tuple[int, int]]:
    """The (r, c), r <= c, entries of an na x na symmetric M_CI that are outputs."""
    return [(r, c) for r in range(na) for c in range(na) if r <= c]


def _values(Fs, mcis, F0, M0) -> np.ndarray:
    """y in the order of :func:`output_names` from the forces along the trajectory ``Fs``
    (n, na), the MCI at the workspace states ``mcis`` (m, na), and F and M_CI at the
    trajectory's first state."""
    Fs = np.asarray(Fs)
    kmax = np.argmax(np.abs(Fs), axis=0)
    na = Fs.shape[1]
    y = [abs(Fs[kmax[i], i]) for i in range(na)] + list(np.mean(mcis, axis=0)) + list(F0)
    return np.array(y + [M0[r, c] for r, c in _pairs(na)], float)


def output_names(na: int) -> list[tuple[str, str]]:
    pairs = _pairs(na)
    return ([(f"peak_abs_F{i + 1}", "max over the trajectory of |F_i|") for i in range(na)]
            + [(f"mean_MCI{i + 1}", "mean MCI_i over the workspace states") for i in range(na)]
            + [(f"F{i + 1}", "F_i at the trajectory's first state") for i in range(na)]
            + [(f"Mci_{r + 1}{c + 1}", "M_CI(r,c) at the trajectory's first state") for r, c in pairs])


def check_rel_steps(rel_steps) -> tuple[float, float]:
    """(h1, h2) of ``--rel-steps``, or GenericSensitivityError naming them and the valid range."""
    h1, h2 = (float(h) for h in rel_steps)
    # written so that NaN fails too
    if not (0 < h2 < h1 < 0.5):
        raise GenericSensitivityError(f"--rel-steps {h1:g} {h2:g}: need 0 < H2 < H1 < 0.5")
    return h1, h2


def _rel(a: float, b: float) -> float:
    if not (math.isfinite(a) and math.isfinite(b)):
        return float("nan")
    return abs(a - b) / max(abs(b), S_FLOOR)


def _norm(dy: float, p: float, y: float) -> float:
    return dy * p / y + 0.0 if y != 0 and math.isfinite(dy) else float("nan")  # + 0.0: no -0


def sensitivity_table(mech, params, *, names=None, circle_samples: int = 50, workspace_states: int = 20,
                      seed: int = 0, rel_steps=(1e-3, 1e-4), step_tol: float = 1e-3, check: bool = False,
                      progress=None, backend: str = "compiled") -> dict[str, Any]:
    """Normalised sensitivities of every output to every parameter of ``mech``.

    Parameters
    ----------
    mech, params : the mechanism and its nominal parameters.
    names : parameters to differentiate (default: :func:`parameter_names`); each once.
    circle_samples, workspace_states, seed : the trajectory and the random workspace states.
    rel_steps : (h1, h2), 0 < h2 < h1 < 0.5: relative difference steps (absolute where
        the parameter is 0); S is reported at h2, ``step_diff`` compares it with h1.
    step_tol : rows whose ``step_diff`` or ``check_diff`` exceed it are flagged.
    check : also difference the inertial parameters (step h2) and report ``check_diff``.
    progress : called with each parameter name when its rows are done.
    backend : the reference's backend for the outputs y at every parameter value,
        ``"compiled"`` (the C++ core) or ``"python"``; the regressor route's derivatives
        are Python on either.

    Returns
    -------
    dict
        ``rows`` {output, parameter, kind, p, y, dy_dp, S, route, S_h1, step_diff, check_S,
        check_diff, flag} for every output x parameter, plus run information.
    """
    from pinmodel.compiled import check_backend

    backend = check_backend(backend)
    h1, h2 = check_rel_steps(rel_steps)
    if not (math.isfinite(step_tol) and step_tol > 0):
        raise GenericSensitivityError(f"--step-tol {step_tol}: must be > 0")
    t0 = time.perf_counter()
    allowed = parameter_names(params)
    names = allowed if names is None else tuple(names)
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise GenericSensitivityError(f"--only: unknown parameter(s) {bad} of {mech.name}; "
                                      f"choose from {', '.join(allowed)}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise GenericSensitivityError(f"--only: parameter(s) {', '.join(twice)} listed twice")
    dyn0 = mech.dynamics(params)
    traj = mech.trajectory(circle_samples, params)
    pts = mech.random_states(params, workspace_states, seed, dyn0).x
    dirs = {n: inertial_direction(mech, params, n, dyn0) for n in names}
    inertial = [n for n in names if dirs[n] is not None]
    if inertial:
        dpi = np.stack([dirs[n][0] for n in inertial], axis=1)
        darm = np.stack([dirs[n][1] for n in inertial], axis=1)
        y0, dy = _outputs(mech, dyn0, traj, pts, dpi, darm)
    else:
        y0, dy = _outputs(mech, dyn0, traj, pts)

    def outputs(dyn) -> np.ndarray:
        return _outputs_compiled(dyn, traj, pts) if backend == "compiled" else _outputs(mech, dyn, traj, pts)[0]

    if backend == "compiled":  # every difference's centre from the same backend as its ends
        y0 = outputs(dyn0)
    outs = output_names(dyn0.na)
    nan = np.full(len(outs), np.nan)
    rows = []
    for name in names:
        p0 = param_value(params, name)
        scale = abs(p0) if p0 != 0 else 1.0  # a nominal 0 gets absolute steps

        def y_at(v: float, name: str = name) -> np.ndarray:
            return outputs(mech.dynamics(with_param(params, name, v)))

        d1 = chk = None
        if name in inertial:
            d = dy[:, inertial.index(name)]
            route, kind = "regressor", "inertial"
            if check:
                chk, _ = difference(y_at, p0, h2 * scale, y0)
        else:
            d, route = difference(y_at, p0, h2 * scale, y0)
            d1, _ = difference(y_at, p0, h1 * scale, y0)
            kind = "other"
        d = nan if d is None else d
        for j, (out, _) in enumerate(outs):
            S = _norm(float(d[j]), p0, y0[j])
            s1 = _norm(float(d1[j]), p0, y0[j]) if d1 is not None else float("nan")
            step_diff = _rel(s1, S)
            check_S = _norm(float(chk[j]), p0, y0[j]) if chk is not None else float("nan")
            check_diff = _rel(S, check_S)
            flag = bool((math.isfinite(step_diff) and step_diff > step_tol)
                        or (math.isfinite(check_diff) and check_diff > step_tol))
            rows.append({"output": out, "parameter": name, "kind": kind, "p": p0, "y": float(y0[j]),
                         "dy_dp": float(d[j]), "S": S, "route": route, "S_h1": s1, "step_diff": step_diff,
                         "check_S": check_S, "check_diff": check_diff, "flag": flag})
        if progress is not None:
            progress(name)
    return {"mechanism": mech.name, "rows": rows,
            "outputs": [{"name": o, "description": dsc} for o, dsc in outs],
            "setup": {"trajectory_samples": circle_samples, "workspace_states": workspace_states, "seed": seed,
                      "friction": False},
            "rel_steps": [h1, h2], "step_tol": step_tol, "s_floor": S_FLOOR, "backend": backend,
            "parameters": mech.params_dict(params), "seconds": time.perf_counter() - t0}


def disagreements(a: dict[str, Any], b: dict[str, Any], y_rtol: float = 1e-12, margin: float = 10.0) -> list[dict]:
    """Rows where two tables of one setup (e.g. the two reference backends) differ by more
    than the rounding of their outputs can explain.

    Outputs that agree to ``y_rtol`` relative to their group's scale Y (the largest |y| of
    the outputs of one kind: peak forces, mean MCI, forces, M_CI entries) move a difference
    of step h = h_rel |p| by up to y_rtol Y / h, hence S = (dy/dp) p / y by up to
    y_rtol Y / (h_rel |y|): 1e-8 Y / |y| at h_rel = 1e-4 (an output whose own
    sensitivity is ~0 shows that much). A row disagrees when its output, parameter or
    route differs, when y differs by more than ``margin`` y_rtol Y, or when S, check_S
    (step h2) or S_h1 (step h1) differ by more than ``margin`` times their bound; a value
    present in one table only disagrees too. Returns the rows of ``a`` that disagree,
    each with ``why``.
    """
    h1, h2 = a["rel_steps"]
    scale: dict[str, float] = {}
    for r in a["rows"]:
        g = r["output"].rstrip("0123456789")
        scale[g] = max(scale.get(g, 0.0), abs(r["y"]) if math.isfinite(r["y"]) else 0.0)
    bad = []
    if len(a["rows"]) != len(b["rows"]):
        return [{"why": f"{len(a['rows'])} rows against {len(b['rows'])}"}]
    for ra, rb in zip(a["rows"], b["rows"], strict=True):
        Y = scale[ra["output"].rstrip("0123456789")]
        why = None
        if (ra["output"], ra["parameter"], ra["route"]) != (rb["output"], rb["parameter"], rb["route"]):
            why = "output, parameter or route"
        elif not abs(ra["y"] - rb["y"]) <= margin * y_rtol * max(Y, 1e-300):
            why = "y"
        else:
            for key, h in (("S", h2), ("check_S", h2), ("S_h1", h1)):
                x, z = ra[key], rb[key]
                if math.isfinite(x) != math.isfinite(z):
                    why = key
                elif math.isfinite(x) and not abs(x - z) <= margin * y_rtol * Y / (h * abs(ra["y"])):
                    why = key
        if why:
            bad.append({**ra, "why": why, "other": rb})
    return bad


_COLS = ("output", "parameter", "kind", "p", "y", "dy_dp", "S", "route", "S_h1", "step_diff", "check_S",
         "check_diff", "flag")


def _cell(x, digits: int = 6) -> str:
    """One table cell; a non-finite number (no value, e.g. S where y = 0) is left empty."""
    if isinstance(x, bool):
        return "FLAG" if x else ""
    if isinstance(x, float):
        return f"{x:.{digits}g}" if math.isfinite(x) else ""
    return str(x)


def data_table(result: dict[str, Any], cols: tuple[str, ...], fmt: str) -> str | None:
    """A sensitivity result as ``fmt`` "json" (every key; NaN as null) or "csv" (``cols``; NaN
    as an empty cell, flags as 0/1); None for another format. Shared by both mechanisms'
    tables (``compare.sensitivity.format_table`` for the paper's)."""
    rows = result["rows"]
    if fmt == "json":
        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v
        doc = {k: v for k, v in result.items() if k != "rows"}
        doc["rows"] = [{k: clean(v) for k, v in r.items()} for r in rows]
        return json.dumps(doc, indent=1) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow([int(r[c]) if isinstance(r[c], bool) else
                        "" if isinstance(r[c], float) and not math.isfinite(r[c]) else r[c] for c in cols])
        return buf.getvalue()
    return None


def format_table(result: dict[str, Any], fmt: str = "md") -> str:
    """The rows of :func:`sensitivity_table` as ``fmt`` (md, csv or json; no NaN in any)."""
    rows = result["rows"]
    data = data_table(result, _COLS, fmt)
    if data is not None:
        return data
    s = result["setup"]
    h1, h2 = result["rel_steps"]
    lines = [f"# Normalised sensitivities S = (dy/dp)(p/y) of the {result['mechanism']} reference", "",
             f"Trajectory: {s['trajectory_samples']} samples; mean MCI over {s['workspace_states']} random "
             f"workspace states (seed {s['seed']}); friction off. Difference steps h1 = {h1:g}, h2 = {h2:g} "
             f"(S at h2); flag: step_diff or check_diff > {result['step_tol']:g}.", "",
             "| " + " | ".join(_COLS) + " |", "|" + "---|" * len(_COLS)]
    for r in rows:
        lines.append("| " + " | ".join(_cell(r[c]) for c in _COLS) + " |")
    return "\n".join(lines) + "\n"
