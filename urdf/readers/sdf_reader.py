"""Input (e): an SDF whose links may have two parents (Cassie in example-robot-data).

The SDF -> URDF + closures translation is :func:`urdf.sdf.sdf_to_urdf` (strict: a part
the closure file cannot hold is refused, naming it); here only the choices a generic
reader has to make: the root is the link a joint attaches to ``world`` (else the first
link), fixed at its model pose; the actuated joints come from ``--actuated`` (SDF has
no actuators); gravity is SDFormat's default (0, 0, -9.8) m/s^2; joint springs and
dampers are listed (:attr:`RobotDescription.springs`, ``dampers``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from urdf.readers.description import RobotDescription, check_actuated, make_spec
from urdf.readers.urdf_tree import parse_urdf_tree
from urdf.sdf import load_sdf, sdf_to_urdf

SDF_GRAVITY = (0.0, 0.0, -9.8)  # m/s^2, SDFormat's default <world><gravity>


def read_sdf(path: str | Path, actuated: Sequence[str], *, home: dict | None = None,
             task: tuple[str, tuple[float, float, float]] | None = None) -> RobotDescription:
    """Read input (e). Raises :class:`DescriptionError` naming the file and element."""
    path = Path(path)
    model = load_sdf(path)
    world = [j.child for j in model.joints if j.parent == "world"]
    root = world[0] if world else model.links[0].name
    desc = sdf_to_urdf(model, root, strict=True)
    tree = parse_urdf_tree(desc.urdf, path.name + " (translated)")
    act = check_actuated(actuated, path.name, "--actuated")
    for j in act:
        tree.moving_joint(j, f"{path.name}: --actuated")
    spec = make_spec(source=path.name, name=model.name, urdf_name=path.with_suffix(".urdf").name,
                     closures=desc.closures, actuated=act, gravity=SDF_GRAVITY, home=home, task=task)
    dampers = {j.name: j.damping for j in model.joints if j.damping and j.name in desc.tree.tree_joints}
    # urdf.sdf notes that springs and damping are not in its closure file; here they are
    # carried (springs, dampers) and enter the reference as forces of the state
    notes = tuple(n for n in desc.notes if "<dynamics>" not in n[0]) + (
        ("gravity", "SDFormat's default (0, 0, -9.8) m/s^2 (a <world><gravity> is not read; not 9.81)"),)
    return RobotDescription(source=str(path), kind="sdf", urdf=desc.urdf, spec=spec, notes=notes,
                            not_represented=tuple(desc.not_represented), springs=dict(desc.springs),
                            dampers=dampers)
