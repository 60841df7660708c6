"""Forces of the state: joint springs and dampers (Dynamics.passive), per-state joint
torques (tau_extra) and per-state wrenches, on both backends.

Independent routes: closed forms through the coordinates' map G (a damper on the
coordinate joint adds d xdot to its torque; a spring on a dependent joint adds
k (q - q_ref) G_j), constrained forward dynamics under the resulting torque, and the
Python inverse state by state against one compiled batch."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pinmodel import ClosedLoopModel, Dynamics, solve_state
from pinmodel.dynamics import JointPassive
from urdf.closure import load_closure_spec

DATA = Path(__file__).parent / "data"
XS = np.array([[0.9], [1.05], [1.2], [1.35]])
XD = np.array([[0.7], [-0.4], [1.1], [0.2]])
XDD = np.array([[-1.3], [0.8], [0.3], [-2.0]])


@pytest.fixture(scope="module")
def model():
    return ClosedLoopModel((DATA / "fourbar.urdf").read_text(), load_closure_spec(DATA / "fourbar.closures.json"))


def passive(m, k=3.0, ref=1.2, d=0.05):
    return JointPassive.from_joints(m, {"rocker_joint": (k, ref)}, {"crank_joint": d})


def test_closed_forms_and_forward_dynamics(model):
    plain, sprung = Dynamics(model), Dynamics(model, passive=passive(model))
    ir = model.v_index("rocker_joint", "test")
    for x, xd, xdd in zip(XS, XD, XDD, strict=True):
        st = solve_state(model, x, xd, xdd)
        F0, F1 = plain.inverse(st).F[0], sprung.inverse(st).F[0]
        # J = 1 (the crank is the coordinate): F1 = F0 - G^T tau_p
        expected = F0 + 0.05 * xd[0] + 3.0 * (st.q[ir] - 1.2) * st.G[ir, 0]
        assert F1 == pytest.approx(expected, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(sprung.forward(st, [F1]), st.qddot, rtol=1e-9, atol=1e-9)
        # the same forces given as a per-state joint torque
        tau_p = sprung.passive.forces(st.q, st.qdot)
        assert plain.inverse(st, tau_extra=tau_p).F[0] == pytest.approx(F1, rel=1e-14, abs=1e-14)


def test_tau_extra_is_validated(model):
    from urdf.errors import InputShapeError

    st = solve_state(model, XS[0])
    with pytest.raises(InputShapeError, match="tau_extra: expected 3 finite numbers"):
        Dynamics(model).inverse(st, tau_extra=[1.0, np.nan, 0.0])


@pytest.fixture(scope="module")
def compiled():
    c = pytest.importorskip("pinmodel.compiled")
    if not c.available():
        pytest.skip(c.unavailable_reason())
    if "passive" not in getattr(c._core, "FEATURES", ()):
        pytest.skip("the compiled core predates per-state forces (rebuild it)")
    return c


def test_compiled_passive_tau_extra_and_per_state_wrenches(model, compiled):
    rng = np.random.default_rng(4)
    W = rng.uniform(-2, 2, (len(XS), 6))
    T = rng.uniform(-1, 1, (len(XS), model.model.nv))
    dyn = Dynamics(model, passive=passive(model))
    b = compiled.CompiledModel(model, dyn).evaluate(XS, XD, XDD, wrench=W, tau_extra=T)
    for k in range(len(XS)):
        st = solve_state(model, XS[k], XD[k], XDD[k])
        res = dyn.inverse(st, wrench=W[k], tau_extra=T[k])
        np.testing.assert_allclose(b["F"][k], res.F, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(b["lam"][k], res.lam, rtol=1e-10, atol=1e-10)
        for j, name in enumerate(model.joint_names[1:]):
            np.testing.assert_allclose(b["joint_force"][k, j], res.joint_force[name], rtol=1e-10, atol=1e-10)
    # one wrench for the whole batch is still accepted, and differs from none
    b1 = compiled.CompiledModel(model).evaluate(XS, XD, XDD, wrench=W[0])
    b0 = compiled.CompiledModel(model).evaluate(XS, XD, XDD)
    assert np.abs(b1["F"] - b0["F"]).max() > 1e-6


def test_compiled_refuses_bad_per_state_arrays(model, compiled):
    from urdf.errors import InputShapeError

    cm = compiled.CompiledModel(model)
    with pytest.raises(InputShapeError, match=r"wrench: expected shape \(6,\) or \(4, 6\)"):
        cm.evaluate(XS, XD, XDD, wrench=np.zeros((3, 6)))
    with pytest.raises(InputShapeError, match=r"tau_extra: expected shape \(4, 3\)"):
        cm.evaluate(XS, XD, XDD, tau_extra=np.zeros((4, 2)))


def test_an_old_core_is_refused_not_ignored(model, compiled, monkeypatch):
    monkeypatch.setattr(compiled._core, "FEATURES", (), raising=False)
    cm = compiled.CompiledModel(model, Dynamics(model, passive=passive(model)))
    with pytest.raises(compiled.BackendUnavailableError, match=r"built without \['passive'\]: rebuild it"):
        cm.evaluate(XS, XD, XDD)


def test_robot_from_files_gets_its_dampers(compiled):
    from compare.mechanisms.from_files.mechanism import RobotMechanism
    from urdf.readers.read import read_robot

    mech = RobotMechanism(read_robot(DATA / "robots" / "mjcf_fourbar" / "fourbar.xml"))
    assert dataclasses.asdict(mech.dynamics().passive)["d"].max() == 0.01
    st = mech.trajectory(5)
    a = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python")
    b = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="compiled")
    np.testing.assert_allclose(b["F"], a["F"], rtol=1e-11)
    np.testing.assert_allclose(a["Q_passive"][:, 0], -0.01 * st.xdot[:, 0], rtol=1e-12)  # the crank's damper
    bare = Dynamics(mech.redundant.model)
    for k in range(5):
        s = solve_state(mech.redundant.model, st.x[k], st.xdot[k], st.xddot[k])
        assert a["F"][k, 0] == pytest.approx(bare.inverse(s).F[0] - a["Q_passive"][k, 0], rel=1e-12)
