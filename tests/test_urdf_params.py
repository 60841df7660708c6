"""Parameters: units, validation rules, round trip."""

import math
import warnings

import numpy as np
import pytest

from urdf.errors import ParameterError
from urdf.pkm_3ups_up.params import (
    DEFAULT_PARAMS_FILE,
    MechanismParams,
    default_params,
    load_params,
    params_from_mapping,
)

try:
    import tomllib
except ImportError:  # pragma: no cover
    import tomli as tomllib


def test_default_file_holds_the_papers_tables_in_si():
    p = default_params()
    # Table 1 (mm), Table 2 (kg), Table 3 (kg*mm^2), Table 4 (mm) converted by hand
    assert p.a == pytest.approx(0.150) and p.b == pytest.approx(0.400)
    assert p.l_r1 == pytest.approx(0.65708) and p.l_u2 == pytest.approx(0.12549)
    assert p.l_c1 == pytest.approx(0.82002) and p.l_m == pytest.approx(0.070)
    assert p.p == pytest.approx(0.006)
    assert (p.m_l, p.m_u, p.m, p.m_c) == pytest.approx((29.19, 70.80, 32.66, 117.83))
    assert np.diag(p.inertia("I_l")) == pytest.approx([5.942980, 5.942846, 0.029240])
    assert np.diag(p.inertia("I_u")) == pytest.approx([14.263739, 14.597782, 0.203094])
    assert p.I_mi == pytest.approx(782e-6)
    assert p.R_ay == pytest.approx(0.0085) and p.mu_cb == 0.05
    assert p.gravity == pytest.approx((-9.81 * 0.5, 0.0, 9.81 * math.sqrt(3) / 2))
    assert (p.l_min, p.l_max) == pytest.approx((0.95, 1.77))
    assert p.beta_B_max == pytest.approx(math.pi / 4)
    # Eq. (26): about 858 kg, as docs/mechanism.md says
    assert p.M_s == pytest.approx((2 * math.pi / 0.006) ** 2 * 782e-6)
    assert 850 < p.M_s < 865


def test_toml_round_trip_and_unit_suffixes():
    p = default_params()
    assert params_from_mapping(tomllib.loads(p.to_toml())) == p
    data = tomllib.loads(DEFAULT_PARAMS_FILE.read_text())
    data["geometry"].pop("a_mm")
    data["geometry"]["a_m"] = 0.15
    assert params_from_mapping(data).a == pytest.approx(0.15)


def test_geometry_u_joint_axes_tangential():
    p = default_params()
    for i in range(3):
        x_i = np.array([math.cos(p.psi[i]), math.sin(p.psi[i]), 0.0])
        expected = np.cross([0, 0, 1], p.b_points[i] / np.linalg.norm(p.b_points[i]))
        assert np.allclose(x_i, expected, atol=1e-15)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"m_l": -1.0}, "m_l"),
        ({"m_u": float("nan")}, "m_u"),
        ({"p": 0.0}, "p"),
        ({"a": float("inf")}, "a"),
        ({"I_l": [1.0, 1.0, -0.1]}, "I_l"),
        ({"I_c": [1.0, 1.0, 3.0]}, "I_c"),  # triangle inequality
        ({"I_m": [[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, "I_m"),  # not symmetric
        ({"l_min": 2.0}, "l_min"),
        ({"l_r1": 2.0}, "l_r1"),
        ({"beta_B_max": 2.0}, "beta_B_max"),
        ({"u_axis": "diagonal"}, "u_axis"),
        ({"mu_ch": -0.1}, "mu_ch"),
        ({"gravity": (0.0, float("nan"), 9.81)}, "gravity"),
    ],
)
def test_invalid_parameters_are_rejected_naming_the_field(change, field):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ParameterError, match=field):
            default_params().replace(**change)


def test_geometry_that_cannot_assemble_is_rejected():
    with pytest.raises(ParameterError, match="cannot assemble"):
        default_params().replace(b=3.0)


def test_table3_cylinder_inertia_violates_triangle_inequality_and_is_accepted_knowingly():
    p = default_params()
    Ixx, Iyy, Izz = np.diag(p.inertia("I_u"))
    assert Iyy > Ixx + Izz  # the printed tensor is not a rigid body's
    with pytest.raises(ParameterError, match="triangle inequality"):
        p.replace(nonphysical_inertia_ok=())
    with pytest.warns(UserWarning, match="I_u"):
        p.replace(m_u=70.0)


def test_bad_files(tmp_path):
    with pytest.raises(ParameterError, match="cannot read"):
        load_params(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("a_mm = = 3")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_params(bad)
    bad.write_text(DEFAULT_PARAMS_FILE.read_text() + "\n[extra]\nfoo_mm = 3\n")
    with pytest.raises(ParameterError, match="unknown parameter key 'foo_mm'"):
        load_params(bad)
    bad.write_text("[geometry]\na_mm = 150\n")
    with pytest.raises(ParameterError, match="missing parameters"):
        load_params(bad)


def test_frozen():
    p = default_params()
    with pytest.raises(AttributeError):
        p.a = 1.0  # type: ignore[misc]
    assert isinstance(p, MechanismParams)


def test_stroke_interval_must_be_nonempty():
    """0 < l_min < l_max: an empty stroke (l_min = l_max) is rejected naming both limits;
    the narrowest non-empty one is accepted."""
    p = default_params()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ParameterError, match="l_min .* l_max"):
            p.replace(l_min=p.l_max)
        q = p.replace(l_min=float(np.nextafter(p.l_max, 0.0)))
    assert q.l_min < q.l_max
