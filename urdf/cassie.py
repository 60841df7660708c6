"""Cassie (Agility Robotics) from example-robot-data: URDF of the tree + closure file.

The per-mechanism part of the SDF route (:mod:`urdf.sdf` is the generic part): which
file, which link is fixed, which joints are the generalised coordinates and which
carry the actuator forces, and the stance the closure solver starts from.

Choices (reasons in docs/cassie.md):

- file ``cassie_description/robots/cassie_v2.sdf``: its loop joints are the four
  ball joints of the achilles and plantar rods, the only loop joints the closure
  file can hold; in the other Cassie files the loops close at gearbox, revolute or
  prismatic joints;
- the pelvis is fixed at its model pose (0, 0, 1.01) m; no floating base;
- 22 tree joints, 10 closure rows (achilles rod ball: 3 per leg; plantar rod ball: 2
  per leg, the planar loop's out-of-plane row is redundant), so 12 generalised
  coordinates, per leg: hip roll, yaw, pitch, knee, foot motors (``*-op``) and the
  knee spring ``*-knee-shin-joint``. The heel spring ``*-tarsus-spring-joint`` is
  not independent in this SDF (see docs/cassie.md);
- stance: hip pitch, knee and foot motors as in the "standing" state of
  ``cassie_v2.srdf``, hip roll, hip yaw and the knee spring at 0;
- actuated joints = the coordinates: the five motors and the knee spring, whose
  "actuator force" is the torque the spring has to exert;
- gravity (0, 0, -9.8) m/s^2, SDFormat's default (the shipped world file sets none).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import textwrap
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path

from urdf.closure import FORMAT, VERSION, ClosureSpec, parse_closure_spec
from urdf.errors import DescriptionError, PkmXvalError
from urdf.files import write_new_files
from urdf.sdf import SdfDescription, SdfModel, load_sdf, sdf_to_urdf

DISTRIBUTION = "example-robot-data"
CASSIE_DIR = "cassie_description/robots"
CASSIE_SDF = "cassie_v2.sdf"
ROOT = "pelvis"
SIDES = ("left", "right")
MOTORS = ("roll-op", "yaw-op", "pitch-op", "knee-op", "foot-op")
SPRING_COORDINATE = "knee-shin-joint"
GRAVITY = (0.0, 0.0, -9.8)  # m/s^2, SDFormat's default <world><gravity>

CASSIE_SRDF = "cassie_description/srdf/cassie_v2.srdf"
SRDF_STATE = "standing"
# motors whose stance value is read from the SRDF state; the others start at 0
SRDF_MOTORS = ("pitch-op", "knee-op", "foot-op")
# starting guess of the dependent joints for the closure solver only (rad)
_GUESS = {"shin-tarsus-joint": 0.07, "tarsus-spring-joint": 0.22, "achilles-spring-joint": -0.3,
          "tarsus-crank-joint": -1.75, "crank-rod-joint": 1.75}


def robot_data_file(subpath: str) -> Path:
    """Path of a file shipped by the installed example-robot-data distribution.

    example-robot-data >= 4.4 ships the robot files only (its Python loaders moved to
    ``example-robot-data-loaders``, which pins example-robot-data 5.0.0), so the file
    is found through the distribution's own installed-file record.

    Raises
    ------
    DescriptionError
        If example-robot-data is not installed or does not ship ``subpath``.
    """
    try:
        dist = metadata.distribution(DISTRIBUTION)
    except metadata.PackageNotFoundError as exc:
        raise DescriptionError(f"{DISTRIBUTION!r} is not installed; it ships {subpath!r}") from exc
    want = "/" + subpath.strip("/")
    for f in dist.files or ():
        if ("/" + str(f).replace("\\", "/")).endswith(want) and "example-robot-data/robots" in str(f):
            return Path(dist.locate_file(f))
    raise DescriptionError(f"{DISTRIBUTION} {dist.version} does not ship {subpath!r}")


def cassie_files() -> list[Path]:
    """Every SDF of ``cassie_description/robots`` in the installed example-robot-data."""
    dist = metadata.distribution(DISTRIBUTION)
    out = [Path(dist.locate_file(f)) for f in dist.files or ()
           if f"{CASSIE_DIR}/" in str(f).replace("\\", "/") and str(f).endswith(".sdf")]
    return sorted(out)


def cassie_sdf(name: str = CASSIE_SDF) -> SdfModel:
    """The parsed Cassie SDF ``name`` of example-robot-data."""
    return load_sdf(robot_data_file(f"{CASSIE_DIR}/{name}"))


def coordinate_joints() -> tuple[str, ...]:
    """The 12 generalised coordinates (= actuated joints), left leg first."""
    return tuple(f"{s}-{j}" for s in SIDES for j in (*MOTORS, SPRING_COORDINATE))


def cassie_description(name: str = CASSIE_SDF) -> tuple[SdfDescription, ClosureSpec]:
    """URDF + closure spec of Cassie (pelvis fixed), from example-robot-data.

    Raises
    ------
    DescriptionError
        If the SDF holds a part the project's format cannot represent (strict conversion).
    """
    model = cassie_sdf(name)
    desc = sdf_to_urdf(model, ROOT, strict=True)
    home = {f"{s}-{j}": v for s in SIDES for j, v in _GUESS.items()}
    home |= dict(zip(coordinate_joints(), stance(), strict=True))
    spec = parse_closure_spec({
        "format": FORMAT, "version": VERSION, "name": f"Cassie ({name}, pelvis fixed)",
        "urdf": Path(name).with_suffix(".urdf").name,
        "closures": list(desc.closures),
        "actuated_joints": list(coordinate_joints()),
        "coordinate_joints": list(coordinate_joints()),
        "reference_point": {"link": ROOT, "xyz": [0.0, 0.0, 0.0]},
        "gravity": list(GRAVITY),
        "home": home,
        "armature": {}, "limits": [], "friction": [],
    })
    return desc, spec


def srdf_state(name: str = SRDF_STATE) -> dict[str, float]:
    """1-DOF joint values (rad) of the group state ``name`` of example-robot-data's
    ``cassie_v2.srdf`` (written for ``cassie.sdf``; multi-value entries skipped)."""
    path = robot_data_file(CASSIE_SRDF)
    from urdf.readers.xmlsafe import load_xml

    root = load_xml(path, "SRDF")  # defusedxml, size bounded; DescriptionError naming the file
    for gs in root.iter("group_state"):
        if gs.get("name") == name:
            out = {}
            for j in gs.iter("joint"):
                vals = (j.get("value") or "").split()
                if len(vals) == 1:
                    out[j.get("name", "")] = float(vals[0])
            return out
    raise DescriptionError(f"{path.name}: no group_state {name!r}")


def stance() -> list[float]:
    """Coordinate values (rad) of the default stance, order of :func:`coordinate_joints`:
    hip pitch, knee and foot motors from the SRDF's "standing" state, hip roll, hip yaw
    and the knee spring at 0."""
    srdf = srdf_state()
    return [srdf[j] if j.split("-", 1)[1] in SRDF_MOTORS else 0.0 for j in coordinate_joints()]


# ----------------------------------------------------------------------------- command line
class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line and exit 2 (main), not argparse's usage dump
        raise _UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    """``python -m urdf.cassie``: write Cassie's URDF + closure file, or report what
    of each shipped Cassie SDF the project's format can represent."""
    p = _Parser(prog="python -m urdf.cassie", description=build_parser.__doc__)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", metavar="DIR", help="write SDF_NAME.urdf and SDF_NAME.closures.json into DIR")
    g.add_argument("--report", action="store_true",
                   help="list, for every Cassie SDF of example-robot-data, the tree, loops and unrepresented parts")
    p.add_argument("--sdf", default=CASSIE_SDF, metavar="NAME", help=f"Cassie SDF file name (default {CASSIE_SDF})")
    return p


