"""Input (a): a URDF of the open tree + the project's closure JSON (:mod:`urdf.closure`).

The closure file is ``--closures FILE`` or the sibling ``<stem>.closures.json``. The
URDF is normalised like every URDF input (:mod:`urdf.readers.urdf_tree`); the link and
joint names of the closure file are checked against it here, so that a wrong name is
refused naming the closure file and its key.
"""

from __future__ import annotations

from pathlib import Path

from urdf.closure import load_closure_spec
from urdf.errors import DescriptionError
from urdf.readers.description import RobotDescription
from urdf.readers.urdf_tree import UrdfTree, parse_urdf_tree
from urdf.readers.xmlsafe import read_text


def sibling_closures(urdf_path: str | Path) -> Path:
    """``<stem>.closures.json`` beside the URDF."""
    p = Path(urdf_path)
    return p.with_name(p.stem + ".closures.json")


def check_names(spec, tree: UrdfTree, source: str) -> None:
    """Every link and joint the spec names exists in the tree (message: file, key, rule)."""
    def link(name: str, key: str) -> None:
        if name not in tree.links:
            raise DescriptionError(f"{source}: {key} = {name!r} is not a link of {tree.source}")

    def joint(name: str, key: str) -> None:
        tree.moving_joint(name, f"{source}: {key}")

    for k, c in enumerate(spec.closures):
        link(c.link1, f"closures[{k}].link1")
        link(c.link2, f"closures[{k}].link2")
    for k, j in enumerate(spec.actuated_joints):
        joint(j, f"actuated_joints[{k}]")
    for k, j in enumerate(spec.coordinate_joints):
        joint(j, f"coordinate_joints[{k}]")
    if spec.reference_link:
        link(spec.reference_link, "reference_point.link")
    for j in spec.home:
        joint(j, f"home[{j!r}]")
    for j in spec.armature:
        joint(j, f"armature[{j!r}]")
    for j in spec.springs:
        joint(j, f"springs[{j!r}]")


def read_urdf_closures(urdf_path: str | Path, closures_path: str | Path | None = None) -> RobotDescription:
    """Read input (a). Raises :class:`DescriptionError` naming the file and key."""
    urdf_path = Path(urdf_path)
    cpath = Path(closures_path) if closures_path is not None else sibling_closures(urdf_path)
    tree = parse_urdf_tree(read_text(urdf_path, "URDF"), urdf_path.name, urdf_path.parent)
    try:
        spec = load_closure_spec(cpath)
    except DescriptionError as exc:
        msg = str(exc)
        raise DescriptionError(msg if cpath.name in msg else f"{cpath.name}: {msg}") from exc
    check_names(spec, tree, cpath.name)
    return RobotDescription(source=str(urdf_path), kind="urdf+closures", urdf=tree.text(), spec=spec,
                            notes=tuple(tree.notes), missing_meshes=tuple(tree.missing_meshes),
                            springs=dict(spec.springs))
