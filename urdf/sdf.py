"""SDF (SDFormat 1.4-1.7) -> URDF of a spanning tree + loop-closure entries.

No Pinocchio here: defusedxml reads the file, numpy does the
frame algebra. Only kinematics and inertia are read (``<visual>``, ``<collision>``,
``<plugin>``, ``<sensor>`` are ignored).

Pose semantics (SDFormat 1.4-1.6, and 1.7+ without ``relative_to``):

- a link's ``<pose>`` is X_ML, the link frame in the *model* frame M;
- a joint's ``<pose>`` is X_CJ, the joint frame J in its *child* link's frame;
- ``<axis><xyz>`` is expressed in the joint frame J, or in the model frame M when
  ``<use_parent_model_frame>`` is true (1.4-1.6) or ``expressed_in="__model__"`` (1.7+);
- at zero joint coordinates every link sits at its ``<pose>``; a revolute joint q
  rotates the child about the axis through J's origin by q (right hand), a prismatic
  one translates it by q along the axis;
- ``<pose>`` text is ``x y z roll pitch yaw``, R = Rz(yaw) Ry(pitch) Rx(roll) (as URDF).

Tree: breadth-first from the root link over parent -> child joints, in file order;
the first joint to reach a link is its tree joint, every later one is a loop joint
(it closes a kinematic loop). The root is fixed to the world at its model pose.

URDF written: a ``world`` link (= the SDF model frame), a fixed joint to the root,
then per tree joint a URDF joint whose frame is the SDF joint frame J. A URDF child
frame must be its joint frame, so a joint with a non-identity X_CJ gets a massless
link ``<joint>__frame`` at J and a fixed joint X_CJ^-1 to the SDF child: every URDF
link named after an SDF link then has exactly that link's frame (and its inertial).

Loop joints become closures (schema of :mod:`urdf.closure`): ``ball`` -> point
closure (3 rows) at J's origin, ``fixed`` -> 6D closure of J seen from both links.
A revolute or prismatic loop joint would need the 5 rows of a 6D closure that keep
the motion about/along its axis free; the closure file selects rows in *world* axes
only, so such a joint is not representable (listed in
:attr:`SdfDescription.not_represented` or raised). So are ``gearbox``, ``revolute2``,
``universal`` and ``screw`` joints, nested models, ``<frame>`` elements, joint
springs (``spring_stiffness``) and damping (no field for them in URDF/closure file
that pinmodel reads).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from urdf.errors import DescriptionError
from urdf.files import MAX_DESCRIPTION_BYTES, read_text_file
from urdf.readers.xmlsafe import parse_xml
from urdf.writing import num, vec

SUPPORTED_TREE_TYPES = ("revolute", "prismatic", "fixed", "continuous")
SUPPORTED_LOOP_TYPES = ("ball", "fixed")
KNOWN_TYPES = ("revolute", "prismatic", "fixed", "continuous", "ball", "gearbox", "revolute2", "universal",
               "screw")
PLANAR_TOL = 1e-6  # rad: axes this parallel make a loop planar (files round angles to ~1e-5 rad)
SDF_UNBOUNDED = 1e16  # SDFormat's default joint limit ("no limit"), rad or m
SUPPORTED_VERSIONS = ("1.4", "1.5", "1.6", "1.7", "1.8", "1.9", "1.10", "1.11", "1.12")


# ----------------------------------------------------------------------------- frame algebra
def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (SDF and URDF convention)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll), pitch in [-pi/2, pi/2].

    Near pitch = +-pi/2 roll and yaw are ill-determined separately (1/cos(pitch));
    roll is therefore solved from Ry(pitch)^T Rz(yaw)^T R after pitch and yaw, so
    that the three angles reproduce R to rounding even there.
    """
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    yaw = math.atan2(R[1, 0], R[0, 0]) if math.hypot(R[0, 0], R[1, 0]) > 0 else 0.0
    M = rpy_matrix(0.0, pitch, yaw).T @ R
    roll = math.atan2(M[2, 1], M[1, 1])
    return roll, pitch, yaw


