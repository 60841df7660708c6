"""Delta parameters: the shipped file in SI, derived geometry, validation messages, round trip."""

import math

import numpy as np
import pytest

from urdf.delta import DEFAULT_DELTA_FILE, default_delta_params, delta_params_from_mapping
from urdf.errors import ParameterError

try:
    import tomllib
except ImportError:  # pragma: no cover
    import tomli as tomllib


def test_default_file_in_si():
    p = default_delta_params()
    assert (p.base_radius, p.platform_radius, p.arm_length, p.forearm_length) == pytest.approx((0.2, 0.05, 0.35, 0.8))
    assert p.parallelogram_width == pytest.approx(0.08)
    assert (p.m_arm, p.m_rod, p.m_platform) == pytest.approx((0.9, 0.1, 1.5))
    assert p.I_rod == pytest.approx(p.m_rod * p.forearm_length ** 2 / 12)  # uniform thin rod
    assert p.I_motor == pytest.approx(25.0 ** 2 * 1.2e-4)
    assert p.theta_max == pytest.approx(math.radians(95.0))
    assert p.gravity == pytest.approx((0.0, 0.0, -9.81))


def test_home_arm_angle_closes_every_loop():
    p = default_delta_params()
    th = p.home_arm_angle
    Z = np.array([0.0, 0.0, 1.0])
    for i in range(3):
        B = p.shoulders[i] + p.arm_length * (math.cos(th) * p.radial[i] - math.sin(th) * Z)
        C = p.home_pose + p.platform_radius * p.radial[i]
        assert np.linalg.norm(C - B) == pytest.approx(p.forearm_length, abs=1e-14)
    # the "elbow out" branch: the elbow lies outside the shoulder circle
    assert p.arm_length * math.cos(th) > 0
    # shoulder axes tangential, radial and tangent orthonormal
    assert np.allclose(np.cross(p.radial, p.tangent), np.tile(Z, (3, 1)), atol=1e-15)


def test_toml_round_trip_and_unit_suffixes():
    p = default_delta_params()
    assert delta_params_from_mapping(tomllib.loads(p.to_toml())) == p
    data = tomllib.loads(DEFAULT_DELTA_FILE.read_text())
    data["geometry"].pop("arm_length_m")
    data["geometry"]["arm_length_mm"] = 360.0
    assert delta_params_from_mapping(data).arm_length == pytest.approx(0.36)


@pytest.mark.parametrize("change, words", [
    ({"arm_length": -0.1}, ["arm_length = -0.1 m", "[0.001, 10] m"]),
    ({"m_platform": float("nan")}, ["m_platform", "finite"]),
    ({"gear_ratio": 0.5}, ["gear_ratio = 0.5", "[1, 1000]"]),
    ({"I_arm": 0.01}, ["I_arm = 0.01 kg*m^2", "0.02025"]),
    ({"arm_com": 0.4}, ["arm_com = 0.4 m", "[0, arm_length = 0.35] m"]),
    ({"rod_com": 0.9}, ["rod_com = 0.9 m", "forearm_length = 0.8"]),
    ({"I_rod": 0.02}, ["I_rod = 0.02 kg*m^2", "[0, 0.016] kg*m^2"]),
    ({"home_height": 1.3}, ["home_height = 1.3 m", "cannot reach"]),
    ({"theta_max": math.radians(20)}, ["arm angle 25.36", "[-40, 20] deg"]),
    ({"theta_min": math.radians(100)}, ["theta_min = 100 deg", "theta_max = 95 deg"]),
    ({"elbow_cone_max": math.radians(85)}, ["elbow_cone_max = 85 deg", "(0, 80) deg"]),
    ({"gravity": (0.0, 9.81)}, ["gravity", "3 finite components"]),
])
def test_bad_values_name_value_and_range(change, words):
    p = default_delta_params()
    with pytest.raises(ParameterError) as exc:
        p.replace(**change)
    for w in words:
        assert w in str(exc.value)


def test_rod_inertia_upper_bound_is_two_point_masses():
    p = default_delta_params()
    c, L, m = 0.8 / 3, 0.8, 0.1
    q = p.replace(rod_com=c, I_rod=m * c * (L - c))  # the dumbbell: allowed, on the boundary
    assert q.I_rod == pytest.approx(q.rod_inertia_ends)
    with pytest.raises(ParameterError, match="two point masses"):
        p.replace(rod_com=c, I_rod=1.001 * m * c * (L - c))


def test_massless_rods_allowed_for_the_explicit_models_refused_by_the_reference():
    p = default_delta_params().replace(m_rod=0.0, I_rod=0.0)
    with pytest.raises(ParameterError, match="m_rod = 0.0 kg: the reference needs rods of at least"):
        p.check_reference_range()


def test_unknown_and_missing_keys():
    with pytest.raises(ParameterError, match="unknown parameter key 'arm_lenght_m'"):
        delta_params_from_mapping({"arm_lenght_m": 0.3})
    with pytest.raises(ParameterError, match="missing parameters"):
        delta_params_from_mapping({"arm_length_m": 0.3})
