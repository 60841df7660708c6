"""Parameters of the 6-UPS Gough-Stewart platform, SI units, validated on construction.

The TOML file spells the unit in every key, as for the first mechanism
(:mod:`urdf.pkm_3ups_up.params`): ``base_radius_m = 0.5`` or ``base_radius_mm = 500``,
``base_half_angle_deg = 12``, ``I_rod_kg_m2 = [ixx, iyy, izz]``. The loader converts
by suffix with the same table.

Geometry (all in the base frame {B} or the platform frame {P}, see
``docs/stewart.md``):

- base joints B_j on a circle of radius ``base_radius`` in the plane z = 0 of {B},
  in pairs at polar angles 120 k -+ ``base_half_angle`` (k = 0, 1, 2);
- platform joints A_j on a circle of radius ``platform_radius`` in the plane z = 0
  of {P}, at polar angles 120 k -+ (60 deg - ``platform_half_angle``): leg j = 2k + s
  (s = 0 for the "-" joint, 1 for the "+" one) joins B_j to A_j, so that each base
  pair feeds two neighbouring platform pairs (the usual 6-6 crossing pattern).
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
    as_inertia,
    check_bound,
    check_components,
    check_inertia,
    check_leg_ratio,
    flat_keys,
    load_toml_params,
    suffixed_key_to_field,
)

DEFAULT_STEWART_FILE = Path(__file__).with_name("data") / "default.toml"
N_LEGS = 6
LEG_NAMES = tuple(f"L{j + 1}" for j in range(N_LEGS))

_LENGTHS = ("base_radius", "platform_radius", "home_height", "l_min", "l_max", "cylinder_length",
            "rod_length", "cylinder_com", "rod_com", "screw_lead")
_MASSES = ("m_cylinder", "m_rod", "m_platform")
#: the main dimensions (never below 1 mm; urdf.params_io.check_unit_plausible)
_DIMENSIONS = ("base_radius", "platform_radius", "home_height", "l_min", "l_max", "cylinder_length", "rod_length")
_INERTIAS = ("I_cylinder", "I_rod", "I_platform")
_ANGLES = ("base_half_angle", "platform_half_angle", "u_joint_max", "s_joint_max")
_VECTORS = ("platform_com", "gravity")

#: Stated bounds (SI, closed intervals) of the scalar parameters; the angles have their own
#: open intervals below. Generous for real platforms (a desktop hexapod to a 100 t motion
#: base), and inside them every term is finite at workspace states and the check stays
#: consistent. Measured with `pkm-xval check --mechanism stewart --samples 12 --random 4 --out
#: DIR` at files just inside the bounds (worst relative error of the exact variant, rtol 1e-9;
#: all 30 terms agree in each): geometry scaled to l_max = 10 m 3.6e-14; base_radius, cylinder_com,
#: rod_com at 1e-3 m 2.4e-11, platform_radius at 1e-3 m 2.0e-12; screw_lead 1e-5 m and 1 m
#: 1.4e-13; every mass, inertia entry and rotor_inertia at its upper bound with gravity at
#: 1e3 m/s^2 per component 2.9e-13, every mass at 1e-3 kg 2.5e-13; platform_com at 10 m per
#: component 5.1e-12; m_platform and I_platform at 1e-300 (alone) 2.4e-13. Masses may be as
#: small as 1e-300 kg for the explicit models' limits; the reference needs MIN_LEG_MASS and the
#: ratios below (all masses at 1e-300: 14 terms differ). The error grows as about 1e-14 times
#: the mass ratios (m_platform
#: 1e6 kg on the default 4.5 kg legs, ratio 2.2e5: 1.3e-9, differs; M_s at 8.8e6 times the
#: legs: 5.7e-8), hence their limits: at 0.999 of them 1.5e-10 (platform ratio, platform_com
#: at 10 m), 4.2e-11 (screw ratio), 5.9e-11 (both, with gravity at 1e3 m/s^2).
BOUNDS: dict[str, tuple[float, float, str]] = {
    **{n: (1e-3, 10.0, "m") for n in _LENGTHS if n != "screw_lead"},
    "screw_lead": (1e-5, 1.0, "m"),
    **{n: (1e-300, 1e5, "kg") for n in _MASSES},  # the explicit models' limits (massless legs)
    "rotor_inertia": (0.0, 1.0, "kg*m^2"),
}
MAX_INERTIA = 1e5  # kg*m^2, every entry of I_cylinder, I_rod, I_platform
MAX_GRAVITY = 1e3  # m/s^2, every component of gravity (about 100 g)
MAX_PLATFORM_COM = 10.0  # m, every component of platform_com (as far as the longest leg)
#: the reference's resolution (:meth:`StewartParams.check_reference_range`, checked where it is
#: built): below this leg mass and beyond these ratios its per-leg split (leg forces from
#: whole-mechanism solves) loses the digits that the check's rtol 1e-9 needs
MIN_LEG_MASS = 1e-3  # kg, m_cylinder and m_rod (every mass scaled by 1e-12: the reference fails)
MAX_PLATFORM_TO_LEG_MASS = 1e4  # (m_platform + max moment about P / l_max^2) / (m_cylinder + m_rod)
MAX_SCREW_TO_LEG_MASS = 1e4  # M_s / (m_cylinder + m_rod)


@dataclass(frozen=True)
class StewartParams(ParamsMixin):
    """A 6-UPS Gough-Stewart platform, SI units (m, kg, kg*m^2, rad, m/s^2).

    Geometry: ``base_radius``, ``platform_radius`` radii of the joint circles (m);
    ``base_half_angle``, ``platform_half_angle`` half the angular spacing of a joint
    pair (rad, in (0, pi/3)); ``home_height`` height of {P} above {B} at the level,
    centred home pose (m).

    Legs (identical): stroke ``l_min`` .. ``l_max`` (distance B_j to A_j, m);
    ``cylinder_length``, ``rod_length`` (m); ``cylinder_com`` centroid of the cylinder
    (with the motor) from B_j along the leg axis e_j; ``rod_com`` centroid of the rod
    from A_j back along e_j (m). Masses ``m_cylinder``, ``m_rod`` (kg); inertias
    ``I_cylinder``, ``I_rod`` about each centroid in the leg frame [u_j v_j e_j]
    (3x3, kg*m^2; 3 numbers = principal moments on those axes).

    Platform: ``m_platform`` (kg); ``platform_com`` centroid in {P} (m);
    ``I_platform`` about its centroid, axes of {P} (kg*m^2).

    Drive: ball screw of lead ``screw_lead`` (m/rev) driven by a rotor of spin
    inertia ``rotor_inertia`` (kg*m^2, screw included); the reflected inertia on the
    leg coordinate is :attr:`M_s` = (2 pi / lead)^2 rotor_inertia.

    ``gravity`` in {B} (m/s^2). Joint-angle limits (cones, rad): ``u_joint_max``
    between the base normal Z and the leg axis; ``s_joint_max`` between the platform
    normal z_P and the leg axis.
    """

    INERTIA_FIELDS = _INERTIAS

    base_radius: float
    platform_radius: float
    base_half_angle: float
    platform_half_angle: float
    home_height: float
    l_min: float
    l_max: float
    cylinder_length: float
    rod_length: float
    cylinder_com: float
    rod_com: float
    m_cylinder: float
    m_rod: float
    m_platform: float
    I_cylinder: tuple
    I_rod: tuple
    I_platform: tuple
    platform_com: tuple
    screw_lead: float
    rotor_inertia: float
    gravity: tuple
    u_joint_max: float
    s_joint_max: float

    def __post_init__(self) -> None:
        for name in _INERTIAS:
            object.__setattr__(self, name, as_inertia(name, getattr(self, name)))
        for name in _VECTORS:
            try:
                v = tuple(float(x) for x in np.asarray(getattr(self, name), dtype=float).ravel())
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"{name} = {getattr(self, name)!r}: must be 3 numbers") from exc
            if len(v) != 3:
                raise ParameterError(f"{name} = {list(v)}: must have 3 components, got {len(v)}")
            if not all(math.isfinite(x) for x in v):
                raise ParameterError(f"{name} = {list(v)}: components must be finite")
            object.__setattr__(self, name, v)
        self._validate()

    # ------------------------------------------------------------------ checks
    def _validate(self) -> None:
        for name in _LENGTHS + _MASSES + _ANGLES + ("rotor_inertia",):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"{name} = {v!r}: must be a finite number")
        for name in _LENGTHS + _MASSES:
            if getattr(self, name) <= 0:
                raise ParameterError(f"{name} = {getattr(self, name)!r}: must be > 0")
        self._validate_bounds()
        for name in ("base_half_angle", "platform_half_angle"):
            v = getattr(self, name)
            if not 0 < v < math.pi / 3:
                raise ParameterError(
                    f"{name} = {math.degrees(v):.6g} deg: must lie in (0, 60) deg (joint pairs must not overlap)"
                )
        for name in ("u_joint_max", "s_joint_max"):
            v = getattr(self, name)
            if not 0 < v < math.pi / 2:
                raise ParameterError(f"{name} = {math.degrees(v):.6g} deg: must lie in (0, 90) deg")
        for name in _INERTIAS:
            msg = check_inertia(name, np.array(getattr(self, name)))
            if msg is not None:
                raise ParameterError(msg)
        if not self.l_min < self.l_max:
            raise ParameterError(
                f"stroke l_min = {self.l_min!r} m, l_max = {self.l_max!r} m: need 0 < l_min < l_max"
            )
        # the rod slides inside the cylinder: it must not reach through B_j at l_min
        # and must stay engaged in the cylinder at l_max
        if self.rod_length > self.l_min:
            raise ParameterError(
                f"rod_length = {self.rod_length!r} m: must be <= l_min = {self.l_min!r} m "
                "(the rod would reach below the universal joint at the shortest stroke)"
            )
        if self.l_max - self.rod_length >= self.cylinder_length:
            raise ParameterError(
                f"cylinder_length = {self.cylinder_length!r} m: must exceed l_max - rod_length = "
                f"{self.l_max - self.rod_length!r} m (the rod would leave the cylinder at full stroke)"
            )
        if self.cylinder_com >= self.cylinder_length:
            raise ParameterError(
                f"cylinder_com = {self.cylinder_com!r} m: must lie on the cylinder, < cylinder_length = "
                f"{self.cylinder_length!r} m"
            )
        if self.rod_com >= self.rod_length:
            raise ParameterError(
                f"rod_com = {self.rod_com!r} m: must lie on the rod, < rod_length = {self.rod_length!r} m"
            )
        # the home pose must lie inside the workspace: it is the solver's start and the
        # centre of every study
        L, tilt = self.home_leg_length, self.home_leg_tilt
        if not self.l_min <= L <= self.l_max:
            raise ParameterError(
                f"home_height = {self.home_height!r} m gives leg length {L:.6g} m at the home pose, "
                f"outside the stroke [{self.l_min!r}, {self.l_max!r}] m"
            )
        for name in ("u_joint_max", "s_joint_max"):
            if tilt >= getattr(self, name):
                raise ParameterError(
                    f"{name} = {math.degrees(getattr(self, name)):.6g} deg: the legs tilt by "
                    f"{math.degrees(tilt):.6g} deg at the home pose (home_height = {self.home_height!r} m); "
                    "need a larger limit or a higher home"
                )

    def _validate_bounds(self) -> None:
        """The stated bounds (:data:`BOUNDS`, :data:`MAX_GRAVITY`, :data:`MAX_PLATFORM_COM`,
        :data:`MAX_INERTIA`), before the rules that relate parameters, so that an out-of-range
        value is named as such."""
        for name, (lo, hi, unit) in BOUNDS.items():
            check_bound(name, getattr(self, name), lo, hi, unit)
        check_components("gravity", self.gravity, MAX_GRAVITY, "m/s^2")
        check_components("platform_com", self.platform_com, MAX_PLATFORM_COM, "m")
        for name in _INERTIAS:
            check_components(name, getattr(self, name), MAX_INERTIA, "kg*m^2", "entry")

    def check_reference_range(self) -> None:
        """The reference's resolution limits (:data:`MIN_LEG_MASS` and the two ratios), checked
        where the reference is built: the explicit models are accurate beyond them (their
        massless-legs limit is taken at leg masses of 1e-12 kg), the reference's per-leg split is not.

        Raises
        ------
        ParameterError
            Naming the parameters, the ratio and its limit.
        """
        for name in ("m_cylinder", "m_rod"):
            if getattr(self, name) < MIN_LEG_MASS:
                raise ParameterError(f"{name} = {getattr(self, name)!r} kg: the reference needs leg masses of at "
                                     f"least {MIN_LEG_MASS:g} kg (below it the check cannot resolve the leg terms)")
        legs = self.m_cylinder + self.m_rod
        plat = self.platform_equivalent_mass
        check_leg_ratio("m_platform + (inertia about P) / l_max^2", plat, legs, "m_cylinder + m_rod",
                        MAX_PLATFORM_TO_LEG_MASS)
        check_leg_ratio("reflected rotor inertia M_s = (2 pi / screw_lead)^2 rotor_inertia", self.M_s, legs,
                        "m_cylinder + m_rod", MAX_SCREW_TO_LEG_MASS,
                        note=f" (screw_lead = {self.screw_lead!r} m, rotor_inertia = {self.rotor_inertia!r} kg*m^2)")

    # ------------------------------------------------------------- derived
    @property
    def platform_equivalent_mass(self) -> float:
        """m_platform + (largest principal moment of the platform about P) / l_max^2, kg.

        The platform's inertia about the origin P of {P} (parallel-axis theorem from its
        centroid at ``platform_com``) seen at the legs' reach: the mass that
        :data:`MAX_PLATFORM_TO_LEG_MASS` compares with the legs'.
        """
        c = np.asarray(self.platform_com)
        about_p = self.inertia("I_platform") + self.m_platform * (c @ c * np.eye(3) - np.outer(c, c))
        return self.m_platform + float(np.linalg.eigvalsh(about_p)[-1]) / self.l_max**2

    @property
    def M_s(self) -> float:
        """Reflected rotor + screw inertia on each leg coordinate, kg: (2 pi / lead)^2 I_rotor."""
        return (2.0 * math.pi / self.screw_lead) ** 2 * self.rotor_inertia

    @property
    def base_angles(self) -> np.ndarray:
        """Polar angles of B_1..B_6 in {B}, rad, shape (6,)."""
        k = np.repeat(np.arange(3), 2)
        s = np.tile([-1.0, 1.0], 3)
        return 2.0 * math.pi / 3.0 * k + s * self.base_half_angle

    @property
    def platform_angles(self) -> np.ndarray:
        """Polar angles of A_1..A_6 in {P}, rad, shape (6,)."""
        k = np.repeat(np.arange(3), 2)
        s = np.tile([-1.0, 1.0], 3)
        return 2.0 * math.pi / 3.0 * k + s * (math.pi / 3.0 - self.platform_half_angle)

    @property
    def b_points(self) -> np.ndarray:
        """Universal-joint centres B_j in {B}, m, shape (6, 3)."""
        t = self.base_angles
        return self.base_radius * np.stack([np.cos(t), np.sin(t), np.zeros(6)], axis=1)

    @property
    def a_points(self) -> np.ndarray:
        """Spherical-joint centres A_j in {P}, m, shape (6, 3)."""
        t = self.platform_angles
        return self.platform_radius * np.stack([np.cos(t), np.sin(t), np.zeros(6)], axis=1)

    @property
    def psi(self) -> np.ndarray:
        """Yaw of the U-joint frames Rz(psi_j) of {B}, rad, shape (6,): the first U-joint
        axis x_j = Rz(psi_j) X is tangential to the base circle (Z x B_j/|B_j|)."""
        return self.base_angles + math.pi / 2.0

    @property
    def u_axes(self) -> np.ndarray:
        """First (base-fixed) U-joint axes x_j in {B}, shape (6, 3)."""
        return np.stack([np.cos(self.psi), np.sin(self.psi), np.zeros(6)], axis=1)

    @property
    def home_pose(self) -> np.ndarray:
        """Home task coordinates (x, y, z, roll, pitch, yaw) = (0, 0, home_height, 0, 0, 0)."""
        return np.array([0.0, 0.0, self.home_height, 0.0, 0.0, 0.0])

    @property
    def home_leg_length(self) -> float:
        """Leg length at the home pose (all six are equal by symmetry), m."""
        d = self.a_points[0] - self.b_points[0]
        return math.hypot(math.hypot(d[0], d[1]), self.home_height)

    @property
    def home_leg_tilt(self) -> float:
        """Angle between each leg and the base normal at the home pose, rad."""
        d = self.a_points[0] - self.b_points[0]
        return math.atan2(math.hypot(d[0], d[1]), self.home_height)

    def to_toml(self) -> str:
        """TOML text (SI keys with unit suffixes) that :func:`load_stewart_params` reads back."""
        lines = ["# pkm-xval 6-UPS Gough-Stewart parameters, SI units", "[parameters]"]
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in _LENGTHS:
                lines.append(f"{f.name}_m = {v!r}")
            elif f.name in _MASSES:
                lines.append(f"{f.name}_kg = {v!r}")
            elif f.name in _INERTIAS:
                lines.append(f"{f.name}_kg_m2 = {[list(r) for r in v]!r}")
            elif f.name == "rotor_inertia":
                lines.append(f"rotor_inertia_kg_m2 = {v!r}")
            elif f.name in _ANGLES:
                lines.append(f"{f.name}_rad = {v!r}")
            elif f.name == "gravity":
                lines.append(f"gravity_m_s2 = {list(v)!r}")
            else:  # platform_com
                lines.append(f"{f.name}_m = {list(v)!r}")
        return "\n".join(lines) + "\n"


_FIELD_NAMES = {f.name for f in dataclasses.fields(StewartParams)}


def _key_to_field(key: str, value: Any) -> tuple[str, Any]:
    return suffixed_key_to_field(key, value, _FIELD_NAMES, _DIMENSIONS, DEFAULT_STEWART_FILE)


def stewart_params_from_mapping(data: dict[str, Any]) -> StewartParams:
    """Build parameters from a (possibly sectioned) mapping of unit-suffixed keys."""
    flat, _ = flat_keys(data, _key_to_field)
    for name in _LENGTHS + _MASSES + _ANGLES + ("rotor_inertia",):
        if name in flat and isinstance(flat[name], list):
            raise ParameterError(f"{name} = {flat[name]!r}: must be a scalar")
    missing = sorted(_FIELD_NAMES - set(flat))
    if missing:
        raise ParameterError(f"missing parameters: {missing} (each with a unit suffix, e.g. base_radius_m)")
    return StewartParams(**flat)


def load_stewart_params(path: str | Path | None = None) -> StewartParams:
    """Load and validate Stewart-platform parameters from a TOML file (default: shipped file).

    Raises
    ------
    ParameterError
        If the file is missing, not TOML, has unknown keys, or a value breaks a rule.
    """
    return load_toml_params(path, DEFAULT_STEWART_FILE, stewart_params_from_mapping)


def default_stewart_params() -> StewartParams:
    """The shipped default Gough-Stewart platform (``urdf/stewart/data/default.toml``)."""
    return load_stewart_params(DEFAULT_STEWART_FILE)
