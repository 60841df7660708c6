"""The compiled reference core: the closed-loop pipeline of :mod:`pinmodel` in C++.

``pinmodel._core`` (``src/core.hpp`` and ``src/core_*.cpp``, built by ``pip install``) runs, for a batch
of N task states and in one C++ loop on the Pinocchio library of the pin wheel, what
:func:`pinmodel.kinematics.solve_state`, :meth:`pinmodel.Dynamics.inverse` and
:meth:`pinmodel.Dynamics.reduced` compute state by state in Python: the Newton closure
solve, the limit and conditioning checks, G, gamma, frame Jacobians and accelerations,
actuator and closure forces (friction fixed point of Eqs. 28-30, external wrench,
gravity on or off), joint reactions, M_red, h, g, M_CI (Eq. 32), lambda_i and MCI
(Eq. 33), and the linear term split used by :func:`compare.mechanisms.pkm_3ups_up.models.reference_batch`.

Generic like the Python reference: the description comes from a
:class:`pinmodel.ClosedLoopModel`; the compiled core parses the same URDF text with
the same library and checks that its tree (joints, placements, inertias, frames) is
the Python model's bit for bit. The Python reference stays the oracle: the tests
compare both backends to 1e-12 relative on every mechanism the project ships.

Errors come back per state (status, detail, value) and are raised as the same
exception classes with the same messages as the Python path (:mod:`urdf.errors`).
"""

from __future__ import annotations

import functools
import importlib.metadata
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin  # loads the wheel's libpinocchio (unversioned SONAME) before _core

from pinmodel.dynamics import Dynamics, FrictionDivergedError, FrictionOptions, _vec
from pinmodel.kinematics import MAX_NEWTON, coordinate_unit
from pinmodel.model import ClosedLoopModel
from urdf.errors import (
    AssemblyError,
    InputShapeError,
    PkmXvalError,
    SingularPoseError,
    WorkspaceError,
)
from urdf.workspace import LIMIT_TOL, NUMERIC_COND, SINGULAR_COND

BACKENDS = ("compiled", "python")
DEFAULT_BACKEND = "compiled"

# status codes of pinmodel._core (src/core.hpp, enum Status)
NOT_EVALUATED, OK, ASSEMBLY, CONE_LIMIT, JOINT_LIMIT, URDF_LIMIT = -1, 0, 1, 2, 3, 4
SINGULAR_K, SINGULAR_J, SINGULAR_A, FRICTION_DIVERGED = 5, 6, 7, 8
#: the statuses of pinmodel.kinematics.solve_state's errors (the others come from the dynamics)
KINEMATIC_ERRORS = (ASSEMBLY, CONE_LIMIT, JOINT_LIMIT, URDF_LIMIT, SINGULAR_K, SINGULAR_J)
_WARM = {"path": 0, "previous": 1, "cold": 2, "auto": 3}


class BackendUnavailableError(PkmXvalError, RuntimeError):
    """The compiled backend cannot be used (not built, or built for another Pinocchio)."""


def _load():
    try:
        # import_module, not `from pinmodel import _core`: the latter names the package, whose
        # __init__ imports this module (an import circle for the layer contracts)
        _core = importlib.import_module("pinmodel._core")
    except ImportError as exc:
        return None, f"the compiled core pinmodel._core cannot be imported ({exc})"
    try:
        wheel = importlib.metadata.version("pin")
    except importlib.metadata.PackageNotFoundError:
        wheel = pin.__version__
    if _core.PINOCCHIO_VERSION != pin.__version__ or wheel != pin.__version__:
        return None, (f"the compiled core was built against Pinocchio {_core.PINOCCHIO_VERSION}, but pin "
                      f"{wheel} (Pinocchio {pin.__version__}) is installed; rebuild it with pip install -e .")
    return _core, None


_core, _IMPORT_ERROR = _load()


def available() -> bool:
    """True if the compiled backend can be used in this environment."""
    return _core is not None


def unavailable_reason() -> str | None:
    """Why the compiled backend cannot be used (None if it can)."""
    return _IMPORT_ERROR


