"""What the paper's mechanism declares for ``pkm-xval dataset`` (``docs/datasets.md``).

- samplings: the Eq. (31) circle (``--trajectory circle``, also ``default``; one instant
  allowed), the grid of Z planes or of a 3-D box with Eq. (34) poses only (``--grid``),
  random states in a box with velocity and acceleration ranges, rejected and redrawn
  outside the workspace (``--random``);
- terms: the leg lengths, their rates and accelerations (the rates are written, not
  compared: :data:`LEG_RATES`), the driving forces, M_CI, MCI and the joint reactions;
- the published model's M_CI in kg*m (as printed);
- a faster reference: the compiled core without the kinematic rows the dataset terms do
  not need (:func:`dataset_reference`; twice as fast as the mechanism's ``reference_batch``).

Units SI, vectors in the base frame {B}.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np

from compare.mechanisms.pkm_3ups_up.hints import metres_hint, plane_hint
from compare.mechanisms.sampling import (
    MAX_SAMPLE_INDICES,
    Block,
    Sampling,
    SamplingOption,
    TrajectorySampling,
    count_arg,
)
from compare.registry import Term
from urdf.errors import PkmXvalError, PoseError

DEFAULT_BOX = (-1.0, 1.0, -1.0, 1.0, 0.9, 1.8)  # m: encloses the whole workspace of the default
DEFAULT_STEP = 0.02  # m
DEFAULT_V_RANGE = (-0.5, 0.5)  # m/s, per component (random sampling)
DEFAULT_A_RANGE = (-2.0, 2.0)  # m/s^2, per component (random sampling)
# Bounds of --box / --v-range / --a-range: far beyond anything the 3UPS/UP can reach or
# move at (legs of about 2 m; a box typed in millimetres still passes, and then gets the
# metres hint of the reach check), yet small enough that box widths, sampled values and
# the products of the dynamics (v^2 m, a m l) stay many decades away from float64 overflow.
BOX_LIMIT = 1e4  # m, every box coordinate
V_LIMIT = 1e3  # m/s, every velocity component
A_LIMIT = 1e6  # m/s^2, every acceleration component

LEG_RATES = (
    Term("Ldot", "Ldot", "leg rates dl_i/dt, m/s", "Eq. 3", unit="m/s"),
    Term("Lddot", "Lddot", "leg accelerations d2l_i/dt2, m/s^2", "Eq. 6", unit="m/s^2"),
)
DATASET_TERMS = ("L", "Ldot", "Lddot", "tau", "M_CI", "MCI", "F_a", "F_b", "F_n")
VARIANT_UNITS = {("published", "M_CI"): "kg*m"}
#: per leg i = 1..3: scalars, or vectors in {B}; M_CI 3 x 3
SHAPES = {"L": (3,), "Ldot": (3,), "Lddot": (3,), "tau": (3,), "M_CI": (3, 3), "MCI": (3,), "F_a": (3, 3),
          "F_b": (3, 3), "F_n": (3, 3)}
NON_FINITE = "NonFiniteReference"

_LOCAL = threading.local()


# ------------------------------------------------------------------ options
def _box_arg(v) -> tuple:
    """The six ``--box`` values (default :data:`DEFAULT_BOX`), each in [-BOX_LIMIT, BOX_LIMIT] m."""
    box = tuple(float(x) for x in (v if v is not None else DEFAULT_BOX))
    shown = " ".join(f"{x:g}" for x in box)
    names = ("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX")
    for what, x in zip(names, box, strict=True):
        if not -BOX_LIMIT <= x <= BOX_LIMIT:  # also NaN and inf
            raise PkmXvalError(f"--box {shown}: {what} = {x:g} is outside the valid range "
                               f"[{-BOX_LIMIT:g}, {BOX_LIMIT:g}] m")
    for i in range(3):
        if box[2 * i] > box[2 * i + 1]:
            raise PkmXvalError(f"--box {shown}: {names[2 * i]} = {box[2 * i]:g} > {names[2 * i + 1]} = "
                               f"{box[2 * i + 1]:g}; need XMIN <= XMAX, YMIN <= YMAX, ZMIN <= ZMAX")
    return box


def _range_arg(name: str, v, limit: float, unit: str) -> list | None:
    """``[LO, HI]`` of a ``--v-range`` / ``--a-range``, each end in [-limit, limit], LO <= HI."""
    if v is None:
        return None
    lo, hi = float(v[0]), float(v[1])
    for what, x in (("LO", lo), ("HI", hi)):
        if not -limit <= x <= limit:  # also NaN and inf
            raise PkmXvalError(f"{name} {lo:g} {hi:g}: {what} = {x:g} is outside the valid range "
                               f"[{-limit:g}, {limit:g}] {unit}")
    if lo > hi:
        raise PkmXvalError(f"{name} {lo:g} {hi:g}: need LO <= HI (each in [{-limit:g}, {limit:g}] {unit})")
    return [lo, hi]


def _seed(args) -> int:
    if args.seed < 0:
        raise PkmXvalError(f"--seed {args.seed}: must be >= 0")
    return int(args.seed)


def _reach(params, box) -> None:
    """ZMIN of the box above the reach of the legs: no pose of the box is in the workspace."""
    if box[4] - params.a > params.l_max:
        raise PkmXvalError(f"--box {' '.join(f'{x:g}' for x in box)}: Z >= {box[4]:g} m is out of reach of the "
                           f"legs (l_max = {params.l_max:g} m)" + metres_hint(params, np.reshape(box, (3, 2)).mean(1)))


BOX = SamplingOption("--box", {"type": float, "nargs": 6, "metavar": ("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"),
                               "help": f"grid/random region, m (default {' '.join(map(str, DEFAULT_BOX))})"})
V_RANGE = SamplingOption("--v-range", {"type": float, "nargs": 2, "metavar": ("LO", "HI"),
                                       "help": "velocity components uniform in [LO, HI] m/s (random default "
                                               f"{DEFAULT_V_RANGE[0]} {DEFAULT_V_RANGE[1]}; grid default v = 0)"})
A_RANGE = SamplingOption("--a-range", {"type": float, "nargs": 2, "metavar": ("LO", "HI"),
                                       "help": "acceleration components uniform in [LO, HI] m/s^2 (random default "
                                               f"{DEFAULT_A_RANGE[0]} {DEFAULT_A_RANGE[1]}; grid default a = 0)"})


# ------------------------------------------------------------------ circle
def circle(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (31) at t_k = 5 k / n s, k = 0..n-1: (t, r, v, a) of
    :func:`compare.mechanisms.pkm_3ups_up.studies.circle_states`.

    circle_states needs n >= 2; for n = 1 the only instant is t_0 = 0, which is the first
    sample of every n, so it is taken from circle_states(2) (no second copy of Eq. 31).
    """
    from compare.mechanisms.pkm_3ups_up.studies import circle_states

    if n >= 2:
        return circle_states(n)
    if n == 1:
        t, r, v, a = circle_states(2)
        return t[:1], r[:1], v[:1], a[:1]
    raise PkmXvalError(f"--samples {n}: must be >= 1")


