"""Redundant closure rows (pinmodel.redundancy): independent rows by a rank-revealing
factorisation at the assembled home; the same mechanism closed with different but
equivalent row sets gives the same driving torque and M_CI.

Independent route: the planar four-bar of tests/data/fourbar.urdf closed by its 2 planar
point rows (no redundancy, the established reference) against the same four-bar closed
by a 3D point (3 rows, rank 2), a 6D weld at a revolute-to-massless-link tip (6 rows,
rank 3), a hinge of two points (6 rows, rank 2) and a 6D closure with 5 rows (rank 2).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pinmodel import Dynamics, solve_state
from pinmodel.redundancy import RANK_TOL, RedundantModel, _rows
from urdf.closure import FORMAT, VERSION, parse_closure_spec
from urdf.errors import AssemblyError, DescriptionError

DATA = Path(__file__).parent / "data"
URDF = (DATA / "fourbar.urdf").read_text()
CRANKS = (0.9, 1.05, 1.3)  # rad, crank angles (assembled branch of fourbar.closures.json's home)
HOME = {"crank_joint": 1.05, "coupler_joint": -0.59, "rocker_joint": 1.31}

# the rocker ends in a revolute joint (axis y) to a massless link at the pin: the
# Gepetto way of closing a planar loop in 6D
TIP = """  <joint name="tip_joint" type="revolute">
    <parent link="rocker"/>
    <child link="rocker_tip"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-20.0" upper="20.0" effort="1000.0" velocity="100.0"/>
  </joint>
  <link name="rocker_tip"/>
  <joint name="coupler_tip_fixed" type="fixed">
    <parent link="coupler"/>
    <child link="coupler_tip"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
  </joint>
  <link name="coupler_tip"/>
</robot>"""
URDF_TIP = URDF.replace("</robot>", TIP)


def spec(closures, actuated=("crank_joint",), home=HOME):
    return parse_closure_spec({
        "format": FORMAT, "version": VERSION, "name": "fourbar", "urdf": "fourbar.urdf",
        "closures": closures, "actuated_joints": list(actuated), "coordinate_joints": ["crank_joint"],
        "gravity": [0.0, 0.0, -9.81], "home": home})


PIN = {"name": "pin", "link1": "coupler", "xyz1": [0.35, 0, 0], "link2": "rocker", "xyz2": [0.25, 0, 0]}
VARIANTS = {
    "planar 2 rows": (URDF, [dict(PIN, type="point", axes=[0, 2])], 2, 2),
    "3D point": (URDF, [dict(PIN, type="point")], 3, 2),
    "6D weld at a revolute tip": (URDF_TIP, [{"name": "weld", "type": "6d", "link1": "coupler_tip",
                                              "link2": "rocker_tip"}], 6, 3),
    "hinge by two points": (URDF, [dict(PIN, type="point"),
                                   dict(PIN, name="pin_z", type="point", xyz1=[0.35, 0.1, 0],
                                        xyz2=[0.25, 0.1, 0])], 6, 2),
    # the tip welded to the rocker: the 5 rows leave the rotation about y (the hinge) free
    "hinge by 5 rows": (URDF_TIP.replace('type="revolute">\n    <parent link="rocker"/>',
                                         'type="fixed">\n    <parent link="rocker"/>'),
                        [{"name": "hinge", "type": "6d", "link1": "coupler_tip", "link2": "rocker_tip",
                          "axes": [0, 1, 2, 3, 5]}], 5, 2),
}


def _terms(urdf, closures):
    rm = RedundantModel(urdf, spec(closures))
    dyn = Dynamics(rm.model)
    out = []
    for x in CRANKS:
        st = solve_state(rm.model, [x], [0.7], [-1.3])
        out.append((dyn.inverse(st).F[0], dyn.reduced(st).M_CI[0, 0], st))
    return rm, out


@pytest.fixture(scope="module")
def reference():
    return _terms(*VARIANTS["planar 2 rows"][:2])[1]


@pytest.mark.parametrize("name", list(VARIANTS))
def test_equivalent_closures_give_the_same_torque_and_MCI(name, reference):
    urdf, closures, nrows, rank = VARIANTS[name]
    rm, got = _terms(urdf, closures)
    assert len(rm.rows.names) == nrows and rm.rows.rank == rank
    assert len(rm.rows.redundant) == nrows - rank
    assert rm.rows.mobility == 1
    for (F, M, st), (F0, M0, _) in zip(got, reference, strict=True):
        assert st.closure_residual < 1e-12
        assert F == pytest.approx(F0, rel=1e-10)
        assert M == pytest.approx(M0, rel=1e-10)


def test_redundant_reactions_are_least_norm_and_flagged():
    urdf, closures, *_ = VARIANTS["3D point"]
    rm, got = _terms(urdf, closures)
    dyn = Dynamics(rm.model)
    st = got[1][2]
    res = dyn.inverse(st)
    reac = rm.reactions(st.q, res.lam)
    assert not reac.unique
    # same generalised force as the selected rows' solution, and no larger
    _, J, _ = _rows(rm.full, st.q)
    lam_sel = np.zeros(len(J))
    lam_sel[list(rm.rows.independent)] = res.lam
    np.testing.assert_allclose(J.T @ reac.lam, J.T @ lam_sel, atol=1e-12)
    assert np.linalg.norm(reac.lam) <= np.linalg.norm(lam_sel) + 1e-12
    # the redundant row (the out-of-plane y force) is zero in the least-norm choice
    assert reac.lam[1] == pytest.approx(0.0, abs=1e-12)
    rm0 = RedundantModel(URDF, spec(VARIANTS["planar 2 rows"][1]))
    st0 = solve_state(rm0.model, [1.05], [0.7], [-1.3])
    assert rm0.reactions(st0.q, Dynamics(rm0.model).inverse(st0).lam).unique


def test_rank_is_stated_with_its_tolerance():
    rm, _ = _terms(*VARIANTS["6D weld at a revolute tip"][:2])
    sv = np.array(rm.rows.singular_values)
    assert rm.rows.tol == RANK_TOL
    assert sv[2] > 1e3 * RANK_TOL * sv[0] and np.all(sv[3:] < RANK_TOL * sv[0])
    assert [rm.rows.names[i][1] for i in rm.rows.independent] == ["x", "z", "ry"]


def test_rank_deficient_actuation_refused_naming_the_rank():
    # a fourth link welded to the ground by a 6D closure cannot move: actuating it
    # instead of the crank leaves the four-bar undriven
    locked = URDF.replace("</robot>", """  <joint name="locked_joint" type="revolute">
    <parent link="ground"/>
    <child link="locked"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-20.0" upper="20.0" effort="1000.0" velocity="100.0"/>
  </joint>
  <link name="locked">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
