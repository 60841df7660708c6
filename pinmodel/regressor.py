"""Derivatives of the driving forces with respect to every link's inertial parameters and the armature.

The tree's inverse dynamics is linear in the inertial parameters: RNEA(q, qdot, qddot) =
Y(q, qdot, qddot) pi (Pinocchio's ``computeJointTorqueRegressor``; per joint body 10
parameters in the joint frame: m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz
about the joint origin), plus armature_j qddot_j. The closed-loop inverse dynamics
solves [S^T J_c^T] [F; lambda] = RNEA (no friction, wrench or springs), so

    dF/dpi = (A^-1)[:na] Y,        dF/d armature_j = (A^-1)[:na, j] qddot_j,

exactly (F is linear in them). A URDF link rigidly attached to a joint body (fixed
joints are merged by Pinocchio) contributes its own parameters pi_l (same layout, link
frame, about the link origin) through the linear map pi_body += T_X pi_l of its
placement X in the joint frame, so dF/dpi_l = dF/dpi_body T_X.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinmodel.dynamics import Dynamics
from pinmodel.kinematics import ClosedLoopState

PARAMETERS = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")


def _transport(X: pin.SE3) -> np.ndarray:
    """T_X (10 x 10): the dynamic parameters of a body given in a frame placed at X,
    expressed in the parent frame. The map is linear; its columns are differences of the
    images of a physical inertia and of that inertia plus a unit parameter (exact up to
    rounding: the composite of Pinocchio's conversions is linear)."""
    base = pin.Inertia(1.0, np.array([0.1, -0.2, 0.3]), np.diag([2.0, 3.0, 4.0])).toDynamicParameters()
    f0 = X.act(pin.Inertia.FromDynamicParameters(base)).toDynamicParameters()
    T = np.empty((10, 10))
    for k in range(10):
        p = base.copy()
        p[k] += 1.0
        T[:, k] = X.act(pin.Inertia.FromDynamicParameters(p)).toDynamicParameters() - f0
    return T


@dataclass(frozen=True)
class InertialSensitivity:
    """dF/d(parameters) at one state.

    Attributes
    ----------
    links : link names (URDF links with a body frame), order of ``dF_dlink``.
    dF_dlink : (na, nlinks, 10) per link, parameters :data:`PARAMETERS` in the link frame
        about the link origin (SI: kg, kg*m, kg*m^2).
    joints : joint names, order of ``dF_darmature``.
    dF_darmature : (na, nv) per joint armature (kg*m^2 or kg).
    """

    links: tuple[str, ...]
    dF_dlink: np.ndarray
    joints: tuple[str, ...]
    dF_darmature: np.ndarray


def inertial_sensitivity(dyn: Dynamics, st: ClosedLoopState) -> InertialSensitivity:
    """dF/dpi for every link and dF/d armature at ``st`` (see the module docstring)."""
    m = dyn.m
    model, data = m.model, m.data
    pin.computeJointJacobians(model, data, st.q)
    pin.updateFramePlacements(model, data)
    A = np.zeros((dyn.nv, dyn.nv))
    A[m.act_v, np.arange(dyn.na)] = 1.0
    A[:, dyn.na:] = dyn.constraint_jacobian().T
    Ainv = np.linalg.inv(A)[: dyn.na]
    Y = pin.computeJointTorqueRegressor(model, data, st.q, st.qdot, st.qddot).copy()
    dF_body = (Ainv @ Y).reshape(dyn.na, model.njoints - 1, 10)
    links, out = [], []
    for link in m.link_names:
        fid = model.getFrameId(link)
        if fid >= len(model.frames) or model.frames[fid].type != pin.FrameType.BODY:
            continue
        f = model.frames[fid]
        links.append(link)
        if f.parentJoint == 0:  # fixed to the world: no motion, no force
            out.append(np.zeros((dyn.na, 10)))
            continue
        out.append(dF_body[:, f.parentJoint - 1] @ _transport(f.placement))
    dF_arm = Ainv * st.qddot[None, :]
    return InertialSensitivity(links=tuple(links), dF_dlink=np.stack(out, axis=1),
                               joints=tuple(model.names[1:]), dF_darmature=dF_arm)
