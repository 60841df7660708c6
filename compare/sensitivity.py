"""``pkm-xval sensitivity``: normalised parameter sensitivities of the reference model.

Outputs y (reference model, :class:`pinmodel.ReferenceModel`, friction off unless
``--friction``):

- ``peak_abs_F1..3``: max_k |F_i(t_k)| over the Eq. (31) circle sampled at
  ``--circle-samples`` instants t_k = 5 k / N s (N);
- ``mean_MCI1..3`` and ``mean_MCI`` (mean of the three): mean coupling index over the
  grid points of the plane Z = ``--plane-z`` (default 1.3 m), X, Y in
  [-E, E] (``--grid-extent``, default 1 m) with spacing ``--grid-step`` (default 0.1 m),
  restricted to the workspace of Eq. (34) *of the nominal parameters* (the point set
  is held fixed when a parameter is perturbed, so the sensitivity excludes the
  motion of the workspace boundary);
- ``Mci_rc`` (r <= c; kg) and ``F1..3`` (N) at one state ``--pose/--vel/--acc``
  (default: the circle at t = 0).

For each numeric mechanism parameter p (masses m_l, m_u, m, m_c; diagonal entries of
I_l, I_u, I_m, I_c in their body frames; I_mi; lengths a, b, l_r1, l_u2, l_c1, l_m,
p) the normalised sensitivity S = (dy/dp) (p / y).

Routes (column ``route``):

- ``regressor``: inertial parameters, exact. The tree's inverse dynamics is linear in
  the standard inertial parameters pi (10 per joint body: m, m c, I about the joint
  origin; Pinocchio's ``toDynamicParameters`` order), tau_tree = Y(q, qdot, qddot) pi
  + armature * qddot, with Y = ``pinocchio.computeJointTorqueRegressor``. The driving
  and closure forces solve [S^T J_c^T] [F; lambda] = tau_tree, so dF/dphi = first 3
  rows of [S^T J_c^T]^-1 Y dpi/dphi; I_mi enters through the armature
  M_s = (2 pi / p)^2 I_mi: dtau/dI_mi = (2 pi / p)^2 lddot on the actuated joints.
  dpi/dphi is exact: pi of a body is linear in its mass (at fixed centroid c) and in
  its centroidal inertia; the UP leg and the platform are merged in one joint body
  and contribute additively.
- ``regressor+envelope``: peak |F_i|: sign(F_i) dF_i/dphi at the argmax sample
  (the derivative of the sampled maximum where the argmax is unique).
- ``regressor+chain``: M_CI, MCI, mean MCI. M_red = G^T M G is linear in pi (M G
  column j = Y(q, 0, G e_j) pi at zero gravity, plus the armature part
  (2 pi / p)^2 J^T J), M_CI = J^-T M_red J^-1, and MCI_i = ln(1 + lambda_i) is
  differentiated analytically (valid away from zero entries of M_CI).
- ``central-difference``: geometric parameters (and every parameter with
  ``--friction``, where the forces are not linear in pi). The model is rebuilt with
  ``params.replace(p = p (1 +- h))`` for two relative steps h1 > h2 (``--rel-steps``,
  default 1e-3 and 1e-4); S is reported at h2; ``step_diff`` is
  |S(h1) - S(h2)| / max(|S(h2)|, 1e-3) and the row is flagged above ``--step-tol``
  (default 1e-3). A parameter at a bound of its valid range (p (1 - h) or p (1 + h)
  refused, or the pose unreachable there) gets the one-sided second-order difference
  away from it (route ``forward-difference`` / ``backward-difference``), never a value
  the user did not give.

``--check`` also differentiates the inertial parameters by central differences (step
h2) and reports ``check_diff`` = |S_route - S_cd| / max(|S_cd|, 1e-3).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import re
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from compare.dataset import _ArgumentError, _error, _Parser, _unexpected
from compare.inputs import metres_hint, nonfinite_keys, overflow_error, plane_hint, quiet_numerics
from compare.mechanisms.pkm_3ups_up.dataset import circle
from compare.models import add_backend_option
from compare.terminal import say
from urdf.errors import PkmXvalError, PoseError
from urdf.files import refuse_existing, write_new
from urdf.pkm_3ups_up.params import MechanismParams, default_params, load_params

MASS_PARAMS = ("m_l", "m_u", "m", "m_c")
INERTIA_PARAMS = tuple(f"{I}_{ax}" for I in ("I_l", "I_u", "I_m", "I_c") for ax in ("xx", "yy", "zz"))
INERTIAL_PARAMS = MASS_PARAMS + INERTIA_PARAMS + ("I_mi",)
GEOMETRIC_PARAMS = ("a", "b", "l_r1", "l_u2", "l_c1", "l_m", "p")
ALL_PARAMS = INERTIAL_PARAMS + GEOMETRIC_PARAMS
_AX = {"xx": 0, "yy": 1, "zz": 2}
# link of the generated URDF -> (mass parameter, inertia parameter)
_LINK_PARAMS = {"cylinder": ("m_u", "I_u"), "rod": ("m_l", "I_l"), "UP_leg": ("m_c", "I_c"),
                "platform": ("m", "I_m")}

OUTPUTS = (
    [(f"peak_abs_F{i}", "N", f"max over the circle of |F_{i}|") for i in (1, 2, 3)]
    + [(f"mean_MCI{i}", "1", f"mean MCI_{i} over the plane grid") for i in (1, 2, 3)]
    + [("mean_MCI", "1", "mean of MCI_1..3 over the plane grid")]
    + [(f"Mci_{r}{c}", "kg", f"M_CI({r},{c}) at the pose") for r in (1, 2, 3) for c in (1, 2, 3) if r <= c]
    + [(f"F{i}", "N", f"driving force F_{i} at the pose") for i in (1, 2, 3)]
)
OUTPUT_NAMES = tuple(o[0] for o in OUTPUTS)
_MCI_PAIRS = [(r, c) for r in range(3) for c in range(3) if r <= c]
S_FLOOR = 1e-3  # |S| below this is compared in absolute terms

__all__ = [
    "ALL_PARAMS", "GEOMETRIC_PARAMS", "INERTIAL_PARAMS", "OUTPUT_NAMES", "Setup", "build_sensitivity_parser",
    "evaluate", "inertial_derivatives", "param_value", "run_sensitivity", "sensitivity_main",
    "sensitivity_table", "with_param",
]


class SensitivityError(PkmXvalError, ValueError):
    """Bad sensitivity arguments."""


# =============================================================== parameters
def param_value(params: MechanismParams, name: str) -> float:
    """Value (SI) of a sensitivity parameter: a scalar field or a diagonal inertia entry."""
    if name in INERTIA_PARAMS:
        base, ax = name[:-3], _AX[name[-2:]]
        return float(params.inertia(base)[ax, ax])
    if name not in ALL_PARAMS:
        raise SensitivityError(f"unknown parameter {name!r}; choose from {', '.join(ALL_PARAMS)}")
    return float(getattr(params, name))


def with_param(params: MechanismParams, name: str, value: float) -> MechanismParams:
    """``params`` with one sensitivity parameter set to ``value`` (validated again)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented Table 3 I_u violation
        if name in INERTIA_PARAMS:
            base, ax = name[:-3], _AX[name[-2:]]
            I = params.inertia(base).copy()
            I[ax, ax] = value
            return params.replace(**{base: I})
        return params.replace(**{name: value})


