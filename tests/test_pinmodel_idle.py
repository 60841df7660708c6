"""Idle DOFs (pinmodel.idle) on both backends: the compiled core's idle accelerations
(``CompiledModel.evaluate(..., idle=ni)``) against the Python reference's solve_idle, and
both against independent routes.

The robots, in two communities' conventions: the Delta-like robot of
tests/data/robots/gepetto_delta (Gepetto robot.yaml with SPHERICAL joints: three rods
between two ball joints, whose spins about their own axes are the 3 idle DOFs), and the
spatial RSSR linkage of tests/data/robots/mjcf_rssr (MJCF: a ball joint and a connect
constraint at the ends of the coupler, whose spin is the idle DOF; a damper on the crank).

Independent routes:
- constrained forward dynamics under the driving forces alone (zero force along the idle
  joints) reproduces the accelerations, idle ones included;
- power balance along a smooth trajectory: with the idle rates integrated from the idle
  accelerations (RK4), the work of the driving forces equals the change of kinetic plus
  potential energy (Pinocchio's computeKineticEnergy / computePotentialEnergy); the same
  check with the idle accelerations set to zero fails (the check has the power to see them);
- the closure residual at every solved state.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pinmodel import Dynamics, compiled
from pinmodel.redundancy import RedundantModel

pytestmark = pytest.mark.skipif(not compiled.available(), reason="compiled core not built")
DATA = Path(__file__).parent / "data" / "robots"
EPS = np.finfo(float).eps


ROBOTS = {"gepetto delta": DATA / "gepetto_delta" / "robot.yaml", "mjcf rssr": DATA / "mjcf_rssr" / "rssr.xml"}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def delta(request):
    from pinmodel.dynamics import JointPassive
    from urdf.readers.read import read_robot

    d = read_robot(ROBOTS[request.param])
    rm = RedundantModel(d.urdf, d.spec)
    passive = JointPassive.from_joints(rm.model, d.springs, d.dampers) if (d.springs or d.dampers) else None
    dyn = Dynamics(rm.model, passive=passive)
    return rm, dyn, compiled.CompiledModel(rm.model, dyn)


def _states(rm, n, seed):
    rng = np.random.default_rng(seed)
    na, nt = rm.na, rm.model.nt
    home = np.array([rm.spec.home[j] for j in rm.model.spec.coordinate_joints])
    X = home + rng.uniform(-0.1, 0.1, (n, nt))
    X[:, na:] = home[na:]  # idle positions at home (F does not depend on them)
    XD = rng.uniform(-0.5, 0.5, (n, nt))
    XD[:, na:] = rng.uniform(-5, 5, (n, nt - na))  # idle rates: spinning rods
    XDD = rng.uniform(-2, 2, (n, nt))
    return X, XD, XDD


def test_compiled_idle_equals_python(delta):
    from pinmodel.idle import solve_idle

    rm, dyn, cm = delta
    na, ni = rm.na, len(rm.idle_joints)
    X, XD, XDD = _states(rm, 12, 4)
    b = cm.evaluate(X, XD, XDD, idle=ni, warm="cold")
    for k in range(len(X)):
        sol = solve_idle(rm, X[k, :na], XD[k, :na], XDD[k, :na], idle_rates=XD[k, na:], dyn=dyn)
        for key, ref in (("F", sol.inverse.F[:na]), ("q", sol.state.q), ("qdot", sol.state.qdot),
                         ("lam", sol.inverse.lam)):
            np.testing.assert_allclose(b[key][k][: len(ref)], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
        # the idle accelerations solve B_ss sddot = -F_s: F_s(0) is a sum of terms of the
        # size of F, so both backends carry its rounding divided by B_ss's smallest singular value
        red = dyn.reduced(sol.state)
        Bss = np.linalg.solve(red.J.T, red.M_red)[na:, na:]
        bound = 64 * EPS * np.abs(sol.F).max() / np.linalg.svd(Bss, compute_uv=False).min()
        np.testing.assert_allclose(b["xddot"][k, na:], sol.idle_accel, rtol=0, atol=bound)
        np.testing.assert_array_equal(b["xddot"][k, :na], XDD[k, :na])
        assert abs(b["F"][k, na:]).max() < 1e-14 * abs(b["F"][k, :na]).max()  # no force along the idle DOFs
        assert b["closure_residual"][k] < 1e-12


def test_compiled_idle_accelerations_follow_the_dynamics(delta):
    """Constrained forward dynamics (Python reference) under the compiled driving forces
    alone, zero along the idle joints, gives the compiled accelerations."""
    from pinmodel.kinematics import solve_state

    rm, dyn, cm = delta
    na, ni = rm.na, len(rm.idle_joints)
    X, XD, XDD = _states(rm, 5, 7)
    b = cm.evaluate(X, XD, XDD, idle=ni, warm="cold")
    for k in range(len(X)):
        st = solve_state(rm.model, X[k], XD[k], b["xddot"][k])
        np.testing.assert_allclose(st.qddot, b["qddot"][k], rtol=1e-10, atol=1e-12)
        qdd = dyn.forward(st, np.concatenate([b["F"][k, :na], np.zeros(ni)]))
        np.testing.assert_allclose(qdd, b["qddot"][k], rtol=0, atol=1e-9 * np.abs(qdd).max())


def _power_balance(rm, dyn, cm, zero_idle: bool, n: int = 400) -> tuple[float, float]:
    """(work of F and of the files' dampers and springs over 0.7 s, change of T + V)
    along x(t) = home + a sin(w t + phi) with the idle positions and rates integrated by
    RK4 from the idle accelerations (or with the idle accelerations taken as zero: zero_idle)."""
    model, data = rm.model.model, rm.model.data
    na, ni = rm.na, len(rm.idle_joints)
    home = np.array([rm.spec.home[j] for j in rm.model.spec.coordinate_joints])
    a, w, phi = 0.08, np.pi, 2.1 * np.arange(na)
    h = 0.7 / n  # not a half period: the change of energy is not zero by symmetry

    def at(t, y):  # y = [s; sdot]
        x = np.concatenate([home[:na] + a * np.sin(w * t + phi), y[:ni]])
        xd = np.concatenate([a * w * np.cos(w * t + phi), y[ni:]])
        xdd = np.concatenate([-a * w * w * np.sin(w * t + phi), np.zeros(ni)])
        b = cm.evaluate(x[None], xd[None], xdd[None], idle=ni, warm="cold")
        sdd = np.zeros(ni) if zero_idle else b["xddot"][0, na:]
        return b, np.concatenate([y[ni:], sdd])

    y = np.concatenate([home[na:], [6.0, -4.0, 3.0][:ni]])
    power, energy = [], []
    for i in range(n + 1):
        t = i * h
        b, k1 = at(t, y)
        q, v = b["q"][0], b["qdot"][0]
        p = b["F"][0, :na] @ v[rm.model.act_v[:na]]
        if dyn.passive is not None:
            p += dyn.passive.forces(q, v) @ v
        power.append(p)
        energy.append(pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q))
        if i < n:
            k2 = at(t + h / 2, y + h / 2 * k1)[1]
            k3 = at(t + h / 2, y + h / 2 * k2)[1]
            k4 = at(t + h, y + h * k3)[1]
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    p = np.array(power)
    work = h / 3 * (p[0] + p[-1] + 4 * p[1:-1:2].sum() + 2 * p[2:-1:2].sum())  # Simpson
    return work, energy[-1] - energy[0]


def test_power_balance_with_spinning_rods(delta):
    rm, dyn, cm = delta
    work, dE = _power_balance(rm, dyn, cm, zero_idle=False)
    scale = abs(work) + abs(dE)
    assert abs(work - dE) < 1e-9 * scale
    # the same with the idle accelerations taken as zero breaks the balance far beyond that
    work0, dE0 = _power_balance(rm, dyn, cm, zero_idle=True)
    assert abs(work0 - dE0) > 100 * abs(work - dE)


def test_idle_option_is_validated(delta):
    from urdf.errors import InputShapeError

    rm, _, cm = delta
    X, XD, XDD = _states(rm, 1, 0)
    for bad in (-1, rm.model.nt + 1, 1.5, True):
        with pytest.raises(InputShapeError, match="idle = "):
            cm.evaluate(X, XD, XDD, idle=bad)