def circle_cached(n: int):
    """circle(n), computed once per process (or thread) and trajectory length."""
    cached = getattr(_LOCAL, "circle", None)
    if cached is None or cached[0] != n:
        _LOCAL.circle = (n, circle(n))
    return _LOCAL.circle[1]


class CircleSampling(TrajectorySampling):
    """``--trajectory circle``: Eq. (31), one 5 s period, t_k = 5 k / N s."""

    mode_option = SamplingOption("--trajectory", {"metavar": "NAME", "help": "trajectory sampling"})
    names = ("circle", "default")
    min_samples = 1

    def states(self, mech, params, n):
        from compare.mechanisms.base import States

        t, r, v, a = circle_cached(n)
        return States(r, v, a, t, "Eq. 31 circle")

    def convention(self, plan):
        return f"Eq. (31) circle, t_k = 5 k / {plan['samples']} s, k = 0..{plan['samples'] - 1}; v, a analytic"


# ------------------------------------------------------------------ grid
class GridSampling(Sampling):
    """``--grid``: points X = XMIN + k DX <= XMAX (same for Y) on the planes Z (or a 3-D grid
    with ``--z-step``); sample = (iz * ny + iy) * nx + ix; v = a = 0 unless ranges are given."""

    mode = "grid"
    mode_option = SamplingOption("--grid", {"action": "store_true",
                                            "help": "grid over workspace plane(s) or a box, Eq. 34 poses only"})
    options = (
        SamplingOption("--planes", {"type": float, "nargs": "+", "metavar": "Z",
                                    "help": "grid: Z planes, m (default 1.3)"}),
        BOX,
        SamplingOption("--step", {"type": float, "metavar": "DX",
                                  "help": f"grid spacing in X and Y, m (default {DEFAULT_STEP})"}),
        SamplingOption("--z-step", {"type": float, "metavar": "DZ",
                                    "help": "grid: 3-D grid over the box Z range with this spacing"}),
        V_RANGE, A_RANGE,
    )
    path = True

    def usage(self) -> str:
        return "--grid [--planes Z ...] [--box ...] [--step DX] [--z-step DZ]"

    def plan(self, mech, params, args) -> dict[str, Any]:
        from compare.mechanisms.pkm_3ups_up.studies import CIRCLE_Z

        if args.planes is not None and args.z_step is not None:
            raise PkmXvalError("--planes and --z-step exclude each other (planes, or the box's Z range)")
        box = _box_arg(args.box)
        v_range = _range_arg("--v-range", args.v_range, V_LIMIT, "m/s")
        a_range = _range_arg("--a-range", args.a_range, A_LIMIT, "m/s^2")
        step = DEFAULT_STEP if args.step is None else float(args.step)
        if not (step > 0 and math.isfinite(step)):
            raise PkmXvalError(f"--step {args.step}: must be > 0 (m)")
        z_step = None if args.z_step is None else float(args.z_step)
        if z_step is not None and not (z_step > 0 and math.isfinite(z_step)):
            raise PkmXvalError(f"--z-step {args.z_step}: must be > 0 (m)")
        planes = None if z_step is not None else [float(z) for z in (args.planes or [CIRCLE_Z])]
        if planes is not None and not all(math.isfinite(z) and z > 0 for z in planes):
            raise PkmXvalError(f"--planes {planes}: Z values must be finite and > 0 (m)")
        for z in planes or ():
            if z - params.a > params.l_max:  # every A_i is above z - a: no leg of length <= l_max reaches it
                raise PkmXvalError(f"--planes {z:g}: Z = {z:g} m is out of reach of the legs (l_max = "
                                   f"{params.l_max:g} m)" + plane_hint(params, z))
        if z_step is not None:
            _reach(params, box)
        plan = {"mode": "grid", "planes": planes, "box": list(box), "step": step, "z_step": z_step,
                "v_range": v_range, "a_range": a_range}
        if v_range is not None or a_range is not None:
            plan["seed"] = _seed(args)
        n = self.n_indices(plan)  # counted, nothing allocated
        if n > MAX_SAMPLE_INDICES:
            raise PkmXvalError(f"--grid: {n} grid points, more than {MAX_SAMPLE_INDICES}; "
                               "increase --step (or --z-step)")
        return plan

    @staticmethod
    def _axis_len(lo: float, hi: float, step: float, option: str, axis: str) -> int:
        q = (hi - lo) / step
        if not (math.isfinite(q) and q < MAX_SAMPLE_INDICES):
            raise PkmXvalError(f"--grid: {option} {step:g} gives more than {MAX_SAMPLE_INDICES} points along "
                               f"{axis} ({lo:g}..{hi:g} m); increase {option}")
        return int(math.floor(q + 1e-9)) + 1

    def shape(self, plan) -> tuple[int, int, int]:
        """(nz, ny, nx) of the grid; sample = (iz * ny + iy) * nx + ix."""
        x0, x1, y0, y1, z0, z1 = plan["box"]
        nx = self._axis_len(x0, x1, plan["step"], "--step", "X")
        ny = self._axis_len(y0, y1, plan["step"], "--step", "Y")
        nz = (len(plan["planes"]) if plan["planes"] is not None
              else self._axis_len(z0, z1, plan["z_step"], "--z-step", "Z"))
        return nz, ny, nx

    def n_indices(self, plan):
        nz, ny, nx = self.shape(plan)
        return nz * ny * nx

    def block(self, mech, params, plan, chunk, start, stop, ref=None) -> Block:
        _, ny, nx = self.shape(plan)
        k = np.arange(start, stop)
        iz, rem = np.divmod(k, nx * ny)
        iy, ix = np.divmod(rem, nx)
        box, step = plan["box"], plan["step"]
        z = (np.asarray(plan["planes"], float)[iz] if plan["planes"] is not None
             else box[4] + plan["z_step"] * iz)
        x = np.column_stack([box[0] + step * ix, box[2] + step * iy, z])
        v, a = np.zeros_like(x), np.zeros_like(x)
        if plan["v_range"] is not None or plan["a_range"] is not None:
            u = self.rng(plan, chunk).random((len(k), 6))  # 6 numbers per grid point, inside or outside
            if plan["v_range"] is not None:
                lo, hi = plan["v_range"]
                v = lo + (hi - lo) * u[:, :3]
            if plan["a_range"] is not None:
                lo, hi = plan["a_range"]
                a = lo + (hi - lo) * u[:, 3:]
        return Block(k, x, v, a, None)

    def stats(self, plan):
        nz, ny, nx = self.shape(plan)
        return {"grid_shape": {"nz": nz, "ny": ny, "nx": nx, "index": "sample = (iz * ny + iy) * nx + ix"}}

    def empty_hint(self, mech, params, plan):
        return "".join(plane_hint(params, z) for z in (plan["planes"] or ()))[:200]

    def convention(self, plan):
        return ("grid points of the box with spacing step on the planes (or z_step); poses outside Eq. (34) "
                "skipped; with v_range/a_range per chunk c numpy Generator(PCG64(SeedSequence(seed, "
                "spawn_key=(c,)))), 6 uniforms per grid point (velocity, acceleration)")


