"""compare.sensitivity.parameters: the parameters of every mechanism (declared groups or
every numeric field), their values and perturbed copies (validated again)."""

from __future__ import annotations

import numpy as np
import pytest

from compare import mechanisms
from compare.sensitivity import SensitivityError, param_value, parameter_names, with_param
from compare.sensitivity.parameters import numeric_fields, selected
from urdf.errors import ParameterError


def test_the_paper_declares_its_groups(params):
    mech = mechanisms.get("3ups_up")
    names, kinds = parameter_names(params, mech.sensitivity_setup())
    assert names[:4] == ("m_l", "m_u", "m", "m_c") and names[-7:] == ("a", "b", "l_r1", "l_u2", "l_c1", "l_m", "p")
    assert len(names) == 24 and "l_r" not in names and "mu_ch" not in names
    assert {kinds[n] for n in names[:17]} == {"inertial"} and {kinds[n] for n in names[17:]} == {"geometric"}


def test_every_numeric_field_without_a_declaration():
    mech = mechanisms.get("stewart")
    p = mech.default_params()
    names, kinds = parameter_names(p, mech.sensitivity_setup())
    assert kinds is None and names == numeric_fields(p) and len(names) == 27
    assert {"I_rod_xx", "I_rod_yy", "I_rod_zz", "m_rod", "rotor_inertia"} <= set(names)
    assert "gravity" not in names  # a 3-vector, not a parameter


def test_values_and_copies_of_a_diagonal_inertia_entry(params):
    assert param_value(params, "I_c_yy") == params.inertia("I_c")[1, 1]
    q = with_param(params, "I_c_yy", 34.0)
    I0, I1 = params.inertia("I_c"), q.inertia("I_c")
    assert I1[1, 1] == 34.0 and np.array_equal(np.delete(I1.ravel(), 4), np.delete(I0.ravel(), 4))
    assert with_param(params, "m", 30.0).m == 30.0 and params.m != 30.0  # a copy


def test_a_copy_is_validated_again(params):
    with pytest.raises(ParameterError):
        with_param(params, "m", -1.0)


@pytest.mark.parametrize("names, fragment", [(["warp"], "unknown parameter(s) ['warp'] of 3ups_up"),
                                             ([], "unknown parameter(s) [] of 3ups_up"),
                                             (["m", "a", "m"], "m is listed twice")])
def test_selected_refuses(names, fragment):
    mech = mechanisms.get("3ups_up")
    with pytest.raises(SensitivityError) as exc:
        selected(mech, ("m", "a"), names)
    assert fragment in str(exc.value) and ("choose from m, a" in str(exc.value)) == ("unknown" in fragment)
    assert selected(mech, ("m", "a"), None) == ("m", "a") and selected(mech, ("m", "a"), ["a"]) == ("a",)
