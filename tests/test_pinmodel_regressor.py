"""dF/d(inertial parameters, armature) of pinmodel.regressor against finite differences
of the URDF itself (a link's mass, centre of mass, inertia changed in the text, the model
rebuilt): an independent route through the URDF parser and Pinocchio's own merging of
fixed links."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from pinmodel import ClosedLoopModel, Dynamics, solve_state
from pinmodel.regressor import PARAMETERS, inertial_sensitivity
from urdf.closure import load_closure_spec

DATA = Path(__file__).parent / "data"
URDF = (DATA / "fourbar.urdf").read_text()
SPEC = load_closure_spec(DATA / "fourbar.closures.json")
STATE = ([1.1], [0.8], [-1.7])


def F_of(text, spec=SPEC):
    m = ClosedLoopModel(text, spec)
    return Dynamics(m).inverse(solve_state(m, *STATE)).F[0]


def _set(text, link, what, value):
    block = re.search(rf'<link name="{link}">.*?</link>', text, re.S)
    new = re.sub(what, value, block.group(0), count=1)
    return text[: block.start()] + new + text[block.end():]


def test_mass_com_and_inertia_derivatives_match_the_urdf():
    m = ClosedLoopModel(URDF, SPEC)
    sens = inertial_sensitivity(Dynamics(m), solve_state(m, *STATE))
    k = sens.links.index("coupler")
    d = sens.dF_dlink[0, k]
    mass, cx = 2.5, 0.175
    h = 1e-6
    # URDF mass with the centre of mass and the inertia about it fixed: d pi = (1, c, -[c]x^2 ...)
    up = F_of(_set(URDF, "coupler", r'<mass value="[^"]*"', f'<mass value="{mass + h!r}"'))
    dn = F_of(_set(URDF, "coupler", r'<mass value="[^"]*"', f'<mass value="{mass - h!r}"'))
    # about the link origin: I_yy = I_C,yy + m cx^2, I_zz = I_C,zz + m cx^2
    chain = d[PARAMETERS.index("m")] + cx * d[PARAMETERS.index("mc_x")] + cx**2 * (
        d[PARAMETERS.index("I_yy")] + d[PARAMETERS.index("I_zz")])
    assert (up - dn) / (2 * h) == pytest.approx(chain, rel=1e-6)
    # the centre of mass along x: d pi = m e_mcx + 2 m cx (e_Iyy + e_Izz)
    up = F_of(_set(URDF, "coupler", r'<origin xyz="0.175 0 0"', f'<origin xyz="{cx + h!r} 0 0"'))
    dn = F_of(_set(URDF, "coupler", r'<origin xyz="0.175 0 0"', f'<origin xyz="{cx - h!r} 0 0"'))
    chain = mass * d[PARAMETERS.index("mc_x")] + 2 * mass * cx * (d[PARAMETERS.index("I_yy")]
                                                                  + d[PARAMETERS.index("I_zz")])
    assert (up - dn) / (2 * h) == pytest.approx(chain, rel=1e-6)
    # the inertia about the centre of mass, iyy: F is linear in it
    iyy = 0.02552083333333333
    up = F_of(_set(URDF, "coupler", r'iyy="[^"]*"', f'iyy="{iyy + 1e-4!r}"'))
    assert (up - F_of(URDF)) / 1e-4 == pytest.approx(d[PARAMETERS.index("I_yy")], rel=1e-8)


def test_fixed_child_links_and_armature():
    # a mass fixed to the rocker off its axis: Pinocchio merges it into the rocker's body
    text = URDF.replace("</robot>", """  <joint name="bob_fix" type="fixed">
    <parent link="rocker"/>
    <child link="bob"/>
    <origin xyz="0.1 0 0.02" rpy="0 0.3 0"/>
  </joint>
  <link name="bob">
    <inertial>
      <origin xyz="0.01 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="3e-4"/>
    </inertial>
  </link>
</robot>""")
    m = ClosedLoopModel(text, SPEC)
    st = solve_state(m, *STATE)
    sens = inertial_sensitivity(Dynamics(m), st)
    d = sens.dF_dlink[0, sens.links.index("bob")]
    h = 1e-6
    up = F_of(_set(text, "bob", r'<mass value="[^"]*"', f'<mass value="{0.4 + h!r}"'), SPEC)
    dn = F_of(_set(text, "bob", r'<mass value="[^"]*"', f'<mass value="{0.4 - h!r}"'), SPEC)
    cx = 0.01  # about bob's origin: I_yy, I_zz grow by m cx^2
    chain = d[0] + cx * d[1] + cx**2 * (d[PARAMETERS.index("I_yy")] + d[PARAMETERS.index("I_zz")])
    assert (up - dn) / (2 * h) == pytest.approx(chain, rel=1e-6)
    # armature of the rocker joint: F is linear in it
    j = sens.joints.index("rocker_joint")
    arm = dataclasses.replace(SPEC, armature={"rocker_joint": 0.01})
    assert (F_of(text, arm) - F_of(text, SPEC)) / 0.01 == pytest.approx(sens.dF_darmature[0, j], rel=1e-9)
    # the ground does not move
    assert not sens.dF_dlink[0, sens.links.index("ground")].any()