def _reference(params: MechanismParams):
    from pinmodel import ReferenceModel

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ReferenceModel.from_params(params)


def pi_map(ref) -> np.ndarray:
    """dpi/dphi: (10 (njoints - 1), 16) derivative of Pinocchio's stacked standard
    inertial parameters w.r.t. the masses and diagonal inertias (order
    MASS_PARAMS + INERTIA_PARAMS), from the generated model's link inertials."""
    import pinocchio as pin

    cm = ref.model
    model = cm.model
    names = list(MASS_PARAMS + INERTIA_PARAMS)
    D = np.zeros((10 * (model.njoints - 1), len(names)))
    for link, ine in cm.inertials.items():
        kind = next((k for k in _LINK_PARAMS if link == k or link.endswith("_" + k)), None)
        if kind is None:
            raise SensitivityError(f"link {link!r} of the model has mass but no parameter mapping")
        mname, iname = _LINK_PARAMS[kind]
        fr = model.frames[model.getFrameId(link)]
        jid, X = fr.parentJoint, fr.placement
        rows = slice(10 * (jid - 1), 10 * jid)
        c = X.act(np.asarray(ine.com, dtype=float))
        D[rows, names.index(mname)] += pin.Inertia(1.0, c, np.zeros((3, 3))).toDynamicParameters()
        for ax, k in _AX.items():
            E = np.zeros((3, 3))
            E[k, k] = 1.0
            D[rows, names.index(f"{iname}_{ax}")] += pin.Inertia(
                0.0, np.zeros(3), X.rotation @ E @ X.rotation.T).toDynamicParameters()
    # self-check: pi = D phi + (off-diagonal inertia part) must reproduce the model
    phi = np.array([param_value(ref.params, n) for n in names])
    pi_model = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    rest = np.zeros_like(pi_model)
    for link, ine in cm.inertials.items():
        fr = model.frames[model.getFrameId(link)]
        off = np.asarray(ine.inertia) - np.diag(np.diag(ine.inertia))
        rest[10 * (fr.parentJoint - 1):10 * fr.parentJoint] += pin.Inertia(
            0.0, np.zeros(3), fr.placement.rotation @ off @ fr.placement.rotation.T).toDynamicParameters()
    err = np.abs(D @ phi + rest - pi_model).max()
    if not err <= 1e-9 * max(1.0, np.abs(pi_model).max()):
        raise SensitivityError(f"inertial parameter map does not reproduce the model (error {err:.3g})")
    return D


# =============================================================== per-state derivatives
def _screw_gain(params: MechanismParams) -> float:
    return (2.0 * math.pi / params.p) ** 2  # dM_s/dI_mi


