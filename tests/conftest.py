"""Fixtures of the independent test suite of the Pinocchio reference (pinmodel).

Everything the tests compare the reference against is built here from docs/mechanism.md
(sections 1-4), never from the reference's own code:

- ``indep``: a numpy-only model of the 3UPS/UP written from the formulas of docs/mechanism.md
  (inverse kinematics of Eq. 2, body placements, kinetic and potential energy).
  It is differentiated by complex steps, so its Jacobians are exact to rounding
  and the second derivatives (finite differences of exact Jacobians) are
  accurate to ~1e-9 relative.
- ``pin_tree``: a Pinocchio model built directly from the generated URDF text
  (not the reference's model object), for "forward kinematics done by us".
- ``fourbar_*``: the planar four-bar linkage of tests/data and text generators for
  variants of it.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import urdf
from pinmodel import ReferenceModel

# the suite never reads or writes the user's cache of validated URDFs (urdf.validate): each
# test sees yourdfpy validate; tests of the cache set their own directory
os.environ["PKM_XVAL_CACHE"] = "off"

DATA = Path(__file__).with_name("data")
CS_H = 1e-30  # complex-step size: derivative exact to rounding


# ----------------------------------------------------------------------------- helpers
def _rx(c, s):
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.array([[one, zero, zero], [zero, c, -s], [zero, s, c]])


def _ry(c, s):
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.array([[c, zero, s], [zero, one, zero], [-s, zero, c]])


def _rz(c, s):
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.array([[c, -s, zero], [s, c, zero], [zero, zero, one]])


def _vee(W):
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2.0


class IndepPKM:
    """The 3UPS/UP written from docs/mechanism.md (sections 2-4), numpy only.

    Works with complex arguments (every formula is algebraic or uses functions that
    have complex extensions), so ``jacobians`` uses complex-step differentiation.
    Body list: 3 cylinders, 3 rods, the UP leg and the platform; the massless
    U-joint cross links carry no energy.
    """

    def __init__(self, p: urdf.MechanismParams):
        self.p = p
        s, c = math.sin(math.pi / 6), math.cos(math.pi / 6)
        tri = np.array([[-1.0, 0.0, 0.0], [s, -c, 0.0], [s, c, 0.0]])  # Eq. (1)
        self.b = p.b * tri
        self.a0 = p.a * tri
        # tangential convention: x_i = Z x b_i/|b_i|, frame Rz(psi_i) of {B}
        self.x_axes = np.array([np.cross([0.0, 0.0, 1.0], bi / np.linalg.norm(bi)) for bi in self.b])
        self.psi = np.arctan2(self.x_axes[:, 1], self.x_axes[:, 0])
        self.g = np.asarray(p.gravity, dtype=float)
        self.M_s = (2.0 * math.pi / p.p) ** 2 * p.I_mi  # Eq. (26)
        self.names = ([f"L{i + 1}_cylinder" for i in range(3)] + [f"L{i + 1}_rod" for i in range(3)]
                      + ["UP_leg", "platform"])
        self.mass = np.array([p.m_u] * 3 + [p.m_l] * 3 + [p.m_c, p.m])
        self.inertia = ([np.array(p.I_u)] * 3 + [np.array(p.I_l)] * 3 + [np.array(p.I_c), np.array(p.I_m)])

    # --------------------------------------------------------------- positions
    def platform_rotation(self, r):
        """R = Rx(alpha) Ry(beta) with R ez = e4 = r/|r| (docs/mechanism.md section 2), no angles."""
        e4 = r / np.sqrt(r @ r)
        cb = np.sqrt(e4[1] ** 2 + e4[2] ** 2)
        return _rx(e4[2] / cb, -e4[1] / cb) @ _ry(cb, e4[0])

    def legs(self, r):
        """Per leg: (l_i, e_i, R_i) with R_i = Rz(psi_i) Rx(t1) Ry(t2), R_i ez = e_i."""
        R = self.platform_rotation(r)
        out = []
        for i in range(3):
            d = r + R @ self.a0[i] - self.b[i]  # l_i e_i = r_A + a_i - b_i (Eq. 2)
            l = np.sqrt(d @ d)
            e = d / l
            Rz = _rz(math.cos(self.psi[i]), math.sin(self.psi[i]))
            dl = Rz.T @ e  # = (sin t2, -sin t1 cos t2, cos t1 cos t2)
            c2 = np.sqrt(1.0 - dl[0] ** 2)
            out.append((l, e, Rz @ _rx(dl[2] / c2, -dl[1] / c2) @ _ry(c2, dl[0])))
        return out

    def joint_q(self, r):
        """Tree coordinates by joint name (real r only), from the docs/mechanism.md inverse map."""
        r = np.asarray(r, dtype=float)
        e4 = r / np.linalg.norm(r)
        q = {"UP_u1": math.atan2(-e4[1], e4[2]), "UP_u2": math.asin(e4[0]), "UP_prismatic": np.linalg.norm(r)}
        for i, (l, e, _) in enumerate(self.legs(r)):
            Rz = _rz(math.cos(self.psi[i]), math.sin(self.psi[i]))
            dl = Rz.T @ e
            q[f"L{i + 1}_u1"] = math.atan2(-dl[1], dl[2])
            q[f"L{i + 1}_u2"] = math.asin(dl[0])
            q[f"L{i + 1}_prismatic"] = float(l)
        return q

    def lengths(self, r):
        return np.array([leg[0] for leg in self.legs(r)])

    def bodies(self, r):
        """(centroids (8, 3), rotations (8, 3, 3)) in the order of ``names``."""
        p = self.p
        R = self.platform_rotation(r)
        legs = self.legs(r)
        e4 = r / np.sqrt(r @ r)
        coms = [self.b[i] + p.l_u2 * e for i, (_, e, _) in enumerate(legs)]
        coms += [self.b[i] + (l - p.l_r1) * e for i, (l, e, _) in enumerate(legs)]
        coms += [r - (p.l_m + p.l_c1) * e4, r]
        rots = [Ri for (_, _, Ri) in legs] * 2 + [R, R]
        return np.array(coms), np.array(rots)

    def sphere_points(self, r):
        """Spherical-joint centres: platform side r_A + R a0_i and rod side b_i + l_i e_i."""
        R = self.platform_rotation(r)
        plat = np.array([r + R @ a for a in self.a0])
        rod = np.array([self.b[i] + l * e for i, (l, e, _) in enumerate(self.legs(r))])
        return plat, rod

    # --------------------------------------------------------------- derivatives
    def jacobians(self, r):
        """Exact (complex-step) Jacobians w.r.t. r_A of every centroid (8, 3, 3), every
        body angular velocity (8, 3, 3) and the leg lengths (3, 3)."""
        r = np.asarray(r, dtype=float)
        Jc = np.zeros((8, 3, 3))
        Jw = np.zeros((8, 3, 3))
        Jl = np.zeros((3, 3))
        _, R0 = self.bodies(r)
        for k in range(3):
            rc = r.astype(complex)
            rc[k] += 1j * CS_H
            coms, rots = self.bodies(rc)
            Jc[:, :, k] = coms.imag / CS_H
            for b in range(8):
                Jw[b, :, k] = _vee((rots[b].imag / CS_H) @ R0[b].T)
            Jl[:, k] = self.lengths(rc).imag / CS_H
        return Jc, Jw, Jl

    def q_jacobian(self, r, joint_names):
        """d q / d r_A (nv x 3) in the order ``joint_names`` (4th-order central
        differences of the exact angle map, h = 1e-4 m: error ~1e-12)."""
        h = 1e-4
        out = np.zeros((len(joint_names), 3))
        for k in range(3):
            dr = np.zeros(3)
            dr[k] = h
            qs = {s: self.joint_q(r + s * dr) for s in (-2, -1, 1, 2)}
            out[:, k] = [(-qs[2][n] + 8 * qs[1][n] - 8 * qs[-1][n] + qs[-2][n]) / (12 * h)
                         for n in joint_names]
        return out

    def mass_matrix(self, r):
        """Task-space inertia: sum over bodies of m Jc^T Jc + Jw^T (R I R^T) Jw, plus the
        screw-drive armature M_s Jl^T Jl. T = 0.5 v^T M v."""
        Jc, Jw, Jl = self.jacobians(r)
        _, rots = self.bodies(np.asarray(r, dtype=float))
        M = self.M_s * Jl.T @ Jl
        for b in range(8):
            Iw = rots[b] @ self.inertia[b] @ rots[b].T
            M += self.mass[b] * Jc[b].T @ Jc[b] + Jw[b].T @ Iw @ Jw[b]
        return M

    def kinetic_energy_by_body(self, r, v):
        """T body by body: 0.5 m |v_c|^2 + 0.5 w^T I w, plus 0.5 M_s sum ldot_i^2."""
        Jc, Jw, Jl = self.jacobians(r)
        _, rots = self.bodies(np.asarray(r, dtype=float))
        T = 0.5 * self.M_s * np.sum((Jl @ v) ** 2)
        for b in range(8):
            vc, w = Jc[b] @ v, Jw[b] @ v
            T += 0.5 * self.mass[b] * vc @ vc + 0.5 * w @ (rots[b] @ self.inertia[b] @ rots[b].T) @ w
        return T

    def potential_energy(self, r):
        coms, _ = self.bodies(np.asarray(r, dtype=float))
        return -float(np.sum(self.mass * (coms @ self.g)))

    def jacobian_rates(self, r, v, h=1e-3):
        """d/dt of (Jc, Jw, Jl) along r_A' = v: 4th-order central differences of the
        exact Jacobians in the direction v (truncation ~(h |v|)^4 ~ 1e-13)."""
        Js = {s: self.jacobians(r + s * h * v) for s in (-2, -1, 1, 2)}
        return tuple((-Js[2][k] + 8 * Js[1][k] - 8 * Js[-1][k] + Js[-2][k]) / (12 * h) for k in range(3))

    def centroid_accelerations(self, r, v, a):
        """(8, 3) a_c = Jc a + (dJc/dt) v."""
        return self.jacobians(r)[0] @ a + self.jacobian_rates(r, v)[0] @ v

    def angular_accelerations(self, r, v, a):
        """(8, 3) omegadot = Jw a + (dJw/dt) v."""
        return self.jacobians(r)[1] @ a + self.jacobian_rates(r, v)[1] @ v

    def length_accelerations(self, r, v, a):
        """(3,) Lddot = Jl a + (dJl/dt) v."""
        return self.jacobians(r)[2] @ a + self.jacobian_rates(r, v)[2] @ v


def trajectory(t):
    """Eq. (31): X = 0.3 cos(0.4 pi t), Y = 0.3 sin(0.4 pi t), Z = 1.3 m (SI)."""
    w = 0.4 * math.pi
    c, s = math.cos(w * t), math.sin(w * t)
    return (np.array([0.3 * c, 0.3 * s, 1.3]), np.array([-0.3 * w * s, 0.3 * w * c, 0.0]),
            np.array([-0.3 * w * w * c, -0.3 * w * w * s, 0.0]))


def fourbar_urdf_text(a, b, c, d, m2, m3, m4, width=0.01):
    """URDF of a planar four-bar in the x-z plane (revolute axes along +y).

    Links: ``ground``; ``crank`` (length a, joint ``crank_joint`` at O2 = origin);
    ``coupler`` (length b, joint ``coupler_joint`` at the crank tip); ``rocker``
    (length c, joint ``rocker_joint`` at O4 = (d, 0, 0)). Every bar lies along its
    local x axis from its joint; uniform thin bars: mass m, centroid at mid-length,
    I_yy = m L^2 / 12 about the centroid (the in-plane moment). A rotation q about +y
    turns x towards -z, so the textbook plane is (X, Y) = (x, -z) and q is the
    textbook angle measured counter-clockwise from the ground line O2 -> O4.
    """
    def bar(name, L, m):
        ixx = m * width**2 / 12
        iyy = m * L**2 / 12
        izz = ixx + iyy
        return (f'  <link name="{name}">\n    <inertial>\n      <origin xyz="{L / 2!r} 0 0" rpy="0 0 0"/>\n'
                f'      <mass value="{m!r}"/>\n'
                f'      <inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/>\n'
                "    </inertial>\n  </link>\n")

    def joint(name, parent, child, x):
        return (f'  <joint name="{name}" type="revolute">\n    <parent link="{parent}"/>\n'
                f'    <child link="{child}"/>\n    <origin xyz="{x!r} 0 0" rpy="0 0 0"/>\n'
                '    <axis xyz="0 1 0"/>\n'
                '    <limit lower="-20.0" upper="20.0" effort="1000.0" velocity="100.0"/>\n  </joint>\n')

    return ('<?xml version="1.0"?>\n<!-- planar four-bar linkage in the x-z plane, SI units -->\n'
            '<robot name="fourbar">\n  <link name="ground"/>\n'
            + joint("crank_joint", "ground", "crank", 0.0) + bar("crank", a, m2)
            + joint("coupler_joint", "crank", "coupler", a) + bar("coupler", b, m3)
            + joint("rocker_joint", "ground", "rocker", d) + bar("rocker", c, m4)
            + "</robot>\n")


def fourbar_closure_dict(b, c, gravity=(0.0, 0.0, 9.81), home=None):
    """Closure file (schema of urdf/closure.py) for :func:`fourbar_urdf_text`."""
    return {
        "format": "pkm-xval-closures", "version": 1, "name": "planar four-bar", "urdf": "fourbar.urdf",
        "closures": [{"name": "coupler_rocker_pin", "type": "point",
                      "link1": "coupler", "xyz1": [b, 0.0, 0.0],
                      "link2": "rocker", "xyz2": [c, 0.0, 0.0], "axes": [0, 2]}],
        "actuated_joints": ["crank_joint"],
        "coordinate_joints": ["crank_joint"],
        "reference_point": {"link": "crank", "xyz": [0.0, 0.0, 0.0]},
        "gravity": list(gravity),
        "home": dict(home or {}),
        "armature": {}, "limits": [], "friction": [],
    }


# crank-rocker of tests/data: crank a, coupler b, rocker c, ground d (Grashof: a + b < c + d)
FOURBAR_DIMS = {"a": 0.10, "b": 0.35, "c": 0.25, "d": 0.30}
FOURBAR_MASSES = {"m2": 1.2, "m3": 2.5, "m4": 1.8}


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def params():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return urdf.default_params()


@pytest.fixture(scope="session")
def ref():
    return ReferenceModel.default()


@pytest.fixture(scope="session")
def indep(params):
    return IndepPKM(params)


@pytest.fixture(scope="session")
def urdf_text(params):
    return urdf.make_urdf(params)


@pytest.fixture(scope="session")
def pin_tree(urdf_text):
    """Our own Pinocchio model of the open tree (gravity/armature untouched)."""
    model = pin.buildModelFromXML(urdf_text)
    return model, model.createData()


@pytest.fixture(scope="session")
def traj():
    return trajectory


@pytest.fixture(scope="session")
def workspace_points():
    """A few reproducible poses of the paper's workspace (Z 1.2..1.4 m, |X|, |Y| <= 0.3 m)."""
    rng = np.random.default_rng(20240611)
    pts = np.column_stack([rng.uniform(-0.3, 0.3, 12), rng.uniform(-0.3, 0.3, 12), rng.uniform(1.2, 1.4, 12)])
    return np.vstack([[0.0, 0.0, 1.3], [0.3, 0.0, 1.3], [0.0, -0.3, 1.25], pts])


