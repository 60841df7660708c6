"""Which reader for a path: ``--robot PATH`` of the CLI.

- ``*.sdf`` (or an ``<sdf>`` root): (e), actuated joints from ``actuated``;
- ``*.xml`` / ``*.mjcf`` with a ``<mujoco>`` root: (d);
- ``*.urdf``: (a) with ``closures`` or a sibling ``<stem>.closures.json``, else (b) with
  a ``robot.yaml`` (or ``<stem>.yaml``) beside it, else (c) if it has ``closing_``
  frames (actuated joints from ``actuated``);
- ``robot.yaml``: (b) with the one URDF beside it; a directory: what it holds, as above.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from urdf.errors import DescriptionError
from urdf.readers.description import RobotDescription

Task = tuple[str, tuple[float, float, float]]


def _one_urdf(directory: Path, why: str) -> Path:
    urdfs = sorted(directory.glob("*.urdf"))
    if len(urdfs) != 1:
        raise DescriptionError(f"{directory}: {why} needs exactly one *.urdf beside it, found "
                               f"{[u.name for u in urdfs]}")
    return urdfs[0]


def _yaml_beside(urdf: Path) -> Path | None:
    for cand in (urdf.with_name("robot.yaml"), urdf.with_suffix(".yaml")):
        if cand.is_file():
            return cand
    return None


def read_robot(path: str | Path, *, closures: str | Path | None = None, actuated: Sequence[str] = (),
               fastened: Sequence[str] = (), task: Task | None = None) -> RobotDescription:
    """The :class:`RobotDescription` of the robot files at ``path``.

    Raises
    ------
    DescriptionError
        One line naming the file, the key and the rule.
    """
    p = Path(path)
    if p.is_dir():
        yamls = [c for c in (p / "robot.yaml",) if c.is_file()]
        jsons = sorted(p.glob("*.closures.json"))
        if yamls or jsons:
            urdf = _one_urdf(p, "a closure file" if jsons else "robot.yaml")
            return read_robot(urdf, closures=closures, actuated=actuated, fastened=fastened, task=task)
        for pattern in ("*.sdf", "*.xml", "*.urdf"):
            found = sorted(p.glob(pattern))
            if len(found) == 1:
                return read_robot(found[0], closures=closures, actuated=actuated, fastened=fastened, task=task)
        raise DescriptionError(f"{p}: directory holds no single robot file (*.urdf with robot.yaml or "
                               "*.closures.json, *.sdf, *.xml)")
    if not p.exists():
        raise DescriptionError(f"{p}: no such file")
    suffix = p.suffix.lower()
    if suffix == ".sdf":
        from urdf.readers.sdf_reader import read_sdf

        return read_sdf(p, actuated, task=task)
    if suffix in (".xml", ".mjcf"):
        from urdf.readers.mjcf import read_mjcf

        return read_mjcf(p, tuple(actuated), task=task)
    if suffix in (".yaml", ".yml"):
        from urdf.readers.gepetto import read_gepetto

        return read_gepetto(_one_urdf(p.parent, p.name), p, task=task)
    if suffix != ".urdf":
        raise DescriptionError(f"{p.name}: suffix {p.suffix!r} is not a robot file (.urdf, .sdf, .xml, .mjcf, "
                               "robot.yaml)")
    from urdf.readers.closures_json import read_urdf_closures, sibling_closures

    if closures is not None or sibling_closures(p).is_file():
        if task is not None:
            raise DescriptionError(f"{p.name}: --task: the closure file states the coordinates "
                                   "(reference_point / coordinate_joints)")
        return _urdf_dampers(read_urdf_closures(p, closures), p.name)
    y = _yaml_beside(p)
    if y is not None:
        from urdf.readers.gepetto import read_gepetto

        return _urdf_dampers(read_gepetto(p, y, task=task), p.name)
    from urdf.readers.onshape import read_onshape

    if not actuated:
        raise DescriptionError(f"{p.name}: no closure file ({sibling_closures(p).name}) and no robot.yaml beside "
                               "it; for an onshape-to-robot URDF name the actuated joints with --actuated J1,J2")
    return _urdf_dampers(read_onshape(p, actuated, fastened, task=task), p.name)


def _urdf_dampers(desc: RobotDescription, source: str) -> RobotDescription:
    """The URDF's ``<dynamics damping>`` as the description's dampers (a URDF-based input)."""
    import dataclasses

    from urdf.readers.passive import urdf_dampers

    found = urdf_dampers(desc.urdf, source)
    return dataclasses.replace(desc, dampers={**found, **desc.dampers}) if found else desc
