"""The paper's studies (docs/mechanism.md section 6): the circular path of Eq. (31), the workspace
planes Z = 1.2, 1.3, 1.4 m within Eq. (34), and the X / Y lines of Fig. 9.

Every study is evaluated on each requested model (``reference``, ``exact``,
``published``) into a :class:`compare.models.Batch`; claims (``compare.mechanisms.pkm_3ups_up.claims``)
and figures (``compare.mechanisms.pkm_3ups_up.figures``) read only the :class:`Studies` object built here.

Choices (SI units throughout):

- Circle: ``n_circle`` samples of t in [0, 5) s (one period, endpoint excluded),
  analytic v_A and vdot_A; evaluated at the full state (friction as requested).
- Planes: a square lattice x = k*step, y = j*step (k, j integers, so the lattice is
  the same on every plane and symmetric about both axes), filtered by the numpy
  workspace check of Eq. (34) (stroke l_min..l_max, spherical- and universal-joint
  angles). M_CI depends only on the pose, so the planes are evaluated **at rest**
  (v_A = vdot_A = 0, friction off): only L, M_CI, lambda and MCI are used there.
  Default step 0.05 m: about 1200 + 990 + 750 = 2940 reference states (~2 s).
- Lines (Fig. 9): y = 0 (along X) and x = 0 (along Y) on Z = 1.3 m, step 0.01 m,
  the contiguous workspace segment through the origin, at rest.
- Poses the reference cannot assemble (AssemblyError / SingularPoseError /
  WorkspaceError despite the numpy pre-check) are dropped from the study and
  recorded in ``Studies.skipped``; the plane ``valid`` masks are updated.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from compare.mechanisms.pkm_3ups_up.models import MODELS, exact_batch, published_batch, reference_batch
from compare.models import Batch
from explicit.pkm_3ups_up.geometry import pose, workspace_mask
from urdf.errors import InputShapeError, PoseError
from urdf.pkm_3ups_up.params import MechanismParams

__all__ = [
    "CIRCLE_PERIOD",
    "CIRCLE_RADIUS",
    "CIRCLE_Z",
    "DEFAULT_GRID_STEP",
    "DEFAULT_LINE_STEP",
    "PLANE_Z",
    "Grid",
    "Line",
    "Studies",
    "axis_line",
    "circle_states",
    "concat_batches",
    "in_workspace",
    "plane_grid",
    "run_studies",
    "study_size",
]

CIRCLE_RADIUS = 0.3  # m (Eq. 31)
CIRCLE_Z = 1.3  # m
CIRCLE_OMEGA = 0.4 * math.pi  # rad/s
CIRCLE_PERIOD = 2.0 * math.pi / CIRCLE_OMEGA  # 5 s
PLANE_Z = (1.2, 1.3, 1.4)  # m (Figs. 10, 11)
LINE_Z = 1.3  # m (Fig. 9)
DEFAULT_GRID_STEP = 0.05  # m
DEFAULT_LINE_STEP = 0.01  # m


# ------------------------------------------------------------------ states
def circle_states(n: int = 500) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (31): X = 0.3 cos(0.4 pi t), Y = 0.3 sin(0.4 pi t), Z = 1.3 m.

    Returns ``(t, r, v, a)``: t (n,) s, uniformly in [0, 5) s (endpoint excluded, so
    the samples tile one period); r (n, 3) m, v (n, 3) m/s, a (n, 3) m/s^2 analytic.
    """
    n = int(n)
    if n < 2:
        raise InputShapeError(f"n_circle = {n}: need at least 2 samples")
    t = np.arange(n) * (CIRCLE_PERIOD / n)
    w = CIRCLE_OMEGA
    c, s = np.cos(w * t), np.sin(w * t)
    R = CIRCLE_RADIUS
    zero = np.zeros(n)
    r = np.column_stack([R * c, R * s, np.full(n, CIRCLE_Z)])
    v = np.column_stack([-R * w * s, R * w * c, zero])
    a = np.column_stack([-R * w * w * c, -R * w * w * s, zero])
    return t, r, v, a


def in_workspace(params: MechanismParams, r: np.ndarray) -> np.ndarray:
    """(N,) bool: pose r (N, 3) satisfies every limit of Eq. (34) (numpy, no Pinocchio)."""
    r = np.asarray(r, float)
    return workspace_mask(params, pose(params, r, check_workspace=False)) & (r[:, 2] > 0)


def _default_params(params):
    if params is not None:
        return params
    import warnings

    from urdf.pkm_3ups_up.params import default_params

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return default_params()


