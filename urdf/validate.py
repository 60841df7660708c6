"""URDF loading and validation with yourdfpy (no Pinocchio here)."""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from urdf.errors import DescriptionError


@dataclass(frozen=True)
class LinkInertial:
    """Inertial of one URDF link: mass (kg), centroid (m) and inertia (kg*m^2, about the
    centroid) expressed in the link frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def load_urdf_checked(text: str):
    """Parse and validate URDF text with yourdfpy; return the ``yourdfpy.URDF`` object.

    Raises
    ------
    DescriptionError
        If the XML is malformed or yourdfpy's validation fails (the message lists why).
    """
    import yourdfpy

    try:
        robot = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)
    except Exception as exc:  # yourdfpy raises lxml/ValueError/KeyError variants
        raise DescriptionError(f"URDF cannot be parsed: {type(exc).__name__}: {exc}") from exc
    if not robot.validate():
        raise DescriptionError(f"URDF fails yourdfpy validation: {robot.errors}")
    names = [j.name for j in robot.robot.joints]
    for j in robot.robot.joints:
        if j.type in ("revolute", "prismatic") and j.limit is None:
            raise DescriptionError(f"URDF joint {j.name!r} ({j.type}) has no <limit>")
        if j.type not in ("revolute", "prismatic", "fixed", "continuous"):
            raise DescriptionError(
                f"URDF joint {j.name!r} has type {j.type!r}; supported: revolute, continuous, prismatic, fixed"
            )
    if len(set(names)) != len(names):
        raise DescriptionError(f"URDF joint names are not unique: {names}")
    return robot


def link_inertials(robot) -> dict[str, LinkInertial]:
    """Per-link inertials of a parsed ``yourdfpy.URDF`` (links without mass omitted)."""
    out = {}
    for link in robot.robot.links:
        ine = link.inertial
        if ine is None or ine.mass is None or ine.mass == 0:
            continue
        T = np.eye(4) if ine.origin is None else np.asarray(ine.origin)
        rot = T[:3, :3]
        out[link.name] = LinkInertial(
            mass=float(ine.mass), com=T[:3, 3].copy(), inertia=rot @ np.asarray(ine.inertia) @ rot.T
        )
    return out
