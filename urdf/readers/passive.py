"""Joint dampers and springs in the project's own input (a): URDF + closure JSON.

A URDF declares a joint's viscous damping as ``<dynamics damping="d"/>`` (N*m*s/rad for a
revolute joint, N*s/m for a prismatic one) and has no element for a spring; the closure
JSON carries springs under the optional key ``springs``: ``{joint: {"stiffness": k,
"reference": q0}}`` (N*m/rad and rad, or N/m and m). ``describe --write`` writes both, so
that the translation of an SDF or MJCF with springs and dampers (Cassie's leg springs)
has the dynamics of the file it came from. ``<dynamics friction>`` (Coulomb) is not read.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Any

from urdf.errors import DescriptionError
from urdf.readers.xmlsafe import parse_xml

__all__ = ["springs_from_json", "springs_to_json", "urdf_dampers", "with_dampers"]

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


def springs_from_json(data: Any, source: str) -> dict[str, tuple[float, float]]:
    """The ``springs`` key of a closure JSON: joint -> (stiffness, reference).

    Raises
    ------
    DescriptionError
        Naming ``source``, the key and the rule.
    """
    raw = data.get("springs") if isinstance(data, dict) else None
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise DescriptionError(f"{source}: springs must be an object {{joint: {{stiffness, reference}}}}, "
                               f"got {type(raw).__name__}")
    out = {}
    for j, v in raw.items():
        if not isinstance(v, dict) or set(v) - {"stiffness", "reference"} or "stiffness" not in v:
            raise DescriptionError(f"{source}: springs[{j!r}] must be {{\"stiffness\": k, \"reference\": q0}} "
                                   f"(N*m/rad and rad, or N/m and m), got {v!r}")
        k, r = v["stiffness"], v.get("reference", 0.0)
        ok = all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in (k, r))
        if not ok or k < 0:
            raise DescriptionError(f"{source}: springs[{j!r}]: stiffness {k!r} must be a finite number >= 0 and "
                                   f"reference {r!r} finite")
        out[str(j)] = (float(k), float(r))
    return out


def springs_to_json(springs: dict[str, tuple[float, float]]) -> dict[str, dict[str, float]]:
    """The ``springs`` key of a closure JSON (see the module docstring)."""
    return {j: {"stiffness": float(k), "reference": float(r)} for j, (k, r) in springs.items()}
