"""The Delta robot (docs/delta.md) as a :class:`Mechanism`.

Task coordinates x = P = (x, y, z): the platform centre in the base frame {B} (m,
Z up, the platform below the base). Variants: ``exact`` (every body's inertia,
:mod:`explicit.delta.exact`) and ``lumped`` (Codourey's model: each rod's mass split
2/3 at the elbow and 1/3 at the platform, rod inertia neglected,
:mod:`explicit.delta.lumped`). The reference is the generic one (URDF of the open tree
+ closures, :mod:`pinmodel`) through the generic builders: no Pinocchio code here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.mechanisms.base import Coordinate, Mechanism, States
from compare.mechanisms.delta.study import LumpingStudy
from compare.models import Batch
from compare.registry import Term

_BODIES_W = "arms A1..A3, then rods A1_a, A1_b, ..., A3_b"
_BODIES_C = _BODIES_W + ", then the platform"


def _body_ref(kind: str, drift: bool):
    def build(s):
        from pinmodel.delta import per_body

        return per_body(s, kind, drift)

    return build


def _joint_space(v, p):
    from explicit.coupling import joint_space_terms

    return joint_space_terms(v["J"], v["M_red"])[0]


def _coupling(v, p):
    A = np.abs(v["M_CI"])
    diag = np.diagonal(A, axis1=-2, axis2=-1)
    return np.log1p((A.sum(axis=-1) - diag) / (2.0 * diag))


TERMS = (
    Term("J", "J", "arm rates thetadot = J xdot, rows d_i^T / (d_i . t_i)", "docs/delta.md (K2)", unit="rad/m",
         ref=lambda s: s.actuator_jacobian()),
    Term("Jdot_v", "Jdot_v", "arm accelerations at xddot = 0", "docs/delta.md (K3)", unit="rad/s^2",
         depends=("J",), ref=lambda s: s.actuator_drift()),
    Term("J_w", "J_w", f"angular-velocity Jacobians of the {_BODIES_W} (rod spin of K5 included)",
         "docs/delta.md (K4-K5)", unit="rad/m", depends=("J",), ref=_body_ref("angular", False)),
    Term("Jdot_w_v", "Jdot_w_v", "angular accelerations of the same bodies at xddot = 0", "docs/delta.md (K6)",
         unit="rad/s^2", depends=("J_w", "Jdot_v"), ref=_body_ref("angular", True)),
    Term("J_C", "J_C", f"centroid velocity Jacobians of the {_BODIES_C}", "docs/delta.md (K4)", unit="1",
         depends=("J",), ref=_body_ref("centroid", False)),
    Term("Jdot_C_v", "Jdot_C_v", "centroid accelerations of the same bodies at xddot = 0", "docs/delta.md (K4)",
         unit="m/s^2", depends=("J_C", "Jdot_v"), ref=_body_ref("centroid", True)),
    Term("M_red", "M_red", "task-space inertia, J^T tau = M_red xddot + h + g", "docs/delta.md (D2, L1)", unit="kg",
         depends=("J", "J_w", "J_C"), ref=lambda s: s.reduced().M_red),
    Term("h", "h", "task-space velocity-product terms", "docs/delta.md (D3, L1)", unit="N",
         depends=("J", "Jdot_v", "J_w", "Jdot_w_v", "J_C", "Jdot_C_v"), ref=lambda s: s.reduced().h),
    Term("g", "g", "task-space gravity terms", "docs/delta.md (D4, L1)", unit="N", depends=("J", "J_C"),
         ref=lambda s: s.reduced().g),
    Term("tau", "F", "shoulder torques (driving torques)", "docs/delta.md (D1, L1)", unit="N*m",
         depends=("J", "M_red", "h", "g"), ref=lambda s: s.actuator_forces()),
    Term("M_CI", "M_CI", "joint-space inertia J^-T M_red J^-1", "docs/delta.md (D1)", unit="kg*m^2",
         depends=("J", "M_red"), ref=lambda s: s.reduced().M_CI, formula=_joint_space),
    Term("MCI", "MCI", "coupling indices ln(1 + lambda_i)", "docs/delta.md (D1)", unit="1", depends=("M_CI",),
         ref=lambda s: s.reduced().MCI, formula=_coupling),
)
_KEYS = {"J": "J", "Jdot_v": "Jdot_v", "J_w": "J_w", "Jdot_w_v": "Jdot_w_v", "J_C": "J_C", "Jdot_C_v": "Jdot_C_v",
         "M_red": "M_red", "h": "h", "g": "g", "tau": "F", "M_CI": "M_CI", "MCI": "MCI"}


class Delta(Mechanism):
    """Delta robot: three arms, parallelogram forearms of two rods (docs/delta.md)."""

    name = "delta"
    title = "Delta robot (Clavel's R-(SS)2, parallelogram forearms)"
    citation = "docs/delta.md; Clavel (1990); Codourey, IJRR 17(12), 1998"
    coordinates = (Coordinate("x", "m", "platform centre P, X in {B}"),
                   Coordinate("y", "m", "P, Y in {B}"),
                   Coordinate("z", "m", "P, Z in {B} (up; the platform hangs below the base, z < 0)"))
    variants = ("exact", "lumped")
    terms = TERMS
    check_variant = "exact"
    figure_terms = ("tau", "MCI")
    studies = (LumpingStudy(),)

    def default_params(self):
        from urdf.delta import default_delta_params

        return default_delta_params()

    def load_params(self, path):
        from urdf.delta import load_delta_params

        return load_delta_params(path)

    def description(self, params):
        from urdf.delta import make_delta_closure_spec, make_delta_urdf

        return make_delta_urdf(params), make_delta_closure_spec(params)

    def write_description(self, params, out_dir) -> list[Path]:
        from urdf.delta import write_delta_description

        return [Path(p) for p in write_delta_description(params, out_dir)]

    def reference(self, params):
        params.check_reference_range()  # a clear refusal, not a check that reports false differences
        return super().reference(params)

    def reference_batch(self, params, x, xdot=None, xddot=None, *, friction: bool = False, ref=None,
                        progress=None, backend: str = "compiled") -> Batch:
        """The generic reference (every declared term by the generic builders), refusing results
        that overflow (:func:`_finite`)."""
        batch = super().reference_batch(params, x, xdot, xddot, friction=friction, ref=ref, progress=progress,
                                        backend=backend)
        def one(x1, v, a):
            return super(Delta, self).reference_batch(params, x1, v, a, ref=ref, backend=backend).values

        return _finite(batch, one)

    def evaluate(self, variant, params, x, xdot, xddot, *, friction=False, split: float | None = None) -> Batch:
        """``exact`` or ``lumped`` (``split``: the lumped model's elbow fraction, default 2/3)."""
        from explicit.delta import DEFAULT_SPLIT, evaluate_exact, evaluate_lumped
        from urdf.errors import InputShapeError

        if friction:
            raise InputShapeError("--friction: the Delta robot's models have no joint friction (docs/delta.md)")
        if variant not in self.variants:
            raise InputShapeError(f"variant {variant!r}: delta has {list(self.variants)}")
        x, xd, xdd = self.as_states(x, xdot, xddot)
        s = DEFAULT_SPLIT if split is None else split

        def values(x1, v, a) -> dict:
            if variant == "exact":
                vals = evaluate_exact(params, x1, v, a)
            else:
                vals = evaluate_lumped(params, x1, v, a, split=s)
            return {_KEYS[k]: val for k, val in vals.items() if k in _KEYS}

        return _finite(Batch(variant, x, xd, xdd, values(x, xd, xdd)), values)

    def trajectory(self, n: int, params=None) -> States:
        from compare.mechanisms.delta.cycle import CYCLE, cycle_states

        p = params if params is not None else self.default_params()
        t, x, xd, xdd = cycle_states(p, n)
        return States(x, xd, xdd, t, f"{n} samples of the pick-and-place cycle ({CYCLE.describe()})")

    def random_box(self, params):
        reach = np.array([0.45, 0.45, 0.3])
        return params.home_pose - reach, params.home_pose + reach, 2.0, 30.0

    def figure_captions(self, paths) -> dict[str, str]:
        from compare.mechanisms.delta.figures import FIGURE

        out = super().figure_captions(paths)
        lines = self.studies[0].last_summary
        out[FIGURE] = ("The lumped (Codourey) model's largest torque error relative to the reference's largest "
                       "torque against the split ratio s, one curve per forearm-to-platform mass ratio; dashed: "
                       "s = 2/3, dots: the best s. Measured: " + "; ".join(lines))
        return out

    def in_workspace(self, params, x, ref=None, backend: str = "compiled") -> np.ndarray:
        """The workspace rule in closed form (:func:`explicit.delta.workspace_mask`: reach, arm
        angles, both ball-joint cones, a regular J); tests check it against the reference's."""
        from explicit.delta import workspace_mask

        return workspace_mask(params, np.asarray(x, float).reshape(-1, 3))


def _finite(batch: Batch, evaluate) -> Batch:
    """``batch`` if every term is finite; else the overflow error of its first bad state
    (:func:`compare.inputs.overflow_error`: the velocity, the acceleration or both named),
    never a NaN printed or written. ``evaluate(x, v, a)`` gives the values at one state."""
    rows = np.zeros(batch.n, bool)
    for v in batch.values.values():
        rows |= ~np.isfinite(np.asarray(v, float).reshape(batch.n, -1)).all(axis=1)
    if not rows.any():
        return batch
    from compare.inputs import overflow_error

    k = int(np.flatnonzero(rows)[0])
    names = {t.key: t.name for t in TERMS}

    def bad_terms(vals: dict) -> list[str]:
        return [names.get(key, key) for key, v in vals.items() if not np.all(np.isfinite(np.asarray(v, float)))]

    x = batch.r_A[k:k + 1]
    raise overflow_error(lambda vv, aa: evaluate(x, np.array([vv], float), np.array([aa], float)),
                         batch.v_A[k].tolist(), batch.vdot_A[k].tolist(),
                         bad_terms({key: v[k:k + 1] for key, v in batch.values.items()}),
                         where="" if batch.n == 1 else f"state {k}: ", nonfinite=bad_terms)


MECHANISM = Delta()
