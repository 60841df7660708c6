"""Parameters -> URDF of the five-bar's open tree + its loop-closure file.

Tree: base -> crank_i (revolute about z at B_i) -> distal_i (revolute about z at the
elbow, (a, 0, 0) in crank_i). Each link frame has its x axis along the link. The loop
is closed by a point closure between the two distal tips (b, 0, 0), restricted to the
plane's x and y rows; the tip of distal_1 is the reference point (task coordinates
x, y). The cranks are actuated.
"""

from __future__ import annotations

from pkm_xval_fivebar.params import FiveBarParams
from urdf.closure import ClosureSpec, parse_closure_spec

HOME_P = (0.0, 0.35)  # m: assembly guess, the middle of the workspace


def _link(name: str, mass: float, com: float, izz: float) -> str:
    # in-plane inertias are irrelevant to planar motion but must make a physical tensor
    return (f'  <link name="{name}">\n    <inertial>\n      <origin xyz="{com!r} 0 0" rpy="0 0 0"/>\n'
            f'      <mass value="{mass!r}"/>\n'
            f'      <inertia ixx="{izz / 2!r}" ixy="0" ixz="0" iyy="{izz!r}" iyz="0" izz="{izz!r}"/>\n'
            "    </inertial>\n  </link>\n")


def _joint(name: str, parent: str, child: str, x: float) -> str:
    return (f'  <joint name="{name}" type="revolute">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="{x!r} 0 0" rpy="0 0 0"/>\n'
            '    <axis xyz="0 0 1"/>\n    <limit lower="-6.3" upper="6.3" effort="1e6" velocity="1e3"/>\n'
            "  </joint>\n")


def make_urdf(p: FiveBarParams) -> str:
    s = ['<?xml version="1.0"?>\n<robot name="fivebar">\n  <link name="base"/>\n']
    for i, x0 in ((1, -p.d / 2), (2, p.d / 2)):
        s.append(_link(f"crank{i}", p.m_a, p.c_a, p.I_a))
        s.append(_link(f"distal{i}", p.m_b, p.c_b, p.I_b))
        s.append(_joint(f"crank{i}_joint", "base", f"crank{i}", x0))
        s.append(_joint(f"distal{i}_joint", f"crank{i}", f"distal{i}", p.a))
    s.append("</robot>\n")
    return "".join(s)


def home_angles(p: FiveBarParams) -> dict[str, float]:
    """Joint angles of the assembled linkage at :data:`HOME_P` (elbows out)."""
    import numpy as np

    from pkm_xval_fivebar.explicit import arm_angles

    th, ph = arm_angles(p, np.array([HOME_P]))
    return {"crank1_joint": float(th[0, 0]), "distal1_joint": float(ph[0, 0] - th[0, 0]),
            "crank2_joint": float(th[0, 1]), "distal2_joint": float(ph[0, 1] - th[0, 1])}


def make_closure_spec(p: FiveBarParams) -> ClosureSpec:
    tip = [p.b, 0.0, 0.0]
    return parse_closure_spec({
        "format": "pkm-xval-closures", "version": 1,
        "closures": [{"name": "tips", "type": "point", "link1": "distal1", "xyz1": tip,
                      "link2": "distal2", "xyz2": tip, "axes": [0, 1]}],
        "actuated_joints": ["crank1_joint", "crank2_joint"],
        "reference_point": {"link": "distal1", "xyz": tip, "axes": [0, 1]},
        "gravity": [0.0, -p.g, 0.0],
        "home": home_angles(p),
        "limits": [],
        "friction": [],
        "armature": {},
    })

