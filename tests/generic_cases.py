"""A small generic mechanism with a friction element, for the tests of the generic road.

The crank-rocker four-bar of ``tests/data`` (conftest's ``fourbar_urdf_text`` and
``fourbar_closure_dict``: crank a, coupler b, rocker c, ground d, revolute axes +y, the
crank angle the task coordinate and the actuator) with one friction element, a
``revolute_pair`` on the coupler and rocker joints with radii ``RADII`` and viscous
coefficient ``MU_V`` only (``mu_c = 0``). Without Coulomb friction the element's
generalised forces are -mu_v r_j^2 qdot_j (Eq. 28) whatever the reactions, so by the
power balance the crank torque grows by

    dF = sum_j mu_v r_j^2 qdot_j^2 / thetadot        (N*m)

at every state: a closed form of what any route of the reference must add with
``friction=True``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from conftest import FOURBAR_DIMS, FOURBAR_MASSES, fourbar_closure_dict, fourbar_urdf_text

from compare.mechanisms import Coordinate, Mechanism, States
from compare.models import Batch
from compare.registry import Term
from urdf import parse_closure_spec

MU_V = 0.02  # N*m*s/rad per m^2 of radius: viscous coefficient of the pair
RADII = (0.4, 1.7)  # m: the pair's radii on the coupler and rocker joints (r != 1: Eq. 28's r^2 shows)
HOME = {"crank_joint": 1.05, "coupler_joint": -0.59, "rocker_joint": 1.31}
V_MAX, A_MAX = 0.5, 50.0  # rad/s, rad/s^2: random-state bounds, far apart so that a swap shows


@dataclass(frozen=True)
class FourBarParams:
    """The four-bar's lengths (m) and masses (kg); defaults those of tests/data."""

    a: float = FOURBAR_DIMS["a"]
    b: float = FOURBAR_DIMS["b"]
    c: float = FOURBAR_DIMS["c"]
    d: float = FOURBAR_DIMS["d"]
    m2: float = FOURBAR_MASSES["m2"]
    m3: float = FOURBAR_MASSES["m3"]
    m4: float = FOURBAR_MASSES["m4"]

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def closure_dict(p: FourBarParams, friction: bool = True) -> dict:
    data = fourbar_closure_dict(p.b, p.c, home=HOME)
    if friction:
        data["friction"] = [{"name": "coupler_rocker_pair", "type": "revolute_pair",
                             "joints": ["coupler_joint", "rocker_joint"], "radii": list(RADII),
                             "mu_c": 0.0, "mu_v": MU_V}]
    return data


def joint_rates(mech, params, x, xd, h: float = 1e-6) -> np.ndarray:
    """(N, 2) coupler and rocker joint rates (rad/s) by central differences (step ``h`` rad)
    of the solved joint angles in the crank angle, times thetadot."""
    from pinmodel import solve_state

    m = mech.dynamics(params).m
    iv = [m.v_index(j, "test") for j in ("coupler_joint", "rocker_joint")]
    out = []
    for xk, vk in zip(np.asarray(x)[:, 0], np.asarray(xd)[:, 0], strict=True):
        dq = (solve_state(m, [xk + h]).q - solve_state(m, [xk - h]).q) / (2 * h) * vk
        out.append(dq[iv])
    return np.array(out)


def friction_torque(qdot_coupler, qdot_rocker, thetadot):
    """The closed form of the module docstring (N*m)."""
    r1, r2 = RADII
    return MU_V * (r1 * r1 * np.square(qdot_coupler) + r2 * r2 * np.square(qdot_rocker)) / thetadot


class FrictionFourBar(Mechanism):
    """The crank-rocker with a viscous friction pair, as a generic mechanism (no explicit variant)."""

    name = "fourbar_friction"
    title = "crank-rocker four-bar with a viscous friction pair (test mechanism)"
    coordinates = (Coordinate("theta", "rad", "crank angle about +y from the ground line"),)
    terms = (
        Term("tau", "F", "crank torque", "-", unit="N*m", ref=lambda s: s.actuator_forces()),
        Term("J", "J", "crank rate = J thetadot", "-", unit="1", ref=lambda s: s.actuator_jacobian()),
        Term("M_CI", "M_CI", "joint-space inertia", "-", unit="kg*m^2", ref=lambda s: s.reduced().M_CI),
    )
    dataset_terms = ("tau",)

    def default_params(self) -> FourBarParams:
        return FourBarParams()

    def description(self, params):
        p = params
        return (fourbar_urdf_text(p.a, p.b, p.c, p.d, p.m2, p.m3, p.m4), parse_closure_spec(closure_dict(p)))

    def evaluate(self, variant, params, x, xdot, xddot, *, friction=False) -> Batch:
        x, xd, xdd = self.as_states(x, xdot, xddot)
        return Batch(variant, x, xd, xdd, {})

    def trajectory(self, n: int, params=None) -> States:
        """theta = 1 + 2 t + 0.1 sin(2 pi t) rad, t in [0, 1) s: the crank never stops (dF divides by thetadot)."""
        t = np.arange(n) * (1.0 / n)
        w = 2 * math.pi
        x = 1.0 + 2.0 * t + 0.1 * np.sin(w * t)
        xd = 2.0 + 0.1 * w * np.cos(w * t)
        xdd = -0.1 * w * w * np.sin(w * t)
        return States(x[:, None], xd[:, None], xdd[:, None], t, f"{n} samples of a turning crank")

    def random_box(self, params):
        return np.array([-math.pi]), np.array([math.pi]), V_MAX, A_MAX


MECHANISM = FrictionFourBar()