def pose_matrix(xyz, rpy) -> np.ndarray:
    """4x4 homogeneous transform of a pose (translation xyz, m; angles rpy, rad)."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def inv(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


# ----------------------------------------------------------------------------- parsed model
@dataclass(frozen=True)
class SdfInertial:
    """Mass (kg), inertial frame X_LI in the link frame, inertia (kg*m^2) about the
    centroid in the inertial frame."""

    mass: float
    pose: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class SdfLink:
    """One ``<link>``: its frame in the model frame (X_ML, 4x4) and its inertial."""

    name: str
    pose: np.ndarray
    inertial: SdfInertial | None


@dataclass(frozen=True)
class SdfJoint:
    """One ``<joint>``.

    Attributes
    ----------
    pose : (4, 4) X_CJ, joint frame in the child link frame.
    axis : (3,) unit axis in the joint frame J (zeros for fixed/ball joints).
    lower, upper : position limits (rad or m); SDF's +-1e16 when absent.
    effort, velocity : SDF limits, -1 when absent (no limit).
    damping, spring_stiffness, spring_reference : ``<dynamics>`` values (N*m*s/rad, N*m/rad, rad).
    extra : names of child elements this reader does not interpret (e.g. gearbox_ratio).
    """

    name: str
    type: str
    parent: str
    child: str
    pose: np.ndarray
    axis: np.ndarray
    lower: float = -SDF_UNBOUNDED
    upper: float = SDF_UNBOUNDED
    effort: float = -1.0
    velocity: float = -1.0
    damping: float = 0.0
    spring_stiffness: float = 0.0
    spring_reference: float = 0.0
    extra: tuple[str, ...] = ()


@dataclass(frozen=True)
class SdfModel:
    """A parsed SDF model: links and joints in file order, frames resolved."""

    name: str
    version: str
    source: str
    links: tuple[SdfLink, ...]
    joints: tuple[SdfJoint, ...]

    def link(self, name: str) -> SdfLink:
        for link in self.links:
            if link.name == name:
                return link
        raise DescriptionError(f"{self.source}: no link {name!r} (links: {[lk.name for lk in self.links]})")

    def joint(self, name: str) -> SdfJoint:
        for j in self.joints:
            if j.name == name:
                return j
        raise DescriptionError(f"{self.source}: no joint {name!r}")

    def joint_frame(self, joint: str | SdfJoint) -> np.ndarray:
        """X_MJ: the joint frame in the model frame at zero joint coordinates."""
        j = self.joint(joint) if isinstance(joint, str) else joint
        return self._pose_of(j.child) @ j.pose

    def joint_axis_model(self, joint: str | SdfJoint) -> np.ndarray:
        """The joint axis in the model frame, at zero joint coordinates."""
        j = self.joint(joint) if isinstance(joint, str) else joint
        return self.joint_frame(j)[:3, :3] @ j.axis

    def _pose_of(self, link: str) -> np.ndarray:
        if link == "world":
            return np.eye(4)
        return self.link(link).pose


# ----------------------------------------------------------------------------- XML reading
def _err(source: str, where: str, msg: str) -> DescriptionError:
    return DescriptionError(f"{source}: {where}: {msg}")


def _floats(text: str | None, n: int, source: str, where: str) -> list[float]:
    parts = (text or "").split()
    if len(parts) != n:
        raise _err(source, where, f"{text!r} must be {n} numbers")
    try:
        vals = [float(p) for p in parts]
    except ValueError as exc:
        raise _err(source, where, f"{text!r} must be numeric") from exc
    if not all(math.isfinite(v) for v in vals):
        raise _err(source, where, f"{text!r} must be finite")
    return vals


def _scalar(el: ET.Element, tag: str, default: float, source: str, where: str) -> float:
    sub = el.find(tag)
    if sub is None:
        return default
    return _floats(sub.text, 1, source, f"{where}/<{tag}>")[0]


def _bool(text: str | None, source: str, where: str) -> bool:
    t = (text or "").strip().lower()
    if t in ("1", "true"):
        return True
    if t in ("0", "false"):
        return False
    raise _err(source, where, f"{text!r} must be 0, 1, true or false")


def _pose(el: ET.Element, source: str, where: str, allowed_relative: tuple[str, ...]) -> tuple[np.ndarray, str]:
    """(X, relative_to) of an element's ``<pose>`` child; identity if absent."""
    p = el.find("pose")
    if p is None:
        return np.eye(4), ""
    w = f"{where}/<pose>"
    frame = p.get("frame", "")
    if frame:
        raise _err(source, w, f"frame={frame!r}: poses relative to named frames are not supported "
                              "(only the default frame)")
    rel = p.get("relative_to", "")
    if rel and rel not in allowed_relative:
        raise _err(source, w, f"relative_to={rel!r}: supported are {list(allowed_relative)} (or none)")
    if p.get("rotation_format", "euler_rpy") != "euler_rpy" or p.get("degrees", "false") not in ("false", "0"):
        raise _err(source, w, "only rotation_format='euler_rpy' in radians is supported")
    v = _floats(p.text, 6, source, w)
    return pose_matrix(v[:3], v[3:]), rel


