"""The five-bar as pkm-xval sees it: one :class:`compare.mechanisms.Mechanism`.

Three methods (parameters, description, explicit variants) and declarations; the
reference side is declared with the generic builders of :mod:`pinmodel.terms`, so
this file holds no Pinocchio code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import tomllib

from compare.mechanisms import Coordinate, Mechanism, States
from compare.models import Batch
from compare.registry import Term
from pkm_xval_fivebar import explicit
from pkm_xval_fivebar.description import make_closure_spec, make_urdf
from pkm_xval_fivebar.params import FiveBarParams
from urdf.errors import ParameterError

B = explicit.BODIES


def _per_body(fn, k):
    return lambda s: np.array([fn(s, body)[k] for body in B])


_angular = _per_body(lambda s, b: s.angular_jacobian(b), 0)
_angular_drift = _per_body(lambda s, b: s.angular_jacobian(b), 1)
_centroid = _per_body(lambda s, b: s.centroid_jacobian(b), 0)
_centroid_drift = _per_body(lambda s, b: s.centroid_jacobian(b), 1)

TERMS = (
    Term("J", "J", "crank rates = J xdot", "Eq. 2", unit="rad/m", ref=lambda s: s.actuator_jacobian()),
    Term("Jdot_v", "Jdot_v", "crank accelerations at xddot = 0", "Eq. 4", unit="rad/s^2", depends=("J",),
         ref=lambda s: s.actuator_drift()),
    Term("J_w", "J_w", "angular-velocity Jacobians of crank1, distal1, crank2, distal2", "Eqs. 2-3",
         unit="rad/m", depends=("J",), ref=_angular),
    Term("Jdot_w_v", "Jdot_w_v", "angular accelerations of the bodies at xddot = 0", "Eqs. 4-5",
         unit="rad/s^2", depends=("J_w", "Jdot_v"), ref=_angular_drift),
    Term("J_C", "J_C", "centroid velocity Jacobians of the bodies", "Eq. 6", unit="1", depends=("J", "J_w"),
         ref=_centroid),
    Term("Jdot_C_v", "Jdot_C_v", "centroid accelerations at xddot = 0", "Eq. 6", unit="m/s^2",
         depends=("J_C", "Jdot_w_v", "Jdot_v"), ref=_centroid_drift),
    Term("M_red", "M_red", "task-space inertia", "Eq. 7", unit="kg", depends=("J_C", "J_w"),
         ref=lambda s: s.reduced().M_red,
         formula=lambda v, p: explicit.reduced_inertia(p, v["J_C"], v["J_w"])),
    Term("h", "h", "velocity-product terms", "Eq. 7", unit="N", depends=("J_C", "Jdot_C_v", "J_w", "Jdot_w_v"),
         ref=lambda s: s.reduced().h,
         formula=lambda v, p: explicit.bias(p, v["J_C"], v["Jdot_C_v"], v["J_w"], v["Jdot_w_v"])),
    Term("g", "g", "generalised gravity", "Eq. 7", unit="N", depends=("J_C",), ref=lambda s: s.reduced().g,
         formula=lambda v, p: explicit.gravity(p, v["J_C"])),
    Term("tau", "F", "crank torques", "Eq. 7", unit="N*m", depends=("J", "M_red", "h", "g"),
         ref=lambda s: s.actuator_forces()),
    Term("M_CI", "M_CI", "joint-space inertia J^-T M_red J^-1", "Eq. 7", unit="kg*m^2", depends=("J", "M_red"),
         ref=lambda s: s.reduced().M_CI,
         formula=lambda v, p: explicit.joint_space_inertia(v["J"], v["M_red"])),
    Term("MCI", "MCI", "coupling indices ln(1 + lambda_i)", "Eq. 7", unit="1", depends=("M_CI",),
         ref=lambda s: s.reduced().MCI, formula=lambda v, p: explicit.coupling(v["M_CI"])),
)


class FiveBar(Mechanism):
    """Planar five-bar linkage with two actuated cranks (worked example of a plugin)."""

    name = "fivebar"
    title = "planar five-bar linkage (pkm-xval worked example)"
    citation = "docs/examples/fivebar of pkm-xval"
    coordinates = (Coordinate("x", "m", "end-effector P, world x"),
                   Coordinate("y", "m", "end-effector P, world y (up, against gravity)"))
    variants = ("exact", "sign_error")
    terms = TERMS
    check_variant = "exact"
    figure_terms = ("tau", "MCI")

    def default_params(self) -> FiveBarParams:
        return FiveBarParams()

    def load_params(self, path):
        if path is None:
            return self.default_params()
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ParameterError(f"parameter file {str(path)!r}: {exc}") from exc
        unknown = sorted(set(data) - set(FiveBarParams.__dataclass_fields__))
        if unknown:
            raise ParameterError(f"parameter file {str(path)!r}: unknown keys {unknown} "
                                 f"(known: {sorted(FiveBarParams.__dataclass_fields__)})")
        return FiveBarParams(**data)

    def description(self, params):
        return make_urdf(params), make_closure_spec(params)

    def evaluate(self, variant, params, x, xdot, xddot, *, friction=False) -> Batch:
        x, xd, xdd = self.as_states(x, xdot, xddot)
        if variant not in self.variants:
            raise ParameterError(f"variant {variant!r}: must be one of {self.variants}")
        vals = explicit.evaluate(params, x, xd, xdd, sign_error=variant == "sign_error")
        return Batch(variant, x, xd, xdd, vals)

    def trajectory(self, n: int, params=None) -> States:
        """A circle of radius 0.05 m about (0, 0.35) m, one revolution in 2 s."""
        t = np.arange(n) * (2.0 / n)
        w = math.pi
        c, s = np.cos(w * t), np.sin(w * t)
        r = 0.05
        x = np.column_stack([r * c, 0.35 + r * s])
        xd = np.column_stack([-r * w * s, r * w * c])
        xdd = np.column_stack([-r * w * w * c, -r * w * w * s])
        return States(x, xd, xdd, t, f"{n} samples of a 0.05 m circle about (0, 0.35) m, period 2 s")

    def random_box(self, params):
        return np.array([-0.15, 0.2]), np.array([0.15, 0.5]), 0.5, 2.0


MECHANISM = FiveBar()