def _force_derivatives(ref, st, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F (3,) and dF/dphi (3, 17) at state st, friction off (phi = INERTIAL_PARAMS)."""
    import pinocchio as pin

    cm, dyn = ref.model, ref.dyn
    model, data = cm.model, cm.data
    out = ref.inverse_dynamics(st, friction=False)  # placements and Jacobians at st.q
    Jc = dyn.constraint_jacobian()
    A = np.zeros((dyn.nv, dyn.nv))
    A[cm.act_v, np.arange(dyn.na)] = 1.0
    A[:, dyn.na:] = Jc.T
    Y = pin.computeJointTorqueRegressor(model, data, st.q, st.qdot, st.qddot)
    dtau = np.zeros((dyn.nv, D.shape[1] + 1))
    dtau[:, :-1] = Y @ D
    dtau[cm.act_v, -1] = _screw_gain(ref.params) * st.qddot[cm.act_v]
    dsol = np.linalg.solve(A, dtau)
    return out.F.copy(), dsol[: dyn.na]


def _mci_derivatives(ref, st, D: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M_CI (3, 3), dM_CI/dphi (3, 3, 17), MCI (3,), dMCI/dphi (3, 17) at st."""
    import pinocchio as pin

    cm = ref.model
    model, data = cm.model, cm.data
    red = ref.reduced(st)
    G, J = st.G, st.J
    g_saved = model.gravity.linear.copy()
    model.gravity.linear = np.zeros(3)
    try:
        zero = np.zeros(model.nv)
        MG = np.stack([pin.computeJointTorqueRegressor(model, data, st.q, zero, G[:, j]) @ D
                       for j in range(G.shape[1])], axis=1)  # (nv, 3, 16): d(M G e_j)/dphi
    finally:
        model.gravity.linear = g_saved
    n = D.shape[1] + 1
    dMred = np.zeros((3, 3, n))
    dMred[:, :, :-1] = np.einsum("vi,vjk->ijk", G, MG)
    dMred[:, :, -1] = _screw_gain(ref.params) * J.T @ J
    Jinv = np.linalg.inv(J)
    dMci = np.einsum("ai,ijk,jb->abk", Jinv.T, dMred, Jinv)
    dMci = 0.5 * (dMci + np.swapaxes(dMci, 0, 1))
    M = red.M_CI
    lam = red.lam
    dlam = np.zeros((3, n))
    for i in range(3):
        d = abs(M[i, i])
        for k in range(3):
            if k != i:
                dlam[i] += np.sign(M[i, k]) * dMci[i, k] / (2.0 * d)
        dlam[i] -= lam[i] * np.sign(M[i, i]) * dMci[i, i] / d
    return M.copy(), dMci, red.MCI.copy(), dlam / (1.0 + lam)[:, None]


def inertial_derivatives(ref, st) -> dict[str, Any]:
    """All regressor-route derivatives at one state (for tests and the CLI):
    {"params": INERTIAL_PARAMS, "F", "dF" (3, 17), "M_CI", "dM_CI" (3, 3, 17), "MCI", "dMCI" (3, 17)}."""
    D = pi_map(ref)
    F, dF = _force_derivatives(ref, st, D)
    M, dM, mci, dmci = _mci_derivatives(ref, st, D)
    return {"params": INERTIAL_PARAMS, "F": F, "dF": dF, "M_CI": M, "dM_CI": dM, "MCI": mci, "dMCI": dmci}


# =============================================================== outputs
_CIRCLE_T0 = tuple(tuple(float(c) + 0.0 for c in x[0]) for x in circle(1)[1:])  # Eq. (31) at t = 0 (+0.0: no -0.0)


@dataclass(frozen=True)
class Setup:
    """Sampling of the outputs (SI). Default pose: the Eq. (31) circle at t = 0."""

    circle_samples: int = 100
    plane_z: float = 1.3
    grid_step: float = 0.1
    grid_extent: float = 1.0
    pose: tuple = _CIRCLE_T0[0]
    vel: tuple = _CIRCLE_T0[1]
    acc: tuple = _CIRCLE_T0[2]
    friction: bool = False

    def circle(self):
        """(r, v, a) of Eq. (31) at t_k = 5 k / N s, k = 0..N-1 (N = circle_samples)."""
        return circle(self.circle_samples)[1:]

    def grid(self) -> np.ndarray:
        n = int(math.floor(2 * self.grid_extent / self.grid_step + 1e-9)) + 1
        xs = -self.grid_extent + self.grid_step * np.arange(n)
        X, Yg = np.meshgrid(xs, xs)  # rows: y, columns: x (x fastest)
        return np.column_stack([X.ravel(), Yg.ravel(), np.full(X.size, self.plane_z)])


def workspace_points(ref, pts: np.ndarray, backend: str = "compiled") -> np.ndarray:
    """The rows of pts that satisfy Eq. (34) (and assemble) for ``ref``."""
    if backend == "compiled":  # each point from the last accepted one, as below
        return pts[ref.batch(pts, kinematics=False, warm="previous", on_error="skip").ok]
    keep, q = [], None
    for k, r in enumerate(pts):
        try:
            q = ref.state(r, q_guess=q).q
        except PoseError:
            continue
        keep.append(k)
    return pts[keep]


def evaluate(params: MechanismParams, setup: Setup, grid_pts: np.ndarray, *, derivs: bool = False,
             ref=None, backend: str = "compiled") -> tuple[np.ndarray, np.ndarray | None, dict]:
    """Outputs y (OUTPUT_NAMES order) for ``params``; with ``derivs`` also dy/dphi
    (len(OUTPUT_NAMES), 17) by the regressor route (friction off only). ``grid_pts``:
    the fixed workspace point set of the plane (evaluated without limit checks).
    ``backend``: the reference's for the outputs; the regressor route is Python."""
    ref = ref or _reference(params)
    if backend == "compiled" and not derivs:
        y, kmax = _evaluate_compiled(ref, setup, grid_pts)
        return y, None, {"peak_sample": kmax}
    fr = setup.friction
    D = pi_map(ref) if derivs else None
    n_out = len(OUTPUT_NAMES)
    y = np.zeros(n_out)
    dy = np.zeros((n_out, len(INERTIAL_PARAMS))) if derivs else None
    info: dict[str, Any] = {}
    # circle: peak |F_i|
    r, v, a = setup.circle()
    q = None
    Fs, dFs = [], []
    for k in range(len(r)):
        st = ref.state(r[k], v[k], a[k], q_guess=q, check=False)
        q = st.q
        if derivs:
            F, dF = _force_derivatives(ref, st, D)
            dFs.append(dF)
        else:
            F = ref.inverse_dynamics(st, friction=fr).F
        Fs.append(F)
    Fs = np.array(Fs)
    kmax = np.argmax(np.abs(Fs), axis=0)
    info["peak_sample"] = kmax.tolist()
    for i in range(3):
        y[i] = abs(Fs[kmax[i], i])
        if derivs:
            dy[i] = np.sign(Fs[kmax[i], i]) * dFs[kmax[i]][i]
    # plane grid: mean MCI
    q = None
    mci, dmci = [], []
    for p in grid_pts:
        st = ref.state(p, q_guess=q, check=False)
        q = st.q
        if derivs:
            _, _, m, dm = _mci_derivatives(ref, st, D)
            dmci.append(dm)
        else:
            m = ref.reduced(st).MCI
        mci.append(m)
    mci = np.array(mci).reshape(-1, 3)
    y[3:6] = mci.mean(axis=0)
    y[6] = mci.mean()
    if derivs:
        dm = np.array(dmci).mean(axis=0)  # (3, 17)
        dy[3:6] = dm
        dy[6] = dm.mean(axis=0)
    # pose
    st = ref.state(np.array(setup.pose), np.array(setup.vel), np.array(setup.acc), check=True)
    if derivs:
        F, dF = _force_derivatives(ref, st, D)
        M, dM, _, _ = _mci_derivatives(ref, st, D)
    else:
        F = ref.inverse_dynamics(st, friction=fr).F
        M = ref.reduced(st).M_CI
    for j, (rr, cc) in enumerate(_MCI_PAIRS):
        y[7 + j] = M[rr, cc]
        if derivs:
            dy[7 + j] = dM[rr, cc]
    y[13:16] = F
    if derivs:
        dy[13:16] = dF
    return y, dy, info


def _evaluate_compiled(ref, setup: Setup, grid_pts: np.ndarray) -> tuple[np.ndarray, list]:
    """The outputs y of :func:`evaluate` by the compiled core (the same states and Newton
    starts) and the circle samples of the peaks."""
    fr = setup.friction
    y = np.zeros(len(OUTPUT_NAMES))
    r, v, a = setup.circle()
    F = ref.batch(r, v, a, friction=fr, check=False, kinematics=False, warm="previous")["F"]
    kmax = np.argmax(np.abs(F), axis=0)
    y[:3] = np.abs(F[kmax, np.arange(3)])
    mci = ref.batch(grid_pts, check=False, kinematics=False, warm="previous")["MCI"].reshape(-1, 3)
    y[3:6] = mci.mean(axis=0)
    y[6] = mci.mean()
    pk = ref.batch(np.array([setup.pose]), np.array([setup.vel]), np.array([setup.acc]), friction=fr,
                   kinematics=False)
    M = pk["M_CI"][0]
    for j, (rr, cc) in enumerate(_MCI_PAIRS):
        y[7 + j] = M[rr, cc]
    y[13:16] = pk["F"][0]
    return y, kmax.tolist()


def _route(out: str, param: str, friction: bool) -> str:
    if param in GEOMETRIC_PARAMS or friction:
        return "central-difference"
    if out.startswith("peak"):
        return "regressor+envelope"
    if "MCI" in out or out.startswith("Mci"):
        return "regressor+chain"
    return "regressor"


def _rel(a: float, b: float) -> float:
    if not (math.isfinite(a) and math.isfinite(b)):
        return float("nan")
    return abs(a - b) / max(abs(b), S_FLOOR)


def _norm(dy: float, p: float, y: float) -> float:
    return dy * p / y if y != 0 and math.isfinite(dy) else float("nan")


def sensitivity_table(params: MechanismParams, setup: Setup, *, names=ALL_PARAMS, rel_steps=(1e-3, 1e-4),
                      step_tol: float = 1e-3, check: bool = False, progress=None,
                      backend: str = "compiled") -> dict[str, Any]:
    """Rows {output, unit, parameter, kind, p, y, dy_dp, S, route, S_h1, step_diff, check_S,
    check_diff, flag} for every output x parameter, plus run information."""
    h1, h2 = rel_steps
    if not (0 < h2 < h1 < 0.5):
        raise SensitivityError(f"--rel-steps {h1:g} {h2:g}: need 0 < H2 < H1 < 0.5")
    t0 = time.perf_counter()
    ref0 = _reference(params)
    grid_pts = workspace_points(ref0, setup.grid(), backend=backend)
    if len(grid_pts) == 0:
        raise SensitivityError(f"no grid point of the plane Z = {setup.plane_z} m lies in the workspace"
                               + plane_hint(params, setup.plane_z))
    try:
        ref0.state(np.array(setup.pose), check=True)
    except PoseError as exc:
        raise SensitivityError(f"--pose {list(setup.pose)}: {exc}") from exc
    use_reg = not setup.friction
    # once: with friction the nominal outputs (no derivatives) are all that is needed
    y0, dy_reg, info = evaluate(params, setup, grid_pts, derivs=use_reg, ref=ref0, backend=backend)

    from compare.generic_sensitivity import difference

    cd_cache: dict[tuple[str, float], tuple[np.ndarray | None, str]] = {}
    nan = np.full(len(OUTPUT_NAMES), np.nan)

    def central(name: str, h: float) -> tuple[np.ndarray, str]:
        """dy/dp at relative step h (absolute at p = 0; one-sided at a bound) and its route."""
        key = (name, h)
        if key not in cd_cache:
            p0 = param_value(params, name)

            def y_at(v: float) -> np.ndarray:
                return evaluate(with_param(params, name, v), setup, grid_pts, backend=backend)[0]

            d, route = difference(y_at, p0, h * (abs(p0) if p0 != 0 else 1.0), y0)
            cd_cache[key] = (nan if d is None else d, route)
        return cd_cache[key]

    rows = []
    for name in names:
        p0 = param_value(params, name)
        kind = "geometric" if name in GEOMETRIC_PARAMS else "inertial"
        cd = cd1 = chk = None
        cd_route = "central-difference"
        if kind == "geometric" or not use_reg:
            (cd, cd_route), (cd1, _) = central(name, h2), central(name, h1)
        elif check:
            chk, _ = central(name, h2)
        for j, (out, unit, _) in enumerate(OUTPUTS):
            route = _route(out, name, setup.friction)
            if route == "central-difference":
                route = cd_route  # one-sided at a bound of the parameter's range
            if cd is not None:
                d = float(cd[j])
                s1 = _norm(float(cd1[j]), p0, y0[j])
            else:
                d = float(dy_reg[j, INERTIAL_PARAMS.index(name)])
                s1 = float("nan")
            S = _norm(d, p0, y0[j])
            step_diff = _rel(s1, S) if cd is not None else float("nan")
            check_S = _norm(float(chk[j]), p0, y0[j]) if chk is not None else float("nan")
            check_diff = _rel(S, check_S) if chk is not None else float("nan")
            flag = bool((math.isfinite(step_diff) and step_diff > step_tol)
                        or (math.isfinite(check_diff) and check_diff > step_tol))
            rows.append({"output": out, "unit": unit, "parameter": name, "kind": kind, "p": p0,
                         "y": float(y0[j]),
                         "dy_dp": d, "S": S, "route": route, "S_h1": s1, "step_diff": step_diff,
                         "check_S": check_S, "check_diff": check_diff, "flag": flag})
        if progress is not None:
            progress(name)
    outputs = [dict(zip(("name", "unit", "description"), o, strict=True)) for o in OUTPUTS]
    return {"rows": rows, "outputs": outputs,
            "setup": {**setup.__dict__, "grid_points_in_workspace": int(len(grid_pts)),
                      "peak_samples": info.get("peak_sample")},
            "rel_steps": [h1, h2], "step_tol": step_tol, "s_floor": S_FLOOR,
            "parameters": params.to_dict(), "seconds": time.perf_counter() - t0}


# =============================================================== formatting
def _fmt(x, digits=6) -> str:
    if isinstance(x, bool):
        return "FLAG" if x else ""
    if isinstance(x, float):
        return "" if not math.isfinite(x) else f"{x:.{digits}g}"
    return str(x)


_COLS = ("output", "unit", "parameter", "kind", "p", "y", "dy_dp", "S", "route", "S_h1", "step_diff",
         "check_S", "check_diff", "flag")


def format_table(result: dict[str, Any], fmt: str) -> str:
    from compare.generic_sensitivity import data_table

    rows = result["rows"]
    data = data_table(result, _COLS, fmt)
    if data is not None:
        return data
    s = result["setup"]
    lines = [
        "# Normalised sensitivities S = (dy/dp)(p/y) of the reference model", "",
        f"Circle (Eq. 31): {s['circle_samples']} samples; plane Z = {s['plane_z']} m, grid step "
        f"{s['grid_step']} m over |X|, |Y| <= {s['grid_extent']} m "
        f"({s['grid_points_in_workspace']} points in "
        f"the workspace); pose r_A = {list(s['pose'])} m, v_A = {[round(x, 6) for x in s['vel']]} m/s, "
        f"vdot_A = {[round(x, 6) for x in s['acc']]} m/s^2; friction {'on' if s['friction'] else 'off'}. "
        f"Central-difference steps h1 = {result['rel_steps'][0]:g}, h2 = {result['rel_steps'][1]:g} "
        f"(S at h2); flag: step_diff or check_diff > {result['step_tol']:g}.", "",
        "| " + " | ".join(_COLS) + " |", "|" + "---|" * len(_COLS)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r[c]) for c in _COLS) + " |")
    return "\n".join(lines) + "\n"


