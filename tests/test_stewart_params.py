"""Stewart-platform parameters: units, derived geometry, validation rules, round trip."""

import math

import numpy as np
import pytest

from urdf.errors import ParameterError
from urdf.stewart import DEFAULT_STEWART_FILE, default_stewart_params, load_stewart_params, stewart_params_from_mapping

try:
    import tomllib
except ImportError:  # pragma: no cover
    import tomli as tomllib


def test_default_file_in_si():
    p = default_stewart_params()
    assert (p.base_radius, p.platform_radius, p.home_height) == pytest.approx((0.5, 0.3, 0.8))
    assert p.base_half_angle == pytest.approx(math.radians(12.0))
    assert p.screw_lead == pytest.approx(0.010)
    assert (p.m_cylinder, p.m_rod, p.m_platform) == pytest.approx((3.0, 1.5, 20.0))
    assert np.diag(p.inertia("I_rod")) == pytest.approx([0.04515, 0.04515, 0.0003])
    assert p.gravity == pytest.approx((0.0, 0.0, -9.81))
    assert p.u_joint_max == pytest.approx(math.pi / 4)
    # reflected inertia of a 10 mm lead screw: (2 pi / 0.01)^2 * 1e-4 kg m^2 = 39.48 kg
    assert p.M_s == pytest.approx(4e4 * math.pi**2 * 1e-4)


def test_joint_layout():
    p = default_stewart_params()
    b, a = p.b_points, p.a_points
    assert np.linalg.norm(b, axis=1) == pytest.approx(np.full(6, 0.5))
    assert np.linalg.norm(a, axis=1) == pytest.approx(np.full(6, 0.3))
    # pairs: B_1, B_2 at -+12 deg around 0; A_2, A_3 at 48 and 72 deg around 60
    ang_b = np.degrees(np.arctan2(b[:, 1], b[:, 0]))
    ang_a = np.degrees(np.arctan2(a[:, 1], a[:, 0]))
    assert ang_b[:2] == pytest.approx([-12.0, 12.0])
    assert ang_a[1:3] == pytest.approx([48.0, 72.0])
    # three-fold symmetry: rotating leg j by 120 deg gives leg j + 2
    rz = np.array([[-0.5, -math.sqrt(3) / 2, 0], [math.sqrt(3) / 2, -0.5, 0], [0, 0, 1]])
    assert np.allclose(b @ rz.T, np.roll(b, -2, axis=0), atol=1e-15)
    assert np.allclose(a @ rz.T, np.roll(a, -2, axis=0), atol=1e-15)
    # first U-joint axis tangential: x_j = Z x B_j / |B_j|
    expected = np.cross([0, 0, 1], b / 0.5)
    assert np.allclose(p.u_axes, expected, atol=1e-15)
    # home: legs of equal length sqrt(d^2 + h^2)
    d = a + [0, 0, 0.8] - b
    assert np.linalg.norm(d, axis=1) == pytest.approx(np.full(6, p.home_leg_length))


def test_toml_round_trip_and_unit_suffixes():
    p = default_stewart_params()
    assert stewart_params_from_mapping(tomllib.loads(p.to_toml())) == p
    data = tomllib.loads(DEFAULT_STEWART_FILE.read_text())
    data["geometry"].pop("base_radius_m")
    data["geometry"]["base_radius_mm"] = 450.0
    assert stewart_params_from_mapping(data).base_radius == pytest.approx(0.45)


@pytest.mark.parametrize("change, field", [
    ({"m_rod": 0.0}, "m_rod"),
    ({"base_radius": -0.1}, "base_radius"),
    ({"screw_lead": float("nan")}, "screw_lead"),
    ({"rotor_inertia": -1e-5}, "rotor_inertia"),
    ({"base_half_angle": math.radians(61)}, "base_half_angle"),
    ({"u_joint_max": math.radians(95)}, "u_joint_max"),
    ({"I_rod": (1.0, 1.0, 3.0)}, "I_rod"),
    ({"I_platform": ((1.0, 0.5, 0.0), (0.4, 1.0, 0.0), (0.0, 0.0, 1.0))}, "I_platform"),
    ({"l_min": 1.2}, "stroke"),
    ({"rod_length": 0.7}, "rod_length"),
    ({"cylinder_length": 0.45}, "cylinder_length"),
    ({"rod_com": 0.65}, "rod_com"),
    ({"home_height": 1.3}, "home_height"),
    ({"home_height": 0.62, "l_min": 0.62, "rod_length": 0.6, "s_joint_max": math.radians(25)}, "s_joint_max"),
    ({"gravity": (0.0, 9.81)}, "gravity"),
    ({"platform_com": (0.0, float("inf"), 0.0)}, "platform_com"),
])
def test_bad_values_name_the_field(change, field):
    with pytest.raises(ParameterError, match=field):
        default_stewart_params().replace(**change)


def test_loader_errors(tmp_path):
    data = tomllib.loads(DEFAULT_STEWART_FILE.read_text())
    bad = dict(data, extra={"wheel_radius_m": 0.1})
    with pytest.raises(ParameterError, match="wheel_radius_m"):
        stewart_params_from_mapping(bad)
    short = {k: dict(v) for k, v in data.items()}
    short["mass"].pop("m_rod_kg")
    with pytest.raises(ParameterError, match="m_rod"):
        stewart_params_from_mapping(short)
    twice = {k: dict(v) for k, v in data.items()}
    twice["mass"]["m_rod_mm"] = 1.0
    with pytest.raises(ParameterError, match="given twice"):
        stewart_params_from_mapping(twice)
    with pytest.raises(ParameterError, match="cannot read"):
        load_stewart_params(tmp_path / "missing.toml")
    (tmp_path / "x.toml").write_text("base_radius_m = [", encoding="utf-8")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_stewart_params(tmp_path / "x.toml")


@pytest.mark.parametrize(("section", "key", "value", "words"), [
    ("geometry", "base_radius_m", "0.5", "got a string"),
    ("mass", "m_rod_kg", True, "got a boolean"),
    ("inertia", "I_rod_kg_m2", [0.01, "0.01", 0.001], "I_rod_kg_m2[1]"),
])
def test_a_value_that_is_not_a_number_is_refused_not_converted(section, key, value, words):
    """``base_radius_m = "0.5"`` or ``m_rod_kg = true`` is a mistake in the file, not 0.5 m or
    1 kg (numpy's float conversion accepted both)."""
    data = {k: dict(v) for k, v in tomllib.loads(DEFAULT_STEWART_FILE.read_text()).items()}
    sec = next(s for s, body in data.items() if key in body)
    assert sec == section
    data[sec][key] = value
    with pytest.raises(ParameterError, match="must be a number") as exc:
        stewart_params_from_mapping(data)
    assert words in str(exc.value)
