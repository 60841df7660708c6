"""Redundant closure rows: assemble with every joint free, pick independent rows, solve on them.

Robot files close planar loops with 6D constraints (6 rows of rank 3), hinges with two
points (6 rows of rank 5), Delta-like robots with 18 rows of rank 9. The reference
(:mod:`pinmodel.kinematics`, :mod:`pinmodel.dynamics`) needs independent rows:

1. **Assembly** from the description's home (the closure file's ``home``, else zero):
   Gauss-Newton on the closure residual c(q) alone, every joint free, minimum-norm steps
   ``dq = -pinv(J_c) c`` (damped to 0.5 rad or m), until every translation row is below
   ``ASSEMBLY_TOL * L`` and every rotation row below ``ASSEMBLY_TOL`` rad, then one
   more step (the last step halves the rounding of the stopping test). ``L`` is the
   mechanism's size: the largest distance of a joint or closure frame from the world
   origin at home (so that a centimetre mechanism converges to its own rounding).
   Actuated joints the home names (``--home``, the closure file's ``home``) are first
   held at their values, the loops closed by the other joints: a user's motor angles
   stay as given (least-norm steps over every joint would move them too, e.g. Cassie's
   hip roll by 0.4 rad for a knee loop); if the loops cannot close so, every joint is
   free.
2. **Rank** of J_c at the assembled configuration, rows scaled to one unit (translation
   rows divided by L): the singular values above ``RANK_TOL * sigma_max`` count
   (``RANK_TOL`` = 1e-9). The independent rows are the first ``rank`` pivots of a
   column-pivoted QR of the scaled J_c^T (Businger-Golub), i.e. rows of J_c picked
   greedily by the size of what they add.
3. The model is rebuilt on those rows (a closure file whose ``axes`` keep them, world
   axes), its ``home`` = the assembled configuration, so that Newton on the task
   coordinates starts on the assembled branch. On the constant-rank neighbourhood the
   selected rows' zero set is the full one (constant-rank theorem).

Closure forces in redundant rows are not unique: :func:`least_norm_reactions` returns
the least-norm ones over *all* rows (``pinv(J_c^T) J_sel^T lambda_sel``, the same
generalised force), flagged ``unique = False``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from pinmodel.model import LWA, ClosedLoopModel, mechanism_size
from urdf.closure import ClosureSpec
from urdf.errors import AssemblyError, DescriptionError

RANK_TOL = 1e-9  # singular values of the scaled J_c below RANK_TOL * sigma_max count as zero
ASSEMBLY_TOL = 1e-12  # relative to the mechanism's size L (translation rows), rad (rotation rows)
ASSEMBLY_MAX = 200  # Gauss-Newton iterations
MAX_STEP = 0.5  # rad or m per iteration
STALL_CHECK = 20  # iterations between progress checks of the assembly
NUDGE = 0.05  # rad or m: the nudge off a stalled (straight) configuration
#: a smallest gap below this (relative) that never reaches ASSEMBLY_TOL: the loops nearly
#: close, the file's numbers are off by rounding, not its lengths or its home
ALMOST_CLOSED = 1e-5


@dataclass(frozen=True)
class Rows:
    """Closure rows of a description at its assembled home.

    Attributes
    ----------
    names : (closure, axis label) per row of the description, e.g. ("pin", "y") or ("weld", "ry").
    independent, redundant : indices into ``names``.
    rank : rank of J_c.   tol : RANK_TOL (relative to the largest singular value).
    singular_values : of the scaled J_c, descending.
    length : the mechanism's size L, m.
    q_home : the assembled configuration (nv,).   gap : largest residual after assembly (m or rad).
    iterations : Gauss-Newton iterations used.
    nv : tree DOF.   mobility : nv - rank.
    """

    names: tuple[tuple[str, str], ...]
    independent: tuple[int, ...]
    redundant: tuple[int, ...]
    rank: int
    tol: float
    singular_values: tuple[float, ...]
    length: float
    q_home: np.ndarray
    gap: float
    iterations: int
    nv: int
    mobility: int


def _rows(m: ClosedLoopModel, q: np.ndarray):
    """Residual, Jacobian (world axes, selected axes) and a per-row 'is translation' mask."""
    model, data = m.model, m.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    r, J, lin = [], [], []
    for c, f1, f2, axes in m.closure_frames:
        p1, p2 = data.oMf[f1.frame_id], data.oMf[f2.frame_id]
        J1 = pin.getFrameJacobian(model, data, f1.frame_id, LWA)
        J2 = pin.getFrameJacobian(model, data, f2.frame_id, LWA)
        if c.type == "point":
            rr, JJ = p1.translation - p2.translation, J1[:3] - J2[:3]
        else:
            rr = np.concatenate([p1.translation - p2.translation, p2.rotation @ pin.log3(p2.rotation.T @ p1.rotation)])
            JJ = J1 - J2
        r.append(rr[axes])
        J.append(JJ[axes])
        lin.append(np.asarray(axes) < 3)
    return np.concatenate(r), np.vstack(J), np.concatenate(lin)


def assemble(m: ClosedLoopModel, q0: np.ndarray, length: float,
             held: tuple[int, ...] = ()) -> tuple[np.ndarray, float, int]:
    """Close every loop from ``q0`` with all joints free but the velocity indices ``held``
    (module docstring, step 1).

    Raises
    ------
    AssemblyError
        With the largest closure gap and the closure (loop) it belongs to.
    """
    q = q0.copy()
    converged_once = False
    best = least = np.inf
    free = np.ones(m.model.nv)
    free[list(held)] = 0.0
    for it in range(1, ASSEMBLY_MAX + 1):
        r, J, lin = _rows(m, q)
        J = J * free
        scale = np.where(lin, 1.0 / length, 1.0)
        rs = r * scale
        err = np.abs(rs).max()
        least = min(least, err)
        if err < ASSEMBLY_TOL:
            if converged_once:
                return q, float(np.abs(r).max()), it
            converged_once = True
        if it % STALL_CHECK == 0:
            # Gauss-Newton stalls at configurations where the loop is stretched straight
            # (J_c loses rank there, e.g. a four-bar's links collinear at zero): a small
            # deterministic nudge off that set lets it continue
            if err > 0.5 * best:
                q = pin.integrate(m.model, q, free * NUDGE * np.cos(np.arange(m.model.nv) * 2.4 + it))
            best = min(best, err)
        dq = np.linalg.lstsq(J * scale[:, None], rs, rcond=None)[0]
        step = np.abs(dq).max()
        q = pin.integrate(m.model, q, -dq * (MAX_STEP / step if step > MAX_STEP else 1.0))
    r, _, lin = _rows(m, q)
    k = int(np.argmax(np.abs(r) * np.where(lin, 1.0 / length, 1.0)))
    names = _row_names(m)
    unit = "m" if lin[k] else "rad"
    c = next(c for c, *_ in m.closure_frames if c.name == names[k][0])
    also = ""
    if not lin[k] and lin.any():  # the translation gap too: a length in mm shows there
        t = int(np.flatnonzero(lin)[np.argmax(np.abs(r[lin]))])
        also = (f", largest translation gap {abs(r[t]):.3g} m (row {names[t][1]} of {names[t][0]!r}; the robot is "
                f"{length:.3g} m across)")
    how = "every joint free" if not held else f"{len(held)} actuated joints held at home"
    if least < ALMOST_CLOSED:
        # the loops nearly close and Gauss-Newton cannot finish: rows no motion can zero
        raise AssemblyError(
            f"the loops cannot be closed exactly: the smallest closure gap reached is {least:.2g} (translation rows "
            f"relative to the robot's size {length:.3g} m, rotation rows in rad), not the {ASSEMBLY_TOL:g} an "
            f"assembly needs (now {abs(r[k]):.3g} {unit} in closure {c.name!r}, {c.link1} - {c.link2}, after "
            f"{ASSEMBLY_MAX} iterations with {how}): frames or axes off by rounding (rpy 1.5708 for pi/2 tilts an "
            "axis by 3.7e-6 rad; a planar loop closed as a hinge then has rows its joints cannot zero); write the "
            "angles in full (1.5707963267948966), or close the loop by fewer rows (a point)")
    raise AssemblyError(f"the loops cannot be closed from home: largest closure gap {abs(r[k]):.3g} {unit} "
                        f"(row {names[k][1]}) in closure {c.name!r} ({c.link1} - {c.link2}){also} after "
                        f"{ASSEMBLY_MAX} Gauss-Newton iterations with {how}; give a home closer to an "
                        "assembly, or check the file's lengths (metres)")


_LABELS = ("x", "y", "z", "rx", "ry", "rz")


def _row_names(m: ClosedLoopModel) -> list[tuple[str, str]]:
    return [(c.name, _LABELS[a]) for c, _, _, axes in m.closure_frames for a in axes]


def closure_rows(urdf_text: str, spec: ClosureSpec, rank_tol: float = RANK_TOL) -> tuple[Rows, ClosedLoopModel]:
    """Assemble the description and find its independent closure rows (steps 1-2).

    Returns the :class:`Rows` and the lenient model (all rows) they refer to.
    """
    full = ClosedLoopModel(urdf_text, spec, check_dof=False)
    length = mechanism_size(full, full.q_home)
    held = tuple(full.v_index(j, "home") for j in spec.actuated_joints if j in spec.home)
    try:
        q, gap, its = assemble(full, full.q_home, length, held)
    except AssemblyError:
        if not held:
            raise
        q, gap, its = assemble(full, full.q_home, length)
    _, J, lin = _rows(full, q)
    Js = J * np.where(lin, 1.0 / length, 1.0)[:, None]
    sv = np.linalg.svd(Js, compute_uv=False)
    rank = int(np.sum(sv > rank_tol * sv[0])) if sv.size and sv[0] > 0 else 0
    _, _, piv = scipy.linalg.qr(Js.T, mode="economic", pivoting=True)
    indep = tuple(sorted(int(i) for i in piv[:rank]))
    red = tuple(i for i in range(len(J)) if i not in indep)
    nv = full.model.nv
    return Rows(names=tuple(_row_names(full)), independent=indep, redundant=red, rank=rank, tol=rank_tol,
                singular_values=tuple(float(s) for s in sv), length=length, q_home=q, gap=gap, iterations=its,
                nv=nv, mobility=nv - rank), full


def independent_spec(spec: ClosureSpec, full: ClosedLoopModel, rows: Rows) -> ClosureSpec:
    """The closure spec keeping the independent rows only, home = the assembled configuration."""
    keep = set(rows.independent)
    closures, k = [], 0
    for c, _, _, axes in full.closure_frames:
        sel = tuple(int(a) for i, a in enumerate(axes) if k + i in keep)
        k += len(axes)
        if sel:
            closures.append(dataclasses.replace(c, axes=sel))
    home = {name: float(rows.q_home[full.model.idx_vs[full.model.getJointId(name)]])
            for name in full.model.names[1:]}
    return dataclasses.replace(spec, closures=tuple(closures), home=home)


def task_rank(full: ClosedLoopModel, rows: Rows, actuated: bool = False) -> int:
    """Rank of [J_c; J_t] (``actuated``: [J_c; J_t; S], S the actuated joints' selector)
    at the assembled home: the independent closure rows and the task point's rows (world
    axes), translation rows divided by the mechanism's size."""
    _, J, lin = _rows(full, rows.q_home)
    Js = (J * np.where(lin, 1.0 / rows.length, 1.0)[:, None])[list(rows.independent)]
    pin.computeJointJacobians(full.model, full.data, rows.q_home)
    pin.updateFramePlacements(full.model, full.data)
    Jt = pin.getFrameJacobian(full.model, full.data, full.ref.frame_id, LWA)[:3][full.ref_axes] / rows.length
    A = np.vstack([Js, Jt])
    if actuated:
        S = np.zeros((len(full.act_v), full.model.nv))
        S[np.arange(len(full.act_v)), full.act_v] = 1.0
        A = np.vstack([A, S])
    sv = np.linalg.svd(A, compute_uv=False)
    return int(np.sum(sv > rows.tol * sv[0]))