_TERMINAL_COLS = ("output", "unit", "parameter", "y", "S", "step_diff", "route", "flag")


def print_table(result: dict[str, Any], file=None) -> None:
    """The table for a terminal (rich, fitted to its width, cells folded not cut; 4 significant
    digits; the full precision is in --format md/csv/json)."""
    from rich.console import Console
    from rich.table import Table

    of = f"the {result['mechanism']} reference" if "mechanism" in result else "the reference model"
    table = Table(title=f"Normalised sensitivities S = (dy/dp)(p/y) of {of}")
    cols = [c for c in _TERMINAL_COLS if not result["rows"] or c in result["rows"][0]]  # generic: no unit
    # a number folded over two lines reads as another number: numbers and routes keep their
    # line (3 significant digits, the route's first word) and the names fold instead
    cells = [[_fmt(r[c], 3) if c != "route" else re.split("[-+]", str(r[c]))[0] for c in cols]
             for r in result["rows"]]
    fold = ("output", "parameter")
    for i, c in enumerate(cols):
        width = None if c in fold else max([len(c)] + [len(row[i]) for row in cells])
        table.add_column(c, justify="right" if c in ("y", "S", "step_diff") else "left",
                         overflow="fold", no_wrap=c not in fold, min_width=width)
    console = Console(file=file)
    names = [i for i, c in enumerate(cols) if c in ("output", "parameter", "unit")]
    # the whole columns, 6 characters for each folding one, and the rules between columns
    need = sum(col.min_width or 0 for col in table.columns) + 6 * len(fold) + 3 * len(cols) + 1
    if console.width < need:  # too narrow for the grid: one line per row, folded at spaces
        from compare.terminal import fit

        for row in cells:
            print(fit(" / ".join(row[i] for i in names) + ": "
                      + ", ".join(f"{c} {v}" for c, v in zip(cols, row, strict=True)
                                  if v and c not in ("output", "parameter", "unit")), console.width),
                  file=file or sys.stdout)
        return
    for row in cells:
        table.add_row(*row)
    console.print(table)