def _fold(lines: list[str], width: int) -> list[str]:
    """Each line folded at word boundaries to ``width`` columns, continuation lines indented
    4 more than the line's own indent; joint names (``left-pitch-rod-joint``) and numbers are
    never split."""
    out = []
    for line in lines:
        indent = " " * (len(line) - len(line.lstrip(" ")))
        out += textwrap.wrap(line, width=width, subsequent_indent=indent + "    ", break_long_words=False,
                             break_on_hyphens=False) or [line]
    return out


def report_lines(width: int | None = None) -> list[str]:
    """One block per shipped Cassie SDF: counts, loop joints, what is not represented; folded
    to ``width`` columns (default: the terminal's, or $COLUMNS, or 80)."""
    width = width or shutil.get_terminal_size((80, 24)).columns
    out = []
    for path in cassie_files():
        model = load_sdf(path)
        desc = sdf_to_urdf(model, ROOT, strict=False)
        refused = desc.not_represented
        out.append(f"{path.name}: SDFormat {model.version}, {len(model.links)} links, "
                   f"{len(desc.tree.tree_joints)} tree joints, loops closed by "
                   + ", ".join(f"{n} ({model.joint(n).type})" for n in desc.tree.loop_joints))
        rows = sum(len(c.get("axes", range(3 if c["type"] == "point" else 6))) for c in desc.closures)
        out.append(f"  closures: {len(desc.closures)} ({rows} rows); springs: "
                   + ", ".join(f"{j} {k:g}" for j, (k, _) in desc.springs.items()))
        out.append("  representable: " + ("yes" if not refused else f"no ({len(refused)} parts)"))
        out += [f"  - {e}: {r}" for e, r in refused]
        out += [f"  note: {e}: {r}" for e, r in desc.notes if "damping" not in e and "spring_stiffness" not in e]
    return _fold(out, max(width, 40))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 bad input or unrepresentable SDF)."""
    try:
        args = build_parser().parse_args(argv)
    except _UsageError as exc:
        print(f"python -m urdf.cassie: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    try:
        if args.report:
            print("\n".join(report_lines()))
            return 0
        desc, spec = cassie_description(args.sdf)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        stem = Path(args.sdf).stem
        for t in write_new_files([(out / f"{stem}.urdf", desc.urdf), (out / f"{stem}.closures.json", spec.dumps())]):
            print(t)
        return 0
    except (PkmXvalError, OSError) as exc:
        print(f"python -m urdf.cassie: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
