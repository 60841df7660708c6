"""The generic mechanism of a robot from files (compare.mechanisms.from_files): its
reference terms on both backends, and independent checks of the reference on the test
robots: power balance along a smooth trajectory, M_red against finite differences of
the kinetic energy (Pinocchio's computeKineticEnergy), the closure residual on every
row of the description, and the own-terms round trip with one injected error found as
the lowest differing term."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from compare.mechanisms.from_files.mechanism import RobotMechanism
from pinmodel import solve_state
from pinmodel.redundancy import _rows
from urdf.readers.read import read_robot

ROBOTS = Path(__file__).parent / "data" / "robots"
CASES = {
    "gepetto five-bar": (ROBOTS / "gepetto_fivebar", {}),
    "onshape four-bar": (ROBOTS / "onshape_fourbar" / "robot.urdf", {"actuated": ["crank_joint"]}),
    "mjcf four-bar": (ROBOTS / "mjcf_fourbar" / "fourbar.xml", {}),
    # idle DOFs (the Delta, also as a point): test_idle_robot_through_the_batch_road,
    # test_idle_robot_with_a_task_point, tests/test_pinmodel_idle.py
    "gepetto delta as a point": None,
}


@pytest.fixture(scope="module", params=[k for k, v in CASES.items() if v is not None])
def mech(request):
    path, kw = CASES[request.param]
    return RobotMechanism(read_robot(path, **kw))


def test_both_backends_agree(mech):
    compiled = pytest.importorskip("pinmodel.compiled")
    if not compiled.available():
        pytest.skip(compiled.unavailable_reason())
    st = mech.trajectory(7)
    a = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python")
    b = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="compiled")
    for t in mech.terms:
        scale = max(np.abs(a[t.key]).max(), 1e-300)
        assert np.abs(a[t.key] - b[t.key]).max() <= 1e-10 * scale, t.name


def _energy(m, st):
    T = pin.computeKineticEnergy(m.model, m.data, st.q, st.qdot)
    return T + pin.computePotentialEnergy(m.model, m.data, st.q)


def test_power_balance_along_the_trajectory(mech):
    """F . Ldot + tau_p . qdot = dE/dt (no friction, no wrench; tau_p the springs and dampers,
    E kinetic + gravity): Ldot = xdot here (coordinates = actuated joints)."""
    m = mech.redundant.model
    h0, a = mech._home_x(), mech._amplitudes()
    w = 2 * math.pi / 2.0
    phi = 2 * math.pi * np.arange(mech.nt) / mech.nt

    def state(t):
        arg = w * t + phi
        return solve_state(m, h0 + a * np.sin(arg), a * w * np.cos(arg), -a * w * w * np.sin(arg))

    dyn = mech.dynamics()
    for t in (0.1, 0.7, 1.3):
        st = state(t)
        power = float(dyn.inverse(st).F @ st.Ldot)
        if dyn.passive is not None:  # the files' springs and dampers work on the tree too
            power += float(dyn.passive.forces(st.q, st.qdot) @ st.qdot)
        dt = 1e-4
        dE = (-_energy(m, state(t + 2 * dt)) + 8 * _energy(m, state(t + dt)) - 8 * _energy(m, state(t - dt))
              + _energy(m, state(t - 2 * dt))) / (12 * dt)
        assert power == pytest.approx(dE, rel=1e-6, abs=1e-9 * max(abs(power), 1e-3))


def test_M_red_is_the_hessian_of_the_kinetic_energy(mech):
    m = mech.redundant.model
    x = mech.trajectory(5).x[2]
    M = mech.dynamics().reduced(solve_state(m, x)).M_red
    n = mech.nt
    E = np.eye(n)

    def T(v):
        st = solve_state(m, x, v)
        return pin.computeKineticEnergy(m.model, m.data, st.q, st.qdot)

    H = np.array([[T(E[i] + E[j]) - T(E[i]) - T(E[j]) for j in range(n)] for i in range(n)])
    H = 0.5 * (H + H.T)
    np.fill_diagonal(H, [2 * T(E[i]) for i in range(n)])
    np.testing.assert_allclose(M, H, rtol=1e-9, atol=1e-12 * np.abs(H).max())


def test_every_row_of_the_description_closes(mech):
    m, full = mech.redundant.model, mech.redundant.full
    for x in mech.trajectory(6).x:
        st = solve_state(m, x)
        r, _, _ = _rows(full, st.q)
        assert np.abs(r).max() < 1e-11


def test_terms_spec_and_lowest_differing_term(tmp_path, mech):
    from compare.commands.own_terms import run_own_check
    from compare.own_terms import write_states, write_terms

    spec = mech.terms_spec()
    params = mech.default_params()
    st = mech.trajectory(6)
    states = write_states(tmp_path / "states.csv", spec, params, st.x, st.xdot, st.xddot)
    ref = mech.reference_batch(params, st.x, st.xdot, st.xddot, backend="python")
    good = write_terms(tmp_path / "good.csv", ref, spec)
    doc = run_own_check(spec, good, states_path=states)
    assert doc["summary"][doc["variant"]]["differs"] == 0
    link = sorted(mech.redundant.model.com_points)[-1]
    key = f"J_C_{link}"
    ref.values[key] = ref.values[key] * (1 + 1e-3)
    bad = write_terms(tmp_path / "bad.csv", ref, spec, terms=[key])
    doc = run_own_check(spec, bad, states_path=states)
    assert doc["lowest_differing"][doc["variant"]] == [key]


def compiled_available() -> bool:
    from pinmodel import compiled

    return compiled.available()


def _same_terms(mech, b, c) -> None:
    """Every term of two idle batches equal to 1e-12 relative, the idle accelerations to
    their rounding bound: they solve B_ss sddot = -F_s, F_s a sum of terms of the size of
    F, so they carry eps |F| / sigma_min(B_ss) (B_ss: the rods' axial inertia, ~5e-6 kg m^2)."""
    acc = max(np.abs(b[k]).max() for k in b.values if k.startswith("Jdot_"))
    for key in b.values:
        # accelerations that are zero to rounding (a link at the task point) on the scale of
        # the others; lambda and MCI are ratios to the diagonal of M_CI (scale 1)
        scale = acc if key.startswith("Jdot_") else 1.0 if key in ("lam_ci", "MCI") else np.abs(b[key]).max()
        if key != "idle_accel":
            np.testing.assert_allclose(c[key], b[key], rtol=1e-12, atol=1e-12 * scale, err_msg=key)
    np.testing.assert_allclose(c["idle_accel"], b["idle_accel"], rtol=0,
                               atol=64 * np.finfo(float).eps * np.abs(b["F"]).max() / 4e-6)


def test_idle_rates_in_states_files(tmp_path):
    """``<idle joint>_dot`` columns of a states file are the idle rates (F changes with
    them: gyroscopic terms), on both backends; a partial set is refused naming the file
    and the expected columns."""
    from compare.commands.own_terms import run_own_check
    from compare.own_terms import OwnTermsError, read_states, write_states, write_terms
    from compare.tables import read_table, write_table

    mech = RobotMechanism(read_robot(ROBOTS / "gepetto_delta"))
    spec = mech.terms_spec()
    assert [n for n, _, _ in spec.idle_rates] == ["spherical1_dot", "spherical2_dot", "spherical3_dot"]
    st = mech.random_states(None, 3, 5)
    path = write_states(tmp_path / "s.csv", spec, mech.default_params(), st.x, st.xdot, st.xddot)
    t = read_table(path)
    assert np.all(t.columns["spherical2_dot"] == 0.0)  # written as zero, for the user to edit
    rates = np.array([[5.0, -3.0, 4.0], [0.0, 2.0, 0.0], [-6.0, 1.0, 1.0]])
    cols = dict(t.columns)
    for j, name in enumerate(("spherical1_dot", "spherical2_dot", "spherical3_dot")):
        cols[name] = rates[:, j]
    spun = write_table(tmp_path / "spun.csv", cols, t.metadata, t.units, struct_name="states")
    s = read_states(spun, spec)
    np.testing.assert_array_equal(s.qd[:, 3:], rates)
    ref = spec.reference(mech.default_params(), s.q, s.qd, s.qdd)
    still = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python")
    spin = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python", idle_rates=rates)
    np.testing.assert_allclose(ref["F"], spin["F"], rtol=1e-12)
    assert np.abs(spin["F"] - still["F"]).max() > 1e-7 * np.abs(still["F"]).max()
    if compiled_available():
        _same_terms(mech, spin, mech.reference_batch(None, st.x, st.xdot, st.xddot, idle_rates=rates))
    doc = run_own_check(spec, write_terms(tmp_path / "t.csv", spin, spec, terms=["F", "idle_accel"]),
                        states_path=spun)
    assert {t["term"]: t["verdict"] for t in doc["terms"]} == {"F": "agrees", "idle_accel": "agrees"}
    del cols["spherical3_dot"]
    part = write_table(tmp_path / "part.csv", cols, t.metadata, t.units, struct_name="states")
    with pytest.raises(OwnTermsError, match=r"part.csv: 2 of the 3 idle-rate columns \(spherical1_dot, "
                       r"spherical2_dot\); give all of spherical1_dot, spherical2_dot, spherical3_dot, or none"):
        read_states(part, spec)


def test_idle_robot_through_the_batch_road(tmp_path):
    """The Delta-like robot (3 idle rod spins): the batch is pinmodel.idle's solution
    (constrained forward dynamics under F alone reproduces it), the compiled backend gives
    the Python reference's terms, and the own-terms round trip works."""
    from pinmodel import Dynamics
    from pinmodel.idle import solve_idle

    mech = RobotMechanism(read_robot(ROBOTS / "gepetto_delta"))
    st = mech.trajectory(4)
    b = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python")
    if compiled_available():
        c = mech.reference_batch(None, st.x, st.xdot, st.xddot)
        assert not b.diagnostics and not c.diagnostics
        _same_terms(mech, b, c)
    dyn = Dynamics(mech.redundant.model)
    for k in range(4):
        sol = solve_idle(mech.redundant, st.x[k], st.xdot[k], st.xddot[k])
        np.testing.assert_allclose(b["F"][k], sol.F, rtol=1e-10, atol=1e-12)
        qdd = dyn.forward(sol.state, np.concatenate([b["F"][k], np.zeros(3)]))
        np.testing.assert_allclose(qdd, sol.state.qddot, rtol=0, atol=1e-8 * np.abs(qdd).max())
    from compare.commands.own_terms import run_own_check
    from compare.own_terms import write_states, write_terms

    spec = mech.terms_spec()
    states = write_states(tmp_path / "s.csv", spec, mech.default_params(), st.x, st.xdot, st.xddot)
    b.values["M_CI"] = b.values["M_CI"] * (1 + 1e-3)
    doc = run_own_check(spec, write_terms(tmp_path / "t.csv", b, spec, terms=["F", "M_CI"]), states_path=states)
    assert {t["term"]: t["verdict"] for t in doc["terms"]} == {"F": "agrees", "M_CI": "differs"}


def test_continuation_keeps_the_assembly_branch():
    """Five-bar, 0.2 rad from home in both motors: Newton straight from home lands on the
    other assembly mode (the distal links' crossing sign sin(t4 - t2) flips), the
    continuation of reference_batch keeps the home's on both backends."""
    mech = RobotMechanism(read_robot(ROBOTS / "gepetto_fivebar"))
    m = mech.redundant.model

    def mode(q):  # q: mot1, passive1, mot2, passive2, closedloop1_B; t4 includes mot2's 3 pi / 4 zero
        return math.sin(3 * math.pi / 4 + q[2] + q[3] - q[0] - q[1])

    x = mech._home_x() + [-0.2, 0.2]
    home = mode(mech.redundant.rows.q_home)
    assert mode(solve_state(m, x).q) * home < 0  # the direct solve changes branch
    for backend in ("python", "compiled"):
        q = mech.reference_batch(None, x[None], backend=backend)["q"][0]
        assert mode(q) * home > 0, backend
        r, _, _ = _rows(mech.redundant.full, q)
        assert np.abs(r).max() < 1e-11


def test_least_norm_closure_forces_are_terms_flagged_not_unique():
    """The five-bar closed in 6D (6 rows, rank 3): ``lam_ln_<closure>`` holds the forces over
    every row; they give the same generalised force J_c^T lam as the independent rows'
    unique forces (J_c of all rows from pinmodel.redundancy._rows), with no larger a norm,
    and are flagged not unique in the meaning and the JSON."""
    mech = RobotMechanism(read_robot(ROBOTS / "gepetto_fivebar"))
    rm = mech.redundant
    terms = {t["name"]: t for t in mech.describe()["terms"]}
    ln = next(k for k in terms if k.startswith("lam_ln_"))
    assert not terms[ln]["unique"] and terms[ln]["meaning"].startswith("NOT UNIQUE")
    assert all(t["unique"] for k, t in terms.items() if not k.startswith("lam_ln_"))
    st = mech.random_states(None, 4, 2)
    for backend in ("python", "compiled") if compiled_available() else ("python",):
        b = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend=backend)
        sel = next(k for k in b.values if k.startswith("lam_") and not k.startswith("lam_ln_") and k != "lam_ci")
        for k in range(len(st.x)):
            _, J, _ = _rows(rm.full, b["q"][k])
            lam_ln, lam_ind = b[ln][k], b[sel][k]
            assert lam_ln.shape == (6,) and lam_ind.shape == (3,)
            tau_ind = J[list(rm.rows.independent)].T @ lam_ind
            np.testing.assert_allclose(J.T @ lam_ln, tau_ind, rtol=0, atol=1e-10 * np.abs(tau_ind).max())
            assert np.linalg.norm(lam_ln) <= np.linalg.norm(lam_ind) * (1 + 1e-12)


