"""Input (c): a URDF exported by onshape-to-robot, loops closed by ``closing_`` frames.

onshape-to-robot writes a mate named ``closing_<name>`` as two frames (massless links on
fixed joints) ``closing_<name>_1`` and ``closing_<name>_2``, one on each side; for a
revolute mate also ``closing_<name>_1_z`` / ``closing_<name>_2_z``, 0.1 m along the
mate's axis. Closures written:

- revolute mate (``_z`` frames present): two point closures (the origins and the ``_z``
  points coincide: 6 rows of rank 5, the hinge);
- fastened mate (named in ``fastened``): a 6D closure of the two frames;
- ball mate (the default without ``_z`` frames): a point closure.

The URDF cannot say whether a mate without ``_z`` frames was fastened or a ball; the
user says it (``--fastened NAME``). The actuated joints come from ``--actuated``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from urdf.errors import DescriptionError
from urdf.readers.description import RobotDescription, check_actuated, make_spec
from urdf.readers.urdf_tree import UrdfTree, parse_urdf_tree
from urdf.readers.xmlsafe import read_text

CLOSING = re.compile(r"^closing_(?P<name>.+?)_(?P<side>[12])(?P<z>_z)?$")


def closing_frames(tree: UrdfTree) -> dict[str, dict[str, str]]:
    """name -> {"1": link, "2": link, "1_z": link, "2_z": link} of the closing frames."""
    out: dict[str, dict[str, str]] = {}
    for name in list(tree.links) + list(tree.joints):
        m = CLOSING.match(name)
        if m:
            key = m["side"] + (m["z"] or "")
            out.setdefault(m["name"], {}).setdefault(key, tree.frame_link(name, f"{tree.source}: closing frame"))
    return out


def read_onshape(urdf_path: str | Path, actuated: Sequence[str], fastened: Sequence[str] = (),
                 task: tuple[str, tuple[float, float, float]] | None = None) -> RobotDescription:
    """Read input (c). Raises :class:`DescriptionError` naming the file and the frame."""
    urdf_path = Path(urdf_path)
    src = urdf_path.name
    tree = parse_urdf_tree(read_text(urdf_path, "URDF"), src, urdf_path.parent)
    frames = closing_frames(tree)
    if not frames:
        raise DescriptionError(f"{src}: no closing_<name>_1 / closing_<name>_2 frames: not an onshape-to-robot "
                               "URDF with loops")
    unknown = sorted(set(fastened) - set(frames))
    if unknown:
        raise DescriptionError(f"{src}: --fastened {unknown}: no such closing mate (mates: {sorted(frames)})")
    closures, notes = [], list(tree.notes)
    for name, f in sorted(frames.items()):
        for need in ("1", "2"):
            if need not in f:
                raise DescriptionError(f"{src}: closing_{name}_{need}: frame missing (its partner is there)")
        if ("1_z" in f) != ("2_z" in f):
            raise DescriptionError(f"{src}: closing_{name}: only one of the _1_z / _2_z frames is there")
        if "1_z" in f:
            if name in fastened:
                raise DescriptionError(f"{src}: --fastened {name}: this mate has _z frames, it is revolute")
            closures.append({"name": name, "type": "point", "link1": f["1"], "link2": f["2"]})
            closures.append({"name": f"{name}_z", "type": "point", "link1": f["1_z"], "link2": f["2_z"]})
            notes.append((f"closing_{name}",
                          "revolute mate: two point closures on its axis (6 rows; rank 5 for a spatial hinge)"))
        elif name in fastened:
            closures.append({"name": name, "type": "6d", "link1": f["1"], "link2": f["2"]})
            notes.append((f"closing_{name}", "fastened mate (--fastened): a 6D closure"))
        else:
            closures.append({"name": name, "type": "point", "link1": f["1"], "link2": f["2"]})
            notes.append((f"closing_{name}", "no _z frames: a ball mate, one point closure (--fastened makes it 6D)"))
    notes += _frames_massless(tree, sorted({link for f in frames.values() for link in f.values()}))
    act = check_actuated(actuated, src, "--actuated")
    for j in act:
        tree.moving_joint(j, f"{src}: --actuated")
    if task is not None:
        tree.frame_link(task[0], f"{src}: --task")
    spec = make_spec(source=src, name=tree.root.get("name", urdf_path.stem), urdf_name=src, closures=closures,
                     actuated=act, task=task)
    notes.append(("gravity", "the URDF has none: (0, 0, -9.81) m/s^2"))
    return RobotDescription(source=str(urdf_path), kind="onshape", urdf=tree.text(), spec=spec, notes=tuple(notes),
                            missing_meshes=tuple(tree.missing_meshes))


#: onshape-to-robot gives each frame link a placeholder inertial (mass 1e-9 kg) that URDF
#: parsers want; up to this mass a closing frame's inertial is that placeholder
FRAME_MASS_MAX = 1e-6  # kg


def _frames_massless(tree: UrdfTree, links: list[str]) -> list[tuple[str, str]]:
    """Remove the placeholder inertials of the closing frames' links (they are frames, not
    bodies: a derivation of the mechanism has no 1e-9 kg point masses at its pins, and with
    them its M_red differs from the reference by 3e-8 relative); the note says so."""
    by_name = {el.get("name"): el for el in tree.root.findall("link")}
    done, masses = [], set()
    for name in links:
        el = by_name.get(name)
        ine = None if el is None else el.find("inertial")
        mass = None if ine is None or ine.find("mass") is None else ine.find("mass").get("value")
        try:
            m = float(mass) if mass is not None else None
        except ValueError:
            m = None
        if ine is not None and m is not None and 0 <= m <= FRAME_MASS_MAX:
            el.remove(ine)
            done.append(name)
            masses.add(f"{m:g}")
    if not done:
        return []
    mass = ", ".join(sorted(masses))
    return [(f"closing frames {', '.join(done)}",
             f"onshape-to-robot's placeholder inertials (mass {mass} kg) removed: frames, massless")]