def _lattice(params: MechanismParams, step: float) -> np.ndarray:
    """Symmetric 1-D lattice k*step covering every reachable horizontal offset."""
    if not (step > 0 and math.isfinite(step)):
        raise InputShapeError(f"grid step = {step!r} m: must be a positive finite length")
    # |r_A horizontal| <= |A_i - B_i| + |b_i| + |a_i| <= l_max + b + a
    K = int(math.ceil((params.l_max + params.b + params.a) / step))
    return np.arange(-K, K + 1) * step


@dataclass(frozen=True)
class Grid:
    """Workspace points of the plane Z = ``z`` on a square lattice.

    ``x`` (nx,), ``y`` (ny,) m: lattice coordinates (trimmed to the rows/columns that
    hold a valid point); ``valid`` (ny, nx) bool: inside Eq. (34); ``r`` (N, 3) m:
    the valid points in row-major order (y outer, x inner); ``index`` (N, 2) int:
    (iy, ix) of each point of ``r``.
    """

    z: float
    step: float
    x: np.ndarray
    y: np.ndarray
    valid: np.ndarray
    r: np.ndarray
    index: np.ndarray

    @property
    def n(self) -> int:
        return self.r.shape[0]

    def to_map(self, values: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Scatter per-point ``values`` (N,) onto an (ny, nx) array, NaN off the workspace."""
        out = np.full(self.valid.shape, np.nan)
        vals = np.asarray(values, float)
        if mask is not None:
            vals = np.where(mask, vals, np.nan)
        out[self.index[:, 0], self.index[:, 1]] = vals
        return out

    def restrict(self, keep: np.ndarray) -> Grid:
        """The same grid with only the points ``keep`` (N,) bool."""
        keep = np.asarray(keep, bool)
        valid = np.zeros_like(self.valid)
        idx = self.index[keep]
        valid[idx[:, 0], idx[:, 1]] = True
        return Grid(self.z, self.step, self.x, self.y, valid, self.r[keep], idx)


def plane_grid(z: float, step: float = DEFAULT_GRID_STEP, params: MechanismParams | None = None) -> Grid:
    """Points of the plane Z = ``z`` (m) inside Eq. (34) on the lattice (k*step, j*step)."""
    p = _default_params(params)
    s = _lattice(p, float(step))
    X, Y = np.meshgrid(s, s)
    r = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, float(z))])
    ok = in_workspace(p, r).reshape(X.shape)
    if not ok.any():
        return Grid(float(z), float(step), np.zeros(0), np.zeros(0), np.zeros((0, 0), bool),
                    np.zeros((0, 3)), np.zeros((0, 2), int))
    rows = np.flatnonzero(ok.any(axis=1))
    cols = np.flatnonzero(ok.any(axis=0))
    sl = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    valid = ok[sl]
    x, y = s[sl[1]], s[sl[0]]
    index = np.argwhere(valid)
    pts = np.column_stack([x[index[:, 1]], y[index[:, 0]], np.full(len(index), float(z))])
    return Grid(float(z), float(step), x, y, valid, pts, index)


@dataclass(frozen=True)
class Line:
    """Points along one axis through (0, 0, z): ``s`` (N,) m the coordinate along
    ``axis`` ("x" or "y"), ``r`` (N, 3) m the poses."""

    axis: str
    z: float
    s: np.ndarray
    r: np.ndarray

    @property
    def n(self) -> int:
        return self.r.shape[0]

    def restrict(self, keep: np.ndarray) -> Line:
        keep = np.asarray(keep, bool)
        return Line(self.axis, self.z, self.s[keep], self.r[keep])


def axis_line(axis: str, z: float = LINE_Z, step: float = DEFAULT_LINE_STEP,
              params: MechanismParams | None = None) -> Line:
    """The contiguous segment of the ``axis`` line through (0, 0, z) inside Eq. (34)."""
    if axis not in ("x", "y"):
        raise InputShapeError(f"axis = {axis!r}: must be 'x' or 'y'")
    p = _default_params(params)
    s = _lattice(p, float(step))
    r = np.zeros((s.size, 3))
    r[:, 0 if axis == "x" else 1] = s
    r[:, 2] = float(z)
    ok = in_workspace(p, r)
    k0 = s.size // 2  # s[k0] == 0
    if not ok[k0]:
        return Line(axis, float(z), np.zeros(0), np.zeros((0, 3)))
    lo = k0
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = k0
    while hi < s.size - 1 and ok[hi + 1]:
        hi += 1
    return Line(axis, float(z), s[lo:hi + 1].copy(), r[lo:hi + 1].copy())


# ------------------------------------------------------------------ batches
def concat_batches(batches: Sequence[Batch]) -> Batch:
    """Concatenate batches of one model along the state axis."""
    if not batches:
        raise InputShapeError("concat_batches: empty sequence")
    b0 = batches[0]
    if len(batches) == 1:
        return b0
    keys = set(b0.values)
    for b in batches[1:]:
        keys &= set(b.values)
    values = {k: np.concatenate([b.values[k] for b in batches], axis=0) for k in b0.values if k in keys}
    dkeys = set().union(*(b.defined for b in batches))
    defined = {k: np.concatenate([b.mask(k) for b in batches]) for k in dkeys}
    diags = [d for b in batches for d in b.diagnostics]
    return Batch(b0.model, np.concatenate([b.r_A for b in batches]), np.concatenate([b.v_A for b in batches]),
                 np.concatenate([b.vdot_A for b in batches]), values, defined, diags)


def _serpentine(grid: Grid) -> np.ndarray:
    """Order of the grid points so that consecutive points are neighbours (warm start)."""
    iy, ix = grid.index[:, 0], grid.index[:, 1]
    key = np.where(iy % 2 == 0, ix, -ix)
    return np.lexsort((key, iy))


def _reference_robust(ref, r, v, a, *, friction, progress, chunk=64, backend="compiled"):
    """reference_batch with failing poses skipped: returns (Batch or None, ok mask)."""
    if backend == "compiled":
        from compare.mechanisms.pkm_3ups_up.models import reference_batch_skipping

        b, ok = reference_batch_skipping(ref, r, v, a, friction=friction, decompose=False, skip=PoseError)
        if progress is not None:
            progress(r.shape[0])
        return b, ok
    n = r.shape[0]
    ok = np.ones(n, bool)
    parts = []
    for s0 in range(0, n, chunk):
        sl = slice(s0, min(n, s0 + chunk))
        try:
            parts.append(reference_batch(ref, r[sl], v[sl], a[sl], friction=friction, decompose=False))
        except PoseError:
            pass
        else:  # counted only once the chunk succeeded: the fallback below counts its own states
            if progress is not None:
                progress(sl.stop - sl.start)
            continue
        for k in range(sl.start, sl.stop):  # fall back to one state at a time
            try:
                parts.append(reference_batch(ref, r[k:k + 1], v[k:k + 1], a[k:k + 1], friction=friction,
                                             decompose=False))
            except PoseError:
                ok[k] = False
            if progress is not None:
                progress(1)
    return (concat_batches(parts) if parts else None), ok


def _evaluate(models, params, ref, r, v, a, *, friction, progress, robust, backend="compiled"):
    """Evaluate every model at the states; returns (dict model -> Batch, ok mask)."""
    ok = np.ones(r.shape[0], bool)
    out = {}
    if "reference" in models:
        if robust:
            b, ok = _reference_robust(ref, r, v, a, friction=friction, progress=progress, backend=backend)
        else:
            b = reference_batch(ref, r, v, a, friction=friction, decompose=False, progress=progress,
                                backend=backend)
        if b is not None:
            out["reference"] = b
    r, v, a = r[ok], v[ok], a[ok]
    for m in models:
        if m == "reference" or r.shape[0] == 0:
            continue
        fn = exact_batch if m == "exact" else published_batch
        out[m] = fn(params, r, v, a, friction=friction)
    return out, ok


@dataclass(frozen=True)
class Studies:
    """All study states and every model's :class:`Batch` on them (SI units).

    - ``params``, ``models`` (tuple of model names), ``friction`` (circle only).
    - Circle (Eq. 31): ``t`` (n,) s; ``circle_r``, ``circle_v``, ``circle_a`` (n, 3);
      ``circle`` dict model -> Batch at the full states.
    - Planes: ``planes`` dict z (m, float) -> :class:`Grid`; ``plane_batches`` dict
      z -> dict model -> Batch at rest (row i of each Batch is ``grid.r[i]``).
    - Lines (Fig. 9, Z = 1.3 m): ``lines`` dict "x"/"y" -> :class:`Line`;
      ``line_batches`` dict axis -> dict model -> Batch at rest.
    - ``grid_step``, ``line_step`` m; ``skipped`` list of (study, r_A list) dropped
      because the reference could not assemble them; ``timings`` s per study;
      ``n_reference`` number of reference states evaluated.
    """

    params: MechanismParams
    models: tuple
    friction: bool
    t: np.ndarray
    circle_r: np.ndarray
    circle_v: np.ndarray
    circle_a: np.ndarray
    circle: dict
    planes: dict
    plane_batches: dict
    lines: dict
    line_batches: dict
    grid_step: float = DEFAULT_GRID_STEP
    line_step: float = DEFAULT_LINE_STEP
    skipped: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    n_reference: int = 0

    def plane(self, z: float) -> Grid:
        """The grid of the plane nearest to ``z``."""
        return self.planes[min(self.planes, key=lambda k: abs(k - z))]

    def plane_batch(self, z: float, model: str) -> Batch:
        return self.plane_batches[min(self.plane_batches, key=lambda k: abs(k - z))][model]


def study_size(params: MechanismParams | None = None, *, n_circle: int = 500,
               grid_step: float = DEFAULT_GRID_STEP, line_step: float = DEFAULT_LINE_STEP) -> int:
    """Number of reference states :func:`run_studies` evaluates (for a progress bar total)."""
    p = _default_params(params)
    n = int(n_circle)
    n += sum(plane_grid(z, grid_step, p).n for z in PLANE_Z)
    n += sum(axis_line(ax, LINE_Z, line_step, p).n for ax in ("x", "y"))
    return n


def run_studies(params: MechanismParams, ref=None, *, n_circle: int = 500,
                grid_step: float = DEFAULT_GRID_STEP, line_step: float = DEFAULT_LINE_STEP,
                friction: bool = False, models: Sequence[str] = MODELS,
                progress: Callable[[int], None] | None = None, backend: str = "compiled") -> Studies:
    """Run the circle, plane and line studies on ``models`` (see module docstring).

    ``ref`` is a :class:`pinmodel.ReferenceModel` (built from ``params`` if None and
    "reference" is requested). ``progress(k)`` is called as reference states finish
    (total :func:`study_size`). ``backend``: the reference's (compiled or python).
    Raises WorkspaceError if the circle leaves Eq. (34).
    """
    models = tuple(models)
    for m in models:
        if m not in MODELS:
            raise InputShapeError(f"model {m!r}: must be one of {MODELS}")
    if "reference" in models and ref is None:
        from pinmodel import ReferenceModel

        ref = ReferenceModel.from_params(params)
    timings = {}
    skipped = []
    n_ref = 0

    t0 = time.perf_counter()
    t, r, v, a = circle_states(n_circle)
    pose(params, r, check_workspace=True)  # the paper's path must be reachable: raise otherwise
    circle, _ = _evaluate(models, params, ref, r, v, a, friction=friction, progress=progress, robust=False,
                          backend=backend)
    n_ref += r.shape[0] if "reference" in models else 0
    timings["circle"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    planes, plane_batches = {}, {}
    for z in PLANE_Z:
        g = plane_grid(z, grid_step, params)
        order = _serpentine(g)
        inv = np.empty_like(order)
        inv[order] = np.arange(order.size)
        rr = g.r[order]
        zero = np.zeros_like(rr)
        bt, ok = _evaluate(models, params, ref, rr, zero, zero, friction=False, progress=progress,
                           robust=True, backend=backend)
        n_ref += rr.shape[0] if "reference" in models else 0
        if not ok.all():
            skipped.append((f"plane z={z}", rr[~ok].tolist()))
        ok_orig = ok[inv]
        g = g.restrict(ok_orig)
        # back to the grid's row-major order: batch rows follow order[ok]
        idx = np.argsort(order[ok], kind="stable")
        bt = {m: b.take(idx) for m, b in bt.items()}
        planes[z] = g
        plane_batches[z] = bt
    timings["planes"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    lines, line_batches = {}, {}
    for ax in ("x", "y"):
        ln = axis_line(ax, LINE_Z, line_step, params)
        zero = np.zeros_like(ln.r)
        bt, ok = _evaluate(models, params, ref, ln.r, zero, zero, friction=False, progress=progress,
                           robust=True, backend=backend)
        n_ref += ln.n if "reference" in models else 0
        if not ok.all():
            skipped.append((f"line {ax}", ln.r[~ok].tolist()))
        lines[ax] = ln.restrict(ok)
        line_batches[ax] = bt
    timings["lines"] = time.perf_counter() - t0

    return Studies(params=params, models=models, friction=bool(friction), t=t, circle_r=r, circle_v=v,
                   circle_a=a, circle=circle, planes=planes, plane_batches=plane_batches, lines=lines,
                   line_batches=line_batches, grid_step=float(grid_step), line_step=float(line_step),
                   skipped=skipped, timings=timings, n_reference=n_ref)