def test_idle_robot_with_a_task_point():
    """The Delta-like robot with the platform's position as coordinates (--task platform)
    and spinning rods: the point's states are mapped onto the actuated joints
    (pinmodel.idle.task_state). Independent checks: the open tree's platform position,
    velocity and acceleration (Pinocchio's forward kinematics of the q, v, a the command
    returns) are the requested x, xdot, xddot; the platform's centre of mass (at the task
    point) has J_C = [I, 0] and zero drift; F and M_CI equal the joint road's at the same
    physical state; M_red = J^T dF/dxddot by exact differences (F is affine in xddot);
    both backends agree."""
    import pinocchio as pin

    from compare.mechanisms.from_files.idle import task_states

    mech = RobotMechanism(read_robot(ROBOTS / "gepetto_delta", task=("platform", (0.0, 0.0, 0.0))))
    assert mech.redundant.task and [c.name for c in mech.coordinates] == ["platform_x", "platform_y", "platform_z"]
    st = mech.random_states(None, 3, 1)
    rates = np.array([[5.0, -3.0, 4.0], [0.0, 2.0, 0.0], [-6.0, 1.0, 1.0]])
    b = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python", idle_rates=rates)
    if compiled_available():
        _same_terms(mech, b, mech.reference_batch(None, st.x, st.xdot, st.xddot, idle_rates=rates))
    acc = max(np.abs(b[k]).max() for k in b.values if k.startswith("Jdot_"))
    np.testing.assert_allclose(b["J_C_platform"][:, :, :3], np.broadcast_to(np.eye(3), (3, 3, 3)), atol=1e-12)
    np.testing.assert_allclose(b["J_C_platform"][:, :, 3:], 0.0, atol=1e-12)
    assert np.abs(b["Jdot_C_v_platform"]).max() < 1e-12 * acc
    full = mech.redundant.full
    model, data = full.model, full.data
    fid = model.getFrameId("platform")
    for k in range(3):
        tree = mech.open_tree_state(None, st.x[k], st.xdot[k], st.xddot[k], idle_rates=rates[k])
        q, v, a = (np.array([tree[key][n] for n in model.names[1:]]) for key in ("q", "v", "a"))
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        np.testing.assert_allclose(data.oMf[fid].translation, st.x[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear,
                                   st.xdot[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear,
                                   st.xddot[k], rtol=0, atol=1e-10)
    joint = RobotMechanism(read_robot(ROBOTS / "gepetto_delta"))
    ts = task_states(mech, st.x, st.xdot, st.xddot, rates)
    j = joint.reference_batch(None, *(np.array([getattr(t, a) for t in ts]) for a in ("xa", "xad", "xadd")),
                              backend="python", idle_rates=rates)
    np.testing.assert_allclose(b["F"], j["F"], rtol=1e-10)
    np.testing.assert_allclose(b["M_CI"], j["M_CI"], rtol=1e-10, atol=1e-12)
    for k in range(3):
        cols = []
        for i in range(3):
            e = np.zeros(3)
            e[i] = 1.0
            bk = mech.reference_batch(None, st.x[k:k + 1], st.xdot[k:k + 1], st.xddot[k:k + 1] + e,
                                      backend="python", idle_rates=rates[k:k + 1])
            cols.append(bk["F"][0] - b["F"][k])
        dF = np.array(cols).T  # dF/dxddot
        np.testing.assert_allclose(b["J"][k].T @ dF, b["M_red"][k], rtol=1e-8, atol=1e-10)


def test_link_jacobians_of_an_idle_robot_see_the_spins():
    """Per-link terms of the Delta-like robot in [xdot; sdot]: idle DOF k spins rod k about
    its own axis (the line through its two ball centres, from Pinocchio's placements) and
    moves nothing else: the arms' and the platform's idle columns vanish, the rods' centres
    of mass (on the axis) do not move with it either."""
    import pinocchio as pin

    mech = RobotMechanism(read_robot(ROBOTS / "gepetto_delta"))
    st = mech.random_states(None, 3, 4)
    b = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python")
    m = mech.redundant.model
    for k in range(3):
        pin.forwardKinematics(m.model, m.data, b["q"][k])
        pin.updateFramePlacements(m.model, m.data)
        for i in (1, 2, 3):
            p = {n: m.data.oMf[m.model.getFrameId(n)].translation for n in (f"rod{i}", f"closedloop{i}_A")}
            axis = p[f"closedloop{i}_A"] - p[f"rod{i}"]
            spin = b[f"J_w_rod{i}"][k][:, 2 + i]
            assert np.linalg.norm(spin) > 0.5
            np.testing.assert_allclose(np.cross(spin, axis), 0.0, atol=1e-12)
            others = [c for c in (3, 4, 5) if c != 2 + i]
            np.testing.assert_allclose(b[f"J_w_rod{i}"][k][:, others], 0.0, atol=1e-12)
            np.testing.assert_allclose(b[f"J_C_rod{i}"][k][:, 3:], 0.0, atol=1e-12)
            for link in (f"arm{i}", "platform"):
                np.testing.assert_allclose(b[f"J_w_{link}"][k][:, 3:], 0.0, atol=1e-12)
                np.testing.assert_allclose(b[f"J_C_{link}"][k][:, 3:], 0.0, atol=1e-12)


def test_mjcf_rssr_with_its_coupler_spinning():
    """The MJCF RSSR linkage (a ball joint and a connect constraint at the coupler's ends,
    a damper on the crank): its one idle DOF is the coupler's spin about its own axis
    (J_w_coupler's idle column along the line through the two ball centres, the crank's and
    rocker's idle columns zero); both backends give the same terms at non-zero spin rates.
    The spin's gyroscopic forces do no work (the rod's axial kinetic energy is constant:
    ball joints exert no axial moment), so with one motor F cannot change with the spin
    rate (F xdot = dE/dt is the same); the closure forces do change (1e-5 relative)."""
    import pinocchio as pin

    mech = RobotMechanism(read_robot(ROBOTS / "mjcf_rssr" / "rssr.xml"))
    assert mech.redundant.idle_joints == ("coupler_ball__rz",) and mech.desc.dampers
    st = mech.random_states(None, 4, 3)
    rates = np.array([[20.0], [-15.0], [0.0], [30.0]])
    b = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python", idle_rates=rates)
    if compiled_available():
        _same_terms(mech, b, mech.reference_batch(None, st.x, st.xdot, st.xddot, idle_rates=rates))
    still = mech.reference_batch(None, st.x, st.xdot, st.xddot, backend="python")
    np.testing.assert_allclose(b["F"], still["F"], rtol=1e-12)
    lam = "lam_ball2"
    assert np.abs(b[lam] - still[lam]).max() > 1e-6 * np.abs(still[lam]).max()
    np.testing.assert_allclose(b[lam][2], still[lam][2], rtol=1e-12)  # the state without spin
    m = mech.redundant.model
    for k in range(4):
        pin.forwardKinematics(m.model, m.data, b["q"][k])
        pin.updateFramePlacements(m.model, m.data)
        ends = [m.data.oMf[f.frame_id].translation for f in m.closure_frames[0][1:3]]
        axis = ends[0] - m.data.oMf[m.model.getFrameId("coupler")].translation
        spin = b["J_w_coupler"][k][:, 1]
        assert np.linalg.norm(spin) > 0.5
        np.testing.assert_allclose(np.cross(spin, axis), 0.0, atol=1e-12)
        np.testing.assert_allclose(ends[0], ends[1], atol=1e-12)  # the loop is closed
        for link in ("crank", "rocker"):
            np.testing.assert_allclose(b[f"J_w_{link}"][k][:, 1], 0.0, atol=1e-12)


@pytest.mark.parametrize("path", [ROBOTS / "mjcf_rssr" / "rssr.xml", ROBOTS / "gepetto_delta"])
def test_idle_robot_own_terms_name_the_lowest_differing_term(tmp_path, path):
    """Every generated term of an idle robot round-trips through a terms file (0 differ,
    idle rates set in the states file), and a centre-of-mass Jacobian off by 1e-3 is the
    lowest differing term."""
    from compare.commands.own_terms import run_own_check
    from compare.own_terms import write_states, write_terms

    mech = RobotMechanism(read_robot(path))
    spec = mech.terms_spec()
    st = mech.random_states(None, 4, 8)
    rates = np.linspace(-3.0, 3.0, 4 * len(mech.redundant.idle_joints)).reshape(4, -1)
    xd = np.hstack([st.xdot, rates])
    states = write_states(tmp_path / "states.csv", spec, mech.default_params(), st.x, xd, st.xddot)
    ref = mech.reference_batch(None, st.x, xd, st.xddot, backend="python")
    doc = run_own_check(spec, write_terms(tmp_path / "good.csv", ref, spec), states_path=states)
    assert doc["summary"][doc["variant"]]["differs"] == 0
    link = "coupler" if "rssr" in str(path) else "rod2"
    ref.values[f"J_C_{link}"] = ref.values[f"J_C_{link}"] * (1 + 1e-3)
    doc = run_own_check(spec, write_terms(tmp_path / "bad.csv", ref, spec, terms=[f"J_C_{link}", "M_CI", "F"]),
                        states_path=states)
    assert doc["lowest_differing"][doc["variant"]] == [f"J_C_{link}"]
