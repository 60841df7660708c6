"""Joint dampers of a URDF: ``<dynamics damping="d"/>`` (N*m*s/rad for a revolute joint,
N*s/m for a prismatic one), read by every URDF-based input and written by ``describe
--write``. A URDF has no element for a spring: those go in the closure file's ``springs``
(:mod:`urdf.closure`), so that the translation of an SDF or MJCF with springs and dampers
(Cassie's leg springs) has the dynamics of the file it came from. ``<dynamics friction>``
(Coulomb) is not read.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from urdf.errors import DescriptionError
from urdf.readers.xmlsafe import parse_xml

__all__ = ["urdf_dampers", "with_dampers"]

_MOVING = ("revolute", "continuous", "prismatic")


def urdf_dampers(urdf_text: str, source: str) -> dict[str, float]:
    """``<dynamics damping>`` of the moving joints (d > 0), by joint name.

    Raises
    ------
    DescriptionError
        Naming ``source``, the joint and the value when it is not a finite number >= 0.
    """
    out = {}
    for j in parse_xml(urdf_text, source).iter("joint"):
        dyn = j.find("dynamics")
        if dyn is None or j.get("type") not in _MOVING or dyn.get("damping") is None:
            continue
        name, raw = j.get("name", ""), dyn.get("damping")
        try:
            d = float(raw)
        except ValueError:
            d = math.nan
        if not (math.isfinite(d) and d >= 0):
            raise DescriptionError(f"{source}: joint {name!r}: <dynamics damping={raw!r}> must be a finite number "
                                   ">= 0 (N*m*s/rad or N*s/m)")
        if d > 0:
            out[name] = d
    return out


def with_dampers(urdf_text: str, dampers: dict[str, float], source: str) -> str:
    """``urdf_text`` with ``<dynamics damping>`` set on each joint of ``dampers``."""
    if not dampers:
        return urdf_text
    root = parse_xml(urdf_text, source)
    for j in root.iter("joint"):
        if j.get("name") in dampers:
            dyn = j.find("dynamics")
            if dyn is None:
                dyn = ET.SubElement(j, "dynamics")
            dyn.set("damping", repr(float(dampers[j.get("name")])))
    head = urdf_text[: urdf_text.find("<robot")] if "<robot" in urdf_text else ""
    return head + ET.tostring(root, encoding="unicode") + "\n"
