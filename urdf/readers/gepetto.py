"""Input (b): a URDF + Gepetto-style ``robot.yaml`` (example-parallel-robots /
toolbox-parallel-robots convention).

Keys read (lists, same length where paired):

- ``closed_loop: [[A, B], ...]``: pairs of URDF frame names (links; or joints, standing
  for their child links), e.g. ``closedloop1_A`` / ``closedloop1_B``; the two frames
  coincide: position and orientation for ``6d``, position for ``3d``;
- ``type: ['6d' | '3d', ...]`` (case ignored), one per pair;
- ``name_mot: [...]``: the actuated joints, in actuator order;
- ``joint_name: [...]`` / ``joint_type: [...]``: URDF joints replaced by ``SPHERICAL``,
  ``FIXED`` or ``UJOINT_XY|YZ|ZX|ZY`` (:meth:`urdf.readers.urdf_tree.UrdfTree.replace_joint`).

Any other key is listed as not represented. A planar loop closed in 6D gives 6 rows of
rank 3: the reference picks the independent rows (:mod:`pinmodel.redundancy`).
"""

from __future__ import annotations

import difflib
from pathlib import Path

from urdf.errors import DescriptionError
from urdf.readers.description import RobotDescription, check_actuated, make_spec
from urdf.readers.urdf_tree import parse_urdf_tree
from urdf.readers.xmlsafe import load_yaml, read_text

KNOWN_KEYS = ("closed_loop", "type", "name_mot", "joint_name", "joint_type")
TYPES = {"6d": "6d", "3d": "point"}


def _list(data: dict, key: str, source: str, required: bool = True) -> list:
    v = data.get(key)
    if v is None and not required:
        return []
    if key not in data:  # a misspelt key is the usual cause: name it
        others = [str(k) for k in data if k not in KNOWN_KEYS]
        close = difflib.get_close_matches(key, others, n=1, cutoff=0.6)
        raise DescriptionError(f"{source}: key {key!r} missing" + (
            f"; {close[0]!r} is not a key of this convention (did you mean {key!r}?)" if close else
            f"; the keys of this convention are {', '.join(KNOWN_KEYS)}"))
    if not isinstance(v, list) or (required and not v):
        raise DescriptionError(f"{source}: {key} = {v!r} must be a non-empty list")
    for k, x in enumerate(v):
        if key != "closed_loop" and not isinstance(x, str):
            raise DescriptionError(f"{source}: {key}[{k}] = {x!r} must be a string")
    return v


def read_gepetto(urdf_path: str | Path, yaml_path: str | Path,
                 task: tuple[str, tuple[float, float, float]] | None = None) -> RobotDescription:
    """Read input (b). Raises :class:`DescriptionError` naming the file and key."""
    urdf_path, yaml_path = Path(urdf_path), Path(yaml_path)
    src = yaml_path.name
    data = load_yaml(yaml_path, "robot.yaml")
    if not isinstance(data, dict):
        raise DescriptionError(f"{src}: top level must be a mapping of keys {list(KNOWN_KEYS)}, "
                               f"got {type(data).__name__}")
    tree = parse_urdf_tree(read_text(urdf_path, "URDF"), urdf_path.name, urdf_path.parent)
    names = _list(data, "joint_name", src, required=False)
    kinds = _list(data, "joint_type", src, required=False)
    if len(names) != len(kinds):
        raise DescriptionError(f"{src}: joint_name has {len(names)} entries and joint_type {len(kinds)}; "
                               "they must pair up")
    for k, (jn, kind) in enumerate(zip(names, kinds, strict=True)):
        tree.replace_joint(jn, kind, f"{src}: joint_type[{k}] for joint_name[{k}] = {jn!r}")
    pairs = _list(data, "closed_loop", src)
    types = _list(data, "type", src)
    if len(types) != len(pairs):
        raise DescriptionError(f"{src}: type has {len(types)} entries for {len(pairs)} closed_loop pairs; "
                               "one type per pair")
    closures = []
    for k, (pair, typ) in enumerate(zip(pairs, types, strict=True)):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(x, str) and x for x in pair)):
            raise DescriptionError(f"{src}: closed_loop[{k}] = {pair!r} must be a pair of frame names [A, B]")
        if typ.lower() not in TYPES:
            raise DescriptionError(f"{src}: type[{k}] = {typ!r} is not a closure type ('6d' or '3d')")
        a, b = (tree.frame_link(x, f"{src}: closed_loop[{k}][{i}]") for i, x in enumerate(pair))
        if a == b:
            raise DescriptionError(f"{src}: closed_loop[{k}] = {pair!r}: both frames are on link {a!r}")
        closures.append({"name": f"{pair[0]}__{pair[1]}", "type": TYPES[typ.lower()], "link1": a, "link2": b})
    act = check_actuated(_list(data, "name_mot", src), src, "name_mot")
    for k, j in enumerate(act):
        tree.moving_joint(j, f"{src}: name_mot[{k}]")
    if task is not None:
        tree.frame_link(task[0], f"{src}: --task")
    spec = make_spec(source=src, name=tree.root.get("name", urdf_path.stem), urdf_name=urdf_path.name,
                     closures=closures, actuated=act, task=task)
    dropped = tuple((f"{src}: {key}", "not part of the convention this reader knows; ignored")
                    for key in data if key not in KNOWN_KEYS)
    notes = tuple(tree.notes) + (("gravity", "robot.yaml has none: (0, 0, -9.81) m/s^2"),)
    return RobotDescription(source=str(urdf_path), kind="gepetto", urdf=tree.text(), spec=spec, notes=notes,
                            not_represented=dropped, missing_meshes=tuple(tree.missing_meshes),
                            replaced=dict(tree.replaced))
