"""The paper's mechanism: the 3UPS/UP parallel manipulator of [Guo2022].

Everything here delegates to the modules written for it before the interface existed
(``urdf.pkm_3ups_up.params``/``urdf.pkm_3ups_up.generate``,
``explicit.pkm_3ups_up.exact``/``explicit.pkm_3ups_up.published``, ``compare.models``,
``compare.mechanisms.pkm_3ups_up.studies``), so its outputs are those of the original
commands byte for byte. Task coordinates: the platform point A, r_A = (x, y, z) in the
base frame {B}, m.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from compare.mechanisms.base import Convention, Coordinate, Mechanism, States
from compare.mechanisms.pkm_3ups_up import dataset as _dataset
from compare.mechanisms.pkm_3ups_up.study import STUDY
from compare.mechanisms.pkm_3ups_up.terms import AXES
from compare.models import Batch
from compare.registry import TERMS


class Pkm3UpsUp(Mechanism):
    """3UPS/UP parallel manipulator (Guo, Cheng, Pang, Mech. Mach. Theory 167 (2022) 104509)."""

    name = "3ups_up"
    title = "3UPS/UP parallel manipulator of a 5-DOF hybrid mirror-polishing robot"
    citation = "Guo, Cheng, Pang, Mech. Mach. Theory 167 (2022) 104509"
    coordinates = (
        Coordinate("x", "m", "X of the platform point A in the base frame {B}", "vx", "ax"),
        Coordinate("y", "m", "Y of the platform point A in {B}", "vy", "ay"),
        Coordinate("z", "m", "Z of the platform point A in {B} (towards the platform)", "vz", "az"),
    )
    variants = ("exact", "published")
    terms = TERMS
    check_variant = "exact"
    studies = (STUDY,)
    conventions = (
        Convention("frames", "every vector in the base frame {B}: origin at the static platform centre B, Z "
                             "towards the moving platform, X along the base-fixed axis of the UP universal joint "
                             "(docs/mechanism.md section 2)"),
        Convention("sign of F", "F_i > 0 pushes the rod out along e_i (from B_i towards A_i)"),
        Convention("per-leg terms", "the screw-nut force of Eq. 24: F_i minus the reflected screw inertia "
                                    "M_s lddot_i"),
        Convention("gravity", "the static platform tilted 30 deg about Y with the moving platform below; the sign "
                              "of the tilt is this project's choice (a parameter)"),
        Convention("friction", "spherical-joint friction on the rod's angular velocity relative to the platform "
                               "(parameter spherical_friction_frame); F_fi of Eq. 24, never defined, is zero"),
        Convention("l_m", "the UP leg's front end to A (the text's reading; Table 1's wording says centroid to A)"),
    )
    term_axes = AXES
    former_ids = ("3ups-up",)  # the mechanism_id of states and terms files before the one road
    trajectory_name = "circle"

    def default_params(self):
        from urdf.pkm_3ups_up.params import default_params

        with warnings.catch_warnings():  # the shipped Table 3 inertia warning is documented
            warnings.simplefilter("ignore")
            return default_params()

    def params_from_dict(self, d):
        from urdf.pkm_3ups_up.params import MechanismParams

        with warnings.catch_warnings():  # the documented Table 3 inertia warning of the default
            warnings.simplefilter("ignore")
            return MechanismParams(**d)

    def load_params(self, path):
        if path is None:
            return self.default_params()
        from urdf.pkm_3ups_up.params import load_params

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_params(path)

    def description(self, params):
        from urdf.pkm_3ups_up.generate import make_closure_spec, make_urdf

        return make_urdf(params), make_closure_spec(params)

    def write_description(self, params, out_dir) -> list[Path]:
        from urdf.pkm_3ups_up.generate import write_description

        return [Path(p) for p in write_description(params, out_dir)]

    def reference(self, params):
        from pinmodel import ReferenceModel

        return ReferenceModel.from_params(params)

    def reference_from(self, params, urdf_text, spec):
        from pinmodel import ClosedLoopModel, ReferenceModel

        return ReferenceModel(ClosedLoopModel(urdf_text, spec), params)

    def evaluate(self, variant, params, x, xdot, xddot, *, friction=False) -> Batch:
        from compare.mechanisms.pkm_3ups_up.models import evaluate_batch

        return evaluate_batch(variant, params, x, xdot, xddot, friction=friction)

    def reference_batch(self, params, x, xdot=None, xddot=None, *, friction=False, ref=None,
                        progress=None, decompose: bool = True, backend: str = "compiled") -> Batch:
        from compare.mechanisms.pkm_3ups_up.models import reference_batch

        return reference_batch(ref if ref is not None else self.reference(params), x, xdot, xddot,
                               friction=friction, decompose=decompose, progress=progress, backend=backend)

    def inverse(self, model, params, x, xdot=None, xddot=None, *, friction=False, backend="compiled") -> Batch:
        """Every model's outputs for ``inverse``, the leg rates included (the batch functions
        of the original command, friction and workspace rules of each model)."""
        from compare.mechanisms.pkm_3ups_up.models import evaluate_batch

        x, xd, xdd = self.as_states(x, xdot, xddot)
        return evaluate_batch(model, params, x, xd, xdd, friction=friction, decompose=False, backend=backend)

    def trajectory(self, n: int, params=None) -> States:
        from compare.mechanisms.pkm_3ups_up.studies import circle_states

        t, r, v, a = circle_states(n)
        return States(r, v, a, t, f"{n} samples of the Eq. 31 circle (one period)")

    def in_workspace(self, params, x, ref=None) -> np.ndarray:
        from compare.mechanisms.pkm_3ups_up.studies import in_workspace

        return in_workspace(params, np.asarray(x, float))

    def random_states(self, params, n: int, seed: int, ref=None) -> States:
        from compare.mechanisms.pkm_3ups_up.states import random_states

        r, v, a = random_states(params, n, seed)
        return States(r, v, a, np.full(n, np.nan), f"{n} random workspace states (seed {seed})")


    # ------------------------------------------------------------ sensitivity (issue 21 item 5)
    def sensitivity_setup(self):
        """The circle, the grid plane, the pose, friction, the parameter groups
        (:mod:`compare.mechanisms.pkm_3ups_up.sensitivity`)."""
        from compare.mechanisms.pkm_3ups_up.sensitivity import SETUP

        return SETUP

    def figure_files(self) -> tuple[str, ...]:
        """The paper's Figs. 6-11 (``compare.check.run`` writes them)."""
        from compare.mechanisms.pkm_3ups_up.figures import FIGURES

        return tuple(f"{n}.png" for n in FIGURES)

    def grid_states(self, params, planes, step) -> States:
        from compare.mechanisms.pkm_3ups_up.terms import grid_states

        return grid_states(params, planes, step)

    # ------------------------------------------------------------ dataset (compare.mechanisms.pkm_3ups_up.dataset)
    dataset_terms = _dataset.DATASET_TERMS
    dataset_only_terms = _dataset.LEG_RATES
    variant_units = _dataset.VARIANT_UNITS

    def dataset_samplings(self):
        return _dataset.SAMPLINGS

    def dataset_shapes(self, params):
        return dict(_dataset.SHAPES)

    def dataset_reference(self, params, x, xdot, xddot, *, ref=None, friction=False, backend="compiled",
                          path=False):
        return _dataset.dataset_reference(ref if ref is not None else self.reference(params), x, xdot, xddot,
                                          friction=friction, backend=backend, path=path)


MECHANISM = Pkm3UpsUp()
