"""The parameters of a robot from files: every link's inertial parameters and every joint's armature.

A robot's parameters are its files; for ``sensitivity --robot`` they are spelled out as
one frozen dataclass per robot (``source`` and ``kind`` say where it came from):

- ``m__<link>`` (kg), ``c__<link>_x``, ``_y``, ``_z`` (m, centre of mass in the link
  frame) and ``I__<link>`` (3 x 3 inertia about the centre of mass in the link frame,
  kg*m^2; its diagonal entries are the parameters ``I__<link>_xx`` ...) for every link
  with mass;
- ``armature__<joint>`` (kg*m^2 or kg) for every moving joint.

:func:`urdf_with` writes them back into the URDF (inertial origins without rotation,
full inertia tensors), so ``pkm-xval sensitivity`` (``compare.sensitivity.routes``)
finds them inertial and takes the exact regressor route.
"""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET

import numpy as np

from urdf.readers.xmlsafe import parse_xml


def _id(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", name)


def params_class(mech):
    """The frozen dataclass of ``mech``'s parameters and its default instance."""
    from urdf.validate import summarize_urdf

    info = summarize_urdf(mech.desc.urdf)
    fields, values, where = [("source", str), ("kind", str)], {"source": mech.desc.source, "kind": mech.desc.kind}, {}
    for link, ine in info.inertials.items():
        k = _id(link)
        fields += [(f"m__{k}", float), (f"c__{k}_x", float), (f"c__{k}_y", float), (f"c__{k}_z", float),
                   (f"I__{k}", tuple)]
        values[f"m__{k}"] = float(ine.mass)
        for ax, v in zip("xyz", ine.com, strict=True):
            values[f"c__{k}_{ax}"] = float(v)
        values[f"I__{k}"] = tuple(tuple(float(x) for x in row) for row in ine.inertia)
        where[k] = link
    armature = dict(mech.desc.spec.armature)
    for joint in mech.joint_names:
        fields.append((f"armature__{_id(joint)}", float))
        values[f"armature__{_id(joint)}"] = float(armature.get(joint, 0.0))
        where[f"armature__{_id(joint)}"] = joint

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __post_init__(self) -> None:
        from urdf.errors import ParameterError

        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name.startswith("I__"):  # read back from JSON as lists: hashable, comparable
                object.__setattr__(self, f.name, tuple(tuple(float(x) for x in row) for row in v))
                v = getattr(self, f.name)
            elif f.name not in ("source", "kind"):
                object.__setattr__(self, f.name, float(v))
                v = getattr(self, f.name)
            if f.name.startswith(("m__", "armature__")) and not (np.isfinite(v) and v >= 0):
                raise ParameterError(f"{f.name} = {v!r}: must be a finite number >= 0")
            if f.name.startswith("I__"):
                ev = np.linalg.eigvalsh(np.asarray(v, float))
                if not np.all(np.isfinite(ev)) or ev[0] < 0:
                    raise ParameterError(f"{f.name}: principal moments {ev.tolist()} kg*m^2 must be >= 0")

    cls = dataclasses.make_dataclass(f"RobotParams_{_id(mech.name)}", fields, frozen=True,
                                     namespace={"to_dict": to_dict, "__post_init__": __post_init__})
    return cls, cls(**values), where


def urdf_with(mech, params) -> str:
    """The robot's URDF with the inertials of ``params``."""
    root = parse_xml(mech.desc.urdf, mech.desc.source)
    for link_el in root.findall("link"):
        k = _id(link_el.get("name", ""))
        if not hasattr(params, f"m__{k}"):
            continue
        ine = link_el.find("inertial")
        for sub in list(ine):
            ine.remove(sub)
        c = [getattr(params, f"c__{k}_{ax}") for ax in "xyz"]
        ET.SubElement(ine, "origin", {"xyz": " ".join(repr(float(v)) for v in c), "rpy": "0 0 0"})
        ET.SubElement(ine, "mass", {"value": repr(float(getattr(params, f"m__{k}")))})
        I = np.asarray(getattr(params, f"I__{k}"), float).tolist()
        ET.SubElement(ine, "inertia", {"ixx": repr(I[0][0]), "ixy": repr(I[0][1]), "ixz": repr(I[0][2]),
                                       "iyy": repr(I[1][1]), "iyz": repr(I[1][2]), "izz": repr(I[2][2])})
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def armature_of(mech, params, where: dict) -> dict:
    return {where[f.name]: float(getattr(params, f.name)) for f in dataclasses.fields(params)
            if f.name.startswith("armature__") and getattr(params, f.name)}