# ------------------------------------------------------------------ random in a box
class BoxRandomSampling(Sampling):
    """``--random N``: positions uniform in the box, redrawn outside Eq. (34); every velocity
    and acceleration component uniform in its range. Each candidate draws 9 uniforms."""

    mode = "random"
    mode_option = SamplingOption("--random", {"type": int, "metavar": "N",
                                              "help": "N random states in --box, rejected outside Eq. 34"})
    options = (BOX, V_RANGE, A_RANGE)
    redraw = True

    def usage(self) -> str:
        return "--random N [--seed S] [--box ...] [--v-range LO HI] [--a-range LO HI]"

    def plan(self, mech, params, args) -> dict[str, Any]:
        box = _box_arg(args.box)
        v_range = _range_arg("--v-range", args.v_range, V_LIMIT, "m/s")
        a_range = _range_arg("--a-range", args.a_range, A_LIMIT, "m/s^2")
        n = count_arg("--random", args.random)
        _reach(params, box)
        return {"mode": "random", "n_random": n, "box": list(box), "seed": _seed(args),
                "v_range": v_range or list(DEFAULT_V_RANGE), "a_range": a_range or list(DEFAULT_A_RANGE)}

    def n_indices(self, plan):
        return int(plan["n_random"])

    def draw(self, mech, params, plan, rng, n):
        box = np.asarray(plan["box"], float)
        lo, hi = box[0::2], box[1::2]
        (v0, v1), (a0, a1) = plan["v_range"], plan["a_range"]
        u = rng.random((n, 9))
        return lo + (hi - lo) * u[:, :3], v0 + (v1 - v0) * u[:, 3:6], a0 + (a1 - a0) * u[:, 6:]

    def give_up(self, mech, params, plan, chunk, accepted, want, tried, skipped):
        """Names the rejection reasons and their likely cause: the box when poses miss the
        workspace, the ranges when the outputs overflow or the friction diverges."""
        why = ", ".join(f"{k} {v}" for k, v in sorted(skipped.items())) or "none"
        top = max(skipped, key=skipped.get) if skipped else ""
        (v0, v1), (a0, a1) = plan["v_range"], plan["a_range"]
        if top == NON_FINITE:
            cause = (f"the reference outputs are not finite for these states (--v-range {v0:g} {v1:g}, "
                     f"--a-range {a0:g} {a1:g})")
        elif top == "FrictionDivergedError":
            cause = (f"the friction fixed point diverges for these states (--v-range {v0:g} {v1:g}, "
                     f"--a-range {a0:g} {a1:g}, --friction)")
        else:
            cause = (f"--box {plan['box']} hardly intersects the workspace of Eq. (34)"
                     + metres_hint(params, np.reshape(plan["box"], (3, 2)).mean(axis=1)))
        return PkmXvalError(f"random sampling: only {accepted} of {want} poses of chunk {chunk} accepted after "
                            f"{tried} candidates (rejected: {why}); {cause}")

    def convention(self, plan):
        return ("per chunk c: numpy Generator(PCG64(SeedSequence(seed, spawn_key=(c,)))); each candidate draws 9 "
                "uniforms: position in the box, velocity in v_range, acceleration in a_range; rejected "
                "candidates (Eq. 34, assembly, singular, non-finite outputs) are redrawn")


