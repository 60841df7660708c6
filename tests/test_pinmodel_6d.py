"""A 6D (frame) closure: two coaxial wheels welded in rotation, known closed form.

Tree: ground -> wheel_a (revolute z, coordinate) and ground -> wheel_b (revolute z,
actuated); the 6D closure of the two wheel frames keeps only the rotation about world
z (axes [5]), i.e. theta_b = theta_a. The torque on b then drives both wheels:
tau_b = (I_a + I_b) theta_ddot, and the closure couple is I_a theta_ddot.
"""

import pytest

from pinmodel import ClosedLoopModel, Dynamics, solve_state
from urdf.closure import parse_closure_spec

I_A, I_B = 0.3, 0.7  # kg m^2 about z


def _wheel(name, izz, x):
    return (f'  <joint name="{name}_joint" type="revolute"><parent link="ground"/><child link="{name}"/>'
            f'<origin xyz="{x} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>\n'
            f'  <link name="{name}"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="2.0"/>'
            f'<inertia ixx="1.0" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="{izz}"/></inertial></link>\n')


URDF = ('<?xml version="1.0"?>\n<robot name="wheels">\n  <link name="ground"/>\n'
        + _wheel("wheel_a", I_A, 0.0) + _wheel("wheel_b", I_B, 0.5) + "</robot>\n")


@pytest.fixture(scope="module")
def model():
    spec = parse_closure_spec({
        "format": "pkm-xval-closures", "version": 1, "name": "welded wheels",
        "closures": [{"name": "weld", "type": "6d", "link1": "wheel_a", "link2": "wheel_b", "axes": [5]}],
        "actuated_joints": ["wheel_b_joint"], "coordinate_joints": ["wheel_a_joint"],
        "reference_point": {"link": "wheel_a"}, "gravity": [0.0, 0.0, -9.81],
        "home": {"wheel_a_joint": 0.0, "wheel_b_joint": 0.4},
    })
    return ClosedLoopModel(URDF, spec)


@pytest.mark.parametrize("theta, rate, acc", [(0.7, 1.3, -2.0), (-1.1, -0.4, 5.0)])
def test_welded_wheels_closed_form(model, theta, rate, acc):
    st = solve_state(model, [theta], [rate], [acc])
    assert st.q[model.v_index("wheel_b_joint", "")] == pytest.approx(theta, abs=1e-12)
    assert st.qdot == pytest.approx([rate, rate], abs=1e-12)
    out = Dynamics(model).inverse(st)
    assert out.F[0] == pytest.approx((I_A + I_B) * acc, rel=1e-12)
    # the couple that wheel b exerts on wheel a through the weld drives wheel a alone
    assert abs(out.lam[0]) == pytest.approx(I_A * abs(acc), rel=1e-12)
    assert Dynamics(model).forward(st, out.F) == pytest.approx(st.qddot, abs=1e-9)