def check_backend(backend: str) -> str:
    """Validate a backend name; raise :class:`BackendUnavailableError` (one line) if
    ``"compiled"`` is asked for and cannot be used."""
    if backend not in BACKENDS:
        raise InputShapeError(f"backend = {backend!r}: must be one of {BACKENDS}")
    if backend == "compiled" and _core is None:
        raise BackendUnavailableError(f"backend 'compiled': {_IMPORT_ERROR}; use --backend python")
    return backend


def compiled_of(owner, m: ClosedLoopModel, dyn: Dynamics | None = None) -> CompiledModel:
    """The compiled core of a reference object ``owner`` (whose model is ``m``, Dynamics
    ``dyn``), built on first use and kept on it (BackendUnavailableError if it cannot be used)."""
    core = owner.__dict__.get("_compiled_core")
    if core is None:
        core = owner._compiled_core = CompiledModel(m, dyn)
    return core


MAX_THREADS = 256  # worker threads of one evaluate call (each holds its own scratch)
NEAR = 0.05  # task-space distance (max norm) under which a state starts from the previous one's path


VISIT_BLOCK = 4096  # states per block of the visiting order (see _visiting_order)


@functools.cache
def _spread_table(nt: int) -> np.ndarray:
    """For each byte value, its 8 bits moved to the positions 0, nt, 2 nt, ... (uint64)."""
    t = np.zeros(256, np.uint64)
    for v in range(256):
        t[v] = sum(((v >> b) & 1) << (b * nt) for b in range(8))
    return t