_ROUTE_WORDS = {"central-difference": "central differences", "forward-difference": "one-sided differences",
                "backward-difference": "one-sided differences", "regressor": "regressor",
                "regressor+envelope": "regressor", "regressor+chain": "regressor"}


def _legend(result: dict[str, Any]) -> str:
    """Title of the tornado plot: the colours and the routes actually used for each kind."""
    parts = []
    for kind, colour in (("inertial", "blue"), ("geometric", "orange"), ("other", "orange")):
        used = sorted({_ROUTE_WORDS.get(r["route"], r["route"]) for r in result["rows"]
                       if r["kind"] == kind and math.isfinite(r["S"])})
        if used:
            parts.append(f"{colour} {kind} ({', '.join(used)})")
    friction = " with friction" if result.get("setup", {}).get("friction") else ""
    return (f"Normalised sensitivity S = (dy/dp)(p/y){friction}; " + ", ".join(parts)
            + "; hatched: step check flagged")


def tornado_plot(result: dict[str, Any], path: str | Path, top: int = 10) -> str:
    """One tornado panel per output: the ``top`` largest |S|, bars sorted, flagged rows hatched.
    Returns the figure title (colours and the differentiation routes used)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outs = [o["name"] for o in result["outputs"]]
    top = max(1, min(top, len({r["parameter"] for r in result["rows"]})))  # a panel has no more bars
    ncol = 4 if len(outs) <= 16 else 6  # a 6-actuator mechanism has 39 outputs
    nrow = math.ceil(len(outs) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 0.32 * top * nrow + 1.2 * nrow), squeeze=False)
    for ax, out in zip(axes.ravel()[: len(outs)], outs, strict=True):
        rows = [r for r in result["rows"] if r["output"] == out and math.isfinite(r["S"])]
        rows = sorted(rows, key=lambda r: abs(r["S"]), reverse=True)[:top][::-1]
        yk = np.arange(len(rows))
        colors = ["tab:blue" if r["kind"] == "inertial" else "tab:orange" for r in rows]
        bars = ax.barh(yk, [r["S"] for r in rows], color=colors)
        for b, r in zip(bars, rows, strict=True):
            if r["flag"]:
                b.set_hatch("//")
                b.set_edgecolor("red")
        ax.set_yticks(yk, [r["parameter"] for r in rows], fontsize=8)
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_title(out, fontsize=9)
        ax.tick_params(axis="x", labelsize=7)
    for ax in axes.ravel()[len(outs):]:
        ax.axis("off")
    title = _legend(result)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format=Path(path).suffix.lstrip(".").lower() or "png")
    plt.close(fig)
    write_new(path, buf.getvalue(), "--plot")
    return title


# =============================================================== CLI
_PROG = "pkm-xval sensitivity"


def build_sensitivity_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``sensitivity`` options to ``parser``."""
    d = Setup()
    parser.description = (parser.description or "") + (
        "Normalised sensitivities S = (dy/dp)(p/y) of peak driving forces on the circle, mean MCI on a "
        "workspace plane, and M_CI and F at a pose, to every numeric mechanism parameter.")
    parser.add_argument("--mechanism", default=None, metavar="NAME",
                        help="mechanism (default: the paper's 3ups_up; others: every parameter of its dataclass, "
                        "outputs on its trajectory and random workspace states)")
    from compare.mechanisms.from_files.inputs import add_robot_option

    add_robot_option(parser)  # --robot PATH: every link's inertial parameters and the armature
    parser.add_argument("--params", metavar="TOML",
                        help="mechanism parameter file (default: the paper's values)")
    # None: not given, so another mechanism can refuse what only 3ups_up implements
    parser.add_argument("--pose", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None,
                        help="pose r_A for M_CI and F, m (default: circle at t = 0; 3ups_up only)")
    parser.add_argument("--vel", type=float, nargs=3, metavar=("VX", "VY", "VZ"), default=None,
                        help="velocity v_A at the pose, m/s (default: circle at t = 0; 3ups_up only)")
    parser.add_argument("--acc", type=float, nargs=3, metavar=("AX", "AY", "AZ"), default=None,
                        help="acceleration vdot_A at the pose, m/s^2 (default: circle at t = 0; 3ups_up only)")
    parser.add_argument("--circle-samples", type=int, default=d.circle_samples,
                        help=f"samples of the circle for peak |F| (default {d.circle_samples})")
    parser.add_argument("--plane-z", type=float, default=None,
                        help=f"plane for mean MCI, m (default {d.plane_z}; 3ups_up only)")
    parser.add_argument("--grid-step", type=float, default=None,
                        help=f"grid spacing, m (default {d.grid_step}; 3ups_up only)")
    parser.add_argument("--grid-extent", type=float, default=None,
                        help=f"grid covers |X|, |Y| <= E, m (default {d.grid_extent}; 3ups_up only)")
    parser.add_argument("--only", metavar="LIST",
                        help="comma list of parameters (default: all); 3ups_up: " + ", ".join(ALL_PARAMS)
                             + "; another mechanism's: the numeric fields of its parameter file "
                             "(an unknown name is refused with the list)")
    parser.add_argument("--rel-steps", type=float, nargs=2, metavar=("H1", "H2"), default=[1e-3, 1e-4],
                        help="relative central-difference steps, H1 > H2 (default 1e-3 1e-4)")
    parser.add_argument("--step-tol", type=float, default=1e-3,
                        help="flag threshold of the step check (default 1e-3)")
    parser.add_argument("--check", action="store_true",
                        help="also differentiate inertial parameters by central differences and compare")
    parser.add_argument("--friction", action=argparse.BooleanOptionalAction, default=None,
                        help="friction on (then every parameter by central differences; default off; "
                        "3ups_up only)")
    parser.add_argument("--format", choices=("md", "csv", "json"), default=None,
                        help="table format (default: from --out suffix, else md)")
    parser.add_argument("--out", metavar="FILE", help="write the table here (default, or -: stdout)")
    parser.add_argument("--plot", metavar="PNG", help="write a tornado plot (PNG)")
    parser.add_argument("--top", type=int, default=10, help="parameters per tornado panel (default 10)")
    parser.add_argument("--quiet", action="store_true", help="no progress messages")
    add_backend_option(parser)
    return parser