def _inertial(el: ET.Element, source: str, where: str) -> SdfInertial | None:
    ine = el.find("inertial")
    if ine is None:
        return None
    w = f"{where}/<inertial>"
    X, _ = _pose(ine, source, w, ())
    mass = _scalar(ine, "mass", 1.0, source, w)
    if not mass > 0:
        raise _err(source, f"{w}/<mass>", f"{mass!r} must be > 0 kg")
    i = ine.find("inertia")
    vals = {k: 0.0 for k in ("ixy", "ixz", "iyz")} | {k: 1.0 for k in ("ixx", "iyy", "izz")}  # SDF defaults
    if i is not None:
        for k in vals:
            vals[k] = _scalar(i, k, vals[k], source, f"{w}/<inertia>")
    I = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]],
                  [vals["ixy"], vals["iyy"], vals["iyz"]],
                  [vals["ixz"], vals["iyz"], vals["izz"]]])
    ev = np.linalg.eigvalsh(I)
    if ev[0] < 0:
        raise _err(source, f"{w}/<inertia>", f"principal moments {ev.tolist()} kg*m^2 must be >= 0")
    return SdfInertial(mass=mass, pose=X, inertia=I)


def _axis(j: ET.Element, typ: str, child_pose: np.ndarray, X_CJ: np.ndarray, links: dict, source: str,
          where: str, version: tuple[int, int]) -> tuple[np.ndarray, dict]:
    ax = j.find("axis")
    lim: dict = {}
    if typ in ("fixed", "ball"):
        return np.zeros(3), lim
    if ax is None:
        if typ in ("revolute", "prismatic", "continuous", "screw", "gearbox"):
            raise _err(source, where, f"{typ} joint has no <axis>")
        return np.zeros(3), lim
    w = f"{where}/<axis>"
    xyz_el = ax.find("xyz")
    xyz = np.array(_floats(xyz_el.text if xyz_el is not None else "0 0 1", 3, source, f"{w}/<xyz>"))
    n = float(np.linalg.norm(xyz))
    if not n > 1e-12:
        raise _err(source, f"{w}/<xyz>", f"{xyz.tolist()} is not a direction (zero length)")
    xyz = xyz / n
    X_MJ = child_pose @ X_CJ
    upm_el = ax.find("use_parent_model_frame")
    expressed = xyz_el.get("expressed_in", "") if xyz_el is not None else ""
    if upm_el is not None and version >= (1, 7):
        raise _err(source, f"{w}/<use_parent_model_frame>", "was removed in SDFormat 1.7 (use expressed_in)")
    if upm_el is not None and _bool(upm_el.text, source, f"{w}/<use_parent_model_frame>"):
        expressed = "__model__"
    if expressed == "__model__":
        xyz = X_MJ[:3, :3].T @ xyz
    elif expressed:
        if expressed not in links:
            raise _err(source, f"{w}/<xyz>", f"expressed_in={expressed!r} is neither '__model__' nor a link")
        xyz = X_MJ[:3, :3].T @ links[expressed][:3, :3] @ xyz
    le = ax.find("limit")
    if le is not None:
        lim["lower"] = _scalar(le, "lower", -SDF_UNBOUNDED, source, f"{w}/<limit>")
        lim["upper"] = _scalar(le, "upper", SDF_UNBOUNDED, source, f"{w}/<limit>")
        lim["effort"] = _scalar(le, "effort", -1.0, source, f"{w}/<limit>")
        lim["velocity"] = _scalar(le, "velocity", -1.0, source, f"{w}/<limit>")
        if lim["lower"] > lim["upper"]:
            raise _err(source, f"{w}/<limit>", f"lower = {lim['lower']} > upper = {lim['upper']}")
    dyn = ax.find("dynamics")
    if dyn is not None:
        lim["damping"] = _scalar(dyn, "damping", 0.0, source, f"{w}/<dynamics>")
        lim["spring_stiffness"] = _scalar(dyn, "spring_stiffness", 0.0, source, f"{w}/<dynamics>")
        lim["spring_reference"] = _scalar(dyn, "spring_reference", 0.0, source, f"{w}/<dynamics>")
    return xyz, lim


