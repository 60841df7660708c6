"""A second closed-loop mechanism with textbook answers: the planar four-bar linkage.

tests/data/fourbar.urdf (+ fourbar.closures.json) is a crank-rocker in the x-z plane
(crank a = 0.10, coupler b = 0.35, rocker c = 0.25, ground d = 0.30 m; Grashof,
a + b < c + d with the crank the shortest link). The tree is ground -> crank ->
coupler and ground -> rocker; a point closure between the coupler tip and the rocker
tip, restricted to the plane's axes x and z ("axes": [0, 2]), closes the loop. The
crank joint is the generalised coordinate and the actuator.

Textbook plane: (X, Y) = (x, -z), angles counter-clockwise from the ground line
O2 -> O4 (a rotation q about +y takes x to -z). theta2 = q_crank, theta3 = q_crank +
q_coupler, theta4 = q_rocker. Closed forms: R. L. Norton, Design of Machinery,
Eqs. 4.8-4.13 (Freudenstein), 6.18 (velocities), 7.12 (accelerations).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pinmodel import ClosedLoopModel, Dynamics, solve_state
from urdf import parse_closure_spec
from urdf.errors import AssemblyError

G0 = 9.81  # gravity along world +z = textbook -Y ("down")


def _wrap(x):
    return math.remainder(x, 2 * math.pi)


def freudenstein(a, b, c, d, t2, branch=-1):
    """theta3, theta4 of the four-bar (Norton Eqs. 4.10, 4.13); branch -1 = open."""
    K1, K2, K3 = d / a, d / c, (a * a - b * b + c * c + d * d) / (2 * a * c)
    A = math.cos(t2) - K1 - K2 * math.cos(t2) + K3
    B = -2 * math.sin(t2)
    C = K1 - (K2 + 1) * math.cos(t2) + K3
    t4 = 2 * math.atan2(-B + branch * math.sqrt(B * B - 4 * A * C), 2 * A)
    K4, K5 = d / b, (c * c - d * d - a * a - b * b) / (2 * a * b)
    D = math.cos(t2) - K1 + K4 * math.cos(t2) + K5
    E = -2 * math.sin(t2)
    F = K1 + (K4 - 1) * math.cos(t2) + K5
    t3 = 2 * math.atan2(-E + branch * math.sqrt(E * E - 4 * D * F), 2 * D)
    return t3, t4


def velocities(a, b, c, t2, t3, t4, w2):
    """omega3, omega4 (Norton Eq. 6.18)."""
    w3 = a * w2 / b * math.sin(t4 - t2) / math.sin(t3 - t4)
    w4 = a * w2 / c * math.sin(t2 - t3) / math.sin(t4 - t3)
    return w3, w4


def accelerations(a, b, c, t2, t3, t4, w2, w3, w4, al2):
    """alpha3, alpha4 (Norton Eq. 7.12)."""
    A, B = c * math.sin(t4), b * math.sin(t3)
    C = (a * al2 * math.sin(t2) + a * w2**2 * math.cos(t2) + b * w3**2 * math.cos(t3)
         - c * w4**2 * math.cos(t4))
    D, E = c * math.cos(t4), b * math.cos(t3)
    F = (a * al2 * math.cos(t2) - a * w2**2 * math.sin(t2) - b * w3**2 * math.sin(t3)
         + c * w4**2 * math.sin(t4))
    return (C * D - A * F) / (A * E - B * D), (C * E - B * F) / (A * E - B * D)


def _angles(m, q):
    names = ("crank_joint", "coupler_joint", "rocker_joint")
    iv = {n: int(m.model.idx_vs[m.model.getJointId(n)]) for n in names}
    return q[iv["crank_joint"]], q[iv["crank_joint"]] + q[iv["coupler_joint"]], q[iv["rocker_joint"]], iv


@pytest.fixture(scope="module")
def crank_rocker(fourbar_files):
    return ClosedLoopModel.from_files(*fourbar_files)


def test_data_files_are_the_documented_linkage(fourbar_files, fourbar_text, fourbar_closure, fourbar_dims,
                                               fourbar_masses, crank_rocker):
    """The data files are the generator's crank-rocker (Grashof), loaded into a 3-DOF
    tree with 2 closure rows and 1 coordinate."""
    urdf_path, closure_path = fourbar_files
    dims, masses = fourbar_dims, fourbar_masses
    assert urdf_path.read_text() == fourbar_text(dims["a"], dims["b"], dims["c"], dims["d"], **masses)
    data = json.loads(closure_path.read_text())
    want = fourbar_closure(dims["b"], dims["c"], home=data["home"])
    assert parse_closure_spec(data) == parse_closure_spec(want)
    L = sorted(dims.values())
    assert L[0] == dims["a"] and L[0] + L[3] < L[1] + L[2]  # Grashof crank-rocker
    m = crank_rocker
    assert (m.model.nv, m.nc, m.nt) == (3, 2, 1)


def test_crank_rocker_positions_velocities_accelerations(crank_rocker, fourbar_dims):
    """A full crank turn (continuation from the closure file's home): theta4 satisfies
    Freudenstein's equation K1 cos t4 - K2 cos t2 + K3 = cos(t2 - t4) and equals its
    closed-form open-branch root; theta3 likewise; omega3/omega2, omega4/omega2 and
    alpha3, alpha4 equal the textbook loop-closure formulas; the rocker oscillates
    between its textbook extreme angles. Measured: Freudenstein residual 1.7e-15,
    angles 8.9e-16 rad, ratios 7.8e-16, accelerations 5.3e-15 rad/s^2."""
    a, b, c, d = (fourbar_dims[k] for k in "abcd")
    K1, K2, K3 = d / a, d / c, (a * a - b * b + c * c + d * d) / (2 * a * c)
    m = crank_rocker
    q = None
    t4s = []
    for t2 in np.linspace(-math.pi, math.pi, 37):
        w2, al2 = 1.7, -2.3
        st = solve_state(m, [t2], [w2], [al2], q_guess=q)
        q = st.q
        th2, th3, th4, iv = _angles(m, st.q)
        assert st.closure_residual <= 1e-12
        assert th2 == t2
        assert K1 * math.cos(th4) - K2 * math.cos(th2) + K3 == pytest.approx(math.cos(th2 - th4), abs=1e-12)
        f3, f4 = freudenstein(a, b, c, d, t2)
        assert _wrap(th4 - f4) == pytest.approx(0.0, abs=1e-12)
        assert _wrap(th3 - f3) == pytest.approx(0.0, abs=1e-12)
        w3, w4 = velocities(a, b, c, f2 := t2, f3, f4, w2)
        assert st.qdot[iv["crank_joint"]] == w2
        assert st.qdot[iv["rocker_joint"]] / w2 == pytest.approx(w4 / w2, abs=1e-12)
        w3_ref = st.qdot[iv["crank_joint"]] + st.qdot[iv["coupler_joint"]]
        assert w3_ref / w2 == pytest.approx(w3 / w2, abs=1e-12)
        assert st.J[0, 0] == 1.0
        al3, al4 = accelerations(a, b, c, f2, f3, f4, w2, w3, w4, al2)
        assert st.qddot[iv["rocker_joint"]] == pytest.approx(al4, abs=1e-11)
        assert st.qddot[iv["crank_joint"]] + st.qddot[iv["coupler_joint"]] == pytest.approx(al3, abs=1e-11)
        t4s.append(_wrap(th4))
    # rocker extremes: crank and coupler collinear (extended / overlapped)
    lo = math.pi - math.acos((c * c + d * d - (a + b) ** 2) / (2 * c * d))
    hi = math.pi - math.acos((c * c + d * d - (b - a) ** 2) / (2 * c * d))
    assert min(t4s) >= lo - 1e-12 and max(t4s) <= hi + 1e-12
    assert min(t4s) < lo + 0.02 and max(t4s) > hi - 0.02


def _crank_rocker_energy(dims, masses, t2, w2):
    """T + V of the crank-rocker from the textbook kinematics (uniform bars:
    I_G = m L^2/12; crank and rocker rotate about fixed pivots, the coupler moves
    with its centroid at mid-span)."""
    a, b, c, d = (dims[k] for k in "abcd")
    m2, m3, m4 = masses["m2"], masses["m3"], masses["m4"]
    t3, t4 = freudenstein(a, b, c, d, t2)
    w3, w4 = velocities(a, b, c, t2, t3, t4, w2)
    u = lambda t: np.array([math.cos(t), math.sin(t)])  # noqa: E731
    n = lambda t: np.array([-math.sin(t), math.cos(t)])  # noqa: E731
    v_G3 = a * w2 * n(t2) + 0.5 * b * w3 * n(t3)
    T = 0.5 * (m2 * a * a / 3 * w2**2 + m3 * v_G3 @ v_G3 + m3 * b * b / 12 * w3**2 + m4 * c * c / 3 * w4**2)
    Y = np.array([0.5 * a * u(t2)[1], a * u(t2)[1] + 0.5 * b * u(t3)[1], 0.5 * c * u(t4)[1]])
    V = G0 * np.array([m2, m3, m4]) @ Y
    return T + V


def test_crank_rocker_torque_by_power_balance(crank_rocker, fourbar_dims, fourbar_masses):
    """tau omega2 = d(T + V)/dt with T, V from the textbook kinematics, theta2(t) =
    theta0 + w t + al t^2/2, d/dt by a 4th-order central difference (h = 1e-3 s);
    forward dynamics returns the crank acceleration. Measured: <= 4e-11 relative."""
    m = crank_rocker
    dyn = Dynamics(m)
    h = 1e-3
    q = None
    for t0, w, al in [(0.3, 2.0, 1.5), (1.9, -1.2, 3.0), (-2.4, 3.1, -4.0), (3.0, 0.8, 0.0)]:
        def E(t, t0=t0, w=w, al=al):
            th = t0 + w * t + 0.5 * al * t * t
            return _crank_rocker_energy(fourbar_dims, fourbar_masses, th, w + al * t)

        st = solve_state(m, [t0], [w], [al], q_guess=q)
        q = st.q
        tau = dyn.inverse(st).F[0]
        dE = (-E(2 * h) + 8 * E(h) - 8 * E(-h) + E(-2 * h)) / (12 * h)
        assert tau * w == pytest.approx(dE, rel=1e-9, abs=1e-10)
        assert dyn.task_acceleration(st, dyn.forward(st, [tau]))[0] == pytest.approx(al, abs=1e-9)


@pytest.mark.parametrize("theta", [0.3, 0.7, 1.5, 2.5, 3.0, -0.5, -1.5, -2.8])
def test_parallelogram_crank_torque_closed_form(fourbar_text, fourbar_closure, theta):
    """Parallelogram (crank = rocker = r, coupler = ground = L), uniform bars.

    Derivation: theta4 = theta2 = theta and theta3 = 0, so the coupler translates and
    each of its points moves like the crank tip, speed r thetadot. Kinetic energy
    T = 1/2 (I_O2 + I_O4 + m3 r^2) thetadot^2 with I_O = m r^2/3 (uniform bar about its
    end): the inertia is constant, so no velocity terms. Potential energy with gravity
    g "down" (-Y): V = g (m2 r/2 + m3 r + m4 r/2) sin(theta). Lagrange:
        tau = (I_O2 + I_O4 + m3 r^2) thetaddot + g r (m2/2 + m3 + m4/2) cos(theta).
    Also M_red = I_O2 + I_O4 + m3 r^2. Measured: <= 5.6e-16 relative."""
    r, L = 0.15, 0.40
    m2, m3, m4 = 1.0, 2.0, 1.5
    spec = parse_closure_spec(fourbar_closure(L, r, home={"crank_joint": 1.0, "coupler_joint": -1.0,
                                                          "rocker_joint": 1.0}))
    m = ClosedLoopModel(fourbar_text(r, L, r, L, m2, m3, m4), spec)
    dyn = Dynamics(m)
    I_eq = m2 * r * r / 3 + m4 * r * r / 3 + m3 * r * r
    # initial guess on the parallelogram branch, in the same half-turn as theta (the
    # branch can change at the change points theta = 0, pi)
    guess = math.copysign(1.0, theta) * np.array([1.0, -1.0, 1.0])
    for thd, thdd in [(0.0, 0.0), (1.3, 0.0), (-0.7, 2.1), (2.5, -3.3)]:
        st = solve_state(m, [theta], [thd], [thdd], q_guess=guess)
        th2, th3, th4, _ = _angles(m, st.q)
        assert _wrap(th4 - th2) == pytest.approx(0, abs=1e-12) and _wrap(th3) == pytest.approx(0, abs=1e-12)
        tau = dyn.inverse(st).F[0]
        want = I_eq * thdd + G0 * r * (m2 / 2 + m3 + m4 / 2) * math.cos(theta)
        assert tau == pytest.approx(want, rel=1e-12, abs=1e-12)
        red = dyn.reduced(st)
        assert red.M_red[0, 0] == pytest.approx(I_eq, rel=1e-12)
        assert red.h[0] == pytest.approx(0.0, abs=1e-12)
        assert dyn.task_acceleration(st, dyn.forward(st, [tau]))[0] == pytest.approx(thdd, abs=1e-9)


def test_parallelogram_regular_pose_from_home_is_not_reported_singular(fourbar_text, fourbar_closure):
    """From the closure file's home (theta = 1), theta = -1.5 must either assemble (on
    either branch) or fail with AssemblyError; the pose itself is regular. (Regression:
    the damped Newton steps from theta = 1 land exactly on the change point theta = 0,
    where K is exactly singular; _newton used to turn that LinAlgError of an *iterate*
    into SingularPoseError.)"""
    r, L = 0.15, 0.40
    spec = parse_closure_spec(fourbar_closure(L, r, home={"crank_joint": 1.0, "coupler_joint": -1.0,
                                                          "rocker_joint": 1.0}))
    m = ClosedLoopModel(fourbar_text(r, L, r, L, 1.0, 2.0, 1.5), spec)
    assert solve_state(m, [-1.5], q_guess=np.array([-1.0, 1.0, -1.0])).cond_K < 100  # regular
    try:
        st = solve_state(m, [-1.5])
    except AssemblyError:
        return
    assert st.closure_residual <= 1e-12
