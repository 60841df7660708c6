"""The options that name a robot's files, and reading them (``--robot PATH`` and ``describe PATH``)."""

from __future__ import annotations

import argparse
import functools
import math

from urdf.errors import DescriptionError
from urdf.readers.description import RobotDescription


def add_robot_file_options(p: argparse.ArgumentParser) -> None:
    """``--closures``, ``--actuated``, ``--fastened``, ``--task`` (the PATH itself is the caller's)."""
    p.add_argument("--closures", metavar="FILE",
                   help="closure JSON of a URDF (default: <stem>.closures.json beside it)")
    p.add_argument("--actuated", metavar="J1,J2", default="",
                   help="actuated joints, actuator order (onshape-to-robot URDF, SDF; MJCF: its <actuator>)")
    p.add_argument("--fastened", metavar="NAME,...", default="",
                   help="onshape closing_<NAME> mates that are fastened (6D closure; default: ball)")
    p.add_argument("--home", metavar="J=V,...",
                   help="joint values (rad or m) the loops are closed from: picks the assembly branch (default: "
                   "the closure file's home, else zero)")
    p.add_argument("--task", metavar="LINK[:x,y,z]",
                   help="coordinates = world position of a point of LINK (offset in m; default: the actuated "
                   "joints)")


def parse_task(text: str | None) -> tuple[str, tuple[float, float, float]] | None:
    """``LINK`` or ``LINK:x,y,z`` (m) -> (link, offset)."""
    if text is None:
        return None
    link, _, rest = text.partition(":")
    if not link:
        raise DescriptionError(f"--task {text!r}: must be LINK or LINK:x,y,z (offset in m)")
    if not rest:
        return link, (0.0, 0.0, 0.0)
    try:
        xyz = tuple(float(v) for v in rest.split(","))
    except ValueError:
        xyz = ()
    if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
        raise DescriptionError(f"--task {text!r}: the offset must be 3 finite numbers x,y,z (m)")
    return link, xyz  # type: ignore[return-value]


def _names(text: str) -> tuple[str, ...]:
    return tuple(n.strip() for n in text.split(",") if n.strip()) if text else ()


def parse_home(text: str | None) -> dict[str, float]:
    """``J1=V1,J2=V2`` (rad or m) -> {joint: value}."""
    if not text:
        return {}
    out = {}
    for item in text.split(","):
        name, eq, value = item.partition("=")
        try:
            v = float(value)
        except ValueError:
            v = math.nan
        if not eq or not name.strip() or not math.isfinite(v):
            raise DescriptionError(f"--home {text!r}: {item!r} must be JOINT=VALUE with a finite value (rad or m)")
        if name.strip() in out:
            raise DescriptionError(f"--home {text!r}: joint {name.strip()!r} is given twice")
        out[name.strip()] = v
    return out


def read_robot_args(path: str, args: argparse.Namespace) -> RobotDescription:
    """The description of ``path`` with the options of :func:`add_robot_file_options`
    (``--home`` overrides the home of the description joint by joint)."""
    import dataclasses

    from urdf.readers.read import read_robot
    from urdf.readers.urdf_tree import parse_urdf_tree

    home = parse_home(getattr(args, "home", None))
    desc = read_robot(path, closures=getattr(args, "closures", None), actuated=_names(getattr(args, "actuated", "")),
                      fastened=_names(getattr(args, "fastened", "")), task=parse_task(getattr(args, "task", None)))
    if home:
        tree = parse_urdf_tree(desc.urdf, desc.source)
        for j in home:
            tree.moving_joint(j, "--home")
        _home_in_radians(tree, home)
        desc = dataclasses.replace(desc, spec=dataclasses.replace(desc.spec, home={**desc.spec.home, **home}))
    return desc


def add_robot_option(p: argparse.ArgumentParser) -> None:
    """``--robot PATH`` beside ``--mechanism``, with the options of :func:`add_robot_file_options`."""
    g = p.add_argument_group("a robot from its own files (docs/robots-from-files.md)")
    g.add_argument("--robot", metavar="PATH", help="robot files instead of an installed --mechanism: URDF (+ "
                   "closure JSON or robot.yaml), onshape-to-robot URDF, MJCF, SDF, or a directory")
    add_robot_file_options(g)


