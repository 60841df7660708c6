"""A URDF as exporters write it -> the URDF of the open tree that :mod:`pinmodel` reads.

Generic for every URDF-based convention (closure JSON, Gepetto's robot.yaml,
onshape-to-robot). What is changed, each said in :attr:`UrdfTree.notes`:

- ``continuous`` joints become ``revolute`` with limits +-1e16 rad (Pinocchio models a
  continuous joint by (cos q, sin q), nq = 2 != nv = 1; the reference needs nq = nv);
- ``revolute`` / ``prismatic`` joints without ``<limit>`` get +-1e16 (URDF requires a
  limit, exporters sometimes leave it out);
- a joint replaced (Gepetto's ``joint_name`` / ``joint_type``) by ``SPHERICAL`` becomes
  three revolute joints ``J`` (x), ``J__ry`` (y), ``J__rz`` (z) about the axes of the
  joint frame, with massless links ``J__ry_link``, ``J__rz_link`` between them (XYZ
  angles: the chain is singular at the middle angle +-pi/2, 90 degrees from the file's
  zero); ``UJOINT_AB`` becomes two revolute joints ``J`` (A) and ``J__rB`` (B);
  ``FIXED`` a fixed joint.

Frames: a URDF has no frames; exporters write them as (massless) links on fixed joints.
A *frame name* of a closure is therefore a link name, or a joint name standing for the
joint's child link (whose frame is the joint frame). Meshes do not enter the dynamics: a
missing mesh file is listed (:attr:`UrdfTree.missing_meshes`), never an error.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from urdf.errors import DescriptionError
from urdf.readers.xmlsafe import parse_xml

UNBOUNDED = 1e16  # rad or m: "no limit"
REPLACEMENTS = ("SPHERICAL", "FIXED", "UJOINT_XY", "UJOINT_YZ", "UJOINT_ZX", "UJOINT_ZY", "UJOINT_XZ",
                "UJOINT_YX")
_AXIS = {"X": "1 0 0", "Y": "0 1 0", "Z": "0 0 1"}


@dataclass
class UrdfTree:
    """A parsed URDF: element tree plus what the readers need to resolve names.

    Attributes
    ----------
    source : file name, for messages.
    root : the ``<robot>`` element (modified in place by :meth:`replace_joint`).
    links : link names, file order.  joints : joint name -> element.
    child_of : joint name -> child link.  parent_joint : link -> joint name.
    notes : (element, what was done) for every change.
    missing_meshes : mesh file names that do not exist beside the file.
    replaced : joint -> (replacement type, tree joints it became).
    """

    source: str
    root: ET.Element
    links: list[str]
    joints: dict[str, ET.Element]
    child_of: dict[str, str]
    parent_joint: dict[str, str]
    notes: list[tuple[str, str]] = field(default_factory=list)
    missing_meshes: list[str] = field(default_factory=list)
    replaced: dict[str, tuple[str, tuple[str, ...]]] = field(default_factory=dict)

    # ---------------------------------------------------------------- names
    def frame_link(self, name: str, where: str) -> str:
        """The link standing for frame ``name`` (a link, or a joint's child link); ``where``
        (file and key, e.g. "robot.yaml: closed_loop[0][1]") starts the error message."""
        if name in self.links:
            return name
        if name in self.joints:
            return self.child_of[name]
        if name in self.replaced:
            return self.child_of[self.replaced[name][1][-1]]
        raise DescriptionError(f"{where}: {name!r} is neither a link nor a joint of {self.source}")

    def moving_joint(self, name: str, where: str) -> str:
        """``name`` if it is a 1-DOF joint of the (rewritten) tree."""
        el = self.joints.get(name)
        if name in self.replaced and self.replaced[name][0] != "FIXED":
            raise DescriptionError(f"{where}: joint {name!r} was replaced by "
                                   f"{self.replaced[name][0]} ({', '.join(self.replaced[name][1])}); "
                                   "name one of those 1-DOF joints")
        if el is None or el.get("type") not in ("revolute", "prismatic"):
            import difflib

            moving = [n for n, j in self.joints.items() if j.get("type") in ("revolute", "prismatic")]
            close = difflib.get_close_matches(name, moving, n=1, cutoff=0.75)  # crank-joint: crank_joint
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise DescriptionError(f"{where}: {name!r} is not a moving joint of {self.source} "
                                   f"(moving joints: {moving}){hint}")
        return name

    def root_link(self) -> str:
        roots = [lk for lk in self.links if lk not in self.parent_joint]
        return roots[0]

    def text(self) -> str:
        return ('<?xml version="1.0"?>\n' + f"<!-- open tree translated by pkm-xval from {self.source} -->\n"
                + ET.tostring(self.root, encoding="unicode") + "\n")

    # ---------------------------------------------------------------- rewriting
    def replace_joint(self, name: str, kind: str, where: str) -> None:
        """Replace joint ``name`` by ``kind`` (one of :data:`REPLACEMENTS`)."""
        kind = str(kind).upper()
        if kind not in REPLACEMENTS:
            raise DescriptionError(f"{where}: joint type {kind!r} must be one of {list(REPLACEMENTS)}")
        el = self.joints.get(name)
        if el is None:
            raise DescriptionError(f"{where}: {name!r} is not a joint of {self.source}")
        if name in self.replaced:
            raise DescriptionError(f"{where}: joint {name!r} is replaced twice")
        for tag in ("axis", "limit", "dynamics", "mimic"):
            for sub in el.findall(tag):
                el.remove(sub)
        if kind == "FIXED":
            el.set("type", "fixed")
            self.replaced[name] = (kind, (name,))
            self.notes.append((f"joint {name!r}", "replaced by a fixed joint"))
            return
        axes = "XYZ" if kind == "SPHERICAL" else kind[-2:]
        child = self.child_of[name]
        names = [name] + [f"{name}__r{a.lower()}" for a in axes[1:]]
        el.set("type", "revolute")
        _set_axis(el, _AXIS[axes[0]])
        prev = name
        for a, jn in zip(axes[1:], names[1:], strict=True):
            mid = f"{jn}_link"
            if mid in self.links or jn in self.joints:
                raise DescriptionError(f"{where}: the names {jn!r}/{mid!r} of the replacement "
                                       "are taken")
            self.joints[prev].find("child").set("link", mid)
            self.child_of[prev] = mid
            self.parent_joint[mid] = prev
            ET.SubElement(self.root, "link", {"name": mid})
            self.links.append(mid)
            j = ET.SubElement(self.root, "joint", {"name": jn, "type": "revolute"})
            ET.SubElement(j, "parent", {"link": mid})
            ET.SubElement(j, "child", {"link": child})
            ET.SubElement(j, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
            _set_axis(j, _AXIS[a])
            self.joints[jn] = j
            self.child_of[jn] = child
            self.parent_joint[child] = jn
            prev = jn
        self.replaced[name] = (kind, tuple(names))
        self.notes.append((f"joint {name!r}", f"replaced by {kind}: revolute joints {names} about the joint frame's "
                           f"{', '.join(axes)} axes, massless links between them"
                           + (" (singular at the middle angle +-pi/2)" if kind == "SPHERICAL" else "")))


def _set_axis(el: ET.Element, xyz: str) -> None:
    for sub in el.findall("axis"):
        el.remove(sub)
    ET.SubElement(el, "axis", {"xyz": xyz})
    lim = el.find("limit")
    if lim is None:
        ET.SubElement(el, "limit", {"lower": repr(-UNBOUNDED), "upper": repr(UNBOUNDED), "effort": repr(UNBOUNDED),
                                    "velocity": repr(UNBOUNDED)})


def parse_urdf_tree(text: str, source: str, directory: Path | None = None) -> UrdfTree:
    """Parse a URDF and normalise it (see the module docstring).

    Raises
    ------
    DescriptionError
        Malformed XML, a root other than ``<robot>``, duplicate or dangling names, a
        floating or planar joint (not a 1-DOF tree joint).
    """
    root = parse_xml(text, source)
    if root.tag != "robot":
        raise DescriptionError(f"{source}: root element <{root.tag}> must be <robot>")
    links = []
    for k, el in enumerate(root.findall("link")):
        name = el.get("name") or ""
        if not name:
            raise DescriptionError(f"{source}: <link> #{k} has no name")
        links.append(name)
    dup = sorted({n for n in links if links.count(n) > 1})
    if dup:
        raise DescriptionError(f"{source}: link names {dup} are not unique")
    tree = UrdfTree(source=source, root=root, links=links, joints={}, child_of={}, parent_joint={})
    for k, el in enumerate(root.findall("joint")):
        name = el.get("name") or ""
        where = f"<joint name={name!r}>" if name else f"<joint> #{k}"
        if not name:
            raise DescriptionError(f"{source}: {where} has no name")
        if name in tree.joints:
            raise DescriptionError(f"{source}: joint name {name!r} is not unique")
        ends = {}
        for tag in ("parent", "child"):
            sub = el.find(tag)
            ends[tag] = sub.get("link", "") if sub is not None else ""
            if ends[tag] not in links:
                raise DescriptionError(f"{source}: {where}/<{tag}>: link {ends[tag]!r} is not a link of the URDF")
        if ends["child"] in tree.parent_joint:
            raise DescriptionError(f"{source}: {where}: link {ends['child']!r} has two parent joints "
                                   f"({tree.parent_joint[ends['child']]!r} and {name!r}); write the loop as a closure")
        typ = el.get("type", "")
        if typ == "continuous":
            el.set("type", "revolute")
            _set_axis(el, (el.find("axis").get("xyz") if el.find("axis") is not None else "1 0 0"))
            el.find("limit").set("lower", repr(-UNBOUNDED))
            el.find("limit").set("upper", repr(UNBOUNDED))
            tree.notes.append((where, "continuous -> revolute with limits +-1e16 rad (the reference needs nq = nv)"))
        elif typ in ("revolute", "prismatic"):
            if el.find("limit") is None:
                _set_axis(el, (el.find("axis").get("xyz") if el.find("axis") is not None else "1 0 0"))
                tree.notes.append((where, "has no <limit>: +-1e16 used"))
        elif typ != "fixed":
            raise DescriptionError(f"{source}: {where}: type {typ!r} is not a 1-DOF tree joint (revolute, continuous, "
                                   "prismatic, fixed)")
        tree.joints[name] = el
        tree.child_of[name] = ends["child"]
        tree.parent_joint[ends["child"]] = name
    roots = [lk for lk in links if lk not in tree.parent_joint]
    if len(roots) != 1:
        raise DescriptionError(f"{source}: the URDF must be one tree; links without a parent joint: {roots}")
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename", "")
        if fn.startswith("package://") or fn.startswith("file://") or directory is None:
            local = None if fn.startswith("package://") else Path(fn.removeprefix("file://"))
        else:
            local = directory / fn
        if local is None or not local.is_file():
            if fn not in tree.missing_meshes:
                tree.missing_meshes.append(fn)
    return tree
