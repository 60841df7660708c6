"""The table of ``pkm-xval sensitivity``: every output x every parameter, one
implementation for every mechanism.

S = (dy/dp)(p / y) for each output y (:mod:`compare.sensitivity.evaluate`) and parameter p
(:mod:`compare.sensitivity.parameters`), by the regressor route where the parameter is
inertial and friction is off, else by differences (:mod:`compare.sensitivity.routes`).
Differences use two relative steps h1 > h2 (``--rel-steps``, default 1e-3 and 1e-4); S
is reported at h2 and ``step_diff`` = abs(S(h1) - S(h2)) / max(abs(S(h2)), s_floor). With
``check`` the inertial parameters are also differenced (step h2): ``check_diff`` =
abs(S_regressor - S_cd) / max(abs(S_cd), s_floor). A row is flagged where either exceeds
``step_tol`` (default 1e-3); s_floor = 1e-3 (abs(S) below it is compared in absolute terms).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from compare.sensitivity.evaluate import output_names, outputs, outputs_compiled
from compare.sensitivity.parameters import SensitivityError, param_value, parameter_names, selected, with_param
from compare.sensitivity.routes import difference, inertial_direction, regressor_route

S_FLOOR = 1e-3  # |S| below this is compared in absolute terms


def check_rel_steps(rel_steps) -> tuple[float, float]:
    """(h1, h2) of ``--rel-steps``, or SensitivityError naming them and the valid range."""
    h1, h2 = (float(h) for h in rel_steps)
    if not (0 < h2 < h1 < 0.5):  # written so that NaN fails too
        raise SensitivityError(f"--rel-steps {h1:g} {h2:g}: need 0 < H2 < H1 < 0.5")
    return h1, h2


def _rel(a: float, b: float) -> float:
    if not (math.isfinite(a) and math.isfinite(b)):
        return float("nan")
    return abs(a - b) / max(abs(b), S_FLOOR)


def _norm(dy: float, p: float, y: float) -> float:
    return dy * p / y + 0.0 if y != 0 and math.isfinite(dy) else float("nan")  # + 0.0: no -0


def units(mech) -> tuple[str, str]:
    """Units of the driving forces and of M_CI: those of the declared terms ``inverse``
    reports as F and M_CI."""
    by_name = {t.name: t for t in mech.terms}

    def unit(key: str) -> str:
        t = by_name.get(mech.inverse_terms.get(key, ""))
        return t.unit if t is not None and t.unit else "?"
    return unit("F"), unit("M_CI")


def sensitivity_table(mech, params, *, names=None, circle_samples: int = 100, options: dict | None = None,
                      friction: bool = False, rel_steps=(1e-3, 1e-4), step_tol: float = 1e-3, check: bool = False,
                      progress=None, backend: str = "compiled", states=None) -> dict[str, Any]:
    """Normalised sensitivities of every output to every parameter of ``mech``.

    Parameters
    ----------
    mech, params : the mechanism and its nominal parameters.
    names : parameters to differentiate (default: those the mechanism declares,
        :func:`compare.sensitivity.parameters.parameter_names`); each once.
    circle_samples : samples of the trajectory.
    options : the values of the options the mechanism declares (missing or None: their
        defaults), e.g. ``{"plane_z": 1.3}`` for the paper's; the generic declaration reads
        ``workspace_states`` and ``seed`` (default 20 and 0).
    friction : friction on (only where the mechanism declares it): every parameter by differences.
    rel_steps : (h1, h2), 0 < h2 < h1 < 0.5: relative difference steps (absolute where
        the parameter is 0).
    step_tol : rows whose ``step_diff`` or ``check_diff`` exceed it are flagged.
    check : also difference the inertial parameters (step h2) and report ``check_diff``.
    progress : called with each parameter name when its rows are done.
    backend : ``"compiled"`` (the C++ core) or ``"python"``: the outputs y at every
        parameter value; the regressor route's derivatives are Python on either.
    states : :class:`compare.mechanisms.sensitivity.SensitivityStates` to use instead of
        the declared ones.

    Returns
    -------
    dict
        ``rows`` {output, unit, parameter, kind, p, y, dy_dp, S, route, S_h1, step_diff,
        check_S, check_diff, flag} for every output x parameter, and ``mechanism``,
        ``outputs``, ``setup``, ``rel_steps``, ``step_tol``, ``s_floor``, ``backend``,
        ``parameters``, ``seconds``.
    """
    from pinmodel.compiled import check_backend

    backend = check_backend(backend)
    h1, h2 = check_rel_steps(rel_steps)
    if not (math.isfinite(step_tol) and step_tol > 0):
        raise SensitivityError(f"--step-tol {step_tol}: must be > 0")
    t0 = time.perf_counter()
    setup = mech.sensitivity_setup()
    if friction and not setup.friction:
        raise SensitivityError(f"sensitivity --mechanism {mech.name}: friction cannot be switched on")
    allowed, kinds = parameter_names(params, setup)
    names = selected(mech, allowed, names)
    dyn0 = mech.dynamics(params)
    st = states if states is not None else setup.states(mech, params, dict(options or {}), dyn0, circle_samples,
                                                        backend)
    # with friction the forces are not linear in pi: no regressor route
    dirs = {} if friction else {n: inertial_direction(mech, params, n, dyn0) for n in names}
    inertial = [n for n in names if dirs.get(n) is not None]
    dy = None
    if inertial:
        dpi = np.stack([dirs[n][0] for n in inertial], axis=1)
        darm = np.stack([dirs[n][1] for n in inertial], axis=1)
        y0, dy, peaks = outputs(dyn0, st, dpi=dpi, darm=darm)

    def y_at_dyn(dyn):
        if backend == "compiled":
            return outputs_compiled(dyn, st, friction=friction)
        return outputs(dyn, st, friction=friction)[::2]

    if backend == "compiled" or not inertial:  # every difference's centre from the backend of its ends
        y0, peaks = y_at_dyn(dyn0)
    outs = output_names(dyn0.na, *units(mech))
    nan = np.full(len(outs), np.nan)
    rows = []
    for name in names:
        p0 = param_value(params, name)
        scale = abs(p0) if p0 != 0 else 1.0  # a nominal 0 gets absolute steps

        def y_at(v: float, name: str = name) -> np.ndarray:
            return y_at_dyn(mech.dynamics(with_param(params, name, v)))[0]

        d1 = chk = None
        if name in inertial:
            d = dy[:, inertial.index(name)]
            route = None
            if check:
                chk, _ = difference(y_at, p0, h2 * scale, y0)
        else:
            d, route = difference(y_at, p0, h2 * scale, y0)
            d1, _ = difference(y_at, p0, h1 * scale, y0)
        kind = kinds[name] if kinds is not None else ("inertial" if name in inertial else "other")
        d = nan if d is None else d
        for j, (out, unit, _) in enumerate(outs):
            S = _norm(float(d[j]), p0, y0[j])
            s1 = _norm(float(d1[j]), p0, y0[j]) if d1 is not None else float("nan")
            step_diff = _rel(s1, S)
            check_S = _norm(float(chk[j]), p0, y0[j]) if chk is not None else float("nan")
            check_diff = _rel(S, check_S)
            flag = bool((math.isfinite(step_diff) and step_diff > step_tol)
                        or (math.isfinite(check_diff) and check_diff > step_tol))
            rows.append({"output": out, "unit": unit, "parameter": name, "kind": kind, "p": p0, "y": float(y0[j]),
                         "dy_dp": float(d[j]), "S": S, "route": route or regressor_route(out), "S_h1": s1,
                         "step_diff": step_diff, "check_S": check_S, "check_diff": check_diff, "flag": flag})
        if progress is not None:
            progress(name)
    point = st.point
    return {"mechanism": mech.name, "rows": rows,
            "outputs": [{"name": o, "unit": u, "description": dsc} for o, u, dsc in outs],
            "setup": {"trajectory_samples": int(st.trajectory.n), "trajectory": st.trajectory.description,
                      "mean_states": st.mean_description, "mean_states_n": int(st.mean.n),
                      "state": {"x": point.x[0].tolist(), "xdot": point.xdot[0].tolist(),
                                "xddot": point.xddot[0].tolist(), "description": point.description},
                      "friction": bool(friction), "peak_samples": peaks, "options": dict(st.options)},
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
