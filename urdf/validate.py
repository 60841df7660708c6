"""URDF loading and validation with yourdfpy (no Pinocchio here)."""

from __future__ import annotations

import hashlib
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


@dataclass(frozen=True)
class UrdfSummary:
    """What the models take from a validated URDF: the link names (file order) and the
    inertials of the links with mass (see :func:`link_inertials`)."""

    link_names: tuple[str, ...]
    inertials: dict[str, LinkInertial]


_SUMMARIES: dict[str, UrdfSummary] = {}  # sha256 of the URDF text -> its summary
_MAX_SUMMARIES = 64  # parameter studies build many models: keep the most recent


def _key(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def summarize_urdf(text: str) -> UrdfSummary:
    """Validate URDF text (:func:`load_urdf_checked`) and summarise it; a text already
    validated in this process, or handed over by :func:`remember_summaries`, is not
    parsed again (importing yourdfpy alone takes about a second)."""
    key = _key(text)
    s = _SUMMARIES.get(key)
    if s is None:
        robot = load_urdf_checked(text)
        s = UrdfSummary(tuple(link.name for link in robot.robot.links), link_inertials(robot))
        remember_summaries({key: s})
    return s


def known_summaries() -> dict[str, UrdfSummary]:
    """The summaries of the URDF texts validated in this process (sha256 of the text -> summary)."""
    return dict(_SUMMARIES)


def remember_summaries(summaries: dict[str, UrdfSummary]) -> None:
    """Adopt summaries that another process of the same run validated (the dataset workers
    get the driver's): keyed by the text's sha256, a different text is validated anew."""
    _SUMMARIES.update(summaries)
    while len(_SUMMARIES) > _MAX_SUMMARIES:
        del _SUMMARIES[next(iter(_SUMMARIES))]
