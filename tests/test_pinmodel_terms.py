"""The generic builders of pinmodel/terms.py, on both backends, on the crank-rocker four-bar.

Every builder is checked against the positions alone: our own Pinocchio tree of the same
URDF (built here, forward kinematics only) placed at the closed-loop configurations the
solver finds at x - h, x, x + h (central differences in x for the Jacobians) and along
the path x(t) = x0 + xdot t (second differences in t for the drifts Jdot xdot, i.e. the
accelerations at xddot = 0), and the frames the URDF declares: a link's origin is its
joint's frame, its centroid the bar's midpoint (L/2 on the link's x axis), its angle
the rotation about +y. The reactions obey Newton's law for each body with accelerations
from second differences in time, and a revolute joint's moment about its axis is its
generalised force (the actuator torque at the crank, zero at the passive joints).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from pinmodel import ClosedLoopModel, Dynamics, solve_state
from pinmodel.terms import CompiledTerms, StateTerms, batch_terms
from urdf import parse_closure_spec

LINKS = ("crank", "coupler", "rocker")
JOINTS = ("crank_joint", "coupler_joint", "rocker_joint")
H_X = 1e-6  # rad: step of the central differences in x
H_T = 1e-4  # s: step of the second differences in time
# states (theta, thetadot, thetaddot): both directions, across the crank's turn
STATES = np.array([[0.4, 1.3, -2.1], [1.05, -0.7, 3.2], [2.3, 2.2, 0.9], [-2.6, -1.6, -1.4]])


@pytest.fixture(scope="module")
def fourbar(fourbar_dims, fourbar_masses):
    from conftest import fourbar_closure_dict, fourbar_urdf_text

    d = fourbar_dims
    text = fourbar_urdf_text(d["a"], d["b"], d["c"], d["d"], **fourbar_masses)
    home = {"crank_joint": 1.05, "coupler_joint": -0.59, "rocker_joint": 1.31}
    spec = parse_closure_spec(fourbar_closure_dict(d["b"], d["c"], home=home))
    m = ClosedLoopModel(text, spec)
    own = pin.buildModelFromXML(text)
    assert list(own.names) == list(m.model.names)  # same joint order: q means the same
    return m, Dynamics(m), own


def _poses(fourbar, dims, x_values):
    """World poses of every link at the closed-loop configurations of ``x_values``:
    {link: (origin (n, 3), centroid (n, 3), angle about +y (n,))} from our own tree."""
    m, _, own = fourbar
    data = own.createData()
    lengths = {"crank": dims["a"], "coupler": dims["b"], "rocker": dims["c"]}
    out = {k: ([], [], []) for k in LINKS}
    q = None
    for x in x_values:
        st = solve_state(m, [x], q_guess=q)
        q = st.q
        pin.framesForwardKinematics(own, data, st.q)
        for link in LINKS:
            M = data.oMf[own.getFrameId(link)]
            out[link][0].append(M.translation.copy())
            out[link][1].append(M.act(np.array([lengths[link] / 2, 0.0, 0.0])))
            out[link][2].append(math.atan2(M.rotation[0, 2], M.rotation[0, 0]))
    return {k: tuple(np.array(v) for v in vals) for k, vals in out.items()}


def _unwrap_angle(a):
    return np.unwrap(a)


def _fd_expectations(fourbar, dims, x0, xd):
    """Per link: Jacobians d(.)/dx of origin, centroid, angle and their drifts
    d^2(.)/dt^2 along x0 + xd t (xddot = 0), all by differences of positions."""
    xs = [x0 - H_X, x0 + H_X]
    ts = np.array([-H_T, 0.0, H_T])
    P = _poses(fourbar, dims, xs)
    T = _poses(fourbar, dims, x0 + xd * ts)
    out = {}
    for link in LINKS:
        (o, c, a), (ot, ct, at) = P[link], T[link]
        a, at = _unwrap_angle(a), _unwrap_angle(at)
        jac = [(v[1] - v[0]) / (2 * H_X) for v in (o, c, a)]
        drift = [(v[2] - 2 * v[1] + v[0]) / H_T**2 for v in (ot, ct, at)]
        out[link] = {"origin": (jac[0], drift[0]), "centroid": (jac[1], drift[1]), "angle": (jac[2], drift[2])}
    return out


def _views(fourbar, backend, X, XD, XDD, **options):
    m, dyn, _ = fourbar
    if backend == "compiled":
        ct = CompiledTerms(dyn, X, XD, XDD, **options)
        return [ct.at(k) for k in range(len(X))]
    return [StateTerms.at(dyn, solve_state(m, X[k], XD[k], XDD[k]), **options) for k in range(len(X))]


def _close(got, want, rtol, scale=None):
    got, want = np.asarray(got, float), np.asarray(want, float)
    s = scale if scale is not None else max(float(np.abs(want).max()), 1e-300)
    assert got.shape == want.shape
    assert np.abs(got - want).max() <= rtol * s, (got, want)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_each_frame_builder_gives_the_velocities_and_drifts_of_the_frame_asked_for(fourbar, fourbar_dims, backend):
    """angular_jacobian, centroid_jacobian, origin_jacobian of every link: J_X equals the
    derivative in x of that frame's position (angle about +y for the angular rows, whose
    x and z rows are zero in this planar linkage), Jdot_X xdot its acceleration along
    the path at xddot = 0, both at xddot != 0 (the drift must not carry J xddot)."""
    views = _views(fourbar, backend, STATES[:, :1], STATES[:, 1:2], STATES[:, 2:])
    for (x0, xd, _), s in zip(STATES, views, strict=True):
        want = _fd_expectations(fourbar, fourbar_dims, x0, xd)
        for link in LINKS:
            w = want[link]
            Jw, dw = s.angular_jacobian(link)
            _close(Jw, np.array([[0.0], [w["angle"][0]], [0.0]]), 1e-7, scale=abs(w["angle"][0]) + 1)
            _close(dw, np.array([0.0, w["angle"][1], 0.0]), 2e-5,
                   scale=abs(w["angle"][1]) + 1)
            for what, fn in (("centroid", s.centroid_jacobian), ("origin", s.origin_jacobian)):
                J, drift = fn(link)
                _close(J[:, 0], w[what][0], 1e-7, scale=np.abs(w[what][0]).max() + 0.01)
                _close(drift, w[what][1], 2e-5, scale=np.abs(w[what][1]).max() + 0.01)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_actuator_drift_is_jdot_xdot_not_the_actuator_acceleration(fourbar, backend):
    """The crank angle is both the coordinate and the actuator: J = 1 and Jdot xdot = 0 at
    any xddot (the actuator's acceleration is xddot itself)."""
    for s in _views(fourbar, backend, STATES[:, :1], STATES[:, 1:2], STATES[:, 2:]):
        assert np.array_equal(s.actuator_jacobian(), [[1.0]])
        assert np.array_equal(s.actuator_drift(), [0.0])


def _accelerations(fourbar, dims, x0, xd, xdd):
    """Centroid accelerations (world, m/s^2) by second differences along x0 + xd t + xdd t^2 / 2."""
    ts = np.array([-H_T, 0.0, H_T])
    T = _poses(fourbar, dims, x0 + xd * ts + 0.5 * xdd * ts**2)
    return {link: (T[link][1][2] - 2 * T[link][1][1] + T[link][1][0]) / H_T**2 for link in LINKS}


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_each_joint_reaction_belongs_to_its_joint(fourbar, fourbar_dims, fourbar_masses, backend):
    """Newton for each bar with the reaction the parent exerts through each joint:
    crank: F(crank_joint) - F(coupler_joint) + m2 g = m2 a_C2; coupler: F(coupler_joint) +
    f_cl + m3 g = m3 a_C3 (f_cl the closure force on the coupler, link1 of the closure,
    rows x and z); rocker: F(rocker_joint) - f_cl + m4 g = m4 a_C4. About each joint's axis
    (+y) the moment is the joint's generalised force: the crank torque, zero at the
    passive joints."""
    m, _, _ = fourbar
    g = np.array(m.spec.gravity)
    mass = {"crank": fourbar_masses["m2"], "coupler": fourbar_masses["m3"], "rocker": fourbar_masses["m4"]}
    for (x0, xd, xdd), s in zip(STATES, _views(fourbar, backend, STATES[:, :1], STATES[:, 1:2], STATES[:, 2:]),
                                strict=True):
        acc = _accelerations(fourbar, fourbar_dims, x0, xd, xdd)
        F = {j: s.joint_reaction(j)[0] for j in JOINTS}
        Mom = {j: s.joint_reaction(j)[1] for j in JOINTS}
        lam = s.closure_force("coupler_rocker_pin")
        f_cl = np.array([lam[0], 0.0, lam[1]])
        scale = max(np.abs(v).max() for v in F.values())
        net = {"crank": F["crank_joint"] - F["coupler_joint"], "coupler": F["coupler_joint"] + f_cl,
               "rocker": F["rocker_joint"] - f_cl}
        for link in LINKS:
            _close(net[link] + mass[link] * g, mass[link] * acc[link], 1e-6, scale=scale)
        tau = float(s.actuator_forces()[0])
        mscale = max(np.abs(v).max() for v in Mom.values())
        assert abs(Mom["crank_joint"][1] - tau) <= 1e-9 * mscale
        assert abs(Mom["coupler_joint"][1]) <= 1e-9 * mscale
        assert abs(Mom["rocker_joint"][1]) <= 1e-9 * mscale
        assert abs(tau) > 1e-3 * mscale  # the crank test above could fail


def test_frame_builders_after_the_inverse_dynamics_are_those_of_the_state(fourbar, fourbar_dims):
    """The Python builders share one Pinocchio data: after inverse dynamics (which leaves
    it at the state's qddot) and the reduced terms the next frame builder recomputes the
    velocity-level pass,
    so a drift read after actuator_forces() is still Jdot xdot (finite differences), not
    Jdot xdot + J xddot; and a new state's builders give that state's values."""
    m, dyn, _ = fourbar
    for x0, xd, xdd in STATES:
        want = _fd_expectations(fourbar, fourbar_dims, x0, xd)
        s = StateTerms.at(dyn, solve_state(m, [x0], [xd], [xdd]))
        before = {k: s.centroid_jacobian(k)[1] for k in LINKS}
        s.actuator_forces()
        s.reduced()
        for link in LINKS:
            after = s.centroid_jacobian(link)[1]
            w = want[link]["centroid"][1]
            _close(after, w, 2e-5, scale=np.abs(w).max() + 0.01)
            _close(after, before[link], 1e-12, scale=np.abs(w).max() + 0.01)
            _close(s.angular_jacobian(link)[1][1], want[link]["angle"][1], 2e-5,
                   scale=abs(want[link]["angle"][1]) + 1)


def test_batch_terms_and_compiled_terms_pass_the_inverse_dynamics_options(fourbar, fourbar_masses):
    """At rest (xdot = xddot = 0) without gravity nothing needs a torque: F = 0 exactly up to
    rounding, on both backends; with gravity it is the static torque, far from zero."""
    m, dyn, _ = fourbar
    X = STATES[:, :1]
    Z = np.zeros_like(X)
    states = [solve_state(m, X[k], Z[k], Z[k]) for k in range(len(X))]
    grav = batch_terms(dyn, states, {"F": lambda s: s.actuator_forces()})["F"]
    assert np.abs(grav).min() > 1e-2  # N*m: the weight of the bars needs a torque
    off = batch_terms(dyn, states, {"F": lambda s: s.actuator_forces()}, gravity=False)["F"]
    assert np.abs(off).max() <= 1e-12 * np.abs(grav).max()
    ct = CompiledTerms(dyn, X, Z, Z, gravity=False)
    assert np.abs([ct.at(k).actuator_forces() for k in range(len(X))]).max() <= 1e-12 * np.abs(grav).max()
    ct = CompiledTerms(dyn, X, Z, Z)
    _close([ct.at(k).actuator_forces() for k in range(len(X))], grav, 1e-12)