def actuation_rank(m: ClosedLoopModel, q: np.ndarray) -> tuple[int, int]:
    """(rank of [S^T J_c^T], nv) at q, on the model's (independent) rows."""
    _, J, _ = _rows(m, q)
    A = np.zeros((m.model.nv, len(m.act_v) + len(J)))
    A[m.act_v, np.arange(len(m.act_v))] = 1.0
    A[:, len(m.act_v):] = J.T
    sv = np.linalg.svd(A, compute_uv=False)
    return int(np.sum(sv > RANK_TOL * sv[0])), m.model.nv


def idle_motions(full: ClosedLoopModel, rows: Rows) -> list[dict[str, float]]:
    """Motions that keep the loops closed and move no actuated joint (the idle DOFs), each
    as joint -> rate component (unit vector; components below 1e-6 left out)."""
    _, J, _ = _rows(full, rows.q_home)
    J = J[list(rows.independent)]
    S = np.zeros((len(full.act_v), full.model.nv))
    S[np.arange(len(full.act_v)), full.act_v] = 1.0
    A = np.vstack([J, S])
    _, sv, Vt = np.linalg.svd(A)
    null = Vt[int(np.sum(sv > RANK_TOL * sv[0])):]
    names = list(full.model.names[1:])
    out = []
    for v in null:
        v = v / v[np.argmax(np.abs(v))]
        out.append({names[i]: float(v[i]) for i in np.flatnonzero(np.abs(v) > 1e-6)})
    return out