@pytest.fixture(scope="session")
def random_states(workspace_points):
    """(r, v, a) triples: workspace poses with random velocities and accelerations."""
    rng = np.random.default_rng(7)
    return [(r, rng.normal(0, 0.3, 3), rng.normal(0, 0.8, 3)) for r in workspace_points[:6]]


@pytest.fixture(scope="session")
def fourbar_dims():
    return dict(FOURBAR_DIMS)


@pytest.fixture(scope="session")
def fourbar_masses():
    return dict(FOURBAR_MASSES)


@pytest.fixture(scope="session")
def fourbar_files():
    return DATA / "fourbar.urdf", DATA / "fourbar.closures.json"


@pytest.fixture(scope="session")
def fourbar_text():
    return fourbar_urdf_text


@pytest.fixture(scope="session")
def fourbar_closure():
    return fourbar_closure_dict


# ----------------------------------------------------------------------------- mechanism plugins
FIVEBAR = Path(__file__).resolve().parents[1] / "docs" / "examples" / "fivebar"


def install_fake_distribution(tmp: Path, dist: str, entry: str) -> Path:
    """Make ``importlib.metadata`` see an installed distribution with one
    ``pkm_xval.mechanisms`` entry point, exactly as ``pip install`` leaves it."""
    info = tmp / f"{dist}-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text(f"[pkm_xval.mechanisms]\n{entry}\n")
    return tmp


@pytest.fixture
def fivebar_installed(tmp_path, monkeypatch):
    """The worked example docs/examples/fivebar as an installed plugin, for one test."""
    import compare.mechanisms as mechanisms

    monkeypatch.syspath_prepend(str(FIVEBAR))
    monkeypatch.syspath_prepend(str(install_fake_distribution(tmp_path, "pkm_xval_fivebar",
                                                              "fivebar = pkm_xval_fivebar.mechanism:MECHANISM")))
    mechanisms.refresh()
    yield mechanisms.get("fivebar")
    mechanisms.refresh()
