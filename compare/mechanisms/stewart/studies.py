"""States and term-by-term errors of the Stewart-platform check (building blocks).

The only module that knows both sides for the 6-UPS Gough-Stewart platform: it
evaluates the Pinocchio reference (:class:`pinmodel.stewart.StewartReference`) and
the explicit variants (:mod:`explicit.stewart`) at the same states and measures

    max_abs_err = max over states of max |term - ref|,
    max_rel_err = max_abs_err / (max over states of max |ref|)

(the definition of :mod:`compare.registry`). States: one period of a smooth
trajectory, random workspace states (rates and accelerations included), and a
horizontal workspace slice of level poses at rest.

``python -m compare.mechanisms.stewart.studies`` prints the table quoted in ``docs/stewart.md``.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from explicit.stewart import TERMS, evaluate_exact, evaluate_massless_legs, workspace_values
from urdf.errors import PkmXvalError
from urdf.stewart import StewartParams, default_stewart_params, load_stewart_params

VARIANTS = {"exact": evaluate_exact, "massless_legs": evaluate_massless_legs}
TRAJ_RADIUS = 0.10  # m, circle of P in the home plane
TRAJ_TILT = 0.10  # rad, roll/pitch amplitude
TRAJ_YAW = 0.20  # rad, yaw amplitude (twice per period)
TRAJ_PERIOD = 2.0  # s
MARGIN = 0.0  # m / rad inside the limits for "in the workspace"


def in_workspace(p: StewartParams, x: np.ndarray, margin: float = MARGIN) -> np.ndarray:
    """(N,) bool: strokes and both joint cones hold (numpy, no Pinocchio)."""
    w = workspace_values(p, x)
    return (np.all((w["L"] >= p.l_min + margin) & (w["L"] <= p.l_max - margin), axis=1)
            & np.all(w["u_angle"] <= p.u_joint_max - margin, axis=1)
            & np.all(w["s_angle"] <= p.s_joint_max - margin, axis=1)
            & (np.abs(np.asarray(x)[:, 4]) < math.pi / 2))


def trajectory_at(p: StewartParams, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The study trajectory at times t (s): (x, xdot, xddot), each (len(t), 6), analytic rates.

    P circles with radius 0.1 m in the home plane, the platform wobbles (roll =
    0.1 sin wt, pitch = 0.1 cos wt) and yaws (0.2 sin 2wt), period 2 s.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    n = len(t)
    w = 2.0 * math.pi / TRAJ_PERIOD
    c, s, c2, s2 = np.cos(w * t), np.sin(w * t), np.cos(2 * w * t), np.sin(2 * w * t)
    R, A, Y = TRAJ_RADIUS, TRAJ_TILT, TRAJ_YAW
    z = np.zeros(n)
    x = np.column_stack([R * c, R * s, np.full(n, p.home_height), A * s, A * c, Y * s2])
    xd = np.column_stack([-R * w * s, R * w * c, z, A * w * c, -A * w * s, 2 * Y * w * c2])
    xdd = np.column_stack([-R * w * w * c, -R * w * w * s, z, -A * w * w * s, -A * w * w * c, -4 * Y * w * w * s2])
    return x, xd, xdd


def trajectory_states(p: StewartParams, n: int = 400):
    """One period of :func:`trajectory_at`, n samples: (t, x, xdot, xddot)."""
    n = int(n)
    if n < 2:
        raise PkmXvalError(f"trajectory samples = {n}: need at least 2")
    t = np.arange(n) * (TRAJ_PERIOD / n)
    x, xd, xdd = trajectory_at(p, t)
    if not np.all(in_workspace(p, x)):
        k = int(np.flatnonzero(~in_workspace(p, x))[0])
        raise PkmXvalError(f"trajectory leaves the workspace at t = {t[k]:.3g} s (x = {x[k].round(4).tolist()})")
    return t, x, xd, xdd


def random_states(p: StewartParams, n: int, seed: int = 0, *, max_draws: int = 100_000):
    """n random (x, xdot, xddot) in the workspace: poses within home +- (0.15 m, 0.3 rad),
    rates up to 0.3 m/s / 1 rad/s, accelerations up to 3 m/s^2 / 8 rad/s^2."""
    rng = np.random.default_rng(seed)
    reach = np.array([0.15, 0.15, 0.15, 0.3, 0.3, 0.3])
    keep: list[np.ndarray] = [np.zeros((0, 6))]
    drawn = 0
    while sum(len(k) for k in keep) < n:
        if drawn >= max_draws:
            raise PkmXvalError(f"only {sum(len(k) for k in keep)} of {n} random poses in the workspace "
                               f"after {max_draws} draws")
        cand = p.home_pose + rng.uniform(-1, 1, (1000, 6)) * reach
        drawn += 1000
        keep.append(cand[in_workspace(p, cand, margin=0.01)])
    x = np.vstack(keep)[:n]
    xd = rng.uniform(-1, 1, (n, 6)) * np.array([0.3, 0.3, 0.3, 1.0, 1.0, 1.0])
    xdd = rng.uniform(-1, 1, (n, 6)) * np.array([3.0, 3.0, 3.0, 8.0, 8.0, 8.0])
    return x, xd, xdd


@dataclass(frozen=True)
class Slice:
    """Level poses at rest on a horizontal grid z = const: X, Y (ny, nx) m; x (N, 6) the
    states inside the workspace; ``mask`` (ny, nx) which grid points they are."""

    X: np.ndarray
    Y: np.ndarray
    x: np.ndarray
    mask: np.ndarray

    def to_map(self, values: np.ndarray) -> np.ndarray:
        """(N,) values at the states -> (ny, nx) map, NaN outside the workspace."""
        out = np.full(self.mask.shape, np.nan)
        out[self.mask] = values
        return out


def slice_states(p: StewartParams, z: float | None = None, step: float = 0.01) -> Slice:
    """Workspace slice at height z (default: home) of the level platform, grid ``step`` m."""
    if not (step > 0 and math.isfinite(step)):
        raise PkmXvalError(f"grid step = {step!r} m: must be a positive finite length")
    z = p.home_height if z is None else float(z)
    half = math.ceil(p.l_max / step) * step
    g = np.arange(-half, half + step / 2, step)
    X, Y = np.meshgrid(g, g)
    cand = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z), np.zeros((X.size, 3))])
    mask = in_workspace(p, cand).reshape(X.shape)
    if not mask.any():
        raise PkmXvalError(f"slice z = {z:.6g} m has no pose inside the workspace")
    # crop the grid to the reachable rows and columns (plus one on each side)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    r = slice(max(rows[0] - 1, 0), rows[-1] + 2)
    c = slice(max(cols[0] - 1, 0), cols[-1] + 2)
    X, Y, mask = X[r, c], Y[r, c], mask[r, c]
    cand = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z), np.zeros((X.size, 3))])
    return Slice(X=X, Y=Y, x=cand[mask.ravel()], mask=mask)


def term_errors(variant: dict, ref: dict) -> list[dict]:
    """Per term of :data:`explicit.stewart.TERMS`: max abs error, max rel error, peak state."""
    rows = []
    for t in TERMS:
        if t.key not in ref or t.key not in variant:
            continue
        a, b = np.asarray(variant[t.key]), np.asarray(ref[t.key])
        diff = np.abs(a - b).reshape(len(a), -1).max(axis=1)
        scale = float(np.abs(b).max())
        k = int(np.argmax(diff))
        rows.append({"term": t.key, "unit": t.unit, "max_abs_err": float(diff[k]),
                     "max_rel_err": float(diff[k] / scale) if scale > 0 else None, "peak_state": k,
                     "ref_scale": scale})
    return rows


@dataclass(frozen=True)
class StewartStudy:
    """Reference and variant terms on the check's states (dicts of (N, ...) arrays).

    ``t``: trajectory times (s), the first ``len(t)`` states of ``ref``/``variants``;
    the rest are the random states. ``slice``: the workspace slice, evaluated at rest
    into ``slice_ref`` / ``slice_variants``.
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray
    ref: dict
    variants: dict
    slice: Slice
    slice_ref: dict
    slice_variants: dict
    seed: int

    @property
    def n_trajectory(self) -> int:
        return len(self.t)