def _version(text: str, source: str) -> tuple[int, int]:
    if text not in SUPPORTED_VERSIONS:
        raise _err(source, "<sdf version>", f"{text!r} is not a supported SDFormat version {list(SUPPORTED_VERSIONS)}")
    major, minor = text.split(".")
    return int(major), int(minor)


def parse_sdf(text: str, source: str = "<string>", model: str | None = None) -> SdfModel:
    """Parse SDF text into an :class:`SdfModel` (frames resolved to the model frame).

    Parameters
    ----------
    text : the XML text.
    source : file name used in error messages.
    model : name of the ``<model>`` to read when the file holds several.

    Raises
    ------
    DescriptionError
        Malformed XML, a missing or non-numeric value, an unknown joint type, a
        dangling parent/child, duplicate names; the message names the element and value.
    """
    root = parse_xml(text, source)  # defusedxml: files from strangers, no entity expansion
    if root.tag != "sdf":
        raise _err(source, "root element", f"<{root.tag}> must be <sdf>")
    version = root.get("version", "")
    ver = _version(version, source)
    models = root.findall("model")
    if model is not None:
        models = [m for m in models if m.get("name") == model]
    if len(models) != 1:
        names = [m.get("name") for m in root.findall("model")]
        raise _err(source, "<sdf>", f"holds models {names}; exactly one must be chosen (model={model!r})")
    m = models[0]
    mname = m.get("name", "")
    for tag in ("model", "include", "frame"):
        if m.find(tag) is not None:
            raise _err(source, f"<model name={mname!r}>", f"<{tag}> elements are not supported")
    if m.find("pose") is not None:
        _pose(m, source, f"<model name={mname!r}>", ())  # validated; links are in the model frame anyway

    link_els = m.findall("link")
    if not link_els:
        raise _err(source, f"<model name={mname!r}>", "has no <link>")
    names = []
    for k, el in enumerate(link_els):
        name = el.get("name", "")
        if not name:
            raise _err(source, f"<link> #{k}", "has no name")
        if name in ("world", "__model__"):
            raise _err(source, f"<link name={name!r}>", "name is reserved by SDFormat")
        names.append(name)
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise _err(source, f"<model name={mname!r}>", f"link names {dup} are not unique")

    # link poses: relative to the model frame, or (1.7+) to another link
    raw = {}
    for el, name in zip(link_els, names, strict=True):
        raw[name] = _pose(el, source, f"<link name={name!r}>", tuple(["__model__"] + names))
    resolved: dict[str, np.ndarray] = {}

    def resolve(name: str, chain: tuple[str, ...] = ()) -> np.ndarray:
        if name in resolved:
            return resolved[name]
        if name in chain:
            raise _err(source, f"<link name={name!r}>/<pose>", f"relative_to cycle {list(chain) + [name]}")
        X, rel = raw[name]
        out = X if rel in ("", "__model__") else resolve(rel, chain + (name,)) @ X
        resolved[name] = out
        return out

    links = []
    for el, name in zip(link_els, names, strict=True):
        links.append(SdfLink(name=name, pose=resolve(name), inertial=_inertial(el, source, f"<link name={name!r}>")))
    poses = {lk.name: lk.pose for lk in links}

    joints = []
    jnames = []
    for k, el in enumerate(m.findall("joint")):
        name = el.get("name", "")
        where = f"<joint name={name!r}>"
        if not name:
            raise _err(source, f"<joint> #{k}", "has no name")
        typ = el.get("type", "")
        if typ not in KNOWN_TYPES:
            raise _err(source, where, f"type={typ!r} is not an SDFormat joint type {list(KNOWN_TYPES)}")
        ends = {}
        for tag in ("parent", "child"):
            sub = el.find(tag)
            val = (sub.text or "").strip() if sub is not None else ""
            if not val:
                raise _err(source, where, f"has no <{tag}>")
            if val not in poses and not (tag == "parent" and val == "world"):
                raise _err(source, f"{where}/<{tag}>", f"{val!r} is not a link of the model")
            ends[tag] = val
        if ends["parent"] == ends["child"]:
            raise _err(source, where, f"parent and child are both {ends['child']!r}")
        X_CJ, rel = _pose(el, source, where, (ends["child"], "__model__") + tuple(names))
        if rel == "__model__":
            X_CJ = inv(poses[ends["child"]]) @ X_CJ
        elif rel and rel != ends["child"]:
            X_CJ = inv(poses[ends["child"]]) @ poses[rel] @ X_CJ
        axis, lim = _axis(el, typ, poses[ends["child"]], X_CJ, poses, source, where, ver)
        known = {"parent", "child", "pose", "axis", "physics", "sensor"}
        extra = tuple(sorted({c.tag for c in el} - known))
        joints.append(SdfJoint(name=name, type=typ, parent=ends["parent"], child=ends["child"], pose=X_CJ,
                               axis=axis, extra=extra, **lim))
        jnames.append(name)
    if len(set(jnames)) != len(jnames):
        dup = sorted({n for n in jnames if jnames.count(n) > 1})
        raise _err(source, f"<model name={mname!r}>", f"joint names {dup} are not unique")
    return SdfModel(name=mname, version=version, source=source, links=tuple(links), joints=tuple(joints))