def _idle_joints(full: ClosedLoopModel, motions: list[dict[str, float]]) -> tuple[tuple[str, ...], list[dict]]:
    """One joint per idle motion whose coordinate, added to the coordinates, determines
    the idle motions (the first pivots of a column-pivoted QR of the idle basis), and the
    idle motions re-expressed so that motion k turns idle joint k at unit rate and the
    other idle joints not at all."""
    names = list(full.model.names[1:])
    N = np.array([[m.get(n, 0.0) for n in names] for m in motions])
    _, _, piv = scipy.linalg.qr(N, mode="economic", pivoting=True)
    cols = sorted(int(i) for i in piv[: len(motions)])
    N = np.linalg.solve(N[:, cols], N)
    out = [{names[i]: float(v[i]) for i in np.flatnonzero(np.abs(v) > 1e-9)} for v in N]
    return tuple(names[i] for i in cols), out


@dataclass(frozen=True)
class ClosureReactions:
    """Closure forces over all rows of the description (world axes; force on link1).

    ``unique`` is False when rows are redundant: ``lam`` is then the least-norm choice
    among the forces that give the same generalised force J_c^T lam."""

    names: tuple[tuple[str, str], ...]
    lam: np.ndarray
    unique: bool


class RedundantModel:
    """A description whose closure rows may be redundant, made solvable.

    Attributes
    ----------
    rows : the :class:`Rows` at the assembled home.
    model : the :class:`ClosedLoopModel` on the independent rows (kinematics, dynamics,
        the compiled backend use it as any model). With idle DOFs its coordinates and
        actuated joints are the description's followed by ``idle_joints`` (see
        :mod:`pinmodel.idle`).
    idle_joints : one joint per idle DOF (empty when there is none).
    task : True when the description's coordinates are a task point and it has idle DOFs:
        the model's coordinates are then the actuated and idle joints all the same, and
        :func:`pinmodel.idle.task_state` maps the point's states onto them.
    idle_motions : the idle DOFs as joint -> rate component at the assembled home.
    na : the description's actuated joints.
    full : the model with all rows (for :meth:`reactions`).
    """

    def __init__(self, urdf_text: str, spec: ClosureSpec, rank_tol: float = RANK_TOL):
        self.rows, self.full = closure_rows(urdf_text, spec, rank_tol)
        r = self.rows
        nt = len(spec.coordinate_joints) or len(spec.reference_axes)
        na = len(spec.actuated_joints)
        self.idle_joints: tuple[str, ...] = ()
        self.idle_motions: list[dict[str, float]] = []
        self.task = False  # idle DOFs with a task point as coordinates (pinmodel.idle.task_state)
        numbers = (f"mobility {r.mobility} (tree DOF {r.nv} - {r.rank} independent closure rows, rank tolerance "
                   f"{r.tol:g})")
        if r.mobility > nt:
            # idle DOFs: motions that keep the loops closed and move no actuated joint
            self.idle_motions = idle_motions(self.full, r)
            ni = len(self.idle_motions)
            if nt + ni != r.mobility or na != nt:
                raise DescriptionError(
                    f"{numbers}, {ni} idle, {nt} coordinates, {na} actuated joints: the coordinates do not "
                    "determine the non-idle motion (mobility must be coordinates + idle, one actuator each)")
            if tuple(spec.coordinate_joints) != tuple(spec.actuated_joints):
                # a task point: it must see the idle DOFs as the actuators do (the idle motions
                # move neither), so that the point determines the non-idle motion
                kt, kta = task_rank(self.full, r), task_rank(self.full, r, actuated=True)
                if not kt == kta == r.nv - ni:
                    raise DescriptionError(
                        f"{numbers}, {ni} idle, {nt} task coordinates: rank [J_c; J_t] = {kt}, rank [J_c; J_t; "
                        f"S] = {kta}, both must be tree DOF - idle = {r.nv - ni}: the task point does not "
                        "determine the non-idle motion (the idle motions move it, or it misses a DOF)")
                self.task = True
            self.idle_joints, self.idle_motions = _idle_joints(self.full, self.idle_motions)
        elif r.mobility < nt:
            raise DescriptionError(f"{numbers} < {nt} coordinates: the coordinates are not independent")
        if na != nt:
            raise DescriptionError(f"{na} actuated joints for {nt} coordinates ({numbers}): the actuator forces "
                                   "are not unique" if na > nt else
                                   f"{na} actuated joints for {nt} coordinates ({numbers}): they cannot drive it")
        self.spec = independent_spec(spec, self.full, r)
        self.independent_spec = self.spec  # the description on its independent rows, as written (input (a))
        if self.idle_joints:
            # the idle joints become coordinates with a generalised force of their own, held
            # at zero by pinmodel.idle (their accelerations follow from the dynamics)
            aug = tuple(spec.actuated_joints) + self.idle_joints
            self.spec = dataclasses.replace(self.spec, actuated_joints=aug, coordinate_joints=aug)
        self.model = ClosedLoopModel(urdf_text, self.spec)
        k, nv = actuation_rank(self.model, r.q_home)
        if k < nv:
            raise DescriptionError(
                f"actuation: [S^T J_c^T] has rank {k} < {nv} (tree DOF) at the assembled home (rank tolerance "
                f"{r.tol:g}): the actuated joints {list(spec.actuated_joints)} cannot produce every motion")
        self.na = na

    @property
    def redundant(self) -> bool:
        return bool(self.rows.redundant)

    def reactions(self, q: np.ndarray, lam_selected: np.ndarray) -> ClosureReactions:
        """Least-norm closure forces over all rows giving the generalised force of
        ``lam_selected`` (the reduced model's ``InverseDynamicsResult.lam``) at ``q``."""
        _, J, _ = _rows(self.full, q)
        tau = J[list(self.rows.independent)].T @ lam_selected
        lam = np.linalg.lstsq(J.T, tau, rcond=None)[0]
        return ClosureReactions(names=self.rows.names, lam=lam, unique=not self.redundant)