def mechanism_of(args: argparse.Namespace):
    """The mechanism of a command: ``--robot PATH`` (a :class:`RobotMechanism`) or
    ``--mechanism NAME`` (installed; default the paper's)."""
    from compare.mechanisms import get

    robot = getattr(args, "robot", None)
    if robot is None:
        for opt in ("closures", "task", "home"):
            if getattr(args, opt, None) is not None:
                raise DescriptionError(f"--{opt} applies to --robot PATH only")
        for opt in ("actuated", "fastened"):
            if getattr(args, opt, ""):
                raise DescriptionError(f"--{opt} applies to --robot PATH only")
        return get(getattr(args, "mechanism", None))
    if getattr(args, "mechanism", None) is not None:
        raise DescriptionError("--robot and --mechanism: give one of them")
    from compare.mechanisms.from_files.mechanism import RobotMechanism

    mech = RobotMechanism(read_robot_args(robot, args))
    _warn_size(mech)
    return mech


def _warn_size(mech) -> None:
    """A robot larger than any robot (a file written in millimetres): said on stderr by
    every command, as ``describe`` says it (its dynamics still solve, so only the size tells)."""
    import sys

    from compare.terminal import say
    from pinmodel.describe import SIZE_MAX

    length = mech.redundant.rows.length
    if length > SIZE_MAX:
        say(f"pkm-xval: warning: {mech.desc.source}: {length:.4g} m across, larger than any robot (> {SIZE_MAX:g} m): "
            "the file's lengths are read as metres (SI); were they written in millimetres?", sys.stderr)


def _home_in_radians(tree, home: dict) -> None:
    """``--home`` angles over 2 pi of a revolute joint: degrees, said with the radians."""
    import math

    for j, v in home.items():
        el = tree.joints.get(j)
        if el is not None and el.get("type") in ("revolute", "continuous") and abs(v) > 2 * math.pi:
            raise DescriptionError(f"--home {j}={v:g}: rad outside [-2 pi, 2 pi]; --home is in radians (SI): did "
                                   f"you mean {j}={math.radians(v):.6g}?")


ROBOT_OPTIONS = ("closures", "actuated", "fastened", "task", "home")


def robot_options(args: argparse.Namespace) -> tuple[tuple[str, str], ...]:
    """``--robot PATH`` and its options as a hashable tuple (for jobs handed to workers);
    empty without ``--robot``. The path is made absolute (workers may run elsewhere)."""
    from pathlib import Path

    robot = getattr(args, "robot", None)
    if robot is None:
        return ()
    out = [("robot", str(Path(robot).resolve()))]
    for opt in ROBOT_OPTIONS:
        v = getattr(args, opt, None)
        if v:
            out.append((opt, str(Path(v).resolve()) if opt == "closures" else str(v)))
    return tuple(out)


@functools.lru_cache(maxsize=8)
def mechanism_from_options(mechanism: str | None, robot: tuple[tuple[str, str], ...] = ()):
    """The mechanism of :func:`mechanism_of` from ``--mechanism`` or :func:`robot_options`
    (a worker process rebuilds a robot once)."""
    if robot:
        d = dict(robot)
        return mechanism_of(argparse.Namespace(robot=d["robot"], mechanism=None,
                                               **{k: d.get(k, "" if k in ("actuated", "fastened") else None)
                                                  for k in ROBOT_OPTIONS}))
    from compare.mechanisms import get

    return get(mechanism)


def description_digest(mech) -> str:
    """sha256 of a robot's translated description (URDF + closure spec): a dataset resumed
    after its files changed is refused, not mixed."""
    import hashlib

    desc = getattr(mech, "desc", None)
    if desc is None:
        return ""
    return hashlib.sha256((desc.urdf + desc.spec.dumps()).encode()).hexdigest()