# options of the regressor-route run (declared by a mechanism's sensitivity_options) that the
# generic run has no counterpart for (its outputs are on its own trajectory and random states,
# friction off)
_DEFAULT_ONLY = {"pose": "--pose", "vel": "--vel", "acc": "--acc", "plane_z": "--plane-z",
                 "grid_step": "--grid-step", "grid_extent": "--grid-extent"}
_GENERIC_OPTIONS = ("--params", "--only", "--circle-samples", "--rel-steps", "--step-tol", "--check",
                    "--format", "--out", "--plot", "--top", "--quiet", "--backend")


def _regressor_routes(mech) -> bool:
    """Whether ``mech`` declares the options of the regressor-route run (:class:`Setup`)."""
    return set(mech.sensitivity_options) >= set(_DEFAULT_ONLY) | {"friction"}


def _refuse_default_only(args: argparse.Namespace, mech) -> None:
    """A generic mechanism's run refuses, naming it, an option only the regressor-route run
    implements (and the mechanisms that declare it)."""
    from compare.mechanisms import available

    given = [opt for nm, opt in _DEFAULT_ONLY.items() if getattr(args, nm, None) is not None]
    if getattr(args, "friction", None):
        given.append("--friction")
    if given:
        who = [m.name for m in available().values() if _regressor_routes(m)]
        raise SensitivityError(f"sensitivity --mechanism {mech.name} does not support {given[0]} "
                               f"(only {', '.join(who) or 'no installed mechanism'} "
                               f"do{'es' if len(who) == 1 else ''}); it supports {', '.join(_GENERIC_OPTIONS)}")


