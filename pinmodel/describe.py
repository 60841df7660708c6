"""What a robot description holds, as the reference sees it: the facts of ``pkm-xval describe``.

From a :class:`urdf.readers.description.RobotDescription`: bodies, joints, total mass,
loops and closure rows; at the assembled home (:mod:`pinmodel.redundancy`) the
independent and redundant rows with the rank tolerance, the mobility (tree DOF minus
independent rows), the actuated joints, the idle DOFs with the joints they turn, and
whether the actuation gives unique driving forces. The rank conditions are those of
RBDL's ``isConstrainedSystemFullyActuated``: with S the actuated-joint selection and
J_c the independent closure rows, the actuator and closure forces [F; lambda] of

    [S^T  J_c^T] [F; lambda] = tau      (nv equations)

exist for every tau iff rank [S^T J_c^T] = nv, and are unique iff the rank equals
na + (independent rows). Idle DOFs count as coordinates with zero force (pinmodel.idle).

Mass checks: principal moments that no rigid body has (negative, or violating the
triangle inequality I1 + I2 >= I3), and masses implausible beside the rest (the
largest over the smallest mass above :data:`FRAME_MASS` exceeds :data:`MASS_RATIO`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pinmodel.redundancy import RANK_TOL, RedundantModel, actuation_rank
from urdf.readers.description import RobotDescription
from urdf.validate import summarize_urdf

MASS_RATIO = 1e4
#: m: a robot larger than this (its size: the scale of its closure translation rows) is taken
#: as written in millimetres; the largest industrial robots reach a few metres
SIZE_MAX = 20.0
FRAME_MASS = 1e-8  # kg: exporters give frame links placeholder masses (onshape-to-robot: 1e-9)
TRIANGLE_TOL = 1e-9  # relative: I1 + I2 >= I3 (1 - TRIANGLE_TOL)


@dataclass(frozen=True)
class RobotFacts:
    """The facts of one description (SI; angles rad). ``to_dict`` is the JSON of
    ``describe --json``."""

    name: str
    source: str
    kind: str
    links: int
    massive_links: int
    joints: tuple[str, ...]
    total_mass: float
    closures: tuple[dict, ...]
    rows: int
    independent: int
    redundant_rows: tuple[str, ...]
    rank_tol: float
    mobility: int
    actuators: tuple[str, ...]
    idle: tuple[dict, ...]
    idle_joints: tuple[str, ...]
    actuation_rank: int
    forces_exist: bool
    forces_unique: bool
    home: dict
    gap: float
    length: float
    inertia_problems: tuple[str, ...]
    mass_problems: tuple[str, ...]
    missing_meshes: tuple[str, ...]
    notes: tuple[tuple[str, str], ...]
    not_represented: tuple[tuple[str, str], ...]
    springs: dict = field(default_factory=dict)
    dampers: dict = field(default_factory=dict)
    #: SI unit of the coordinate of each joint with a spring or damper ("rad" or "m"; JSON key
    #: passive_joint_units, beside springs and damper_units)
    passive_joint_units: dict = field(default_factory=dict)
    error: str = ""

    def spring_units(self, joint: str) -> tuple[str, str, str]:
        """(stiffness, reference, damping) units of ``joint``'s spring and damper, SI."""
        u = self.passive_joint_units.get(joint, "")
        force = "N*m" if u == "rad" else "N" if u == "m" else "N or N*m"
        per = f"/{u}" if u else " per unit"
        return f"{force}{per}", u, f"{force}*s{per}"

    @property
    def size_problems(self) -> tuple[str, ...]:
        """The size when no robot is that large (a file written in millimetres)."""
        if np.isfinite(self.length) and self.length > SIZE_MAX:
            return (f"{self.length:.4g} m across, larger than any robot (> {SIZE_MAX:g} m): the file's lengths are "
                    "read as metres (SI); were they written in millimetres?",)
        return ()

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["size_problems"] = list(self.size_problems)
        d["notes"] = [{"element": e, "what": w} for e, w in self.notes]
        d["not_represented"] = [{"element": e, "why": w} for e, w in self.not_represented]
        d["springs"] = {j: {"stiffness": k, "reference": r, "stiffness_unit": self.spring_units(j)[0],
                            "reference_unit": self.spring_units(j)[1]} for j, (k, r) in self.springs.items()}
        d["damper_units"] = {j: self.spring_units(j)[2] for j in self.dampers}
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d