def load_sdf(path: str | Path, model: str | None = None) -> SdfModel:
    """Read and parse an SDF file (:class:`DescriptionError` if unreadable or malformed)."""
    path = Path(path)
    text = read_text_file(path, f"SDF file {str(path)!r}", DescriptionError, MAX_DESCRIPTION_BYTES,
                          hint="give an SDF file")
    return parse_sdf(text, source=path.name, model=model)


# ----------------------------------------------------------------------------- tree and loops
@dataclass(frozen=True)
class SpanningTree:
    """Tree joints (breadth-first order from ``root``), loop joints and joints dropped
    because the root is fixed (joints from ``world`` to the root), all by name."""

    root: str
    tree_joints: tuple[str, ...]
    loop_joints: tuple[str, ...]
    root_joints: tuple[str, ...] = ()


def spanning_tree(model: SdfModel, root: str) -> SpanningTree:
    """Breadth-first spanning tree from ``root`` over parent -> child joints.

    Raises
    ------
    DescriptionError
        If ``root`` is not a link, a link is unreachable from it, or a joint from
        ``world`` goes to any link but the root.
    """
    model.link(root)
    by_parent: dict[str, list[SdfJoint]] = {}
    root_joints = []
    for j in model.joints:
        if j.parent == "world":
            if j.child != root:
                raise DescriptionError(
                    f"{model.source}: <joint name={j.name!r}>: attaches {j.child!r} to the world; only the "
                    f"root {root!r} may be (it is fixed)")
            root_joints.append(j.name)
            continue
        by_parent.setdefault(j.parent, []).append(j)
    reached = {root}
    tree, loops = [], []
    queue = deque([root])
    while queue:
        link = queue.popleft()
        for j in by_parent.get(link, []):
            if j.child in reached:
                loops.append(j.name)
            else:
                reached.add(j.child)
                tree.append(j.name)
                queue.append(j.child)
    missing = [lk.name for lk in model.links if lk.name not in reached]
    if missing:
        raise DescriptionError(
            f"{model.source}: links {missing} cannot be reached from the root {root!r} along parent -> child joints")
    # a joint whose parent was never reached cannot exist (every link is reached), so
    # every non-world joint is tree or loop
    return SpanningTree(root=root, tree_joints=tuple(tree), loop_joints=tuple(loops),
                        root_joints=tuple(root_joints))


# ----------------------------------------------------------------------------- URDF + closures
def _origin(T: np.ndarray) -> str:
    return f'<origin xyz="{vec(T[:3, 3])}" rpy="{vec(matrix_rpy(T[:3, :3]))}"/>'


