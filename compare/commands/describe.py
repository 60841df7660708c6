"""``pkm-xval describe PATH [--json] [--write DIR]``: what was read from a robot's files.

Text (folded to 80 columns) or one JSON object (keys of
:meth:`pinmodel.describe.RobotFacts.to_dict`: ``mobility``, ``idle``, ``actuators``, ...).
``--write DIR`` writes the translation, ``<name>.urdf`` + ``<name>.closures.json``
(input (a), home = the assembled configuration so that the branch is kept), after every
check passed and never over an existing file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import textwrap
from pathlib import Path

from compare.mechanisms.from_files.inputs import add_robot_file_options, read_robot_args

WIDTH = 80


def build_describe_parser(p: argparse.ArgumentParser) -> None:
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("path", metavar="PATH", nargs="?", help="robot files: URDF (+ closure JSON or robot.yaml), "
                       "MJCF, SDF, or a directory holding them")
    # every other command takes a robot as --robot PATH: describe takes it so too
    where.add_argument("--robot", metavar="PATH", dest="robot_path", help="the same as PATH")
    add_robot_file_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--write", metavar="DIR", help="write the translation (URDF + closure JSON) into DIR")


def _wrap(head: str, text: str) -> list[str]:
    # joint names carry hyphens (Cassie's left-knee-op): a name folds whole, never at them
    return textwrap.wrap(text, WIDTH, initial_indent=head, subsequent_indent=" " * min(len(head), 4),
                         break_on_hyphens=False, break_long_words=False) or [head]


def _num(v: float) -> str:
    return f"{v:.6g}" if abs(v) > 1e-13 else "0"  # assembly rounding (1e-16) is no value


def _n(k: int, word: str) -> str:
    return f"{k} {word}" + ("" if k == 1 else "s")


def describe_lines(f) -> list[str]:
    """The text of ``describe`` (lines of at most 80 columns)."""
    out = _wrap("robot: ", f"{f.name} ({f.kind}, {f.source})")
    out += _wrap("bodies: ", f"{f.links} links ({f.massive_links} with mass), {len(f.joints)} moving joints, "
                 f"total mass {_num(f.total_mass)} kg")
    out += _wrap("loops: ", f"{_n(len(f.closures), 'closure')}, {_n(f.rows, 'closure row')}")
    for c in f.closures:
        out += _wrap("  ", f"{c['name']}: {c['type']}, {c['link1']} - {c['link2']}, {c['rows']} rows")
    if f.mobility >= 0:
        out += _wrap("rows at home: ", f"{f.independent} independent, {len(f.redundant_rows)} redundant "
                     f"(rank tolerance {f.rank_tol:g} of the largest singular value of J_c, translation rows "
                     f"divided by the size {_num(f.length)} m)")
        if f.redundant_rows:
            out += _wrap("  redundant: ", ", ".join(f.redundant_rows))
            out += _wrap("  closure forces: ", "unique on the independent rows (terms lam_<closure>); over every "
                         "row least-norm, NOT unique (terms lam_ln_<closure>; only J_c^T lam is determined)")
        out += _wrap("mobility: ", f"{f.mobility} (tree DOF {len(f.joints)} - {f.independent} independent rows)")
    out += _wrap("actuated joints: ", ", ".join(f.actuators))
    if f.idle:
        out += _wrap("idle DOFs: ", f"{len(f.idle)}, coordinates {', '.join(f.idle_joints)} (rates part of the "
                     "state, zero by default, states-file columns <joint>_dot; accelerations from the dynamics)")
        for k, m in enumerate(f.idle):
            out += _wrap(f"  idle {k + 1}, the joint rates of its motion: ",
                         ", ".join(f"{j} {_num(v)}" for j, v in m["joints"].items()))
    elif f.mobility >= 0 and not f.error:
        out.append("idle DOFs: none")
    if f.actuation_rank >= 0:
        verdict = ("unique" if f.forces_unique else "not unique") if f.forces_exist else "cannot produce every motion"
        out += _wrap("driving forces: ", f"{verdict} (rank [S^T J_c^T] = {f.actuation_rank}, tree DOF "
                     f"{len(f.joints)}; RBDL's isConstrainedSystemFullyActuated conditions)")
    if f.home:
        out += _wrap("assembled home: ", ", ".join(f"{j} = {_num(v)}" for j, v in f.home.items())
                     + f" (largest closure gap {f.gap:.2g})")
    for p in f.inertia_problems:
        out += _wrap("inertia: ", p + " (no rigid body has it; kept as given)")
    for p in f.mass_problems:
        out += _wrap("mass: ", p)
    for p in f.size_problems:
        out += _wrap("size: ", p)
    if f.missing_meshes:
        out += _wrap("meshes: ", f"{_n(len(f.missing_meshes), 'mesh file')} not found (e.g. {f.missing_meshes[0]}); "
                     "meshes do not enter the dynamics")
    for j, (k, r) in f.springs.items():
        ku, ru, _ = f.spring_units(j)
        out += _wrap("spring: ", f"{j}: stiffness {_num(k)} {ku}, reference {_num(r)} {ru} (a force of the state; "
                     "its generalised force is the term Q_passive)")
    for j, d in f.dampers.items():
        out += _wrap("damper: ", f"{j}: {_num(d)} {f.spring_units(j)[2]} (a force of the state; term Q_passive)")
    for e, w in f.notes:
        out += _wrap("note: ", f"{e}: {w}")
    for e, w in f.not_represented:
        out += _wrap("not represented: ", f"{e}: {w}")
    return out


def closure_force_terms(f) -> list[dict]:
    """The closure-force terms of ``mechanisms --terms --robot``: per closure ``lam_<closure>``
    (independent rows, unique) and, where rows are redundant, ``lam_ln_<closure>`` (every
    row, least-norm: ``unique`` false)."""
    from compare.mechanisms.from_files.terms import _ident

    dropped = {c["name"] for c in f.closures
               if sum(r.rsplit(".", 1)[0] == c["name"] for r in f.redundant_rows) == c["rows"]}
    out = [{"term": f"lam_{_ident(c['name'])}", "closure": c["name"], "rows": "independent", "unique": True}
           for c in f.closures if c["name"] not in dropped]
    if f.redundant_rows:
        out += [{"term": f"lam_ln_{_ident(c['name'])}", "closure": c["name"], "rows": "all", "unique": False,
                 "note": "least-norm choice among equivalent forces; only J_c^T lam is determined"}
                for c in f.closures]
    return out


def translation(desc, facts) -> tuple[str, str, str]:
    """(file stem, URDF text, closure JSON text) of ``describe --write``."""
    from urdf.readers.passive import with_dampers

    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", desc.spec.name or Path(desc.source).stem) or "robot"
    # the file's dampers and springs go with it: the URDF's <dynamics damping>, the closure
    # file's "springs" (a URDF has no element for a spring)
    spec = dataclasses.replace(desc.spec, urdf=f"{stem}.urdf", home=dict(facts.home) or dict(desc.spec.home),
                               springs=dict(desc.springs))
    return stem, with_dampers(desc.urdf, desc.dampers, f"{stem}.urdf"), spec.dumps()


def _finite(x):
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def run_describe(args) -> int:
    """Print the facts; exit 2 (one line on stderr, after the facts) when the description
    cannot be evaluated, and then write nothing."""
    import sys

    from compare.terminal import say
    from pinmodel.describe import describe
    from urdf.files import require_directory, write_new_files

    desc = read_robot_args(args.path if args.path is not None else args.robot_path, args)
    facts = describe(desc)
    paths = []
    if args.write is not None and not facts.error:
        require_directory(args.write, "--write")
        stem, urdf, closures = translation(desc, facts)
        out = Path(args.write)
        out.mkdir(parents=True, exist_ok=True)
        paths = write_new_files([(out / f"{stem}.urdf", urdf), (out / f"{stem}.closures.json", closures)], "--write")
    if args.json:
        d = _finite(facts.to_dict())
        d["closure_forces"] = closure_force_terms(facts)
        d["written"] = [str(p) for p in paths]
        print(json.dumps(d))
    else:
        for line in describe_lines(facts):
            print(line)
        for p in paths:
            print(f"written: {p}")
    if facts.error:
        say(f"pkm-xval describe: error: {desc.source}: {' '.join(facts.error.split())}"
            + (" (nothing written)" if args.write is not None else ""), sys.stderr)
        return 2
    return 0
