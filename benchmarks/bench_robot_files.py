"""Cost per state of the reference on a large robot read from files (docs/benchmarks.md).

The robot: two planar legs (x-z plane) of K stacked parallelogram modules each. Module i
of a leg: from bar i, a left rod (revolute) carries bar i+1 (revolute), a right rod
(revolute) ends in a point closed on bar i+1 (a 3D point closure: 3 rows of rank 2, so
every loop has a redundant row). Per module 3 links, 3 joints, 1 loop, mobility 1,
actuated at the left rod. K = 9: 55 links, 54 joints, 18 loops (54 closure rows, 36
independent), 18 actuators = coordinates. Written as URDF + closure JSON (input (a))
into a temporary directory and read by urdf.readers.

    python benchmarks/bench_robot_files.py [--modules K] [--states N] [--cpu C]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from timing import best


def _link(name: str, m: float, L: float) -> str:
    izz = m * L * L / 12
    return (f'  <link name="{name}"><inertial><origin xyz="0 0 {L / 2!r}" rpy="0 0 0"/><mass value="{m}"/>'
            f'<inertia ixx="{izz!r}" ixy="0" ixz="0" iyy="{izz!r}" iyz="0" izz="{m * 1e-4!r}"/></inertial></link>\n')


def _rev(name: str, parent: str, child: str, xyz: str) -> str:
    return (f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="0 1 0"/>'
            '<limit lower="-3" upper="3" effort="100" velocity="10"/></joint>\n')


def robot(modules: int, out: Path) -> Path:
    """Write the robot's URDF and closure JSON into ``out``; the URDF's path."""
    L, w = 0.1, 0.06  # rod length and bar width, m
    parts = ['<?xml version="1.0"?>\n<robot name="ladder_legs">\n', _link("base", 5.0, 0.1)]
    closures, act, home = [], [], {}
    for leg, y in (("l", 0.15), ("r", -0.15)):
        bar = "base"
        for i in range(modules):
            rl, rr, nb = f"{leg}{i}_rodL", f"{leg}{i}_rodR", f"{leg}{i}_bar"
            # a bar's frame is at its left rod's top; its right end is w along its x
            off = f"{-w / 2} {y} 0" if bar == "base" else "0 0 0"
            offr = f"{w / 2} {y} 0" if bar == "base" else f"{w} 0 0"
            parts += [_rev(f"{rl}_joint", bar, rl, off), _link(rl, 0.2, L),
                      _rev(f"{nb}_joint", rl, nb, f"0 0 {L}"), _link(nb, 0.3, L),
                      _rev(f"{rr}_joint", bar, rr, offr), _link(rr, 0.2, L)]
            closures.append({"name": f"{leg}{i}_loop", "type": "point", "link1": rr, "xyz1": [0, 0, L],
                             "link2": nb, "xyz2": [w, 0, 0]})
            act.append(f"{rl}_joint")
            home[f"{rl}_joint"] = 0.1
            home[f"{rr}_joint"] = 0.1
            home[f"{nb}_joint"] = -0.1
            bar = nb
    parts.append("</robot>\n")
    urdf = out / "ladder_legs.urdf"
    urdf.write_text("".join(parts))
    (out / "ladder_legs.closures.json").write_text(json.dumps({
        "format": "pkm-xval-closures", "version": 1, "name": "ladder_legs", "urdf": urdf.name,
        "closures": closures, "actuated_joints": act, "coordinate_joints": act,
        "gravity": [0, 0, -9.81], "home": home}, indent=1))
    return urdf


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modules", type=int, default=9)
    ap.add_argument("--states", type=int, default=2000)
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this CPU")
    a = ap.parse_args()
    if a.cpu is not None:
        os.sched_setaffinity(0, {a.cpu})
    from compare.mechanisms.from_files.mechanism import RobotMechanism
    from urdf.readers.read import read_robot
    from urdf.validate import summarize_urdf

    with tempfile.TemporaryDirectory() as d:
        path = robot(a.modules, Path(d))
        t0 = time.perf_counter()
        mech = RobotMechanism(read_robot(path))
        rm = mech.redundant
        build = time.perf_counter() - t0
        info = summarize_urdf(mech.desc.urdf)
        print(f"robot: {len(info.link_names)} links, {rm.full.model.nv} joints, {len(rm.full.closure_frames)} loops, "
              f"{len(rm.rows.names)} closure rows ({rm.rows.rank} independent), {mech.nt} coordinates; "
              f"read + assembly + rank {build:.2f} s")
        st = mech.trajectory(a.states)
        from pinmodel.compiled import CompiledModel

        core = CompiledModel(rm.model)
        runs = [("python", min(200, a.states), lambda n: mech.reference_batch(
                    None, st.x[:n], st.xdot[:n], st.xddot[:n], backend="python"), "every generated term"),
                ("compiled", a.states, lambda n: mech.reference_batch(
                    None, st.x[:n], st.xdot[:n], st.xddot[:n], backend="compiled"), "every generated term"),
                ("compiled", a.states, lambda n: core.evaluate(st.x[:n], st.xdot[:n], st.xddot[:n]),
                 "core only (F, reactions, M_red, h, g, M_CI)")]
        for backend, n, run, what in runs:
            wall, cpu = best(lambda run=run, n=n: run(n), 3)
            print(f"{backend}, {what} ({len(mech.terms)} terms): {1e6 * wall / n:.0f} us/state wall, "
                  f"{1e6 * cpu / n:.0f} us/state cpu (best of 3, {n} states)")
        print(f"load average {os.getloadavg()[0]:.1f} ({os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