</robot>""")
    closures = [dict(PIN, type="point", axes=[0, 2]),
                {"name": "weld", "type": "6d", "link1": "locked", "xyz1": [0.1, 0, 0], "link2": "ground",
                 "xyz2": [0.1, 0, -0.2]}]
    with pytest.raises(DescriptionError, match=r"^actuation: \[S\^T J_c\^T\] has rank 3 < 4 "):
        RedundantModel(locked, spec(closures, actuated=("locked_joint",)))
    RedundantModel(locked, spec(closures))  # the crank drives it


def test_unassemblable_closure_refused_with_its_gap_and_loop():
    far = [dict(PIN, type="point", axes=[0, 2], xyz2=[2.0, 0, 0])]  # a 2 m rocker cannot reach
    with pytest.raises(AssemblyError, match=r"largest closure gap \d.*in closure 'pin' \(coupler - rocker\)"):
        RedundantModel(URDF, spec(far))


def test_assembly_from_an_open_configuration_keeps_the_closure():
    zero = {"crank_joint": 0.2, "coupler_joint": 0.0, "rocker_joint": 0.0}
    rm = RedundantModel(URDF, spec(VARIANTS["3D point"][1], home=zero))
    assert rm.rows.gap < 1e-12 * 10 * rm.rows.length
    r, *_ = _rows(rm.full, rm.rows.q_home)
    assert np.abs(r).max() < 1e-14


def test_home_of_the_independent_spec_is_the_assembly():
    rm, _ = _terms(*VARIANTS["hinge by two points"][:2])
    q = np.array([rm.spec.home[n] for n in rm.model.model.names[1:]])
    np.testing.assert_array_equal(q, rm.rows.q_home)
    assert dataclasses.replace(rm.spec).closures[0].axes == (0, 2)


@pytest.mark.parametrize("name", ["3D point", "6D weld at a revolute tip", "hinge by two points", "hinge by 5 rows"])
def test_compiled_backend_solves_on_the_independent_rows(name, reference):
    compiled = pytest.importorskip("pinmodel.compiled")
    if not compiled.available():
        pytest.skip(compiled.unavailable_reason())
    urdf, closures, *_ = VARIANTS[name]
    rm = RedundantModel(urdf, spec(closures))
    cm = compiled.CompiledModel(rm.model)
    X = np.array(CRANKS)[:, None]
    b = cm.evaluate(X, np.full((3, 1), 0.7), np.full((3, 1), -1.3))
    for k, (F0, M0, _) in enumerate(reference):
        assert b["F"][k, 0] == pytest.approx(F0, rel=1e-10)
        assert b["M_CI"][k, 0, 0] == pytest.approx(M0, rel=1e-10)


# ------------------------------------------------------------------ idle DOFs (pinmodel.idle)
@pytest.fixture(scope="module")
def delta():
    from urdf.readers.read import read_robot

    d = read_robot(DATA / "robots" / "gepetto_delta" / "robot.yaml")
    return RedundantModel(d.urdf, d.spec)


X, XD, XDD = np.array([0.1, -0.05, 0.2]), np.array([0.5, -0.3, 0.8]), np.array([1.0, 2.0, -1.0])


def test_idle_spins_are_found_and_become_coordinates(delta):
    assert delta.rows.mobility == 6 and delta.na == 3
    assert delta.idle_joints == ("spherical1", "spherical2", "spherical3")
    assert delta.model.spec.coordinate_joints == ("mot1", "mot2", "mot3", *delta.idle_joints)


@pytest.mark.parametrize("kw", [{}, {"idle_positions": [0.7, -0.4, 1.1]}, {"idle_rates": [5.0, -3.0, 4.0]}])
def test_idle_accelerations_follow_the_dynamics(delta, kw):
    from pinmodel.idle import solve_idle

    sol = solve_idle(delta, X, XD, XDD, **kw)
    assert sol.state.closure_residual < 1e-12
    np.testing.assert_allclose(sol.inverse.F[3:], 0.0, atol=1e-12)  # no generalised force along the idle DOFs
    # constrained forward dynamics under the driving forces alone reproduces the motion,
    # idle accelerations included
    qdd = Dynamics(delta.model).forward(sol.state, np.concatenate([sol.F, np.zeros(3)]))
    np.testing.assert_allclose(qdd, sol.state.qddot, rtol=0, atol=1e-9 * np.abs(sol.state.qddot).max())


def test_driving_forces_depend_on_idle_rates_not_angles(delta):
    from pinmodel.idle import solve_idle

    still = solve_idle(delta, X, np.zeros(3), XDD).F
    turned = solve_idle(delta, X, np.zeros(3), XDD, idle_positions=[0.7, -0.4, 1.1]).F
    np.testing.assert_allclose(turned, still, rtol=1e-10)  # the rods are axisymmetric
    base = solve_idle(delta, X, XD, XDD).F
    spinning = solve_idle(delta, X, XD, XDD, idle_rates=[5.0, -3.0, 4.0]).F
    assert np.abs(spinning - base).max() > 1e-7 * np.abs(base).max()  # gyroscopic terms of the spinning rods
    # the gyroscopic forces do no work (ball joints exert no axial moment on the rods): they
    # redistribute F among the three motors at the same power F . xdot
    assert abs((spinning - base) @ XD) < 1e-12 * np.abs(base).max() * np.abs(XD).max()


# ------------------------------------------------------------------ closure solver tolerance
def test_centimetre_mechanism_converges_to_its_own_rounding():
    """The four-bar scaled by s = 0.01 at equal density (lengths s, masses s^3, inertias
    s^5) must give F = s^5 F_inertial + s^4 F_gravity of the full-size one: similarity,
    an independent route. Newton stopped at an absolute 1e-13 m left 4e-11 relative here."""
    import re

    from pinmodel import ClosedLoopModel
    from urdf.closure import load_closure_spec

    s = 0.01
    small = re.sub(r'(<origin xyz=")([^"]*)"', lambda mt: mt.group(1) + " ".join(
        repr(float(v) * s) for v in mt.group(2).split()) + '"', URDF)
    small = re.sub(r'<mass value="([^"]*)"', lambda mt: f'<mass value="{float(mt.group(1)) * s**3!r}"', small)
    small = re.sub(r'(i[xyz]{2})="([^"]*)"', lambda mt: f'{mt.group(1)}="{float(mt.group(2)) * s**5!r}"', small)
    spec = load_closure_spec(DATA / "fourbar.closures.json")
    c = spec.closures[0]
    sspec = dataclasses.replace(spec, closures=(dataclasses.replace(
        c, xyz1=tuple(v * s for v in c.xyz1), xyz2=tuple(v * s for v in c.xyz2)),))
    big, sm = ClosedLoopModel(URDF, spec), ClosedLoopModel(small, sspec)
    assert sm.size == pytest.approx(s * big.size)
    assert sm.position_tol < 1e-15  # scaled with the size
    for x in np.linspace(0.8, 1.4, 7):
        args = ([x], [0.7], [-1.3])
        sb, ss = solve_state(big, *args), solve_state(sm, *args)
        db = Dynamics(big)
        Fi = db.inverse(sb, gravity=False).F[0]
        Fg = db.inverse(sb).F[0] - Fi
        assert Dynamics(sm).inverse(ss).F[0] == pytest.approx(s**5 * Fi + s**4 * Fg, rel=1e-12)


def test_effective_inertia_with_free_idle_dofs_is_dF_dxddot(delta):
    """M_CI of solve_idle is the derivative of F in the driving accelerations with the idle
    accelerations following (finite differences of solve_idle itself are exact: F is
    affine in xddot)."""
    from pinmodel.idle import solve_idle

    base = solve_idle(delta, X, XD, XDD)
    cols = []
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        cols.append(solve_idle(delta, X, XD, XDD + e).F - base.F)
    np.testing.assert_allclose(np.array(cols).T, base.M_CI, rtol=1e-8, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(base.M_CI) > 0)
