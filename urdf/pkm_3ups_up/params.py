"""Mechanism parameters of the 3UPS/UP parallel manipulator, SI units.

Values of the shipped default file are the paper's Tables 1-4 [Guo2022] plus the
conventions fixed in ``docs/mechanism.md`` (gravity direction, U-joint axes
of the UPS legs, beta_max). Everything is stored in SI: metres, kilograms,
kg*m^2, radians, m/s^2.

The TOML file spells the unit in every key (``a_mm``, ``m_l_kg``, ``I_l_kg_mm2``,
``gravity_m_s2``, ``beta_B_max_deg``); the loader converts by suffix, so a user may
write either ``a_mm = 150`` or ``a_m = 0.15``. Dimensionless coefficients
(``mu_*``) have no suffix.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from urdf.errors import ParameterError
from urdf.params_io import (
    MAX_FILE_BYTES,  # noqa: F401 - re-exported (tests, callers)
    UNIT_SUFFIXES,
    ParamsMixin,
    as_inertia,
    as_number,
    as_numbers,
    check_bound,
    check_components,
    check_inertia,
    check_leg_ratio,
    check_unit_plausible,
    file_keys,
    flat_keys,
    kind,
    load_toml_params,
    show,
    unknown_key,
)

DEFAULT_PARAMS_FILE = Path(__file__).with_name("data") / "default.toml"

_UNIT_SUFFIXES = UNIT_SUFFIXES
_show, _kind, _as_inertia = show, kind, as_inertia

_LENGTHS = ("a", "b", "l_r1", "l_r", "l_u2", "l_c1", "l_m", "p")
#: the main dimensions (never below 1 mm; urdf.params_io.check_unit_plausible): not the
#: lead p, the offset l_m or the friction radii, which are small by nature
_DIMENSIONS = ("a", "b", "l_r1", "l_r", "l_u2", "l_c1", "l_min", "l_max")
_MASSES = ("m_l", "m_u", "m", "m_c")
_INERTIAS = ("I_l", "I_c", "I_m", "I_u")
_RADII = ("R_ax", "R_ay", "R_aw", "R_bx", "R_by")
_MU_COULOMB = ("mu_ch", "mu_cs", "mu_cb")
_MU_VISCOUS = ("mu_vh", "mu_vs", "mu_vb")
U_AXIS_CONVENTIONS = ("tangential", "radial")
SPHERICAL_FRICTION_FRAMES = ("relative", "omega_i")


#: Stated bounds (SI, closed intervals) of the numeric parameters. Within them every result
#: is finite for states of the workspace, and the term-by-term check stays consistent (the
#: exact model agrees with the reference to its rtol 1e-9; measured by scaling one parameter at a
#: time: M_s at 8.6e3 times the leg mass gives 2e-10, m at 3.3e5 times 1.3e-9, I_c x 1e6 1.3e-9).
BOUNDS: dict[str, tuple[float, float, str]] = {
    **{n: (1e-6, 10.0, "m") for n in ("a", "b", "l_r1", "l_r", "l_u2", "l_c1", "l_m", "l_min", "l_max")},
    "p": (1e-5, 1.0, "m"),
    **{n: (1e-6, 1e4, "kg") for n in ("m_l", "m_u", "m", "m_c")},
    "I_mi": (0.0, 1.0, "kg*m^2"),  # > 0 checked first
    **{n: (0.0, 1.0, "m") for n in ("R_ax", "R_ay", "R_aw", "R_bx", "R_by")},
    **{n: (0.0, 10.0, "") for n in ("mu_ch", "mu_cs", "mu_cb")},
    **{n: (0.0, 1e4, "N*s/m") for n in ("mu_vh", "mu_vs", "mu_vb")},
}
MAX_INERTIA = 1e4  # kg*m^2, every entry of I_l, I_c, I_m, I_u
MAX_GRAVITY = 1e3  # m/s^2, every component of gravity (about 100 g)
#: dynamic range of the inertial parameters: beyond these ratios the reference's per-leg term
#: split (nut force = F - M_s lddot, leg terms from whole-mechanism solves) loses the digits that
#: the check's rtol of 1e-9 needs
MAX_PLATFORM_TO_LEG_MASS = 1e4  # (m + m_c + max moment of I_m + I_c / l_max^2) / (m_l + m_u)
MAX_SCREW_TO_LEG_MASS = 1e3  # M_s / (m_l + m_u)


@dataclass(frozen=True)
class MechanismParams(ParamsMixin):
    """Parameters of the 3UPS/UP manipulator, SI units, validated on construction.

    Geometry (Table 1), m: ``a`` circumradius of the spherical joints A_i, ``b``
    circumradius of the universal joints B_i, ``l_r1`` rod centroid to A_i, ``l_r``
    rod length, ``l_u2`` cylinder-block centroid to B_i, ``l_c1`` UP-leg centroid to
    its front end, ``l_m`` UP-leg front end to A, ``p`` ball-screw lead.

    Masses (Table 2), kg: ``m_l`` rod component, ``m_u`` cylinder block, ``m``
    moving platform, ``m_c`` UP leg.

    Inertias (Table 3), kg*m^2, 3x3 about each body's centroid in the body frame
    ({B_i-u_i v_i w_i} for leg bodies, {A-uvw} for platform and UP leg): ``I_l``,
    ``I_c``, ``I_m``, ``I_u``; ``I_mi`` spin inertia of the driving component.

    Friction (Table 4): radii in m, Coulomb coefficients dimensionless, viscous
    coefficients in N*s/m (as printed; they multiply a radius squared and a rate).

    Conventions: ``gravity`` in {B}, m/s^2; ``u_axis`` ("tangential": x_i = Z x
    b_i/|b_i|, or "radial"); ``spherical_friction_frame`` ("relative": rod vs
    platform angular velocity in {u_i v_i w_i}; "omega_i": the paper's choice).

    Limits (Eq. 34): stroke ``l_min``..``l_max`` (m), spherical-joint angle
    ``alpha_A_max`` and universal-joint angle ``beta_B_max`` (rad).

    ``nonphysical_inertia_ok`` lists inertia names for which a violated triangle
    inequality is accepted (with a warning) instead of rejected; the shipped
    default needs it for ``I_u`` because Table 3 prints an impossible tensor.
    """

    INERTIA_FIELDS = ("I_l", "I_c", "I_m", "I_u")

    a: float
    b: float
    l_r1: float
    l_r: float
    l_u2: float
    l_c1: float
    l_m: float
    p: float
    m_l: float
    m_u: float
    m: float
    m_c: float
    I_l: tuple
    I_c: tuple
    I_m: tuple
    I_u: tuple
    I_mi: float
    R_ax: float
    R_ay: float
    R_aw: float
    R_bx: float
    R_by: float
    mu_ch: float
    mu_cs: float
    mu_vh: float
    mu_vs: float
    mu_cb: float
    mu_vb: float
    gravity: tuple
    l_min: float
    l_max: float
    u_axis: str = "tangential"
    spherical_friction_frame: str = "relative"
    alpha_A_max: float = math.pi / 4
    beta_B_max: float = math.pi / 4
    nonphysical_inertia_ok: tuple = field(default=())

    def __post_init__(self) -> None:
        for name in _INERTIAS:
            object.__setattr__(self, name, _as_inertia(name, getattr(self, name)))
        g = as_numbers("gravity", self.gravity)
        if g.shape != (3,):
            raise ParameterError(f"gravity = {_show(self.gravity)}: must be 3 components [gx, gy, gz] in {{B}}, "
                                 f"m/s^2")
        object.__setattr__(self, "gravity", tuple(float(x) for x in g))
        ok = self.nonphysical_inertia_ok
        if isinstance(ok, str) or not isinstance(ok, (list, tuple)) or any(n not in _INERTIAS for n in ok):
            raise ParameterError(f"nonphysical_inertia_ok = {_show(ok)}: must be a list of inertia names, e.g. "
                                 f"[\"I_u\"] (names: {', '.join(_INERTIAS)})")
        object.__setattr__(self, "nonphysical_inertia_ok", tuple(ok))
        self._validate()

    # ------------------------------------------------------------------ checks
    def _validate(self) -> None:
        scalars = _LENGTHS + _MASSES + ("I_mi",) + _RADII + _MU_COULOMB + _MU_VISCOUS
        scalars += ("l_min", "l_max", "alpha_A_max", "beta_B_max")
        for name in scalars:
            as_number(name, getattr(self, name))
        if not all(math.isfinite(x) for x in self.gravity):
            raise ParameterError(f"gravity = {self.gravity}: components must be finite")
        for name in _LENGTHS + _MASSES + ("I_mi",):
            if getattr(self, name) <= 0:
                raise ParameterError(f"{name} = {getattr(self, name)!r}: must be > 0")
        for name in _RADII + _MU_COULOMB + _MU_VISCOUS:
            if getattr(self, name) < 0:
                raise ParameterError(f"{name} = {getattr(self, name)!r}: must be >= 0")
        for name, (lo, hi, unit) in BOUNDS.items():
            check_bound(name, getattr(self, name), lo, hi, unit)
        check_components("gravity", self.gravity, MAX_GRAVITY, "m/s^2")
        for name in _INERTIAS:
            check_components(name, getattr(self, name), MAX_INERTIA, "kg*m^2", "entry")
            self._validate_inertia(name)
        legs = self.m_l + self.m_u
        plat = self.m + self.m_c + float(np.linalg.eigvalsh(self.inertia("I_m") + self.inertia("I_c"))[-1]
                                         / self.l_max**2)
        check_leg_ratio("m + m_c + I_m + I_c / l_max^2", plat, legs, "m_l + m_u", MAX_PLATFORM_TO_LEG_MASS)
        check_leg_ratio("reflected screw inertia M_s = (2 pi / p)^2 I_mi", self.M_s, legs, "m_l + m_u",
                        MAX_SCREW_TO_LEG_MASS, note=f" (p = {self.p!r} m, I_mi = {self.I_mi!r} kg*m^2)")
        if self.u_axis not in U_AXIS_CONVENTIONS:
            raise ParameterError(f"u_axis = {self.u_axis!r}: must be one of {U_AXIS_CONVENTIONS}")
        if self.spherical_friction_frame not in SPHERICAL_FRICTION_FRAMES:
            raise ParameterError(
                f"spherical_friction_frame = {self.spherical_friction_frame!r}: "
                f"must be one of {SPHERICAL_FRICTION_FRAMES}"
            )
        for name in ("alpha_A_max", "beta_B_max"):
            v = getattr(self, name)
            if not 0 < v < math.pi / 2:
                raise ParameterError(f"{name} = {v!r} rad: must lie in (0, pi/2)")
        if not 0 < self.l_min < self.l_max:
            raise ParameterError(
                f"stroke limits l_min = {self.l_min!r} m, l_max = {self.l_max!r} m: "
                "need 0 < l_min < l_max"
            )
        if self.l_r1 >= self.l_r:
            raise ParameterError(
                f"l_r1 = {self.l_r1!r} m: rod centroid must lie on the rod, need l_r1 < l_r = {self.l_r!r} m"
            )
        # Assembly: the level, centred pose r_A = (0, 0, z) has every leg length
        # sqrt((b-a)^2 + z^2) and both joint angles atan(|b-a|/z); some z must satisfy
        # the stroke and angle limits of Eq. (34), or no pose of the workspace exists.
        d = abs(self.b - self.a)
        z_angle = d / math.tan(min(self.alpha_A_max, self.beta_B_max))
        z_lo = max(z_angle, math.sqrt(max(self.l_min**2 - d**2, 0.0)))
        if d >= self.l_max or math.hypot(d, z_lo) > self.l_max:
            raise ParameterError(
                f"geometry cannot assemble: with |b - a| = {d:.6g} m the centred pose needs a "
                f"leg length of at least {math.hypot(d, z_lo):.6g} m to respect the joint-angle "
                f"limits, above l_max = {self.l_max:.6g} m"
            )

    def _validate_inertia(self, name: str) -> None:
        msg = check_inertia(name, np.array(getattr(self, name)))
        if msg is not None:  # the paper's Table 3 I_u is such a tensor: accepted only when listed
            if name not in self.nonphysical_inertia_ok:
                raise ParameterError(
                    msg + f"; list {name!r} in nonphysical_inertia_ok to accept it knowingly"
                )
            warnings.warn(msg + " (accepted: listed in nonphysical_inertia_ok)", stacklevel=4)

    # ------------------------------------------------------------- derived
    @property
    def M_s(self) -> float:
        """Reflected screw-drive inertia on each UPS prismatic joint, kg (Eq. 26).

        M_si = (2 pi / p)^2 I_mi.
        """
        return (2.0 * math.pi / self.p) ** 2 * self.I_mi

    @property
    def l_c2_offset(self) -> float:
        """Distance from A back to the UP-leg centroid along e4, m: l_m + l_c1."""
        return self.l_m + self.l_c1

    @property
    def b_points(self) -> np.ndarray:
        """Universal-joint centres b_i in {B}, m, shape (3, 3), row i = b_(i+1) (Eq. 1)."""
        return self.b * _UNIT_TRIAD

    @property
    def a0_points(self) -> np.ndarray:
        """Spherical-joint centres a_0i in {A-uvw}, m, shape (3, 3), row i = a_0(i+1) (Eq. 1)."""
        return self.a * _UNIT_TRIAD

    @property
    def psi(self) -> np.ndarray:
        """Yaw psi_i of the reference frame {B_i-x_i y_i z_i} = Rz(psi_i) {B}, rad, shape (3,).

        "tangential": x_i = Z x b_i/|b_i| (convention of docs/mechanism.md section 2); "radial": x_i = b_i/|b_i|.
        """
        ang = np.arctan2(_UNIT_TRIAD[:, 1], _UNIT_TRIAD[:, 0])
        return ang + (math.pi / 2 if self.u_axis == "tangential" else 0.0)

    def to_toml(self) -> str:
        """TOML text (SI keys with unit suffixes) that :func:`load_params` reads back."""
        lines = ["# pkm-xval mechanism parameters, SI units", "[parameters]"]
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in _LENGTHS + _RADII + ("l_min", "l_max"):
                lines.append(f"{f.name}_m = {v!r}")
            elif f.name in _MASSES:
                lines.append(f"{f.name}_kg = {v!r}")
            elif f.name in _INERTIAS:
                lines.append(f"{f.name}_kg_m2 = {[list(r) for r in v]!r}")
            elif f.name == "I_mi":
                lines.append(f"I_mi_kg_m2 = {v!r}")
            elif f.name in _MU_VISCOUS:
                lines.append(f"{f.name}_N_s_per_m = {v!r}")
            elif f.name in ("alpha_A_max", "beta_B_max"):
                lines.append(f"{f.name}_rad = {v!r}")
            elif f.name == "gravity":
                lines.append(f"gravity_m_s2 = {list(v)!r}")
            elif f.name in ("u_axis", "spherical_friction_frame"):
                lines.append(f'{f.name} = "{v}"')
            elif f.name == "nonphysical_inertia_ok":
                lines.append(f"{f.name} = {list(v)!r}".replace("'", '"'))
            else:
                lines.append(f"{f.name} = {v!r}")
        return "\n".join(lines) + "\n"


_S, _C = math.sin(math.pi / 6), math.cos(math.pi / 6)
_UNIT_TRIAD = np.array([[-1.0, 0.0, 0.0], [_S, -_C, 0.0], [_S, _C, 0.0]])
_FIELD_NAMES = {f.name for f in dataclasses.fields(MechanismParams)}


def _key_to_field(key: str, value: Any) -> tuple[str, Any]:
    if key in _MU_COULOMB:
        return key, as_number(key, value)
    if key in ("u_axis", "spherical_friction_frame", "nonphysical_inertia_ok"):
        return key, value
    for suffix, factor in _UNIT_SUFFIXES:
        if key.endswith(suffix) and key[: -len(suffix)] in _FIELD_NAMES:
            name = key[: -len(suffix)]
            if name in ("u_axis", "spherical_friction_frame", "nonphysical_inertia_ok"):
                break
            check_unit_plausible(key, name, suffix, value, name in _DIMENSIONS)
            if name in _INERTIAS or name == "gravity":
                if not isinstance(value, list):
                    raise ParameterError(f"{key} = {_show(value)}: must be a list of numbers, got {_kind(value)}")
                return name, (as_numbers(key, value) * factor).tolist()
            return name, as_number(key, value) * factor
    raise unknown_key(key, _KEY_CANDIDATES, file_keys(DEFAULT_PARAMS_FILE))


#: every key the loader takes (each field with each unit suffix, and the keys without one):
#: the candidates of the closest-name suggestion
_KEY_CANDIDATES = sorted({f + s for f in _FIELD_NAMES for s, _ in _UNIT_SUFFIXES}
                         | set(_MU_COULOMB) | {"u_axis", "spherical_friction_frame", "nonphysical_inertia_ok",
                                              "gravity_magnitude_m_s2", "base_tilt_deg"})


def params_from_mapping(data: dict[str, Any]) -> MechanismParams:
    """Build parameters from a (possibly sectioned) mapping of unit-suffixed keys."""
    flat, apart = flat_keys(data, _key_to_field, passthrough=("gravity_magnitude_m_s2", "base_tilt_deg"))
    gravity_tilt = {key: as_number(key, value) for key, value in apart.items()}
    if gravity_tilt:
        if "gravity" in flat or len(gravity_tilt) != 2:
            raise ParameterError(
                "gravity: give either gravity_m_s2 = [gx, gy, gz] or both "
                "gravity_magnitude_m_s2 and base_tilt_deg"
            )
        g0, tilt = gravity_tilt["gravity_magnitude_m_s2"], gravity_tilt["base_tilt_deg"]
        if not 0 <= g0 <= MAX_GRAVITY:
            raise ParameterError(f"gravity_magnitude_m_s2 = {g0!r}: must lie in [0, {MAX_GRAVITY:g}] m/s^2")
        if not -360 <= tilt <= 360:
            raise ParameterError(f"base_tilt_deg = {tilt!r}: must lie in [-360, 360] deg")
        tilt = math.radians(tilt)
        # convention (docs/mechanism.md section 3): static platform tilted about Y, moving platform hanging below it
        flat["gravity"] = (-g0 * math.sin(tilt), 0.0, g0 * math.cos(tilt))
    for key in ("u_axis", "spherical_friction_frame"):
        if key in flat and not isinstance(flat[key], str):
            raise ParameterError(f"{key} = {flat[key]!r}: must be a string")
    for name in _MASSES + _LENGTHS + _RADII + _MU_VISCOUS + ("I_mi", "l_min", "l_max"):
        if name in flat and isinstance(flat[name], list):
            raise ParameterError(f"{name} = {flat[name]!r}: must be a scalar")
    required = [f.name for f in dataclasses.fields(MechanismParams)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [n for n in required if n not in flat]
    if missing:
        raise ParameterError(f"missing parameters: {missing} (each with a unit suffix, e.g. a_mm)")
    try:
        return MechanismParams(**flat)
    except TypeError as exc:
        raise ParameterError(f"bad parameter value: {exc}") from exc


def load_params(path: str | Path | None = None) -> MechanismParams:
    """Load and validate parameters from a TOML file (default: the paper's values).

    Raises
    ------
    ParameterError
        If the file is missing, not a regular file, too large, not TOML, has unknown keys,
        or a value breaks a rule.
    """
    return load_toml_params(path, DEFAULT_PARAMS_FILE, params_from_mapping)


def default_params() -> MechanismParams:
    """The paper's default mechanism, read from the shipped TOML file."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the known Table 3 I_u violation is documented
        return load_params(DEFAULT_PARAMS_FILE)
