"""The two routes of ``pkm-xval sensitivity``: the regressor (exact, inertial parameters)
and differences (every other parameter; every parameter with friction).

- ``regressor`` for the *inertial* parameters, found by the model itself: a parameter is
  inertial when changing it leaves the kinematics (joint placements, closures, limits,
  gravity, URDF joint axes) unchanged and moves Pinocchio's stacked standard inertial
  parameters pi (10 per joint body: m, m c, I about the joint origin; the order of
  ``Inertia.toDynamicParameters``) and the armature linearly (second difference at steps
  of 10 % of the parameter below 1e-12 of pi; central, or one-sided away from a bound of
  the parameter's range, so a rotor inertia of 0 is still inertial). dpi/dp is the
  difference of the generated models' pi over that stencil, exact for a linear map up to
  rounding. Then tau_tree = Y(q, qdot, qddot) pi + armature qddot is linear in p
  (Y = ``pinocchio.computeJointTorqueRegressor``); F and the closure forces solve
  [S^T J_c^T] [F; lambda] = tau_tree, so dF/dp = rows of [S^T J_c^T]^-1 (Y dpi/dp +
  darm/dp qddot). M_red = G^T M G is linear in pi in the same way (column j of M G is
  Y(q, 0, G e_j) pi at zero gravity, plus diag(armature) G e_j), M_CI = J^-T M_red J^-1,
  and MCI_i = ln(1 + lambda_i) is differentiated analytically (valid away from zero
  entries of M_CI). Route names by output: ``regressor`` (F at the point state),
  ``regressor+envelope`` (peak abs(F_i): sign(F_i) dF_i/dp at the argmax sample, the
  derivative of the sampled maximum where the argmax is unique), ``regressor+chain``
  (M_CI, MCI and their means: through the chain above).
- differences for every other parameter: the model is rebuilt at p (1 +- h) (absolute
  steps where p = 0) and every state solved again, second order: ``central-difference``,
  or where p - h or p + h is invalid (p at a bound of its range) or a state is unreachable
  there, the one-sided three-point formula away from it (``forward-difference`` /
  ``backward-difference``), never a value the user did not give; where neither side can
  be used, ``not differentiable (why)``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from compare.sensitivity.parameters import param_value, with_param
from urdf.errors import PkmXvalError

LINEARITY_STEP = 0.1
LINEAR_TOL = 1e-12


def _pi(model) -> np.ndarray:
    """Pinocchio's stacked standard inertial parameters of every joint body."""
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


def forces(dyn, st, dpi=None, darm=None, friction: bool = False):
    """F at state ``st`` and (with directions dpi (n_pi, k), darm (nv, k); friction off) dF/dp
    (na, k), one column per direction."""
    import pinocchio as pin

    m = dyn.m
    out = dyn.inverse(st, friction=friction)
    if dpi is None:
        return out.F, None
    Jc = dyn.constraint_jacobian()
    A = np.zeros((dyn.nv, dyn.nv))
    A[m.act_v, np.arange(dyn.na)] = 1.0
    A[:, dyn.na:] = Jc.T
    Y = pin.computeJointTorqueRegressor(m.model, m.data, st.q, st.qdot, st.qddot)
    dtau = Y @ dpi + darm * st.qddot[:, None]
    return out.F, np.linalg.solve(A, dtau)[: dyn.na]


def mci(dyn, st, dpi=None, darm=None):
    """M_CI, MCI at state ``st`` and (with directions) their derivatives (..., k)."""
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


def regressor_route(output: str) -> str:
    """The regressor route's name for ``output`` (see the module docstring)."""
    if output.startswith("peak"):
        return "regressor+envelope"
    if "MCI" in output or output.startswith("Mci"):
        return "regressor+chain"
    return "regressor"