def _names(only: str | None, allowed: tuple[str, ...] | None = None) -> tuple[str, ...] | None:
    """The --only list (None: all), refusing an empty list and a name listed twice."""
    if only is None:
        return None
    names = tuple(n.strip() for n in only.split(",") if n.strip())
    if not names:
        raise SensitivityError(f"--only {only!r}: no parameter named"
                               + (f"; choose from {', '.join(allowed)}" if allowed else ""))
    twice = [n for i, n in enumerate(names) if n in names[:i]]
    if twice:
        raise SensitivityError(f"--only {only!r}: {twice[0]} is listed twice")
    if allowed is not None:
        bad = [n for n in names if n not in allowed]
        if bad:
            raise SensitivityError(f"--only: unknown parameter(s) {bad}; choose from {', '.join(allowed)}")
    return names


def _progress(args: argparse.Namespace):
    if args.quiet or not sys.stderr.isatty():
        return None

    def progress(name):
        print(f"  done {name}", file=sys.stderr)
    return progress


def _format(args: argparse.Namespace) -> str:
    if args.format is not None:
        return args.format
    suffix = Path(args.out).suffix.lower().lstrip(".") if args.out else ""
    return {"csv": "csv", "json": "json"}.get(suffix, "md")


def _run_generic(args: argparse.Namespace, mech, backend: str) -> int:
    """``sensitivity --mechanism NAME`` for a mechanism other than the paper's."""
    from compare import generic_sensitivity as gs

    _refuse_default_only(args, mech)
    params = mech.load_params(args.params)
    names = _names(args.only)
    result = gs.sensitivity_table(mech, params, names=names, circle_samples=args.circle_samples,
                                  rel_steps=tuple(args.rel_steps), step_tol=args.step_tol, check=args.check,
                                  progress=_progress(args), backend=backend)
    fmt = _format(args)
    _emit(args, result, gs.format_table(result, fmt), fmt, f" of {mech.name}")
    return 0


def _emit(args: argparse.Namespace, result: dict[str, Any], text: str, fmt: str, of: str = "") -> None:
    """The table to ``--out`` (or stdout: at a terminal, without --format, a table that fits its
    width; elsewhere ``text``), the ``--plot``, and the closing line on stderr."""
    written = write_new(args.out, text) if args.out else None
    if written is None:
        if fmt == "md" and args.format is None and sys.stdout.isatty():
            print_table(result)
        else:
            sys.stdout.write(text)
    if args.plot:
        try:
            tornado_plot(result, args.plot, top=args.top)
        except BaseException:  # interrupted or failed: no half of the run's output is left
            if written is not None:
                written.unlink(missing_ok=True)  # the file this run created a moment ago
            raise
    if not args.quiet:
        nflag = sum(r["flag"] for r in result["rows"])
        say(f"{len(result['rows'])} sensitivities{of} in {result['seconds']:.1f} s; {nflag} flagged"
            + (f"; table {args.out}" if args.out else "")
            + (f"; plot {args.plot}" if args.plot else ""), sys.stderr)