def run_study(p: StewartParams, *, samples: int = 400, random_n: int = 200, seed: int = 0,
              step: float = 0.02, progress=None) -> StewartStudy:
    """Evaluate the reference and every variant on trajectory + random states and on the
    home-height slice (reference: one Pinocchio solve per state, warm-started)."""
    from pinmodel.stewart import StewartReference

    ref = StewartReference.from_params(p)
    t, xt, xdt, xddt = trajectory_states(p, samples)
    xr, xdr, xddr = random_states(p, random_n, seed)
    x, xd, xdd = np.vstack([xt, xr]), np.vstack([xdt, xdr]), np.vstack([xddt, xddr])
    R = ref.evaluate(x, xd, xdd, progress=progress)
    sl = slice_states(p, step=step)
    z = np.zeros_like(sl.x)
    Rs = ref.evaluate(sl.x, z, z, decompose=False, progress=progress)
    return StewartStudy(t=t, x=x, xdot=xd, xddot=xdd, ref=R,
                        variants={name: fn(p, x, xd, xdd).as_dict() for name, fn in VARIANTS.items()},
                        slice=sl, slice_ref=Rs,
                        slice_variants={name: fn(p, sl.x, z, z).as_dict() for name, fn in VARIANTS.items()},
                        seed=seed)