SAMPLINGS = (CircleSampling(), GridSampling(), BoxRandomSampling())


# ------------------------------------------------------------------ reference
def dataset_reference(ref, x, xd, xdd, *, friction: bool, backend: str, path: bool):
    """The dataset terms' reference values at N states (see
    :meth:`compare.mechanisms.base.Mechanism.dataset_reference`). Compiled: one batch of
    the core without the kinematic rows (Newton from the previous state along a path,
    otherwise from the nearest solved state of the batch). Python: state by state, along a
    path from the previous solution."""
    from pinmodel.compiled import check_backend
    from pinmodel.dynamics import FrictionDivergedError

    n = len(x)
    keys = ("L", "Ldot", "Lddot", "F", "M_CI", "MCI", "F_a", "F_b", "F_n")
    if check_backend(backend) == "compiled" and n:
        pk = ref.batch(x, xd, xdd, friction=friction, kinematics=False, on_error="skip",
                       warm="previous" if path else "auto")
        ok = np.asarray(pk.ok, bool)
        names = pk.raw.error_names()
        return {k: pk[k] for k in keys}, ok, ["" if ok[j] else names[j] for j in range(n)]
    shapes = {"L": (3,), "Ldot": (3,), "Lddot": (3,), "F": (3,), "M_CI": (3, 3), "MCI": (3,), "F_a": (3, 3),
              "F_b": (3, 3), "F_n": (3, 3)}
    vals = {k: np.full((n, *s), np.nan) for k, s in shapes.items()}
    ok = np.zeros(n, bool)
    errors = [""] * n
    prev_q = None
    for j in range(n):
        try:
            st = ref.state(x[j], xd[j], xdd[j], q_guess=prev_q)
            out = ref.inverse_dynamics(st, friction=friction)
            red = ref.reduced(st)
        except (PoseError, FrictionDivergedError) as exc:
            errors[j] = type(exc).__name__
            continue
        if path:
            prev_q = st.q  # warm start along the path / grid row
        ok[j] = True
        for k, v in (("L", st.L), ("Ldot", st.Ldot), ("Lddot", st.Lddot), ("F", out.F), ("M_CI", red.M_CI),
                     ("MCI", red.MCI), ("F_a", out.F_a), ("F_b", out.F_b), ("F_n", out.F_n)):
            vals[k][j] = v
    return vals, ok, errors