def _inertia_problems(inertials) -> tuple[list[str], list[str]]:
    bad, masses = [], {}
    for link, ine in inertials.items():
        masses[link] = ine.mass
        ev = np.linalg.eigvalsh(0.5 * (ine.inertia + ine.inertia.T))
        if ev[0] < 0:
            bad.append(f"{link}: principal moment {ev[0]:.3g} kg*m^2 < 0")
        elif ev[2] > (ev[0] + ev[1]) * (1 + TRIANGLE_TOL):
            bad.append(f"{link}: principal moments {ev[0]:.3g}, {ev[1]:.3g}, {ev[2]:.3g} kg*m^2 violate "
                       "I1 + I2 >= I3")
    ratio = []
    pos = {k: v for k, v in masses.items() if v > FRAME_MASS}
    if pos:
        hi, lo = max(pos, key=pos.get), min(pos, key=pos.get)
        if pos[hi] > MASS_RATIO * pos[lo]:
            ratio.append(f"{lo} {pos[lo]:.3g} kg beside {hi} {pos[hi]:.3g} kg: ratio {pos[hi] / pos[lo]:.3g} "
                         f"> {MASS_RATIO:g} (a units slip?)")
    return bad, ratio


def describe(desc: RobotDescription, rank_tol: float = RANK_TOL) -> RobotFacts:
    """The facts of ``desc``. A description that cannot be made solvable (not
    assemblable, wrong counts, deficient actuation) still gets its static facts, with
    the reason in ``error``."""
    from urdf.errors import PkmXvalError

    info = summarize_urdf(desc.urdf)
    bad, ratio = _inertia_problems(info.inertials)
    spec = desc.spec
    base = dict(name=spec.name, source=desc.source, kind=desc.kind, links=len(info.link_names),
                massive_links=sum(1 for i in info.inertials.values() if i.mass > 0),
                total_mass=float(sum(i.mass for i in info.inertials.values())),
                closures=tuple({"name": c.name, "type": c.type, "link1": c.link1, "link2": c.link2,
                                "rows": len(c.axes)} for c in spec.closures),
                rows=sum(len(c.axes) for c in spec.closures), rank_tol=rank_tol, actuators=spec.actuated_joints,
                inertia_problems=tuple(bad), mass_problems=tuple(ratio), missing_meshes=desc.missing_meshes,
                notes=desc.notes, not_represented=desc.not_represented, springs=dict(desc.springs),
                dampers=dict(desc.dampers))
    try:
        rm = RedundantModel(desc.urdf, spec, rank_tol)
    except PkmXvalError as exc:
        from pinmodel.redundancy import closure_rows

        try:
            rows, full = closure_rows(desc.urdf, spec, rank_tol)
        except PkmXvalError:
            from pinmodel.model import ClosedLoopModel

            full = ClosedLoopModel(desc.urdf, spec, check_dof=False)
            base["passive_joint_units"] = _units(full.model, desc)
            return RobotFacts(**base, joints=tuple(full.model.names[1:]), independent=0, redundant_rows=(),
                              mobility=-1, idle=(), idle_joints=(), actuation_rank=-1, forces_exist=False,
                              forces_unique=False, home={}, gap=float("nan"), length=float("nan"), error=str(exc))
        k, nv = actuation_rank(full, rows.q_home)
        base["passive_joint_units"] = _units(full.model, desc)
        return RobotFacts(**base, joints=tuple(full.model.names[1:]), independent=rows.rank,
                          redundant_rows=tuple(f"{c}.{a}" for c, a in (rows.names[i] for i in rows.redundant)),
                          mobility=rows.mobility, idle=(), idle_joints=(), actuation_rank=-1, forces_exist=False,
                          forces_unique=False, home=_home(full, rows.q_home), gap=rows.gap, length=rows.length,
                          error=str(exc))
    r = rm.rows
    k, nv = actuation_rank(rm.model, r.q_home)
    n_unknown = len(rm.model.act_v) + rm.model.nc  # idle joints count as (zero-force) actuators
    base["passive_joint_units"] = _units(rm.full.model, desc)
    return RobotFacts(**base, joints=tuple(rm.full.model.names[1:]), independent=r.rank,
                      redundant_rows=tuple(f"{c}.{a}" for c, a in (r.names[i] for i in r.redundant)),
                      mobility=r.mobility, idle=tuple({"joints": m} for m in rm.idle_motions),
                      idle_joints=rm.idle_joints, actuation_rank=k, forces_exist=k == nv,
                      forces_unique=k == n_unknown, home=_home(rm.full, r.q_home), gap=r.gap, length=r.length)


def _units(model, desc) -> dict:
    """The coordinate unit of each joint with a spring or damper (see :func:`coordinate_unit`)."""
    from pinmodel.kinematics import coordinate_unit

    out = {}
    for j in {*desc.springs, *desc.dampers}:
        if model.existJointName(j):
            out[j] = coordinate_unit(model, model.joints[model.getJointId(j)].idx_v)
    return out


def _home(full, q) -> dict:
    return {n: float(q[full.model.idx_vs[full.model.getJointId(n)]]) for n in full.model.names[1:]}