def _check_pose(params: MechanismParams, args: argparse.Namespace) -> None:
    """The state of --pose/--vel/--acc through the reference once: a pose outside the workspace
    (with the metres hint) or an overflow is bad input before any differentiation."""
    from compare.mechanisms.pkm_3ups_up.models import inverse_outputs

    def at(v, a):
        out = inverse_outputs("reference", params, [args.pose], [v], [a], friction=bool(args.friction))
        return {k: (x if k in ("model", "diagnostics") else np.asarray(x[0], dtype=float).tolist())
                for k, x in out.items()}

    try:
        out = at(args.vel, args.acc)
    except PoseError as exc:
        raise PoseError(f"--pose {' '.join(f'{x:g}' for x in args.pose)}: {exc}"
                        + metres_hint(params, args.pose)) from exc
    bad = nonfinite_keys(out)
    if bad:
        raise overflow_error(at, args.vel, args.acc, bad, names=("--vel", "--acc"))


def _check_targets(args: argparse.Namespace) -> None:
    """--out and --plot: an existing directory, no existing file (never overwritten), two
    different files, a plot format the figure can be written in."""
    plot = getattr(args, "plot", None)
    for target, option in ((args.out, "--out"), (plot, "--plot")):
        if target is None:
            continue
        if not str(target).strip():
            raise SensitivityError(f"{option} {target!r}: empty file name")
        parent = Path(target).resolve().parent
        if not parent.is_dir():
            raise SensitivityError(f"{target!r}: directory {str(parent)!r} does not exist")
        refuse_existing([target], option)
    if plot is not None:
        if args.out is not None and Path(args.out).resolve() == Path(plot).resolve():
            raise SensitivityError(f"--out and --plot name the same file {plot!r}")
        from matplotlib.backend_bases import FigureCanvasBase  # what savefig writes

        suffix = Path(plot).suffix.lstrip(".").lower() or "png"
        formats = sorted(FigureCanvasBase.get_supported_filetypes())
        if suffix not in formats:
            raise SensitivityError(f"--plot {plot!r}: format {suffix!r} not supported; "
                                   f"use a name ending in one of {', '.join('.' + f for f in formats)}")


def run_sensitivity(args: argparse.Namespace) -> int:
    """Run ``pkm-xval sensitivity`` with parsed arguments; 0 on success, 2 on an input error."""
    try:
        from compare.mechanisms.from_files.inputs import mechanism_of

        mech = mechanism_of(args)  # --mechanism NAME or --robot PATH
        if args.out == "-":  # the usual name of standard output
            args.out = None
        _check_targets(args)  # before the minutes of computing
        # the options both runs implement, checked alike
        if args.circle_samples < 1:
            raise SensitivityError(f"--circle-samples {args.circle_samples}: must be >= 1")
        if not (math.isfinite(args.step_tol) and args.step_tol > 0):
            raise SensitivityError(f"--step-tol {args.step_tol:g}: must be > 0")
        if args.top < 1:
            raise SensitivityError(f"--top {args.top}: must be >= 1")
        from compare.generic_sensitivity import check_rel_steps

        check_rel_steps(args.rel_steps)
        from pinmodel.compiled import check_backend

        backend = check_backend(args.backend)
        if not _regressor_routes(mech):
            return _run_generic(args, mech, backend)
        d = Setup()
        for nm in _DEFAULT_ONLY:  # the paper's defaults for what was not given
            if getattr(args, nm, None) is None:
                setattr(args, nm, list(getattr(d, nm)) if nm in ("pose", "vel", "acc") else getattr(d, nm))
        for nm in ("grid_step", "grid_extent", "plane_z"):
            v = getattr(args, nm)
            if not (math.isfinite(v) and v > 0):
                raise SensitivityError(f"--{nm.replace('_', '-')} {v}: must be > 0")
        for nm in ("pose", "vel", "acc"):
            if not all(math.isfinite(x) for x in getattr(args, nm)):
                raise SensitivityError(f"--{nm}: components must be finite")
        names = _names(args.only, ALL_PARAMS) or ALL_PARAMS
        fmt = _format(args)
        params = load_params(args.params) if args.params is not None else default_params()
        _check_pose(params, args)
        setup = Setup(circle_samples=args.circle_samples, plane_z=args.plane_z, grid_step=args.grid_step,
                      grid_extent=args.grid_extent, pose=tuple(args.pose), vel=tuple(args.vel),
                      acc=tuple(args.acc), friction=bool(args.friction))
        progress = _progress(args)
        result = sensitivity_table(params, setup, names=names, rel_steps=tuple(args.rel_steps),
                                   step_tol=args.step_tol, check=args.check, progress=progress, backend=backend)
        _emit(args, result, format_table(result, fmt), fmt)
        return 0
    except PkmXvalError as exc:
        return _error(exc, _PROG)
    except OSError as exc:
        return _error(f"{exc.strerror or exc}: {exc.filename or ''}".strip(": "), _PROG)
    except KeyboardInterrupt:
        print(f"{_PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - never a traceback: one line, exit 2
        return _error(_unexpected(exc), _PROG)


def sensitivity_main(argv: list[str] | None = None) -> int:
    """Entry point of ``pkm-xval sensitivity`` (own parser); returns the exit code."""
    parser = build_sensitivity_parser(_Parser(prog=_PROG))
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        return _error(exc, _PROG)
    except SystemExit as exc:
        return int(exc.code or 0)
    with quiet_numerics():
        return run_sensitivity(args)


if __name__ == "__main__":
    with contextlib.suppress(BrokenPipeError):
        sys.exit(sensitivity_main())
