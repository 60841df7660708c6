"""Stewart-platform parameters: units, derived geometry, validation rules, round trip."""

import math

import numpy as np
import pytest

from urdf.errors import ParameterError
from urdf.stewart import DEFAULT_STEWART_FILE, default_stewart_params, load_stewart_params, stewart_params_from_mapping
from urdf.stewart.params import _LENGTHS, BOUNDS, MAX_PLATFORM_TO_LEG_MASS, MAX_SCREW_TO_LEG_MASS, MIN_LEG_MASS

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


# ------------------------------------------------------------------ stated bounds
def _up(x: float) -> float:
    return math.nextafter(x, math.inf)


def _down(x: float) -> float:
    return math.nextafter(x, -math.inf)


def _scaled_to_l_max(l_max: float) -> dict:
    """Every length but the screw lead scaled so that l_max is exactly ``l_max`` (the rules
    that relate lengths hold at any scale)."""
    p = default_stewart_params()
    s = l_max / p.l_max
    out = {n: getattr(p, n) * s for n in _LENGTHS if n != "screw_lead"}
    out["l_max"] = l_max
    return out


_HEAVY = {"m_platform": 1e5, "m_rod": 1e5, "m_cylinder": 1e5, "I_platform": (1e5, 1e5, 1e5),
          "I_rod": (1e5, 1e5, 1e5), "I_cylinder": (1e5, 1e5, 1e5), "gravity": (1e3, -1e3, -1e3),
          "rotor_inertia": 1.0}
_LIGHT = {"m_platform": 1e-300, "m_rod": 1e-300, "m_cylinder": 1e-300, "rotor_inertia": 0.0}

# (parameters just inside, the same just outside, the field named by the refusal)
_EDGES = [
    (_scaled_to_l_max(10.0), {**_scaled_to_l_max(10.0), "l_max": _up(10.0)}, "l_max"),
    ({"base_radius": 1e-3}, {"base_radius": _down(1e-3)}, "base_radius"),
    ({"platform_radius": 1e-3}, {"platform_radius": _down(1e-3)}, "platform_radius"),
    ({"cylinder_com": 1e-3}, {"cylinder_com": _down(1e-3)}, "cylinder_com"),
    ({"rod_com": 1e-3}, {"rod_com": _down(1e-3)}, "rod_com"),
    ({"screw_lead": 1e-5, "rotor_inertia": 1e-10}, {"screw_lead": _down(1e-5), "rotor_inertia": 1e-10}, "screw_lead"),
    ({"screw_lead": 1.0}, {"screw_lead": _up(1.0)}, "screw_lead"),
    (_HEAVY, {**_HEAVY, "m_platform": _up(1e5)}, "m_platform"),
    (_HEAVY, {**_HEAVY, "m_rod": _up(1e5)}, "m_rod"),
    (_HEAVY, {**_HEAVY, "m_cylinder": _up(1e5)}, "m_cylinder"),
    (_LIGHT, {**_LIGHT, "m_platform": _down(1e-300)}, "m_platform"),
    (_LIGHT, {**_LIGHT, "m_rod": _down(1e-300)}, "m_rod"),
    (_LIGHT, {**_LIGHT, "m_cylinder": _down(1e-300)}, "m_cylinder"),
    (_HEAVY, {**_HEAVY, "rotor_inertia": _up(1.0)}, "rotor_inertia"),
    ({"rotor_inertia": 0.0}, {"rotor_inertia": _down(0.0)}, "rotor_inertia"),
    (_HEAVY, {**_HEAVY, "I_platform": (_up(1e5), 1e5, 1e5)}, "I_platform"),
    (_HEAVY, {**_HEAVY, "I_rod": (1e5, _up(1e5), 1e5)}, "I_rod"),
    (_HEAVY, {**_HEAVY, "I_cylinder": (1e5, 1e5, _up(1e5))}, "I_cylinder"),
    (_HEAVY, {**_HEAVY, "gravity": (1e3, -1e3, _down(-1e3))}, "gravity"),
    ({"platform_com": (10.0, -10.0, 10.0)}, {"platform_com": (10.0, -10.0, _up(10.0))}, "platform_com"),
    ({"platform_com": (10.0, -10.0, -10.0)}, {"platform_com": (_down(-10.0), -10.0, -10.0)}, "platform_com"),
]


@pytest.mark.parametrize(("inside", "outside", "field"), _EDGES, ids=[f"{e[2]}-{i}" for i, e in enumerate(_EDGES)])
def test_each_bound_accepts_just_inside_and_refuses_just_outside(inside, outside, field):
    p = default_stewart_params()
    ok = p.replace(**inside)
    for name, value in inside.items():  # kept as given: the edge itself is in the interval
        want = np.diag(value) if name.startswith("I_") and np.ndim(value) == 1 else np.asarray(value, float)
        assert np.array_equal(np.asarray(getattr(ok, name), float), want), name
    with pytest.raises(ParameterError) as exc:
        p.replace(**outside)
    msg = str(exc.value)
    assert msg.startswith(f"{field} = ") and "must lie in [" in msg and "\n" not in msg