def _visiting_order(X: np.ndarray, near: float = NEAR, block: int = VISIT_BLOCK) -> np.ndarray | None:
    """Visiting order of a batch that is not a path (None for a path: keep its order).

    Random states far apart cost the Newton solve 3 steps from the nearest recently
    solved state; visited along a Z (Morton) curve through their bounding box,
    consecutive states are close (1e5 states in the 3UPS/UP workspace: median step
    0.012 m) and Newton needs 2. The curve is followed within blocks of ``block``
    consecutive input states, one block after the other: over the whole batch the
    outputs of consecutive states land anywhere in the output arrays (about 3 KB per
    state in 25 arrays, a cache and TLB miss each), within a block they stay within a
    few MB, and the neighbours are still close (1e5 random states: 12.6 instead of
    13.2 us per state, 2.09 instead of 2.00 Newton steps). A batch whose steps are
    mostly shorter than ``near`` is a path. The curve's cells are 2^-16 of the box
    per axis (2^-10 for six coordinates), far below the spacing of any batch that
    fits in memory; states sharing a cell keep their input order.

    Returns the (N,) int64 permutation.
    """
    n, nt = X.shape
    if n < 3:
        return None
    XT = np.ascontiguousarray(X.T)  # coordinate-major: numpy's reductions over N are fast
    if not np.all(np.isfinite(XT)):
        return None
    steps = np.maximum.reduce(np.abs(np.diff(XT, axis=1)))
    if np.count_nonzero(steps >= near) <= 0.5 * (n - 1):
        return None
    bits = min(63 // nt, 16)  # the key within 63 bits, two bytes per coordinate
    table = _spread_table(nt)
    key = np.zeros(n, np.uint64)
    for d in range(nt):  # interleave the bits of the nt coordinates, a byte at a time
        lo, hi = XT[d].min(), XT[d].max()
        scale = 2.0 ** bits / (hi - lo) if hi > lo else 0.0
        cell = np.minimum((XT[d] - lo) * scale, 2.0 ** bits - 1).astype(np.uint64)
        for byte in range((bits + 7) // 8):
            part = table[(cell >> np.uint64(8 * byte)) & np.uint64(255)]
            key |= part << np.uint64(8 * byte * nt + d)
    order = np.empty(n, np.int64)
    for s in range(0, n, block):
        order[s:s + block] = s + np.argsort(key[s:s + block], kind="stable")
    return order


def output_block(n: int, shapes: dict[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """(n, *shape) float64 arrays, one per name, as views of a single allocation.

    Why one allocation: a batch's outputs are fresh memory that the kernel faults in on
    first write. numpy advises huge pages (2 MB) for allocations from 4 MB, so one block
    is faulted in a few hundred times where a dozen arrays of 2-8 MB each (1e5 states)
    are faulted in by 4 KB pages, tens of thousands of times; on the project's machine
    that was 0.5-1 us per state (docs/benchmarks.md). The compiled core lays out its own
    outputs the same way. A view keeps the whole block alive.
    """
    sizes = {k: int(np.prod(sh, dtype=np.int64)) for k, sh in shapes.items()}
    flat = np.empty(n * sum(sizes.values()))
    out, at = {}, 0
    for k, sh in shapes.items():
        out[k] = flat[at:at + n * sizes[k]].reshape((n, *sh))
        at += n * sizes[k]
    return out


@dataclass(frozen=True)
class CompiledBatch:
    """Outputs of the compiled core at N states (SI, world frame).

    ``values``: name -> (N, ...) array. State: ``q``, ``qdot``, ``qddot``, ``gamma`` (nv),
    ``G`` (nv, nt), ``J`` (nt, nt), ``cond_K``, ``closure_residual``,
    ``newton_iterations``. Inverse dynamics: ``F`` (na), ``lam`` (nc, closure forces on
    link1), ``tau_f`` (nv), ``joint_force``, ``joint_moment`` (njoints - 1, 3; joint j at
    row j - 1), ``friction_iterations``, ``friction_change``, ``element_power``
    (friction elements, W). Idle DOFs (``idle``): ``xddot`` (nt), the task accelerations
    with the idle ones from the dynamics. Reduced terms (``reduced``): ``M_red``, ``M_CI``, ``A`` =
    J^-T M_red (nt, nt), ``h``, ``g``, ``lam_ci`` (lambda_i of Eq. 33), ``MCI`` (nt).
    Kinematics (``kinematics``): ``angular_J`` (k, 3, nt) = J_omega G and
    ``angular_acc`` (k, 3) at xddot = 0 for the angular frames; ``point_J``,
    ``point_acc`` (classical) for the point frames; ``rotation`` (k, 3, 3). Term split
    (``decompose``): ``sol_M`` (nt, nv) = [F; lambda] for unit task accelerations at
    rest without gravity, ``sol_C`` at xddot = 0 without gravity, ``sol_G`` at rest with
    gravity, ``sol_nofriction`` the solve before the friction fixed point.

    Rows of states that failed are NaN; ``status`` (0 = ok), ``detail`` and ``value``
    say why (:meth:`error` gives the exception the Python path raises).
    """

    model: ClosedLoopModel
    x: np.ndarray
    values: dict
    status: np.ndarray
    detail: np.ndarray
    value: np.ndarray
    options: FrictionOptions = field(default_factory=FrictionOptions)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.values[key]

    @property
    def n(self) -> int:
        return int(self.status.shape[0])

    @property
    def ok(self) -> np.ndarray:
        """(N,) True where the state was evaluated without error."""
        return self.status == OK

    def error(self, k: int) -> PkmXvalError | None:
        """The exception the Python reference raises at state ``k`` (None if it is fine)."""
        code = int(self.status[k])
        if code == OK:
            return None
        return _exception(self.model, code, int(self.detail[k]), float(self.value[k]), self.x[k], self.options)

    def error_names(self) -> np.ndarray:
        """(N,) class name of each state's error ("" where the state is fine), without
        building the messages."""
        out = np.full(self.n, "", dtype=object)
        for code, cls in _ERROR_CLASSES.items():
            out[self.status == code] = cls.__name__
        return out

    def first_error(self) -> int | None:
        """Index of the first failed state, or None."""
        bad = np.flatnonzero(self.status > OK)
        return int(bad[0]) if len(bad) else None

    def raise_first(self) -> None:
        """Raise the error of the first failed state, if any."""
        k = self.first_error()
        if k is not None:
            raise self.error(k)


_ERROR_CLASSES = {ASSEMBLY: AssemblyError, CONE_LIMIT: WorkspaceError, JOINT_LIMIT: WorkspaceError,
                  URDF_LIMIT: WorkspaceError, SINGULAR_K: SingularPoseError, SINGULAR_J: SingularPoseError,
                  SINGULAR_A: SingularPoseError, FRICTION_DIVERGED: FrictionDivergedError,
                  NOT_EVALUATED: PkmXvalError}


def _exception(m: ClosedLoopModel, code: int, detail: int, value: float, x: np.ndarray,
               opts: FrictionOptions) -> PkmXvalError:
    """The exception (class and message) of pinmodel.kinematics / pinmodel.dynamics."""
    xs = np.asarray(x, dtype=float).tolist()
    if code == ASSEMBLY:
        return AssemblyError(
            f"loop closures cannot be assembled at x = {xs}: Newton left residual "
            f"{value:.3g} after {MAX_NEWTON} iterations (tolerance {m.position_tol:g})"
        )
    if code == CONE_LIMIT:
        return WorkspaceError(m.cone_limits[detail].name, "angle (rad)", value, (0.0, m.cone_max[detail]))
    if code == JOINT_LIMIT:
        lim, iv = m.joint_limits[detail]
        return WorkspaceError(lim.name, "joint coordinate", value, (lim.min, lim.max),
                              unit=coordinate_unit(m.model, iv))
    if code == URDF_LIMIT:
        model = m.model
        jname = next(n for j, n in zip(model.joints, model.names, strict=True) if j.idx_q == detail)
        return WorkspaceError(f"joint {jname} (URDF limits)", "position", value, (m.q_lower[detail], m.q_upper[detail]),
                              unit=coordinate_unit(model, detail, velocity=False))
    if code == SINGULAR_K:
        return SingularPoseError(
            f"closed-loop Jacobian [J_c; J_t] has condition number {value:.3g} at x = {xs} "
            f"(not invertible above {NUMERIC_COND:g})"
        )
    if code == SINGULAR_J:
        return SingularPoseError(
            f"actuator Jacobian J has condition number {value:.3g} at x = {xs} "
            f"(singular at {SINGULAR_COND:g} and above): the actuators do not control the platform"
        )
    if code == SINGULAR_A:
        return SingularPoseError(
            f"[S^T J_c^T] has condition number {value:.3g} at x = {xs} (not invertible above "
            f"{NUMERIC_COND:g}): actuator and closure forces are not unique"
        )
    if code == FRICTION_DIVERGED:
        return FrictionDivergedError(
            f"friction fixed point did not converge in {opts.max_iter} iterations "
            f"(last relative change {value:.3g} > tol {opts.tol:g}) at x = {xs}"
        )
    return PkmXvalError(f"state at x = {xs} was not evaluated (an earlier state of the batch failed)")


def _real_array(name: str, v, nt: int) -> np.ndarray:
    """``v`` as a float array, or InputShapeError naming ``name`` (non-numbers, complex values)."""
    if np.iscomplexobj(v):  # float() would drop the imaginary part with only a warning
        raise InputShapeError(f"{name}: must be an (N, {nt}) array of real numbers, got complex values")
    try:
        return np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputShapeError(f"{name}: must be an (N, {nt}) array of numbers") from exc


def _states(name: str, v, n: int, nt: int) -> np.ndarray:
    if v is None:
        return np.zeros((n, nt))
    arr = _real_array(name, v, nt)
    if arr.ndim == 1 and nt == arr.shape[0] and n == 1:
        arr = arr[None]
    if arr.shape != (n, nt):
        raise InputShapeError(f"{name}: expected shape ({n}, {nt}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputShapeError(f"{name}: entries must be finite")
    return np.ascontiguousarray(arr)


class CompiledModel:
    """The compiled core of one :class:`ClosedLoopModel` (built once, evaluated in batches).

    Raises :class:`BackendUnavailableError` if the compiled backend cannot be used.
    """

    def __init__(self, m: ClosedLoopModel, dyn: Dynamics | None = None):
        if _core is None:
            check_backend("compiled")
        dyn = dyn or Dynamics(m)
        self.m = m
        self.passive = dyn.passive  # joint springs and dampers, applied by the core per state
        self.core = _core.Core(m.urdf_text, self._description(m, dyn))
        if (self.core.nv, self.core.nc, self.core.nt) != (m.model.nv, m.nc, m.nt):
            raise RuntimeError("compiled core: dimensions differ from the Python model")
        if self.core.nframes != len(m.model.frames):
            raise RuntimeError("compiled core: frame count differs from the Python model")

    @staticmethod
    def _description(m: ClosedLoopModel, dyn: Dynamics) -> dict:
        model = m.model
        jid = {name: k for k, name in enumerate(model.names)}
        friction = []
        for el in m.spec.friction:
            e = {"mu_c": el.mu_c, "mu_v": el.mu_v, "radii": list(el.radii), "iv": [], "reaction": -1,
                 "closure": -1, "b1": -1, "b2": -1, "relative": el.mode == "relative"}
            if el.type == "revolute_pair":
                e.update(type=0, iv=[m.v_index(j, el.name) for j in el.joints], reaction=jid[el.joints[0]] - 1)
            elif el.type == "spherical":
                k = dyn._cid[el.closure]
                c = m.closure_frames[k][0]
                e.update(type=1, closure=k, b1=m.body_frames[c.link1].frame_id, b2=m.body_frames[c.link2].frame_id)
            else:
                e.update(type=2, iv=[m.v_index(el.joints[0], el.name)], reaction=jid[el.joints[0]] - 1)
            friction.append(e)
        return {
            "joint_names": list(model.names),
            "joint_placements": [model.jointPlacements[j].homogeneous.ravel().tolist() for j in range(model.njoints)],
            "inertias": [model.inertias[j].toDynamicParameters().tolist() for j in range(model.njoints)],
            "frames": [(f.name, int(f.parentJoint), int(f.parentFrame), f.placement.homogeneous.ravel().tolist())
                       for f in model.frames],
            "armature": model.armature.tolist(),
            "gravity": model.gravity.linear.tolist(),
            # limits widened by the one workspace rule's tolerance (urdf.workspace.within)
            "q_lower": (m.q_lower - LIMIT_TOL).tolist(), "q_upper": (m.q_upper + LIMIT_TOL).tolist(),
            "q_home": m.q_home.tolist(),
            "closures": [(c.type == "6d", f1.frame_id, f2.frame_id, [int(a) for a in axes])
                         for c, f1, f2, axes in m.closure_frames],
            "act_v": [int(i) for i in m.act_v], "coord_v": [int(i) for i in m.coord_v],
            "ref_axes": [int(i) for i in m.ref_axes], "ref_frame": m.ref.frame_id,
            # the same expression as kinematics.check_limits, so that the thresholds agree to the bit
            "cones": [(int(f[0]), int(f[1]), ax[0].tolist(), ax[1].tolist(), float(cm))
                      for f, ax, cm in zip(m.cone_frames, m.cone_axes,
                                           np.cos(np.minimum(np.pi, np.asarray(m.cone_max) + LIMIT_TOL)), strict=True)],
            "joint_limits": [(iv, lim.min - LIMIT_TOL, lim.max + LIMIT_TOL) for lim, iv in m.joint_limits],
            "friction": friction,
            "app_frames": [int(f) for f in dyn._app_frames],
            "incidence": dyn._incidence.tolist(),
            "position_tol": m.position_tol, "singular_cond": SINGULAR_COND, "numeric_cond": NUMERIC_COND,
            "max_newton": MAX_NEWTON,
        }

    @property
    def k_blocks(self) -> list[int]:
        """Sizes of the diagonal blocks of K = [J_c; J_t] in its block upper-triangular
        form, in elimination order (empty: K is factored as one dense block).

        A leg closure has entries only in the columns of its own joints and of the
        joints carrying its platform-side frame, so K of a parallel mechanism permutes to
        blocks (the 3UPS/UP: the three UPS legs, then the UP leg with the task rows) and
        the Newton steps and K^-1 factor them one at a time.
        """
        return list(self.core.k_blocks)

    def evaluate(self, x, xdot=None, xddot=None, *, friction: bool = False, wrench=None, gravity: bool = True,
                 options: FrictionOptions | None = None, check: bool = True, reduced: bool = True,
                 decompose: bool = False, angular_frames=(), point_frames=(), rotation_frames=(),
                 warm: str = "auto", predictor: int = 2, on_error: str = "raise",
                 threads: int = 1, pinocchio_passes: bool = False, dense_lu: bool = False,
                 tau_extra=None, idle: int = 0) -> CompiledBatch:
        """Evaluate N states (x, xdot, xddot: (N, nt), SI, world frame).

        Parameters
        ----------
        friction, gravity, options : as :meth:`pinmodel.Dynamics.inverse`.
        wrench : (6,) one external wrench at the reference point for every state, or (N, 6)
            one per state (world frame, N and N*m).
        tau_extra : (N, nv) generalised forces applied to the tree, one row per state
            (:meth:`pinmodel.Dynamics.inverse`'s ``tau_extra``); the model's joint springs
            and dampers (``Dynamics.passive``) are applied by the core at each solved state.
        check : the limit checks of :func:`pinmodel.kinematics.check_limits`.
        reduced, decompose : the reduced terms; the linear term split (see CompiledBatch).
        angular_frames, point_frames, rotation_frames : frame ids whose angular
            (J_omega G, acceleration at xddot = 0), point (J_p G, classical acceleration)
            and rotation outputs are wanted.
        warm : Newton start. ``"path"``: from the previous state by a second-order
            predictor (``predictor`` = 2: the curvature from the change of G over the
            previous step; 1: q + G dx) when it lies within 0.05 in every task
            coordinate, else from its q (the rule of reference_batch's Python loop);
            ``"auto"`` (default): the same along paths, but a state far from the
            previous one starts from the nearest of the last 64 solved states (q + G dx),
            and a batch that is not a path (most steps longer than 0.05) is visited in
            Z order (:func:`_visiting_order`) so that each state starts next to the one
            before; outputs stay in the input order. ``"previous"``: from
            the previous state's q; ``"cold"``: from the closure file's home
            configuration. The first state starts from home. The solution does not
            depend on the start (Newton to 1e-13) unless a start falls into another
            assembly branch.
        on_error : ``"raise"`` (stop at the first failing state and raise its error,
            as the Python path does) or ``"skip"`` (NaN rows, see ``status``).
        pinocchio_passes : compute the joint placements and Jacobians with Pinocchio's
            ``computeJointJacobians`` and the velocity, force and mass-matrix terms with its
            RNEA and CRBA, instead of the core's own passes (``kinematics_pass`` and
            ``world_pass``, used when every joint is revolute or prismatic about a fixed
            axis); the same values to rounding (a test hook).
        dense_lu : factor K = [J_c; J_t] as one dense matrix instead of block by block
            (:attr:`k_blocks`); the same values to rounding (a test hook).
        threads : worker threads; the batch is cut into contiguous chunks, each starting
            from home.
        idle : the last ``idle`` task coordinates are idle DOFs (:mod:`pinmodel.idle`; they
            must also be the last actuated joints, as
            :class:`pinmodel.redundancy.RedundantModel` makes them): no generalised force
            along them, their accelerations follow from the dynamics (the given ones are
            ignored) and come back in the output ``xddot`` (N, nt); F, lam, qddot and the
            reactions are at those accelerations. Not with friction.
        """
        if on_error not in ("raise", "skip"):
            raise InputShapeError(f"on_error = {on_error!r}: must be 'raise' or 'skip'")
        if warm not in _WARM:
            raise InputShapeError(f"warm = {warm!r}: must be one of {sorted(_WARM)}")
        if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or not 1 <= threads <= MAX_THREADS:
            raise InputShapeError(f"threads = {threads!r}: must be an integer in 1..{MAX_THREADS}")
        nt = self.m.nt
        xa = _real_array("x", x, nt)
        n = xa.shape[0] if xa.ndim == 2 else (1 if xa.ndim == 1 else -1)
        if n < 0:
            raise InputShapeError(f"x: expected shape (N, {nt}), got {xa.shape}")
        X = _states("x", xa, n, nt)
        XD, XDD = _states("xdot", xdot, n, nt), _states("xddot", xddot, n, nt)
        opts = options or FrictionOptions()
        w, wrenches = None, None
        if wrench is not None and np.ndim(wrench) == 2:
            wrenches = _real_array("wrench", wrench, 6)
            if wrenches.shape != (n, 6) or not np.all(np.isfinite(wrenches)):
                raise InputShapeError(f"wrench: expected shape (6,) or ({n}, 6) of finite numbers, "
                                      f"got {wrenches.shape}")
        elif wrench is not None:
            w = _vec("wrench", wrench, 6).tolist()
        extra = None
        if tau_extra is not None:
            extra = np.asarray(_real_array("tau_extra", tau_extra, self.m.model.nv), dtype=float)
            if extra.shape != (n, self.m.model.nv) or not np.all(np.isfinite(extra)):
                raise InputShapeError(f"tau_extra: expected shape ({n}, {self.m.model.nv}) of finite numbers, "
                                      f"got {extra.shape}")
        if isinstance(idle, bool) or not isinstance(idle, int | np.integer) or not 0 <= idle <= nt:
            raise InputShapeError(f"idle = {idle!r}: must be an integer in 0..{nt} (idle task coordinates)")
        if idle and (len(self.m.act_v) != nt or list(self.m.act_v[nt - idle:]) != list(self.m.coord_v[nt - idle:])):
            raise InputShapeError(f"idle = {idle}: the last {idle} task coordinates must be the last actuated joints")
        if idle and friction and self.m.spec.friction:
            raise InputShapeError("idle DOFs with friction: friction is not modelled on idle DOFs")
        wanted = [f for f, on in (("wrenches", wrenches is not None), ("tau_extra", extra is not None),
                                  ("passive", self.passive is not None), ("idle", bool(idle))) if on]
        missing = [f for f in wanted if f not in getattr(_core, "FEATURES", ())]
        if missing:  # an older build would ignore them silently
            raise BackendUnavailableError(f"the compiled core was built without {missing}: rebuild it (pip install "
                                          "-e .) or use --backend python")
        passive = {} if self.passive is None else {
            "spring_k": self.passive.k.tolist(), "spring_ref": self.passive.ref.tolist(),
            "damping": self.passive.d.tolist()}
        kin = bool(len(angular_frames) or len(point_frames) or len(rotation_frames))
        order = _visiting_order(X, NEAR) if warm == "auto" else None
        vals = self.core.evaluate(X, XD, XDD, {
            "friction": bool(friction), "gravity": bool(gravity), "check": bool(check), "kinematics": kin,
            "reduced": bool(reduced), "decompose": bool(decompose),
            # out of order, the first state that fails is known only when all have run
            "stop_on_error": on_error == "raise" and order is None, "order": order,
            "wrench": w, "wrenches": wrenches, "tau_extra": extra, **passive,
            "warm": _WARM[warm], "predictor": int(predictor), "near": NEAR,
            "smooth": float(opts.smooth), "zero_rate": float(opts.zero_rate), "tol": float(opts.tol),
            "max_iter": int(opts.max_iter), "threads": int(threads), "pinocchio_passes": bool(pinocchio_passes),
            "dense_lu": bool(dense_lu), "n_idle": int(idle),
            "angular_frames": [int(f) for f in angular_frames], "point_frames": [int(f) for f in point_frames],
            "rotation_frames": [int(f) for f in rotation_frames],
        })
        status, detail, value = vals.pop("status"), vals.pop("detail"), vals.pop("value")
        b = CompiledBatch(self.m, X, vals, status, detail, value, opts)
        if on_error == "raise":
            b.raise_first()
        return b
