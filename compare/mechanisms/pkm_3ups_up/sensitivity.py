"""What ``pkm-xval sensitivity`` evaluates for the paper's 3UPS/UP (its declaration).

- trajectory: the Eq. (31) circle, ``--circle-samples`` instants t_k = 5 k / N s (N = 1:
  t = 0 only), each state solved from the previous one's q;
- mean states: the grid of the plane Z = ``--plane-z`` (1.3 m), X, Y in [-E, E]
  (``--grid-extent``, 1 m), spacing ``--grid-step`` (0.1 m), x fastest, restricted to the
  workspace of Eq. (34) *of the nominal parameters* (242 points by default), each point
  solved from the previous one's q;
- point state: ``--pose/--vel/--acc`` (default: the circle at t = 0, r_A = (0.3, 0, 1.3) m),
  limits checked;
- ``--friction`` may be switched on (spherical-joint friction, Eq. 24);
- parameters: the masses m_l, m_u, m, m_c, the diagonal entries of I_l, I_u, I_m, I_c in
  their body frames and I_mi (kind ``inertial``), and the lengths a, b, l_r1, l_u2, l_c1,
  l_m, p (kind ``geometric``). Not included: l_r (no dynamic effect), the stroke and angle
  limits (they only move the workspace boundary), gravity, the friction coefficients.
"""

from __future__ import annotations

import math

import numpy as np

from compare.mechanisms.base import States
from compare.mechanisms.sensitivity import SensitivityOption, SensitivitySetup, SensitivityStates
from urdf.errors import PoseError

MASS_PARAMS = ("m_l", "m_u", "m", "m_c")
INERTIA_PARAMS = tuple(f"{I}_{ax}" for I in ("I_l", "I_u", "I_m", "I_c") for ax in ("xx", "yy", "zz"))
INERTIAL_PARAMS = MASS_PARAMS + INERTIA_PARAMS + ("I_mi",)
GEOMETRIC_PARAMS = ("a", "b", "l_r1", "l_u2", "l_c1", "l_m", "p")
ALL_PARAMS = INERTIAL_PARAMS + GEOMETRIC_PARAMS

PLANE_Z, GRID_STEP, GRID_EXTENT = 1.3, 0.1, 1.0  # m
MAX_GRID_POINTS = 1_000_000  # of the plane before the workspace test (the default has 441)


def circle(n: int) -> States:
    """Eq. (31) at t_k = 5 k / n s, k = 0..n-1 (n = 1: t = 0, the first sample of every n)."""
    from compare.mechanisms.pkm_3ups_up.studies import circle_states

    t, r, v, a = circle_states(max(n, 2))
    return States(r[:n], v[:n], a[:n], t[:n], f"{n} samples of the Eq. 31 circle (one period)")


def grid(plane_z: float, step: float, extent: float) -> np.ndarray:
    """(n^2, 3) points of the plane Z = plane_z, X, Y = -extent + step k (rows: y, x fastest);
    at most :data:`MAX_GRID_POINTS` (PoseError naming the options otherwise)."""
    per_axis = math.floor(2 * extent / step + 1e-9) + 1  # a float: no int of 1e300
    if per_axis * per_axis > MAX_GRID_POINTS:
        raise PoseError(f"--grid-step {step:g} m with --grid-extent {extent:g} m: {per_axis:.6g} x {per_axis:.6g} "
                        f"grid points, at most {MAX_GRID_POINTS} (a larger step or a smaller extent)")
    n = int(per_axis)
    xs = -extent + step * np.arange(n)
    X, Y = np.meshgrid(xs, xs)
    return np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, plane_z)])


def workspace_points(dyn, pts: np.ndarray, backend: str = "compiled") -> np.ndarray:
    """The rows of ``pts`` that assemble within every limit of Eq. (34) for ``dyn``, each
    solved from the last accepted one's q."""
    if backend == "compiled":
        from pinmodel.compiled import compiled_of

        b = compiled_of(dyn, dyn.m, dyn).evaluate(pts, warm="previous", on_error="skip")
        return pts[b.ok]
    from pinmodel import solve_state

    keep, q = [], None
    for k, r in enumerate(pts):
        try:
            q = solve_state(dyn.m, r, q_guess=q).q
        except PoseError:
            continue
        keep.append(k)
    return pts[keep]


def states(mech, params, values: dict, dyn, samples: int, backend: str) -> SensitivityStates:
    """The circle, the workspace points of the grid plane, the pose (see the module docstring)."""
    from compare.mechanisms.pkm_3ups_up.hints import plane_hint

    def given(name, default):
        return default if values.get(name) is None else float(values[name])

    z, step, extent = given("plane_z", PLANE_Z), given("grid_step", GRID_STEP), given("grid_extent", GRID_EXTENT)
    traj = circle(samples)
    pts = workspace_points(dyn, grid(z, step, extent), backend)
    if len(pts) == 0:
        raise PoseError(f"no grid point of the plane Z = {z} m lies in the workspace" + plane_hint(params, z))
    t0 = circle(1)
    pose, vel, acc = (np.asarray(values[k] if values.get(k) is not None else d[0], float) + 0.0
                      for k, d in (("pose", t0.x), ("vel", t0.xdot), ("acc", t0.xddot)))
    zero = np.zeros_like(pts)
    mean = States(pts, zero, zero, np.full(len(pts), np.nan), f"{len(pts)} points of the plane grid")
    point = States(pose[None], vel[None], acc[None], np.full(1, np.nan), "the pose --pose/--vel/--acc")
    return SensitivityStates(
        traj, mean, point,
        f"{len(pts)} grid points of the plane Z = {z:g} m, abs(X), abs(Y) <= {extent:g} m, step {step:g} m, "
        "in the workspace of the nominal parameters",
        trajectory_warm="previous", mean_warm="previous", point_check=True,
        point_options=("--pose", "--vel", "--acc"),
        options={"plane_z": z, "grid_step": step, "grid_extent": extent, "pose": pose.tolist(), "vel": vel.tolist(),
                 "acc": acc.tolist()})


SETUP = SensitivitySetup(
    options=(
        SensitivityOption("pose", "pose r_A for M_CI and F", "m", nargs=3, default="the circle at t = 0",
                          metavar=("X", "Y", "Z")),
        SensitivityOption("vel", "velocity v_A at the pose", "m/s", nargs=3, default="the circle at t = 0",
                          metavar=("VX", "VY", "VZ")),
        SensitivityOption("acc", "acceleration vdot_A at the pose", "m/s^2", nargs=3, default="the circle at t = 0",
                          metavar=("AX", "AY", "AZ")),
        SensitivityOption("plane_z", "plane Z for the mean MCI", "m", positive=True, default=PLANE_Z, metavar="Z"),
        SensitivityOption("grid_step", "grid spacing of the plane", "m", positive=True, default=GRID_STEP,
                          metavar="STEP"),
        SensitivityOption("grid_extent", "the grid covers abs(X), abs(Y) <= E", "m", positive=True,
                          default=GRID_EXTENT, metavar="E"),
    ),
    friction=True,
    groups=(("inertial", INERTIAL_PARAMS), ("geometric", GEOMETRIC_PARAMS)),
    states=states,
)