def test_the_bounds_are_stated_in_the_message():
    p = default_stewart_params()
    with pytest.raises(ParameterError, match=r"^m_platform = 1e\+308 kg: must lie in \[1e-300, 100000\] kg"):
        p.replace(m_platform=1e308)
    with pytest.raises(ParameterError, match=r"^platform_com = \[0\.0, 0\.0, 1e\+300\] m: every component must lie "
                                             r"in \[-10, 10\] m$"):
        p.replace(platform_com=(0.0, 0.0, 1e300))
    with pytest.raises(ParameterError, match=r"^gravity = \[0\.0, 0\.0, -1e\+308\] m/s\^2: .* \[-1000, 1000\] m/s\^2$"):
        p.replace(gravity=(0.0, 0.0, -1e308))
    with pytest.raises(ParameterError, match=r"^home_height = 10\.000000000000002 m: must lie in \[0\.001, 10\] m"):
        p.replace(home_height=_up(10.0))
    # every length has the bound, checked before the rules that relate lengths
    for name in _LENGTHS:
        lo, hi, unit = BOUNDS[name]
        for v in (_down(lo), _up(hi)):
            with pytest.raises(ParameterError, match=f"^{name} = .*must lie in"):
                p.replace(**{name: v})


@pytest.mark.parametrize("ratio, ok", [(0.999, True), (1.001, False)])
def test_platform_to_leg_mass_ratio(ratio, ok):
    p = default_stewart_params().replace(platform_com=(10.0, -10.0, 10.0))
    legs = p.m_cylinder + p.m_rod
    m = ratio * MAX_PLATFORM_TO_LEG_MASS * legs / (p.platform_equivalent_mass / p.m_platform)
    q = p.replace(m_platform=m)  # a valid platform: the explicit models take it
    if ok:
        q.check_reference_range()
        assert 0.99 * MAX_PLATFORM_TO_LEG_MASS < q.platform_equivalent_mass / legs <= MAX_PLATFORM_TO_LEG_MASS
    else:
        with pytest.raises(ParameterError, match=r"^m_platform \+ \(inertia about P\).* must be at most 10000 times"):
            q.check_reference_range()


def test_platform_equivalent_mass_uses_the_parallel_axis_theorem():
    p = default_stewart_params().replace(platform_com=(0.0, 0.0, 0.5), I_platform=(1.0, 1.0, 1.0))
    # about P the moments are 1 + m 0.5^2 (x, y) and 1 (z)
    assert p.platform_equivalent_mass == pytest.approx(p.m_platform + (1.0 + p.m_platform * 0.25) / p.l_max**2)


@pytest.mark.parametrize("ratio, ok", [(0.999, True), (1.001, False)])
def test_screw_to_leg_mass_ratio(ratio, ok):
    p = default_stewart_params()
    legs = p.m_cylinder + p.m_rod
    rotor = ratio * MAX_SCREW_TO_LEG_MASS * legs / p.M_s * p.rotor_inertia
    q = p.replace(rotor_inertia=rotor)
    assert q.M_s / legs == pytest.approx(ratio * MAX_SCREW_TO_LEG_MASS)
    if ok:
        q.check_reference_range()
    else:
        with pytest.raises(ParameterError, match=r"^reflected rotor inertia M_s .* must be at most 10000 times"):
            q.check_reference_range()


@pytest.mark.parametrize("name", ["m_cylinder", "m_rod"])
def test_the_reference_needs_a_leg_mass(name):
    p = default_stewart_params()
    p.replace(**{name: MIN_LEG_MASS, "m_platform": 1e-3}).check_reference_range()
    q = p.replace(**{name: _down(MIN_LEG_MASS), "m_platform": 1e-3})
    with pytest.raises(ParameterError, match=f"^{name} = .* kg: the reference needs leg masses of at least 0.001 kg"):
        q.check_reference_range()


def test_the_stewart_reference_refuses_parameters_beyond_its_resolution(tmp_path, capsys):
    from compare.cli import main

    path = tmp_path / "light_legs.toml"
    path.write_text(default_stewart_params().replace(m_rod=1e-12, m_cylinder=1e-12).to_toml())
    assert main(["check", "--mechanism", "stewart", "--samples", "12", "--random", "4", "--params", str(path),
                 "--out", str(tmp_path / "out")]) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "m_cylinder = 1e-12 kg: the reference needs leg masses" in err