def _urdf_link(link: SdfLink) -> str:
    ine = link.inertial
    if ine is None:
        return f'  <link name="{link.name}"/>\n'
    i = ine.inertia
    return (f'  <link name="{link.name}">\n    <inertial>\n      {_origin(ine.pose)}\n'
            f'      <mass value="{num(ine.mass)}"/>\n'
            f'      <inertia ixx="{num(i[0, 0])}" ixy="{num(i[0, 1])}" ixz="{num(i[0, 2])}" '
            f'iyy="{num(i[1, 1])}" iyz="{num(i[1, 2])}" izz="{num(i[2, 2])}"/>\n'
            "    </inertial>\n  </link>\n")


def _urdf_joint(name, typ, parent, child, T, axis=None, limit=None) -> str:
    s = (f'  <joint name="{name}" type="{typ}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
         f"    {_origin(T)}\n")
    if axis is not None:
        s += f'    <axis xyz="{vec(axis)}"/>\n'
    if limit is not None:
        s += (f'    <limit lower="{num(limit[0])}" upper="{num(limit[1])}" effort="{num(limit[2])}" '
              f'velocity="{num(limit[3])}"/>\n')
    return s + "  </joint>\n"


def joint_frame_link(joint: str) -> str:
    """Name of the massless URDF link placed at the SDF joint frame of ``joint`` when
    that frame differs from the child link frame."""
    return f"{joint}__frame"


@dataclass(frozen=True)
class SdfDescription:
    """The spanning-tree URDF and loop closures of an SDF model.

    Attributes
    ----------
    urdf : URDF text; link ``world`` is the SDF model frame, every SDF link keeps its
        frame and name, tree joints keep their names and coordinates.
    closures : closure entries (dicts of the closure-file schema, :mod:`urdf.closure`),
        one per represented loop joint, named after it; link1 = the SDF child.
    tree : the spanning tree.
    not_represented : (element, reason) for every part of the SDF left out
        (only when built with ``strict=False``; with ``strict=True`` they raise).
    notes : (element, what) for what is kept or left out on purpose: the joint
        from ``world`` to the fixed root, damping and springs (not part of the
        reference dynamics), redundant rows of planar loops, inertias that violate
        the triangle inequality (kept as given).
    springs : joint -> (stiffness N*m/rad or N/m, reference) of tree joints with a
        spring, which neither URDF nor the closure file can hold.
    planar_loops : loop joint -> (normal at zero (3,), dropped world row) for ball
        joints closing a planar loop.
    """

    urdf: str
    closures: tuple[dict, ...]
    tree: SpanningTree
    not_represented: tuple[tuple[str, str], ...] = ()
    notes: tuple[tuple[str, str], ...] = ()
    springs: dict = field(default_factory=dict)
    planar_loops: dict = field(default_factory=dict)


def _tree_limit(j: SdfJoint) -> tuple[float, float, float, float]:
    effort = j.effort if j.effort >= 0 else SDF_UNBOUNDED
    vel = j.velocity if j.velocity >= 0 else SDF_UNBOUNDED
    return (j.lower, j.upper, effort, vel)