SLICE_TERMS = ("F", "g", "M_CI", "MCI")


def measure(study: StewartStudy) -> dict:
    """Plain-JSON errors of every variant: all terms on trajectory + random states, and
    :data:`SLICE_TERMS` on the slice."""
    out: dict = {"states": {"trajectory": study.n_trajectory, "random": len(study.x) - study.n_trajectory,
                            "seed": study.seed}, "terms": {}, "slice": {"n": len(study.slice.x)}}
    for name in VARIANTS:
        out["terms"][name] = term_errors(study.variants[name], study.ref)
        out["slice"][name] = [r for r in term_errors(study.slice_variants[name], study.slice_ref)
                              if r["term"] in SLICE_TERMS]
    return out


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3g}"


def print_table(doc: dict, file=None) -> None:
    """The error table of :func:`measure` as plain text."""
    file = sys.stdout if file is None else file
    s = doc["states"]
    print(f"states: {s['trajectory']} on the trajectory + {s['random']} random (seed {s['seed']})", file=file)
    for name, rows in doc["terms"].items():
        print(f"\n{name}: term, max abs error, max rel error, reference scale", file=file)
        for r in rows:
            print(f"  {r['term']:<11} {_fmt(r['max_abs_err']):>10} {_fmt(r['max_rel_err']):>10} "
                  f"{_fmt(r['ref_scale']):>10} {r['unit']}", file=file)
    print(f"\nslice z = home, level, at rest ({doc['slice']['n']} poses)", file=file)
    for name in VARIANTS:
        for r in doc["slice"][name]:
            print(f"  {name:<14} {r['term']:<5} {_fmt(r['max_abs_err']):>10} {_fmt(r['max_rel_err']):>10}",
                  file=file)


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage block
        raise _UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="python -m compare.mechanisms.stewart.studies",
                                 description="Stewart platform: explicit variants vs the Pinocchio reference.")
    ap.add_argument("--params", help="parameter TOML file (default: the shipped Stewart platform)")
    ap.add_argument("--samples", type=int, default=400, help="trajectory samples (one period)")
    ap.add_argument("--random", type=int, default=200, help="random workspace states")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--step", type=float, default=0.02, help="slice grid step, m")
    ap.add_argument("--figures", type=Path, help="directory for the PNG figures (created if missing; only "
                    "the stewart_*.png files of compare.mechanisms.stewart.figures are replaced)")
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except _UsageError as exc:
        print(f"error: {exc} (see --help)", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    try:
        p = default_stewart_params() if args.params is None else load_stewart_params(args.params)
        if args.random < 0:
            raise PkmXvalError(f"--random = {args.random}: must be >= 0")
        study = run_study(p, samples=args.samples, random_n=args.random, seed=args.seed, step=args.step)
        if args.figures is not None:
            from compare.mechanisms.stewart.figures import make_stewart_figures

            for path in make_stewart_figures(study, args.figures):
                print(f"wrote {path}")
    except (PkmXvalError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    print_table(measure(study))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
