"""The one internal description every reader produces: URDF of the open tree + closure spec.

A reader (one module per convention in :mod:`urdf.readers`) translates its input into a
:class:`RobotDescription`; :mod:`pinmodel` consumes ``urdf`` and ``spec`` exactly as it
consumes a URDF + closure JSON (input (a)), so ``describe --write`` can write the pair
and the user can read, edit and reuse it.

Defaults a reader applies when its convention has no field for them:

- generalised coordinates = the actuated joints (``coordinate_joints``), which suits
  legged robots with leg loops; ``task=(link, xyz)`` selects a point's world position;
- gravity (0, 0, -9.81) m/s^2 unless the file gives one (MJCF ``<option gravity>``);
- home = zero joint coordinates (the assembly closes the loops from there).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from urdf.closure import FORMAT, VERSION, ClosureSpec, parse_closure_spec
from urdf.errors import DescriptionError

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)  # m/s^2, world frame


@dataclass(frozen=True)
class RobotDescription:
    """A robot read from its own files.

    Attributes
    ----------
    source : the file read (path as given).
    kind : "urdf+closures", "gepetto", "onshape", "mjcf" or "sdf".
    urdf : URDF text of the open tree.
    spec : the closure spec (loops, actuation, coordinates, gravity, home).
    notes : (element, what) for what was changed or kept on purpose.
    not_represented : (element, why) for what of the file is left out.
    missing_meshes : mesh files that do not exist (they do not enter the dynamics).
    springs : joint -> (stiffness N*m/rad or N/m, reference rad or m) the file declares.
    dampers : joint -> viscous damping (N*m*s/rad or N*s/m) the file declares.
    replaced : joint -> (replacement type, the 1-DOF tree joints it became).
    """

    source: str
    kind: str
    urdf: str
    spec: ClosureSpec
    notes: tuple[tuple[str, str], ...] = ()
    not_represented: tuple[tuple[str, str], ...] = ()
    missing_meshes: tuple[str, ...] = ()
    springs: dict = field(default_factory=dict)
    dampers: dict = field(default_factory=dict)
    replaced: dict = field(default_factory=dict)


def check_actuated(actuated: Sequence[str], source: str, key: str) -> tuple[str, ...]:
    """The actuated joints as a tuple; refused if empty or a joint is named twice."""
    act = tuple(actuated)
    if not act:
        how = {"<actuator>": "add <actuator> elements, or give --actuated J1,J2,...",
               "--actuated": "give --actuated J1,J2,... in actuator order"}.get(key, "name the motors' joints")
        raise DescriptionError(f"{source}: {key}: no actuated joint given ({how})")
    dup = sorted({j for j in act if act.count(j) > 1})
    if dup:
        raise DescriptionError(f"{source}: {key}: joints {dup} are named twice")
    return act


def make_spec(*, source: str, name: str, urdf_name: str, closures: Sequence[dict], actuated: Sequence[str],
              gravity: Sequence[float] = DEFAULT_GRAVITY, home: dict | None = None,
              task: tuple[str, Sequence[float]] | None = None, armature: dict | None = None) -> ClosureSpec:
    """A validated :class:`ClosureSpec` from a reader's findings (coordinates = actuated
    joints unless ``task`` = (link, xyz) names a point whose world position they are)."""
    data = {
        "format": FORMAT, "version": VERSION, "name": name, "urdf": urdf_name,
        "closures": list(closures), "actuated_joints": list(actuated),
        "gravity": list(gravity), "home": dict(home or {}), "armature": dict(armature or {}),
        "limits": [], "friction": [],
    }
    if task is None:
        data["coordinate_joints"] = list(actuated)
    else:
        data["reference_point"] = {"link": task[0], "xyz": list(task[1])}
    try:
        return parse_closure_spec(data)
    except DescriptionError as exc:
        raise DescriptionError(f"{source}: {exc}") from exc