def sdf_to_urdf(model: SdfModel, root: str, *, strict: bool = True) -> SdfDescription:
    """URDF of the spanning tree from ``root`` (fixed at its model pose) + closures.

    Parameters
    ----------
    model : a parsed SDF model.
    root : the link fixed to the world (a floating base is *not* modelled).
    strict : raise on the first part that cannot be represented (default); with
        False, leave it out and list it in ``not_represented``.

    Raises
    ------
    DescriptionError
        A tree joint of a type URDF lacks (ball, gearbox, ...), a loop joint other
        than ball/fixed, a joint type that couples coordinates (gearbox), or any
        of the errors of :func:`spanning_tree`.
    """
    tree = spanning_tree(model, root)
    dropped: list[tuple[str, str]] = []
    notes: list[tuple[str, str]] = []

    def refuse(element: str, reason: str) -> None:
        if strict:
            raise DescriptionError(f"{model.source}: {element}: {reason}")
        dropped.append((element, reason))

    for name in tree.root_joints:
        j = model.joint(name)
        notes.append((f"<joint name={name!r}> ({j.type}, world -> {root})",
                      f"the root {root!r} is fixed to the world at its model pose; this joint's freedom is "
                      "not modelled"))

    links = {lk.name: lk for lk in model.links}
    for lk in model.links:
        if lk.inertial is not None:
            ev = np.linalg.eigvalsh(lk.inertial.inertia)
            if ev[2] > (ev[0] + ev[1]) * (1 + 1e-12):
                notes.append((f"<link name={lk.name!r}>/<inertial>/<inertia>",
                              f"principal moments {ev.tolist()} kg*m^2 violate the triangle inequality (no rigid "
                              "body has this tensor); kept as given"))
    out = ['<?xml version="1.0"?>\n',
           f"<!-- spanning tree of SDF model {model.name!r} ({model.source}, SDFormat {model.version}); "
           f"root {root!r} fixed; generated by urdf.sdf -->\n",
           f'<robot name="{model.name}">\n', '  <link name="world"/>\n',
           _urdf_joint(f"{root}__fixed", "fixed", "world", root, links[root].pose), _urdf_link(links[root])]
    springs = {}
    for name in tree.tree_joints:
        j = model.joint(name)
        X_MP = links[j.parent].pose
        X_MC = links[j.child].pose
        X_PJ = inv(X_MP) @ X_MC @ j.pose
        has_frame = not np.allclose(j.pose, np.eye(4), rtol=0, atol=0)
        target = joint_frame_link(name) if has_frame else j.child
        if j.type in ("revolute", "continuous", "prismatic"):
            typ = "prismatic" if j.type == "prismatic" else "revolute"
            out.append(_urdf_joint(name, typ, j.parent, target, X_PJ, axis=j.axis, limit=_tree_limit(j)))
            if j.spring_stiffness:
                springs[name] = (j.spring_stiffness, j.spring_reference)
        elif j.type == "fixed":
            out.append(_urdf_joint(name, "fixed", j.parent, target, X_PJ))
        else:
            # a tree joint URDF has no type for: the child hangs rigidly so the rest
            # of the tree stays usable when strict=False
            refuse(f"<joint name={name!r}> ({j.type}, tree)",
                   f"tree joints must be one of {list(SUPPORTED_TREE_TYPES)}; a {j.type} joint has no URDF type "
                   "(the project's trees have 1-DOF joints only)")
            out.append(_urdf_joint(name, "fixed", j.parent, target, X_PJ))
        if has_frame:
            out.append(f'  <link name="{target}"/>\n')
            out.append(_urdf_joint(f"{name}__to_child", "fixed", target, j.child, inv(j.pose)))
        out.append(_urdf_link(links[j.child]))
        if j.extra:
            refuse(f"<joint name={name!r}>", f"elements {list(j.extra)} are not interpreted")
        if j.damping:
            notes.append((f"<joint name={name!r}>/<dynamics>/<damping>",
                          f"{j.damping} (viscous damping) is not part of the reference dynamics"))
    out.append("</robot>\n")
    for name, (k, ref) in springs.items():
        notes.append((f"<joint name={name!r}>/<dynamics>/<spring_stiffness>",
                      f"{k} (reference {ref}): URDF and the closure file have no joint springs; the spring's "
                      "generalised force is what inverse dynamics returns at this joint"))

    closures = []
    planar = {}
    for name in tree.loop_joints:
        j = model.joint(name)
        X_MJ = model.joint_frame(j)
        X_child = j.pose  # joint frame in the child link
        X_parent = inv(links[j.parent].pose) @ X_MJ  # the same frame in the parent link at zero coordinates
        hinge_normal = None
        if j.type in ("revolute", "continuous"):
            normal = planar_loop_normal(model, tree, name)
            axis = model.joint_axis_model(j)
            if normal is not None and math.asin(min(1.0, float(np.linalg.norm(
                    np.cross(normal, axis / np.linalg.norm(axis)))))) <= PLANAR_TOL:
                hinge_normal = normal  # a hinge about the normal of a planar loop: in the plane, a point
        if j.type == "ball" or hinge_normal is not None:
            entry = {"name": name, "type": "point", "link1": j.child, "xyz1": X_child[:3, 3].tolist(),
                     "link2": j.parent, "xyz2": X_parent[:3, 3].tolist()}
            normal = planar_loop_normal(model, tree, name)
            if hinge_normal is not None:
                notes.append((f"<joint name={name!r}> ({j.type}, loop)",
                              "closes a planar loop about its normal: the two rotations out of the plane and the "
                              "translation along the normal are identically zero, so it is the point closure of "
                              "the two in-plane rows"))
            if normal is not None:
                # the residual along the normal vanishes identically: a redundant row
                drop = int(np.argmax(np.abs(normal)))
                entry["axes"] = [k for k in range(3) if k != drop]
                planar[name] = (normal, drop)
                notes.append((f"<joint name={name!r}> ({j.type}, loop)",
                              f"closes a planar loop (revolute axes parallel to {np.round(normal, 6).tolist()} "
                              f"within {PLANAR_TOL:g} rad at zero): its residual along the normal is identically "
                              f"zero, so the redundant world row {'xyz'[drop]} is left out"))
            closures.append(entry)
        elif j.type == "fixed" and np.allclose(X_child[:3, :3], X_parent[:3, :3], atol=1e-12, rtol=0):
            # the closure file places 6D frames by offset only (orientation = link frame)
            closures.append({"name": name, "type": "6d", "link1": j.child, "xyz1": X_child[:3, 3].tolist(),
                             "link2": j.parent, "xyz2": X_parent[:3, 3].tolist()})
        elif j.type == "fixed":
            refuse(f"<joint name={name!r}> (fixed, loop)",
                   "the closure file's 6D frames have the link's orientation; this joint's two link frames differ "
                   "in orientation at zero, so the weld cannot be written")
        elif j.type in ("revolute", "continuous", "prismatic"):
            refuse(f"<joint name={name!r}> ({j.type}, loop)",
                   "a 1-DOF loop joint needs the 5 rows of a 6D closure that leave its axis free; the closure "
                   "file selects rows in world axes only, and this joint's axis is not the normal of a planar "
                   "loop (where it would be a point closure); a ball joint there closes the loop as a point")
        else:
            refuse(f"<joint name={name!r}> ({j.type}, loop)",
                   f"loop joints must be one of {list(SUPPORTED_LOOP_TYPES)}"
                   + ("; a gearbox couples two joint rates (q_child = ratio * q_reference), a constraint between "
                      "coordinates that the closure file (point/6D coincidences) cannot state"
                      if j.type == "gearbox" else ""))
        if j.type in SUPPORTED_LOOP_TYPES and j.extra:
            refuse(f"<joint name={name!r}>", f"elements {list(j.extra)} are not interpreted")
    return SdfDescription(urdf="".join(out), closures=tuple(closures), tree=tree,
                          not_represented=tuple(dropped), notes=tuple(notes), springs=springs,
                          planar_loops=planar)


