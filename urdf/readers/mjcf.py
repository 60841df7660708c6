"""Input (d): an MJCF (MuJoCo XML) with loops closed by ``<equality>`` connect / weld.

Read: ``<compiler angle eulerseq>``, ``<option gravity>``, the ``<worldbody>`` body tree
(``pos``, ``quat`` | ``euler`` | ``axisangle`` | ``zaxis``), ``<inertial>`` (``mass``,
``pos``, ``quat``, ``diaginertia`` | ``fullinertia``), ``hinge`` / ``slide`` / ``ball``
joints (``pos``, ``axis``, ``range``, ``armature``, ``stiffness`` / ``springref``,
``damping``), ``<site>``, ``<equality>`` ``connect`` / ``weld`` (body or site form) and
the joint transmissions of ``<actuator>`` (file order = actuator order).

MuJoCo semantics used (MuJoCo XML reference):

- a body's pose is in its parent's frame; ``quat`` is (w, x, y, z); ``euler`` follows
  ``eulerseq`` (lower case: axes that move with the frame), in degrees unless
  ``<compiler angle="radian">`` (ranges of hinges too);
- several joints of one body act in file order, each about/along its axis through its
  ``pos`` (body frame); a ``ball`` joint becomes three revolute joints (x, y, z);
- ``connect``: ``anchor`` in body1's frame; the point of body2 is where the anchor is at
  the model's reference configuration (zero joint coordinates), where the constraint is
  taken to hold; ``weld`` without ``relpose`` holds body1's and body2's relative pose
  there (with ``anchor`` the frame's origin on body1);
- MuJoCo's constraints are soft (``solref``, ``solimp``); here they are rigid.

Not supported, refused naming the element: ``<default>`` classes that set joint, inertial
or equality attributes, ``<include>``, ``<freejoint>`` / free joints, bodies with geoms
and no ``<inertial>`` (inertia from geoms is not computed), joint ``ref``, tendon, site
or body actuator transmissions, equality ``joint`` / ``tendon`` / ``flex``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from urdf.errors import DescriptionError
from urdf.readers.description import RobotDescription, check_actuated, make_spec
from urdf.readers.xmlsafe import floats, load_xml
from urdf.sdf import inv, matrix_rpy

UNBOUNDED = 1e16
ACTUATORS = ("motor", "position", "velocity", "general", "intvelocity", "damper", "cylinder", "muscle", "adhesion")


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _quat(w: float, x: float, y: float, z: float) -> np.ndarray:
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class _Reader:
    def __init__(self, root: ET.Element, source: str):
        self.src = source
        comp = root.find("compiler")
        self.degree = (comp.get("angle", "degree") if comp is not None else "degree") == "degree"
        self.eulerseq = comp.get("eulerseq", "xyz") if comp is not None else "xyz"
        if len(self.eulerseq) != 3 or any(c not in "xyzXYZ" for c in self.eulerseq):
            raise DescriptionError(f"{source}: <compiler eulerseq={self.eulerseq!r}>: must be 3 of x, y, z, X, Y, Z")
        self.links: list[str] = []
        self.out: list[str] = []
        self.pose_world: dict[str, np.ndarray] = {}
        self.sites: dict[str, tuple[str, np.ndarray]] = {}
        self.joints: list[str] = []
        self.armature: dict[str, float] = {}
        self.springs: dict[str, tuple[float, float]] = {}
        self.dampers: dict[str, float] = {}
        self.notes: list[tuple[str, str]] = []

    def angle(self, v: float) -> float:
        return math.radians(v) if self.degree else v

    def frame(self, el: ET.Element, where: str) -> np.ndarray:
        T = np.eye(4)
        T[:3, 3] = floats(el.get("pos", "0 0 0"), 3, self.src, f"{where} pos")
        given = [k for k in ("quat", "euler", "axisangle", "zaxis", "xyaxes") if el.get(k) is not None]
        if len(given) > 1:
            raise DescriptionError(f"{self.src}: {where}: orientation given twice ({given})")
        if "quat" in given:
            T[:3, :3] = _quat(*floats(el.get("quat"), 4, self.src, f"{where} quat"))
        elif "axisangle" in given:
            v = floats(el.get("axisangle"), 4, self.src, f"{where} axisangle")
            T[:3, :3] = _rot(np.array(v[:3]), self.angle(v[3]))
        elif "euler" in given:
            R = np.eye(3)
            for c, a in zip(self.eulerseq, floats(el.get("euler"), 3, self.src, f"{where} euler"), strict=True):
                Rk = _rot(np.eye(3)["xyz".index(c.lower())], self.angle(a))
                R = R @ Rk if c.islower() else Rk @ R
            T[:3, :3] = R
        elif "zaxis" in given:
            z = np.array(floats(el.get("zaxis"), 3, self.src, f"{where} zaxis"))
            z = z / np.linalg.norm(z)
            c = np.cross([0.0, 0.0, 1.0], z)
            s = float(np.linalg.norm(c))
            T[:3, :3] = _rot(c, math.atan2(s, z[2])) if s > 1e-15 else (np.eye(3) if z[2] > 0 else _rot(
                np.array([1.0, 0, 0]), math.pi))
        elif "xyaxes" in given:
            v = floats(el.get("xyaxes"), 6, self.src, f"{where} xyaxes")
            x = np.array(v[:3]) / np.linalg.norm(v[:3])
            y = np.array(v[3:]) - (np.array(v[3:]) @ x) * x
            y = y / np.linalg.norm(y)
            T[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
        return T

    # ------------------------------------------------------------- URDF text
    def link(self, name: str, inertial: str = "") -> None:
        self.links.append(name)
        self.out.append(f'  <link name="{name}">{inertial}</link>\n' if inertial else f'  <link name="{name}"/>\n')

    def joint(self, name, typ, parent, child, T, axis=None, limit=None) -> None:
        xyz = " ".join(repr(float(x)) for x in T[:3, 3])
        rpy = " ".join(repr(float(x)) for x in matrix_rpy(T[:3, :3]))
        s = (f'  <joint name="{name}" type="{typ}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
             f'    <origin xyz="{xyz}" rpy="{rpy}"/>\n')
        if axis is not None:
            s += f'    <axis xyz="{" ".join(repr(float(a)) for a in axis)}"/>\n'
            lo, hi = limit if limit is not None else (-UNBOUNDED, UNBOUNDED)
            s += f'    <limit lower="{lo!r}" upper="{hi!r}" effort="{UNBOUNDED!r}" velocity="{UNBOUNDED!r}"/>\n'
        self.out.append(s + "  </joint>\n")

    def inertial(self, body: ET.Element, where: str) -> str:
        ine = body.find("inertial")
        if ine is None:
            if body.find("geom") is not None:
                raise DescriptionError(f"{self.src}: {where}: has <geom> and no <inertial>; inertia from geoms is not "
                                       "computed: add an <inertial>")
            return ""
        T = self.frame(ine, f"{where}/<inertial>")
        mass = floats(ine.get("mass"), 1, self.src, f"{where}/<inertial> mass")[0]
        if mass < 0:
            raise DescriptionError(f"{self.src}: {where}/<inertial> mass = {mass} must be >= 0 kg")
        if ine.get("diaginertia") is not None:
            I = np.diag(floats(ine.get("diaginertia"), 3, self.src, f"{where}/<inertial> diaginertia"))
        else:
            f = floats(ine.get("fullinertia"), 6, self.src, f"{where}/<inertial> fullinertia (or diaginertia)")
            I = np.array([[f[0], f[3], f[4]], [f[3], f[1], f[5]], [f[4], f[5], f[2]]])
        I = (T[:3, :3] @ I @ T[:3, :3].T).tolist()  # in the body axes, about the centroid
        xyz = " ".join(repr(float(x)) for x in T[:3, 3])
        return (f'\n    <inertial>\n      <origin xyz="{xyz}" rpy="0 0 0"/>\n      <mass value="{mass!r}"/>\n'
                f'      <inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" iyy="{I[1][1]!r}" '
                f'iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/>\n    </inertial>\n  ')

    # ------------------------------------------------------------- body tree
    def body(self, el: ET.Element, parent: str, X_WP: np.ndarray, k: int) -> None:
        name = el.get("name") or f"body{k}"
        where = f"<body name={name!r}>"
        if name in self.links or name == "world":
            raise DescriptionError(f"{self.src}: {where}: body name is not unique")
        if el.find("freejoint") is not None:
            raise DescriptionError(f"{self.src}: {where}/<freejoint>: a floating base is not modelled (fix the root)")
        X_PB = self.frame(el, where)
        prev, X_prev = parent, X_PB  # pose of the next joint frame's parent, then of the body in it
        for jk, j in enumerate(el.findall("joint")):
            jn = j.get("name") or f"{name}_joint{jk}"
            typ = j.get("type", "hinge")
            jw = f"{where}/<joint name={jn!r}>"
            if typ == "free":
                raise DescriptionError(f"{self.src}: {jw}: a free joint (floating base) is not modelled")
            if typ not in ("hinge", "slide", "ball"):
                raise DescriptionError(f"{self.src}: {jw}: type={typ!r} must be hinge, slide or ball")
            if float(j.get("ref", "0")) != 0:
                raise DescriptionError(f"{self.src}: {jw}: ref={j.get('ref')} (a non-zero reference position) is not "
                                       "supported")
            p = np.array(floats(j.get("pos", "0 0 0"), 3, self.src, f"{jw} pos"))
            Tp = np.eye(4)
            Tp[:3, 3] = p
            axis = np.array(floats(j.get("axis", "0 0 1"), 3, self.src, f"{jw} axis"))
            if np.linalg.norm(axis) == 0:
                raise DescriptionError(f"{self.src}: {jw}: axis = 0 0 0 has no direction")
            lim = None
            if j.get("range") is not None and j.get("limited", "auto") != "false":
                lo, hi = floats(j.get("range"), 2, self.src, f"{jw} range")
                lim = (self.angle(lo), self.angle(hi)) if typ == "hinge" else (lo, hi)
            parts = [(jn, axis, lim)] if typ != "ball" else [
                (jn if i == 0 else f"{jn}__r{c}", np.eye(3)[i], None) for i, c in enumerate("xyz")]
            if typ == "ball":
                self.notes.append((jw, f"ball joint -> revolute joints {[q[0] for q in parts]} about the body's "
                                   "x, y, z axes (singular at the middle angle +-pi/2)"))
            for i, (pn, ax, lm) in enumerate(parts):
                mid = f"{name}__{pn}"
                self.link(mid)
                self.joint(pn, "prismatic" if typ == "slide" else "revolute", prev, mid,
                           X_prev @ Tp if i == 0 else np.eye(4), axis=ax / np.linalg.norm(ax), limit=lm)
                self.joints.append(pn)
                prev = mid
            X_prev = inv(Tp)
            arm = float(j.get("armature", "0"))
            if arm:
                self.armature[parts[0][0]] = arm
            if float(j.get("stiffness", "0")):
                self.springs[jn] = (float(j.get("stiffness")), float(j.get("springref", "0")))
            if float(j.get("damping", "0")):
                self.dampers[jn] = float(j.get("damping"))
        self.link(name, self.inertial(el, where))
        self.joint(f"{name}__fixed" if prev != parent else f"{name}__weld", "fixed", prev, name, X_prev)
        X_WB = X_WP @ X_PB
        self.pose_world[name] = X_WB
        for s in el.findall("site"):
            if s.get("name"):
                self.sites[s.get("name")] = (name, self.frame(s, f"{where}/<site name={s.get('name')!r}>"))
        for ck, child in enumerate(el.findall("body")):
            self.body(child, name, X_WB, k * 100 + ck + 1)

    # ------------------------------------------------------------- closures
    def end(self, eq: ET.Element, i: int, where: str) -> tuple[str, np.ndarray]:
        """(body, frame of the constraint in the body at the reference configuration)."""
        site, body = eq.get(f"site{i}"), eq.get(f"body{i}")
        if site is not None:
            if site not in self.sites:
                raise DescriptionError(f"{self.src}: {where} site{i}={site!r}: no such <site>")
            return self.sites[site]
        if body is None and i == 2:
            body = "world"
        if body not in self.pose_world:
            raise DescriptionError(f"{self.src}: {where} body{i}={body!r}: no such <body>")
        return body, np.eye(4)

    def closures(self, root: ET.Element) -> list[dict]:
        out = []
        eqs = root.find("equality")
        for k, eq in enumerate(list(eqs) if eqs is not None else []):
            name = eq.get("name") or f"{eq.tag}{k}"
            where = f"<equality>/<{eq.tag} name={name!r}>"
            if eq.tag not in ("connect", "weld"):
                raise DescriptionError(f"{self.src}: {where}: only connect and weld constraints are loop closures")
            if eq.get("active", "true") == "false":
                self.notes.append((where, "active=false: not a closure"))
                continue
            if eq.get("solref") or eq.get("solimp"):
                self.notes.append((where, "solref/solimp (MuJoCo's softness) ignored: the closure is rigid"))
            b1, F1 = self.end(eq, 1, where)
            b2, F2 = self.end(eq, 2, where)
            if eq.get("site1") is None and eq.get("anchor") is not None:
                F1 = F1.copy()
                F1[:3, 3] = floats(eq.get("anchor"), 3, self.src, f"{where} anchor")
            X1 = self.pose_world[b1] @ F1  # constraint frame in the world at the reference configuration
            if eq.get("relpose") is not None:
                raise DescriptionError(f"{self.src}: {where} relpose: not supported (the weld is taken at the "
                                       "reference configuration)")
            if eq.tag == "connect":
                p2 = (inv(self.pose_world[b2]) @ X1)[:3, 3] if eq.get("site2") is None else F2[:3, 3]
                out.append({"name": name, "type": "point", "link1": b1, "xyz1": F1[:3, 3].tolist(),
                            "link2": b2, "xyz2": p2.tolist()})
            else:
                X2 = inv(self.pose_world[b2]) @ X1 if eq.get("site2") is None else F2
                f1, f2 = f"{name}__frame1", f"{name}__frame2"
                for f, b, T in ((f1, b1, F1), (f2, b2, X2)):
                    self.link(f)
                    self.joint(f"{f}__fixed", "fixed", b, f, T)
                out.append({"name": name, "type": "6d", "link1": f1, "link2": f2})
        return out


def read_mjcf(path: str | Path, actuated: tuple[str, ...] = (),
              task: tuple[str, tuple[float, float, float]] | None = None) -> RobotDescription:
    """Read input (d); actuated joints from ``<actuator>`` unless ``actuated`` is given."""
    path = Path(path)
    src = path.name
    root = load_xml(path, "MJCF")
    if root.tag != "mujoco":
        raise DescriptionError(f"{src}: root element <{root.tag}> must be <mujoco>")
    if root.find("include") is not None:
        raise DescriptionError(f"{src}: <include>: included files are not read; merge them into one file")
    for d in root.iter("default"):
        for c in d:
            if c.tag in ("joint", "inertial", "equality", "body"):
                raise DescriptionError(f"{src}: <default>/<{c.tag}>: default classes of {c.tag} attributes are not "
                                       "applied by this reader; write the attributes on the elements")
    r = _Reader(root, src)
    opt = root.find("option")
    gravity = tuple(floats(opt.get("gravity"), 3, src, "<option> gravity")) if (
        opt is not None and opt.get("gravity") is not None) else (0.0, 0.0, -9.81)
    world = root.find("worldbody")
    if world is None or world.find("body") is None:
        raise DescriptionError(f"{src}: <worldbody> has no <body>")
    r.link("world")
    r.pose_world["world"] = np.eye(4)
    for s in world.findall("site"):
        if s.get("name"):
            r.sites[s.get("name")] = ("world", r.frame(s, f"<worldbody>/<site name={s.get('name')!r}>"))
    for k, b in enumerate(world.findall("body")):
        r.body(b, "world", np.eye(4), k + 1)
    closures = r.closures(root)
    if not closures:
        raise DescriptionError(f"{src}: <equality> has no connect or weld: no loop to close")
    acts = []
    el = root.find("actuator")
    for k, a in enumerate(list(el) if el is not None else []):
        where = f"<actuator>/<{a.tag}> #{k}"
        if a.tag not in ACTUATORS:
            continue
        if a.get("joint") is None:
            trans = [t for t in ("tendon", "site", "body", "jointinparent") if a.get(t) is not None]
            raise DescriptionError(f"{src}: {where}: transmission {trans or ['none']} is not a joint; only joint "
                                   "actuators are read")
        if a.get("joint") not in r.joints:
            raise DescriptionError(f"{src}: {where} joint={a.get('joint')!r}: not a hinge or slide joint of the model")
        acts.append(a.get("joint"))
    act = check_actuated(tuple(actuated) or tuple(acts), src, "--actuated" if actuated else "<actuator>")
    for j in act:
        if j not in r.joints:
            raise DescriptionError(f"{src}: --actuated {j!r}: not a hinge or slide joint of the model")
    if task is not None and task[0] not in r.links:
        raise DescriptionError(f"{src}: --task {task[0]!r}: not a body of the model")
    urdf = ('<?xml version="1.0"?>\n' + f"<!-- open tree translated by pkm-xval from {src} -->\n"
            + f'<robot name="{root.get("model", path.stem)}">\n' + "".join(r.out) + "</robot>\n")
    spec = make_spec(source=src, name=root.get("model", path.stem), urdf_name=path.with_suffix(".urdf").name,
                     closures=closures, actuated=act, gravity=gravity, task=task, armature=r.armature)
    nr = tuple((f"<{t}>", "not part of the rigid-body reference; ignored")
               for t in ("tendon", "contact", "sensor") if root.find(t) is not None)
    return RobotDescription(source=str(path), kind="mjcf", urdf=urdf, spec=spec, notes=tuple(r.notes),
                            not_represented=nr, springs=r.springs, dampers=r.dampers)
