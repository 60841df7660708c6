"""The loop-closure file: what a URDF of an open tree cannot say.

A closed-loop mechanism is described by a URDF of its spanning tree plus this JSON
file (``format = "pkm-xval-closures"``, ``version = 1``), which lists

- ``closures``: point (3 rows) or 6D (6 rows) coincidence constraints between a
  point/frame on ``link1`` and one on ``link2`` (placements in each link's frame, m);
- ``actuated_joints``: the tree joints driven by the actuators, in actuator order;
- ``reference_point``: the task-space point (link + offset, m) whose world position
  (components ``axes``) are the generalised coordinates, and where an external wrench
  is applied; ``coordinate_joints`` instead makes joint coordinates the generalised
  coordinates (e.g. the crank of a four-bar), and then ``reference_point`` is optional
  (without it the wrench point is the root link's origin);
- ``armature``: reflected rotor inertia added to joints (kg or kg*m^2);
- ``gravity``: in the world frame, m/s^2;
- ``home``: a configuration used as initial guess for the closure solver;
- ``limits``: workspace limits, ``joint`` (a joint coordinate interval) or ``cone``
  (the angle between an axis of ``link1`` and an axis of ``link2``, rad);
- ``friction``: friction elements, ``revolute_pair`` (a universal joint: two
  revolute joints, Eq. 28), ``spherical`` (a point closure, Eq. 29) and
  ``prismatic`` (a ball screw, Eq. 30);
- ``springs`` (optional): joint springs ``{joint: {"stiffness": k, "reference": q0}}``
  (N*m/rad and rad, or N/m and m), which a URDF has no element for (its dampers are
  ``<dynamics damping>``); written only when there are some.

Nothing here is specific to one mechanism; validation is structural. Cross-checks
against the URDF (link and joint names exist) are done by :mod:`pinmodel`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from urdf.errors import DescriptionError
from urdf.files import MAX_DESCRIPTION_BYTES, read_text_file

FORMAT = "pkm-xval-closures"
VERSION = 1


@dataclass(frozen=True)
class Closure:
    """Coincidence of a point (``type = "point"``) or frame (``"6d"``) of two links."""

    name: str
    type: str
    link1: str
    xyz1: tuple[float, float, float]
    link2: str
    xyz2: tuple[float, float, float]
    axes: tuple[int, ...] = (0, 1, 2)


@dataclass(frozen=True)
class Limit:
    """A workspace limit; ``joint``: min <= q <= max, ``cone``: angle(axis1, axis2) <= max."""

    name: str
    type: str
    max: float
    min: float = -math.inf
    joint: str = ""
    link1: str = ""
    axis1: tuple[float, float, float] = (0.0, 0.0, 1.0)
    link2: str = ""
    axis2: tuple[float, float, float] = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class FrictionElement:
    """Coulomb + viscous joint friction (Eqs. 28-30), one element of the mechanism.

    ``revolute_pair``: ``joints`` (2 revolute joints), ``radii`` (2), reaction from the
    force transmitted by ``joints[0]``. ``spherical``: ``closure`` (a point closure),
    ``radii`` (3, on the axes of ``link1`` of the closure), ``mode`` "relative"
    (link1 vs link2 angular velocity) or "link1" (link1's own). ``prismatic``:
    ``joints`` (1), reaction = force transmitted normal to the joint axis.
    """

    name: str
    type: str
    mu_c: float
    mu_v: float
    joints: tuple[str, ...] = ()
    radii: tuple[float, ...] = ()
    closure: str = ""
    mode: str = "relative"


@dataclass(frozen=True)
class ClosureSpec:
    """The parsed loop-closure file."""

    name: str
    urdf: str
    closures: tuple[Closure, ...]
    actuated_joints: tuple[str, ...]
    reference_link: str
    reference_xyz: tuple[float, float, float]
    armature: dict
    gravity: tuple[float, float, float]
    home: dict
    limits: tuple[Limit, ...]
    friction: tuple[FrictionElement, ...]
    reference_axes: tuple[int, ...] = (0, 1, 2)
    coordinate_joints: tuple[str, ...] = ()
    springs: dict = field(default_factory=dict)  # joint -> (stiffness, reference)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dictionary, the file's schema."""
        out = {
            "format": FORMAT,
            "version": VERSION,
            "name": self.name,
            "urdf": self.urdf,
            "closures": [_clean(c.__dict__) for c in self.closures],
            "actuated_joints": list(self.actuated_joints),
            "reference_point": {"link": self.reference_link, "xyz": list(self.reference_xyz),
                                "axes": list(self.reference_axes)},
            "coordinate_joints": list(self.coordinate_joints),
            "armature": dict(self.armature),
            "gravity": list(self.gravity),
            "home": dict(self.home),
            "limits": [_clean(lim.__dict__) for lim in self.limits],
            "friction": [_clean(f.__dict__) for f in self.friction],
        }
        if not self.reference_link:
            del out["reference_point"]
        if self.springs:
            out["springs"] = {j: {"stiffness": k, "reference": r} for j, (k, r) in self.springs.items()}
        return out

    def dumps(self) -> str:
        """Deterministic JSON text (sorted keys, 2-space indent, trailing newline)."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"


def _clean(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, float) and math.isinf(v):
            continue
        out[k] = list(v) if isinstance(v, tuple) else v
    return out


def _req(d: dict, key: str, where: str) -> Any:
    if not isinstance(d, dict) or key not in d:
        raise DescriptionError(f"closure file: {where} lacks required key {key!r}")
    return d[key]


def _vec3(v: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise DescriptionError(f"closure file: {where} = {v!r} must be a list of 3 numbers")
    try:
        out = tuple(float(x) for x in v)
    except (TypeError, ValueError) as exc:
        raise DescriptionError(f"closure file: {where} = {v!r} must be numeric") from exc
    if not all(math.isfinite(x) for x in out):
        raise DescriptionError(f"closure file: {where} = {v!r} must be finite")
    return out  # type: ignore[return-value]


def _num(v: Any, where: str, lo: float = -math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < lo:
        raise DescriptionError(f"closure file: {where} = {v!r} must be a finite number >= {lo}")
    return float(v)


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str) or not v:
        raise DescriptionError(f"closure file: {where} = {v!r} must be a non-empty string")
    return v


def _axes(v: Any, n: int, where: str) -> tuple[int, ...]:
    if (not isinstance(v, list) or not v or len(set(v)) != len(v)
            or not all(isinstance(k, int) and not isinstance(k, bool) and 0 <= k < n for k in v)):
        raise DescriptionError(f"closure file: {where} = {v!r} must be distinct indices in 0..{n - 1}")
    return tuple(v)


def parse_closure_spec(data: Any) -> ClosureSpec:
    """Validate a decoded closure file and return it as a :class:`ClosureSpec`.

    Raises
    ------
    DescriptionError
        Naming the offending key and value.
    """
    if not isinstance(data, dict):
        raise DescriptionError(f"closure file: top level must be an object, got {type(data).__name__}")
    if data.get("format") != FORMAT or data.get("version") != VERSION:
        raise DescriptionError(
            f"closure file: format/version = {data.get('format')!r}/{data.get('version')!r}, "
            f"expected {FORMAT!r}/{VERSION}"
        )
    closures = []
    for k, c in enumerate(_req(data, "closures", "top level")):
        w = f"closures[{k}]"
        typ = _str(_req(c, "type", w), w + ".type")
        if typ not in ("point", "6d"):
            raise DescriptionError(f"closure file: {w}.type = {typ!r} must be 'point' or '6d'")
        closures.append(Closure(
            name=_str(_req(c, "name", w), w + ".name"), type=typ,
            link1=_str(_req(c, "link1", w), w + ".link1"), xyz1=_vec3(c.get("xyz1", [0, 0, 0]), w + ".xyz1"),
            link2=_str(_req(c, "link2", w), w + ".link2"), xyz2=_vec3(c.get("xyz2", [0, 0, 0]), w + ".xyz2"),
            axes=_axes(c.get("axes", [0, 1, 2] if typ == "point" else [0, 1, 2, 3, 4, 5]),
                       6 if typ == "6d" else 3, w + ".axes"),
        ))
    if not closures:
        raise DescriptionError("closure file: 'closures' is empty; an open tree needs no closure file")
    names = [c.name for c in closures]
    if len(set(names)) != len(names):
        raise DescriptionError(f"closure file: closure names {names} are not unique")
    act = _req(data, "actuated_joints", "top level")
    if not isinstance(act, list) or not act:
        raise DescriptionError(f"closure file: actuated_joints = {act!r} must be a non-empty list")
    act = tuple(_str(j, "actuated_joints[]") for j in act)
    if len(set(act)) != len(act):
        raise DescriptionError(f"closure file: actuated_joints = {list(act)} has duplicates")
    coords = tuple(_str(j, "coordinate_joints[]") for j in data.get("coordinate_joints", []))
    # joint coordinates need no task point: the reference point (where the external wrench
    # acts) is then the root link's origin, said by an empty reference_link
    ref = data.get("reference_point") if coords else _req(data, "reference_point", "top level")
    ref = {"link": "", "xyz": [0, 0, 0]} if ref is None else ref
    armature = {
        _str(j, "armature key"): _num(v, f"armature[{j!r}]", 0.0)
        for j, v in (data.get("armature") or {}).items()
    }
    home = {_str(j, "home key"): _num(v, f"home[{j!r}]") for j, v in (data.get("home") or {}).items()}
    limits = []
    for k, lim in enumerate(data.get("limits") or []):
        w = f"limits[{k}]"
        typ = _str(_req(lim, "type", w), w + ".type")
        name = _str(_req(lim, "name", w), w + ".name")
        if typ == "joint":
            lo = _num(lim["min"], w + ".min") if "min" in lim else -math.inf
            hi = _num(_req(lim, "max", w), w + ".max")
            if lo > hi:
                raise DescriptionError(f"closure file: {w}: min = {lo} > max = {hi}")
            limits.append(Limit(name=name, type=typ, min=lo, max=hi,
                                joint=_str(_req(lim, "joint", w), w + ".joint")))
        elif typ == "cone":
            hi = _num(_req(lim, "max", w), w + ".max", 0.0)
            if hi > math.pi:
                raise DescriptionError(f"closure file: {w}.max = {hi} rad must be <= pi")
            limits.append(Limit(
                name=name, type=typ, max=hi,
                link1=_str(_req(lim, "link1", w), w + ".link1"), axis1=_vec3(_req(lim, "axis1", w), w + ".axis1"),
                link2=_str(_req(lim, "link2", w), w + ".link2"), axis2=_vec3(_req(lim, "axis2", w), w + ".axis2"),
            ))
        else:
            raise DescriptionError(f"closure file: {w}.type = {typ!r} must be 'joint' or 'cone'")
    friction = []
    for k, f in enumerate(data.get("friction") or []):
        w = f"friction[{k}]"
        typ = _str(_req(f, "type", w), w + ".type")
        joints = tuple(_str(j, w + ".joints[]") for j in f.get("joints", []))
        radii = tuple(_num(r, w + ".radii[]", 0.0) for r in f.get("radii", []))
        want = {"revolute_pair": (2, 2), "spherical": (0, 3), "prismatic": (1, 0)}
        if typ not in want:
            raise DescriptionError(f"closure file: {w}.type = {typ!r} must be one of {sorted(want)}")
        if (len(joints), len(radii)) != want[typ]:
            raise DescriptionError(
                f"closure file: {w} ({typ}) needs {want[typ][0]} joints and {want[typ][1]} radii, "
                f"got {len(joints)} and {len(radii)}"
            )
        closure = f.get("closure", "")
        if typ == "spherical" and closure not in names:
            raise DescriptionError(f"closure file: {w}.closure = {closure!r} is not one of {names}")
        mode = f.get("mode", "relative")
        if mode not in ("relative", "link1"):
            raise DescriptionError(f"closure file: {w}.mode = {mode!r} must be 'relative' or 'link1'")
        friction.append(FrictionElement(
            name=_str(_req(f, "name", w), w + ".name"), type=typ,
            mu_c=_num(_req(f, "mu_c", w), w + ".mu_c", 0.0), mu_v=_num(_req(f, "mu_v", w), w + ".mu_v", 0.0),
            joints=joints, radii=radii, closure=closure, mode=mode,
        ))
    return ClosureSpec(
        name=str(data.get("name", "")),
        urdf=str(data.get("urdf", "")),
        closures=tuple(closures),
        actuated_joints=act,
        reference_link=(ref.get("link", "") if isinstance(ref, dict) and ref.get("link") == "" and coords
                        else _str(_req(ref, "link", "reference_point"), "reference_point.link")),
        reference_xyz=_vec3(ref.get("xyz", [0, 0, 0]), "reference_point.xyz"),
        reference_axes=_axes(ref.get("axes", [0, 1, 2]), 3, "reference_point.axes"),
        coordinate_joints=coords,
        armature=armature,
        gravity=_vec3(_req(data, "gravity", "top level"), "gravity"),
        home=home,
        limits=tuple(limits),
        friction=tuple(friction),
        springs=_springs(data.get("springs")),
    )


def _springs(raw: Any) -> dict[str, tuple[float, float]]:
    """The optional ``springs``: joint -> (stiffness >= 0, reference), finite."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise DescriptionError(f"closure file: springs must be an object {{joint: {{stiffness, reference}}}}, "
                               f"got {type(raw).__name__}")
    out = {}
    for j, v in raw.items():
        if not isinstance(v, dict) or set(v) - {"stiffness", "reference"} or "stiffness" not in v:
            raise DescriptionError(f"closure file: springs[{j!r}] must be {{\"stiffness\": k, \"reference\": q0}} "
                                   f"(N*m/rad and rad, or N/m and m), got {v!r}")
        k, r = v["stiffness"], v.get("reference", 0.0)
        ok = all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in (k, r))
        if not ok or k < 0:
            raise DescriptionError(f"closure file: springs[{j!r}]: stiffness {k!r} must be a finite number >= 0 "
                                   f"and reference {r!r} finite")
        out[_str(j, "springs key")] = (float(k), float(r))
    return out


def load_closure_spec(path: str | Path) -> ClosureSpec:
    """Read and validate a loop-closure JSON file.

    Raises
    ------
    DescriptionError
        If the file cannot be read, is not JSON, or breaks the schema.
    """
    path = Path(path)
    text = read_text_file(path, f"closure file {str(path)!r}", DescriptionError, MAX_DESCRIPTION_BYTES,
                          hint="give a closure JSON file")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DescriptionError(f"closure file {str(path)!r} is not valid JSON: {exc}") from exc
    return parse_closure_spec(data)
