"""The 6-UPS Gough-Stewart platform (docs/stewart.md) as a :class:`Mechanism`.

Task coordinates x = (x, y, z, roll, pitch, yaw): the platform centre P in the base
frame {B} (m) and ZYX angles of R = Rz(yaw) Ry(pitch) Rx(roll) (rad); xdot, xddot are
their time derivatives. Variants: ``exact`` (full Newton-Euler with leg inertia,
:mod:`explicit.stewart.exact`) and ``massless_legs`` (the controllers' simplification,
:mod:`explicit.stewart.massless_legs`). The reference is :class:`pinmodel.stewart.StewartReference`
on the generated description; its per-leg split (M_i, C_i, G_i) is included.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from compare.mechanisms.base import Convention, Coordinate, Mechanism, States
from compare.models import Batch
from compare.registry import Term

_DESCRIPTION = {t.key: t for t in __import__("explicit.stewart", fromlist=["TERMS"]).TERMS}
# report names of the keys that have a 3UPS/UP counterpart of another name
_NAMES = {"F": "tau", "lam": "lambda"}
# "is computed from" in the hand derivation (explicit/stewart): leg maps from the actuator
# Jacobian's rows e_j, body maps from the leg maps, the per-leg Newton-Euler from the body
# maps, the platform equation and the actuator solve from everything per leg
_LEG_BODY = ("J_wi", "J_Cri", "J_Cui")
_LEG_DRIFT = ("Jdot_wi_v", "Jdot_Cri_v", "Jdot_Cui_v")
DEPENDS = {
    "L": (), "Ldot": ("J",), "Lddot": ("J", "Jdot_v"), "J": ("J_tw", "J_w"), "Jdot_v": ("J", "Jdot_w_v"),
    "J_tw": (), "J_w": (), "Jdot_w_v": ("J_w",), "J_wi": ("J", "L"), "Jdot_wi_v": ("J_wi", "Jdot_v"),
    "J_Cri": ("J_wi", "J", "L"), "Jdot_Cri_v": ("J_Cri", "Jdot_wi_v", "Jdot_v"), "J_Cui": ("J_wi",),
    "Jdot_Cui_v": ("J_Cui", "Jdot_wi_v"), "J_Cp": ("J_w",), "Jdot_Cp_v": ("J_Cp", "Jdot_w_v"),
    "M_i": _LEG_BODY, "C_i": _LEG_BODY + _LEG_DRIFT, "G_i": ("J_Cri", "J_Cui"),
    "tau_i": ("M_i", "C_i", "G_i"), "F_a": ("tau_i", "tau"), "F_b": ("F_a", "J_Cri", "J_Cui"),
    "F_n": ("F_a", "J_Cri"), "M_red": ("M_i", "J_w", "J_Cp", "J"), "h": ("C_i", "Jdot_w_v", "Jdot_Cp_v", "J"),
    "g": ("G_i", "J_Cp", "J"), "tau": ("M_red", "h", "g", "J"), "M_CI": ("M_red", "J"), "lambda": ("M_CI",),
    "MCI": ("lambda",),
}


def _units(u: str) -> str:
    return u.replace(" per x6", "/x")


TERMS = tuple(
    Term(_NAMES.get(k, k), k, d.meaning, "docs/stewart.md", unit=_units(d.unit), depends=DEPENDS[_NAMES.get(k, k)])
    for k, d in _DESCRIPTION.items()
)


class Stewart(Mechanism):
    """6-UPS Gough-Stewart platform with screw-driven legs (geometry of docs/stewart.md)."""

    name = "stewart"
    title = "6-UPS Gough-Stewart platform (pkm-xval's second mechanism)"
    citation = "docs/stewart.md; D. Stewart, Proc. Inst. Mech. Eng. 180 (1965) 371-386"
    coordinates = (
        Coordinate("x", "m", "platform centre P, X in {B}"), Coordinate("y", "m", "P, Y in {B}"),
        Coordinate("z", "m", "P, Z in {B} (up)"),
        Coordinate("roll", "rad", "ZYX angle about x"), Coordinate("pitch", "rad", "ZYX angle about y"),
        Coordinate("yaw", "rad", "ZYX angle about z: R = Rz(yaw) Ry(pitch) Rx(roll)"),
    )
    variants = ("exact", "massless_legs")
    terms = TERMS
    check_variant = "exact"
    figure_terms = ("tau", "MCI")
    conventions = (
        Convention("frames", "the platform centre P and every vector in the base frame {B}, Z up; orientation "
                             "R = Rz(yaw) Ry(pitch) Rx(roll) (ZYX angles, docs/stewart.md)"),
        Convention("rates", "xdot, xddot are the time derivatives of the six numbers (Euler-angle rates, not "
                            "the angular velocity)"),
        Convention("sign of F", "F_j > 0 pushes A_j away from B_j (extends the leg); it includes the reflected "
                                "drive inertia M_s lddot_j (nut force F_j - M_s lddot_j)"),
    )

    def default_params(self):
        from urdf.stewart import default_stewart_params

        return default_stewart_params()

    def load_params(self, path):
        from urdf.stewart import load_stewart_params

        return load_stewart_params(path)

    def description(self, params):
        from urdf.stewart import make_stewart_closure_spec, make_stewart_urdf

        return make_stewart_urdf(params), make_stewart_closure_spec(params)

    def write_description(self, params, out_dir) -> list[Path]:
        from urdf.stewart.generate import write_stewart_description

        return [Path(p) for p in write_stewart_description(params, out_dir)]

    def reference(self, params):
        from pinmodel.stewart import StewartReference

        params.check_reference_range()  # a clear refusal, not a check that reports false differences
        return StewartReference.from_params(params)

    def reference_from(self, params, urdf_text, spec):
        from pinmodel import ClosedLoopModel
        from pinmodel.stewart import StewartReference

        return StewartReference(ClosedLoopModel(urdf_text, spec), params)

    def reference_batch(self, params, x, xdot=None, xddot=None, *, friction=False, ref=None, progress=None,
                        decompose: bool = True, backend: str = "compiled") -> Batch:
        from pinmodel.compiled import check_backend

        _no_friction(friction)
        x, xd, xdd = self.as_states(x, xdot, xddot)
        ref = ref if ref is not None else self.reference(params)
        backend = check_backend(backend)

        def values(x1, v, a, progress=None) -> dict:
            if backend == "compiled":
                out = ref.evaluate_compiled(x1, v, a, decompose=decompose)
                if progress is not None:
                    progress(len(x1))
                return out
            return ref.evaluate(x1, v, a, decompose=decompose, progress=progress)

        return _finite(Batch("reference", x, xd, xdd, values(x, xd, xdd, progress)), values)

    def evaluate(self, variant, params, x, xdot, xddot, *, friction=False) -> Batch:
        from compare.mechanisms.stewart.studies import VARIANTS
        from urdf.errors import InputShapeError

        _no_friction(friction)
        if variant not in VARIANTS:
            raise InputShapeError(f"variant {variant!r}: stewart has {list(VARIANTS)}")
        x, xd, xdd = self.as_states(x, xdot, xddot)
        return _finite(Batch(variant, x, xd, xdd, VARIANTS[variant](params, x, xd, xdd).as_dict()),
                       lambda x1, v, a: VARIANTS[variant](params, x1, v, a).as_dict())

    def trajectory(self, n: int, params=None) -> States:
        from compare.mechanisms.stewart.studies import trajectory_states

        t, x, xd, xdd = trajectory_states(params if params is not None else self.default_params(), n)
        return States(x, xd, xdd, t, f"{n} samples of the study trajectory (circle of P, wobble and yaw, 2 s)")

    def in_workspace(self, params, x, ref=None) -> np.ndarray:
        from compare.mechanisms.stewart.studies import in_workspace

        return in_workspace(params, np.asarray(x, float))

    def random_states(self, params, n: int, seed: int, ref=None) -> States:
        from compare.mechanisms.stewart.studies import random_states

        x, xd, xdd = random_states(params, n, seed)
        return States(x, xd, xdd, np.full(n, np.nan), f"{n} random workspace states (seed {seed})")

    def figure_files(self) -> tuple[str, ...]:
        """The four figures :meth:`figures` writes (``STEWART_FIGURES``)."""
        from compare.mechanisms.stewart.figures import STEWART_FIGURES

        return tuple(f"{n}.png" for n in STEWART_FIGURES)

    def figures(self, params, states: States, batches: dict, out_dir, backend: str = "compiled") -> list[Path]:
        """Driving forces and MCI along the trajectory, and over the home-height slice at rest
        (evaluated by the run's reference ``backend``)."""
        from compare.mechanisms.stewart.figures import make_stewart_figures
        from compare.mechanisms.stewart.studies import VARIANTS, StewartStudy, slice_states

        on = np.isfinite(states.t)
        sl = slice_states(params, step=0.02)
        zero = np.zeros_like(sl.x)
        at_rest = self.reference_batch(params, sl.x, zero, zero, decompose=False, backend=backend)
        study = StewartStudy(
            t=states.t[on], x=states.x, xdot=states.xdot, xddot=states.xddot, ref=batches["reference"].values,
            variants={k: batches[k].values for k in VARIANTS}, slice=sl,
            slice_ref=at_rest.values,
            slice_variants={k: fn(params, sl.x, zero, zero).as_dict() for k, fn in VARIANTS.items()}, seed=0)
        return make_stewart_figures(study, out_dir)

    def figure_captions(self, paths) -> dict[str, str]:
        return {
            "stewart_F_trajectory": "Driving forces F_1..F_6 [N] over one period of the trajectory, one panel per "
            "leg: reference black, exact variant dashed (on top of it), massless legs dotted: the gap is the "
            "legs' own weight and inertia.",
            "stewart_MCI_trajectory": "Coupling indices MCI_1..MCI_6 (dimensionless) over the same period: the "
            "massless-legs curve sits below the reference where the legs' inertia couples the actuators.",
            "stewart_F_slice": "At rest, level platform on the home-height slice (x, y in m): left, the "
            "reference's largest |F_j| [N]; right, the massless-legs error max_j |dF_j| [N], largest where the "
            "legs are most inclined.",
            "stewart_MCI_slice": "The same slice: left, the reference's largest MCI_j; right, the massless-legs "
            "error max_j |dMCI_j|.",
        }


def _nonfinite_terms(values: dict, row: int | None = None) -> list[str]:
    """Names (report spelling) of the terms in ``values`` with a non-finite entry (in ``row`` if given)."""
    bad = []
    for t in TERMS:
        if t.key in values:
            v = np.asarray(values[t.key], dtype=float)
            if not np.all(np.isfinite(v if row is None else v[row])):
                bad.append(t.name)
    return bad


def _finite(batch: Batch, evaluate: Callable[[np.ndarray, np.ndarray, np.ndarray], dict]) -> Batch:
    """``batch`` if every term is finite; else raise the overflow error of its first bad state.

    Every term is finite at workspace states for parameters within the stated bounds
    (:data:`urdf.stewart.params.BOUNDS`), so a non-finite one comes from an input too large
    for double precision: bad input, named as the first mechanism names it
    (:func:`compare.inputs.overflow_error`), never a NaN printed or a ``null`` written as a
    result. ``evaluate(x, v, a)`` gives the values of one state (each (1, 6)): the bad state is
    retried with its velocity, then its acceleration, set to zero to find the culprit.

    Raises
    ------
    NonFiniteResultError
        Naming the velocity, the acceleration, both, or the parameters.
    """
    rows = np.zeros(batch.n, bool)  # the states with a non-finite entry in any term, in one pass
    for t in TERMS if batch.n else ():  # (no state: nothing to reshape)
        if t.key in batch.values:
            rows |= ~np.isfinite(np.asarray(batch.values[t.key], float).reshape(batch.n, -1)).all(axis=1)
    if not rows.any():
        return batch
    from compare.inputs import overflow_error

    k = int(np.flatnonzero(rows)[0])
    bad = _nonfinite_terms(batch.values, k)
    x, v, a = batch.r_A[k:k + 1], batch.v_A[k:k + 1], batch.vdot_A[k:k + 1]
    raise overflow_error(lambda vv, aa: evaluate(x, np.array([vv], float), np.array([aa], float)),
                         v[0].tolist(), a[0].tolist(), bad, units=("(m/s, rad/s)", "(m/s^2, rad/s^2)"),
                         where="" if batch.n == 1 else f"state {k}: ", nonfinite=_nonfinite_terms)


def _no_friction(friction: bool) -> None:
    if friction:
        from urdf.errors import InputShapeError

        raise InputShapeError("--friction: the Stewart models have no joint friction")


MECHANISM = Stewart()
