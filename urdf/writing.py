"""URDF text written by the generators of every mechanism (``urdf/<mechanism>/generate.py``):
links, joints, inertials, and the virtual 6-DOF chain that carries a floating platform.

Numbers are written by ``repr`` (the shortest round-tripping form), so the generated files
are deterministic bytes of exact values.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["floating_platform", "inertial", "joint", "link", "num", "vec"]


def num(x: float) -> str:
    # repr is the shortest round-tripping form: deterministic bytes, exact values
    x = float(x)
    return "0" if x == 0 else repr(x)


def vec(v) -> str:
    return " ".join(num(x) for x in v)


def inertial(mass: float, xyz, inertia: np.ndarray) -> str:
    i = np.asarray(inertia)
    return (
        "    <inertial>\n"
        f'      <origin xyz="{vec(xyz)}" rpy="0 0 0"/>\n'
        f'      <mass value="{num(mass)}"/>\n'
        f'      <inertia ixx="{num(i[0, 0])}" ixy="{num(i[0, 1])}" ixz="{num(i[0, 2])}" '
        f'iyy="{num(i[1, 1])}" iyz="{num(i[1, 2])}" izz="{num(i[2, 2])}"/>\n'
        "    </inertial>\n"
    )


def link(name: str, inertial_xml: str = "") -> str:
    if not inertial_xml:
        return f'  <link name="{name}"/>\n'
    return f'  <link name="{name}">\n{inertial_xml}  </link>\n'


def joint(name, typ, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=None, limit=None) -> str:
    s = f'  <joint name="{name}" type="{typ}">\n'
    s += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="{vec(xyz)}" rpy="{vec(rpy)}"/>\n'
    if axis is not None:
        s += f'    <axis xyz="{vec(axis)}"/>\n'
    if limit is not None:
        lo, hi, effort, vel = limit
        s += (f'    <limit lower="{num(lo)}" upper="{num(hi)}" effort="{num(effort)}" '
              f'velocity="{num(vel)}"/>\n')
    return s + "  </joint>\n"


def floating_platform(reach: float, parent: str = "base") -> list[str]:
    """The joints (and virtual links) that carry the link ``platform`` from ``parent``:
    slides along world x, y, z within [-reach, reach] m, then ZYX angles (yaw, pitch, roll;
    pitch within [-pi/2, pi/2] rad, its gimbal lock). Joints platform_x ... platform_roll,
    links virtual_x ... virtual_pitch."""
    chain = [  # (joint, type, axis, limits)
        ("platform_x", "prismatic", (1, 0, 0), (-reach, reach)),
        ("platform_y", "prismatic", (0, 1, 0), (-reach, reach)),
        ("platform_z", "prismatic", (0, 0, 1), (-reach, reach)),
        ("platform_yaw", "revolute", (0, 0, 1), (-math.pi, math.pi)),
        ("platform_pitch", "revolute", (0, 1, 0), (-math.pi / 2, math.pi / 2)),
        ("platform_roll", "revolute", (1, 0, 0), (-math.pi, math.pi)),
    ]
    out = []
    for k, (name, typ, axis, (lo, hi)) in enumerate(chain):
        child = "platform" if k == len(chain) - 1 else f"virtual_{name.split('_')[1]}"
        out.append(joint(name, typ, parent, child, axis=axis, limit=(lo, hi, 1e6, 10.0)))
        if child != "platform":
            out.append(link(child))
        parent = child
    return out
