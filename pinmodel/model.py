"""URDF + loop-closure file -> Pinocchio model of a closed-loop mechanism.

Generic: nothing here knows the 3UPS/UP manipulator. The tree comes from the URDF,
everything else (closures, actuation, task coordinates, armature, gravity, limits,
friction elements) from the closure file (:mod:`urdf.closure`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from urdf.closure import ClosureSpec, load_closure_spec
from urdf.errors import DescriptionError
from urdf.files import MAX_DESCRIPTION_BYTES, read_text_file
from urdf.validate import summarize_urdf

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
POSITION_TOL = 1e-13  # m (or rad): Newton's stopping residual for a mechanism of 1 m or more


def mechanism_size(m: ClosedLoopModel, q: np.ndarray) -> float:
    """L: the largest distance of a joint or closure frame from the world origin at ``q``, m
    (1 m if everything sits at the origin)."""
    pin.forwardKinematics(m.model, m.data, q)
    pin.updateFramePlacements(m.model, m.data)
    pts = [m.data.oMi[j].translation for j in range(1, m.model.njoints)]
    pts += [m.data.oMf[f.frame_id].translation for _, f1, f2, _ in m.closure_frames for f in (f1, f2)]
    L = max((float(np.linalg.norm(p)) for p in pts), default=0.0)
    return L if L > 0 else 1.0


@dataclass(frozen=True)
class BodyPoint:
    """A frame of the Pinocchio model standing for a point/frame of a URDF link."""

    name: str
    link: str
    frame_id: int
    joint_id: int


class ClosedLoopModel:
    """A Pinocchio model of the open tree plus the closure description.

    Attributes
    ----------
    model : pinocchio.Model
        The open tree, with armature and gravity from the closure file.
    spec : ClosureSpec
        The parsed closure file.
    closure_frames : list[tuple[BodyPoint, BodyPoint, np.ndarray]]
        Per closure: the two frames and the selected constraint rows.
    act_v : np.ndarray
        Velocity indices of the actuated joints, actuator order.
    nc, nt : int
        Number of constraint rows and of task (generalised) coordinates.
    """

    def __init__(self, urdf_text: str, spec: ClosureSpec, *, check_dof: bool = True):
        # check_dof=False: the closure rows may be redundant and the coordinates fewer than
        # the mobility (pinmodel.redundancy builds such a model only to assemble and
        # choose independent rows; kinematics and dynamics need check_dof=True)
        info = summarize_urdf(urdf_text)
        try:
            model = pin.buildModelFromXML(urdf_text)
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError variants
            raise DescriptionError(f"Pinocchio cannot build the URDF: {exc}") from exc
        if model.nq != model.nv:
            raise DescriptionError(
                f"tree has nq = {model.nq} != nv = {model.nv}; only 1-DOF joints are supported"
            )
        self.model = model
        self.spec = spec
        self.urdf_text = urdf_text  # the compiled core (pinmodel.compiled) parses the same text
        self.inertials = dict(info.inertials)
        self.joint_names = list(model.names)
        self.link_names = list(info.link_names)
        model.gravity.linear = np.asarray(spec.gravity, dtype=float)
        for jname, value in spec.armature.items():
            model.armature[self.v_index(jname, "armature")] = value

        self.closure_frames = []
        for c in spec.closures:
            f1 = self._add_point(f"closure_{c.name}_1", c.link1, c.xyz1, f"closure {c.name!r}.link1")
            f2 = self._add_point(f"closure_{c.name}_2", c.link2, c.xyz2, f"closure {c.name!r}.link2")
            self.closure_frames.append((c, f1, f2, np.asarray(c.axes, dtype=int)))
        # no reference point (joint coordinates): the wrench point is the root link's origin
        ref_link = spec.reference_link or next(
            f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == 0
            and f.name in self.link_names)
        self.ref = self._add_point("reference_point", ref_link, spec.reference_xyz, "reference_point")
        self.ref_axes = np.asarray(spec.reference_axes, dtype=int)
        self.act_v = np.array([self.v_index(j, "actuated_joints") for j in spec.actuated_joints])
        self.coord_v = np.array([self.v_index(j, "coordinate_joints") for j in spec.coordinate_joints], dtype=int)
        self.nc = sum(len(ax) for *_, ax in self.closure_frames)
        self.nt = len(self.coord_v) if len(self.coord_v) else len(self.ref_axes)
        if check_dof and self.nc + self.nt != model.nv:
            raise DescriptionError(
                f"closure rows ({self.nc}) + task coordinates ({self.nt}) = {self.nc + self.nt} "
                f"must equal the tree DOF nv = {model.nv}"
            )
        if check_dof and len(self.act_v) != self.nt:
            raise DescriptionError(
                f"{len(self.act_v)} actuated joints for {self.nt} task coordinates: must be equal"
            )
        self.com_points = {}
        for link, ine in self.inertials.items():
            self.com_points[link] = self._add_point(f"com_{link}", link, ine.com, f"link {link!r}")
        self.body_frames = {
            link: self._add_point(f"body_{link}", link, (0.0, 0.0, 0.0), f"link {link!r}")
            for link in self.link_names
        }
        # limits as arrays: the check runs at every state
        self.joint_limits = [(lim, self.v_index(lim.joint, f"limit {lim.name!r}"))
                             for lim in spec.limits if lim.type == "joint"]
        self.cone_limits = [lim for lim in spec.limits if lim.type == "cone"]
        self.cone_frames = np.array([[self.body_frames[self._link(lim.link1, lim.name)].frame_id,
                                      self.body_frames[self._link(lim.link2, lim.name)].frame_id]
                                     for lim in self.cone_limits], dtype=int).reshape(-1, 2)
        axes = np.array([[lim.axis1, lim.axis2] for lim in self.cone_limits], dtype=float).reshape(-1, 2, 3)
        self.cone_axes = axes / np.linalg.norm(axes, axis=2, keepdims=True) if len(axes) else axes
        self.cone_max = np.array([lim.max for lim in self.cone_limits])
        self.cone_cos_max = np.cos(self.cone_max)
        self.cone_unique = sorted(set(self.cone_frames.ravel().tolist()))
        self.cone_index = np.searchsorted(self.cone_unique, self.cone_frames)
        self.q_lower = model.lowerPositionLimit.copy()
        self.q_upper = model.upperPositionLimit.copy()
        for el in spec.friction:  # fail at load time, not at the first friction solve
            for j in el.joints:
                self.v_index(j, f"friction element {el.name!r}")
        self.q_home = pin.neutral(model)
        for jname, value in spec.home.items():
            self.q_home[self.v_index(jname, "home")] = value
        self.data = model.createData()
        self.size = mechanism_size(self, self.q_home)
        # Newton's stopping residual: POSITION_TOL for mechanisms of a metre or more, relative
        # to the size below (a centimetre mechanism stopped at 1e-13 m kept a 4e-11 relative
        # error in its torques), never below the rounding of positions of that size
        self.position_tol = max(POSITION_TOL * min(1.0, self.size), 64 * np.finfo(float).eps * self.size)

    # ----------------------------------------------------------------- loading
    @classmethod
    def from_files(cls, urdf_path: str | Path, closure_path: str | Path) -> ClosedLoopModel:
        """Load a URDF and its closure file (:class:`DescriptionError` if malformed)."""
        text = read_text_file(urdf_path, f"URDF {str(urdf_path)!r}", DescriptionError, MAX_DESCRIPTION_BYTES,
                              hint="give a URDF file")
        return cls(text, load_closure_spec(closure_path))

    def _link(self, link: str, where: str) -> str:
        if link not in self.link_names:
            raise DescriptionError(f"{where}: link {link!r} is not in the URDF (links: {self.link_names})")
        return link

    def v_index(self, joint: str, where: str) -> int:
        """Velocity index of a 1-DOF joint named in the closure file."""
        if joint not in self.joint_names:
            raise DescriptionError(
                f"{where}: joint {joint!r} is not a moving joint of the URDF (joints: {self.joint_names[1:]})"
            )
        return int(self.model.idx_vs[self.model.getJointId(joint)])

    def _add_point(self, name: str, link: str, xyz, where: str) -> BodyPoint:
        self._link(link, where)
        model = self.model
        body = model.getFrameId(link)
        if body >= len(model.frames):
            raise DescriptionError(f"{where}: link {link!r} has no frame in the Pinocchio model")
        parent = model.frames[body]
        placement = parent.placement * pin.SE3(np.eye(3), np.asarray(xyz, dtype=float))
        # a massless point: adding its zero inertia to the joint's would still round the
        # joint's inertia (Pinocchio recombines centre of mass and rotational inertia)
        fid = model.addFrame(pin.Frame(name, parent.parentJoint, body, placement, pin.FrameType.OP_FRAME), False)
        return BodyPoint(name, link, fid, parent.parentJoint)