def tree_path(model: SdfModel, tree: SpanningTree, link_a: str, link_b: str) -> tuple[str, ...]:
    """Tree joints on the path between two links (the loop a loop joint closes)."""
    parent_joint = {model.joint(n).child: model.joint(n) for n in tree.tree_joints}

    def up(link: str) -> list[str]:
        out = []
        while link in parent_joint:
            j = parent_joint[link]
            out.append(j.name)
            link = j.parent
        return out

    a, b = up(link_a), up(link_b)
    common = set(a) & set(b)
    return tuple([n for n in a if n not in common] + [n for n in b if n not in common])


def planar_loop_normal(model: SdfModel, tree: SpanningTree, loop_joint: str) -> np.ndarray | None:
    """Unit normal of the loop closed by ``loop_joint`` if every tree joint of the
    loop is revolute with axes parallel within :data:`PLANAR_TOL` rad at zero
    coordinates (a planar loop; the axes stay parallel at every configuration),
    else None."""
    j = model.joint(loop_joint)
    path = tree_path(model, tree, j.parent, j.child)
    if not path or any(model.joint(n).type not in ("revolute", "continuous") for n in path):
        return None
    axes = np.array([model.joint_axis_model(n) for n in path])
    n0 = axes[0]
    for a in axes[1:]:
        if math.asin(min(1.0, float(np.linalg.norm(np.cross(n0, a))))) > PLANAR_TOL:
            return None
    return n0 / np.linalg.norm(n0)
