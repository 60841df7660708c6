"""Parameters of the Delta robot (Clavel's R-(SS)2 translational parallel robot), SI, validated.

The TOML file spells the unit in every key, as for the other mechanisms
(:mod:`urdf.params_io`): ``arm_length_mm = 350`` or ``arm_length_m = 0.35``,
``theta_max_deg = 95``. The loader converts by suffix to SI.

Geometry (base frame {B}: origin at the centre of the shoulder circle, Z up; the
platform hangs below the base, z < 0; see ``docs/delta.md``):

- arm i = 1, 2, 3 at polar angle phi_i = 120 (i - 1) deg. Its shoulder axis passes
  through A_i = R (cos phi_i, sin phi_i, 0) along the tangent u_i = (-sin phi_i,
  cos phi_i, 0); the arm angle theta_i (positive down) puts the elbow at
  B_i = A_i + L_A (cos theta_i e_ri - sin theta_i Z), e_ri the radial unit vector;
- forearm i: a parallelogram of two identical rods of length L_B, from the elbow
  pivots B_i -+ (w / 2) u_i to the platform points P + r e_ri -+ (w / 2) u_i
  (w = ``parallelogram_width``); both rods stay parallel, which keeps the platform's
  orientation constant: the task coordinates are the platform centre P = (x, y, z).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from urdf.errors import ParameterError
from urdf.params_io import (
    ParamsMixin,
    check_bound,
    check_components,
    flat_keys,
    load_toml_params,
    suffixed_key_to_field,
)

DEFAULT_DELTA_FILE = Path(__file__).with_name("data") / "default.toml"
N_ARMS = 3
ARM_NAMES = tuple(f"A{i + 1}" for i in range(N_ARMS))
#: the two rods of a parallelogram: side s = -1 ("a") and +1 ("b") along u_i
ROD_SIDES = (("a", -1.0), ("b", 1.0))

_LENGTHS = ("base_radius", "platform_radius", "arm_length", "forearm_length", "parallelogram_width",
            "arm_com", "rod_com", "home_height")
_MASSES = ("m_arm", "m_rod", "m_platform")
_INERTIAS = ("I_arm", "I_rod", "rotor_inertia")  # scalar moments, kg*m^2
_ANGLES = ("theta_min", "theta_max", "elbow_cone_max", "platform_cone_max")
_RATIOS = ("gear_ratio",)
#: the main dimensions (never below 1 mm; urdf.params_io.check_unit_plausible)
_DIMENSIONS = ("base_radius", "platform_radius", "arm_length", "forearm_length", "parallelogram_width")

#: stated bounds (SI, closed intervals); a table-top Delta to a large palletiser
BOUNDS: dict[str, tuple[float, float, str]] = {
    **{n: (1e-3, 10.0, "m") for n in ("base_radius", "arm_length", "forearm_length", "home_height")},
    "platform_radius": (0.0, 10.0, "m"),
    "parallelogram_width": (1e-3, 10.0, "m"),
    "arm_com": (0.0, 10.0, "m"),
    "rod_com": (0.0, 10.0, "m"),
    "m_arm": (1e-3, 1e4, "kg"),
    "m_rod": (0.0, 1e4, "kg"),  # 0: the massless-rods limit of the explicit models
    "m_platform": (1e-3, 1e4, "kg"),
    "I_arm": (1e-9, 1e4, "kg*m^2"),
    "I_rod": (0.0, 1e4, "kg*m^2"),
    "rotor_inertia": (0.0, 1.0, "kg*m^2"),
    "gear_ratio": (1.0, 1e3, ""),
}
MAX_GRAVITY = 1e3  # m/s^2, every component
MIN_ROD_MASS_REFERENCE = 1e-4  # kg: below it the reference's rod terms are not resolved (checked where built)


@dataclass(frozen=True)
class DeltaParams(ParamsMixin):
    """A Delta robot, SI units (m, kg, kg*m^2, rad, m/s^2).

    Geometry: ``base_radius`` R (shoulder axes from the centre), ``platform_radius`` r
    (forearm attachments on the platform), ``arm_length`` L_A (shoulder axis to elbow),
    ``forearm_length`` L_B (rod length, pivot to pivot), ``parallelogram_width`` w
    (distance between the two rods of a forearm); ``home_height``: depth of P below
    the base plane at the centred home pose (P = (0, 0, -home_height)).

    Arm i (rigid, turns about its shoulder axis): ``m_arm`` with its centroid at
    ``arm_com`` from the shoulder axis along the arm; ``I_arm`` its moment of inertia
    about the shoulder axis (elbow housings included). Drive: rotor inertia
    ``rotor_inertia`` behind a gear of ratio ``gear_ratio`` (motor turns n times per
    arm turn): reflected inertia :attr:`I_motor` = n^2 I_rotor on the arm angle.

    Rod (each of the six, a thin straight body): ``m_rod``, centroid at ``rod_com``
    from its elbow pivot, ``I_rod`` its moment of inertia about any axis through its
    centroid normal to the rod; the moment about its own axis is zero (a thin line:
    the rod's spin carries no kinetic energy). A uniform rod has rod_com = L_B / 2,
    I_rod = m L_B^2 / 12; any mass distribution on the segment has
    0 <= I_rod <= m c (L_B - c), c = rod_com, with equality for two point masses at
    the ends (the lumped model's rod).

    ``m_platform``: travelling plate plus payload. ``gravity`` in {B} (m/s^2).
    Limits: arm angle ``theta_min`` .. ``theta_max``; cones: ``elbow_cone_max``
    between a rod and the arm's normal n_i (the elbow seat axis, see
    :meth:`arm_normal`), ``platform_cone_max`` between a rod and -Z (the platform's
    seat axis).
    """

    INERTIA_FIELDS = ()

    base_radius: float
    platform_radius: float
    arm_length: float
    forearm_length: float
    parallelogram_width: float
    home_height: float
    m_arm: float
    arm_com: float
    I_arm: float
    m_rod: float
    rod_com: float
    I_rod: float
    m_platform: float
    rotor_inertia: float
    gear_ratio: float
    gravity: tuple
    theta_min: float
    theta_max: float
    elbow_cone_max: float
    platform_cone_max: float

    def __post_init__(self) -> None:
        try:
            v = tuple(float(x) for x in np.asarray(self.gravity, dtype=float).ravel())
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"gravity = {self.gravity!r}: must be 3 numbers (m/s^2)") from exc
        if len(v) != 3 or not all(math.isfinite(x) for x in v):
            raise ParameterError(f"gravity = {list(v)}: must be 3 finite components (m/s^2)")
        object.__setattr__(self, "gravity", v)
        self._validate()

    # ------------------------------------------------------------------ checks
    def _validate(self) -> None:
        for name in _LENGTHS + _MASSES + _INERTIAS + _ANGLES + _RATIOS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"{name} = {v!r}: must be a finite number")
        for name, (lo, hi, unit) in BOUNDS.items():
            check_bound(name, getattr(self, name), lo, hi, unit)
        check_components("gravity", self.gravity, MAX_GRAVITY, "m/s^2")
        if not -math.pi / 2 < self.theta_min < self.theta_max < math.pi:
            raise ParameterError(
                f"arm angle limits theta_min = {math.degrees(self.theta_min):.6g} deg, theta_max = "
                f"{math.degrees(self.theta_max):.6g} deg: need -90 deg < theta_min < theta_max < 180 deg")
        for name in ("elbow_cone_max", "platform_cone_max"):
            v = getattr(self, name)
            if not 0 < v < math.radians(80):
                raise ParameterError(f"{name} = {math.degrees(v):.6g} deg: must lie in (0, 80) deg "
                                     "(a ball joint's cone; 90 deg would admit the rod's gimbal lock)")
        if self.arm_com > self.arm_length:
            raise ParameterError(f"arm_com = {self.arm_com!r} m: must lie on the arm, in [0, arm_length = "
                                 f"{self.arm_length!r}] m")
        I_c = self.I_arm - self.m_arm * self.arm_com ** 2
        if I_c < 0:
            raise ParameterError(
                f"I_arm = {self.I_arm!r} kg*m^2: must be at least m_arm arm_com^2 = "
                f"{self.m_arm * self.arm_com ** 2:.6g} kg*m^2 (parallel-axis theorem: the arm's moment about "
                "its own centroid cannot be negative)")
        if self.rod_com > self.forearm_length:
            raise ParameterError(f"rod_com = {self.rod_com!r} m: must lie on the rod, in [0, forearm_length = "
                                 f"{self.forearm_length!r}] m")
        top = self.m_rod * self.rod_com * (self.forearm_length - self.rod_com)
        if self.I_rod > top * (1 + 1e-12) + 1e-300:
            raise ParameterError(
                f"I_rod = {self.I_rod!r} kg*m^2: must lie in [0, m_rod c (L_B - c)] = [0, {top:.6g}] kg*m^2 "
                f"(c = rod_com = {self.rod_com!r} m; no mass distribution on the rod has more: the maximum is "
                "two point masses at its ends)")
        if self.parallelogram_width > 2 * self.base_radius * math.sin(math.pi / 3) * 2:
            raise ParameterError(f"parallelogram_width = {self.parallelogram_width!r} m: the forearms of "
                                 "neighbouring arms would overlap (must be < 2 sqrt(3) base_radius = "
                                 f"{2 * math.sqrt(3) * self.base_radius:.6g} m)")
        th = self.home_arm_angle
        if th is None:
            raise ParameterError(
                f"home_height = {self.home_height!r} m: the arms cannot reach P = (0, 0, -home_height) "
                f"(arm_length = {self.arm_length!r} m, forearm_length = {self.forearm_length!r} m, "
                f"R - r = {self.base_radius - self.platform_radius:.6g} m)")
        if not self.theta_min <= th <= self.theta_max:
            raise ParameterError(
                f"home_height = {self.home_height!r} m gives the arm angle {math.degrees(th):.6g} deg at the "
                f"home pose, outside [theta_min, theta_max] = [{math.degrees(self.theta_min):.6g}, "
                f"{math.degrees(self.theta_max):.6g}] deg")

    def check_reference_range(self) -> None:
        """The reference's resolution limit on the rod mass, checked where the reference is built
        (the explicit models take m_rod = 0, the massless-rods limit)."""
        if self.m_rod < MIN_ROD_MASS_REFERENCE:
            raise ParameterError(f"m_rod = {self.m_rod!r} kg: the reference needs rods of at least "
                                 f"{MIN_ROD_MASS_REFERENCE:g} kg (the explicit models accept 0)")

    # ------------------------------------------------------------- derived
    @property
    def I_motor(self) -> float:
        """Rotor inertia reflected on the arm angle, n^2 I_rotor, kg*m^2."""
        return self.gear_ratio ** 2 * self.rotor_inertia

    @property
    def phi(self) -> np.ndarray:
        """Polar angles of the arms, rad, (3,)."""
        return 2.0 * math.pi / 3.0 * np.arange(N_ARMS)

    @property
    def radial(self) -> np.ndarray:
        """e_ri (3, 3): radial unit vectors of the arms in {B}."""
        return np.stack([np.cos(self.phi), np.sin(self.phi), np.zeros(N_ARMS)], axis=1)

    @property
    def tangent(self) -> np.ndarray:
        """u_i (3, 3): shoulder axes' directions in {B} (theta_i > 0 turns the arm down)."""
        return np.stack([-np.sin(self.phi), np.cos(self.phi), np.zeros(N_ARMS)], axis=1)

    @property
    def shoulders(self) -> np.ndarray:
        """A_i (3, 3): points of the shoulder axes in {B}, m."""
        return self.base_radius * self.radial

    @property
    def home_pose(self) -> np.ndarray:
        """Home task coordinates (0, 0, -home_height), m."""
        return np.array([0.0, 0.0, -self.home_height])

    @property
    def home_arm_angle(self) -> float | None:
        """Arm angle at the home pose (all three equal), rad; None if the arms cannot reach."""
        qx, qz = self.platform_radius - self.base_radius, -self.home_height
        rho = math.hypot(qx, qz)
        K = (qx * qx + qz * qz + self.arm_length ** 2 - self.forearm_length ** 2) / (2 * self.arm_length)
        if not abs(K) <= rho:
            return None
        return -math.atan2(qz, qx) - math.acos(K / rho)

    @property
    def rod_inertia_ends(self) -> float:
        """m_rod c (L_B - c): the largest I_rod, that of two point masses at the rod's ends, kg*m^2."""
        return self.m_rod * self.rod_com * (self.forearm_length - self.rod_com)

    def to_toml(self) -> str:
        """TOML text (SI keys with unit suffixes) that :func:`load_delta_params` reads back."""
        lines = ["# pkm-xval Delta robot parameters, SI units", "[parameters]"]
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in _LENGTHS:
                lines.append(f"{f.name}_m = {v!r}")
            elif f.name in _MASSES:
                lines.append(f"{f.name}_kg = {v!r}")
            elif f.name in _INERTIAS:
                lines.append(f"{f.name}_kg_m2 = {v!r}")
            elif f.name in _ANGLES:
                lines.append(f"{f.name}_rad = {v!r}")
            elif f.name == "gravity":
                lines.append(f"gravity_m_s2 = {list(v)!r}")
            else:  # gear_ratio, dimensionless
                lines.append(f"{f.name} = {v!r}")
        return "\n".join(lines) + "\n"


_FIELD_NAMES = {f.name for f in dataclasses.fields(DeltaParams)}


def _key_to_field(key: str, value: Any) -> tuple[str, Any]:
    return suffixed_key_to_field(key, value, _FIELD_NAMES, _DIMENSIONS, DEFAULT_DELTA_FILE, unitless=_RATIOS)


def delta_params_from_mapping(data: dict[str, Any]) -> DeltaParams:
    """Build parameters from a (possibly sectioned) mapping of unit-suffixed keys."""
    flat, _ = flat_keys(data, _key_to_field)
    for name in _FIELD_NAMES - {"gravity"}:
        if name in flat and isinstance(flat[name], list):
            raise ParameterError(f"{name} = {flat[name]!r}: must be a scalar")
    missing = sorted(_FIELD_NAMES - set(flat))
    if missing:
        raise ParameterError(f"missing parameters: {missing} (each with a unit suffix, e.g. arm_length_m)")
    return DeltaParams(**flat)


def load_delta_params(path: str | Path | None = None) -> DeltaParams:
    """Load and validate Delta parameters from a TOML file (default: the shipped file).

    Raises
    ------
    ParameterError
        If the file is missing, not TOML, has unknown keys, or a value breaks a rule.
    """
    return load_toml_params(path, DEFAULT_DELTA_FILE, delta_params_from_mapping)


def default_delta_params() -> DeltaParams:
    """The shipped default Delta robot (``urdf/delta/data/default.toml``)."""
    return load_delta_params(DEFAULT_DELTA_FILE)
