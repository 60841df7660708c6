"""The compiled core on the other mechanisms, and the visiting order of random batches.

The Stewart platform (its own mapping of the core's outputs to its 30 terms) and a
plugin mechanism (the five-bar of docs/examples, whose declared builders run on
:class:`pinmodel.terms.CompiledTerms`) against the Python reference, the oracle, to
1e-12 relative per term; and :func:`pinmodel.compiled._visiting_order`: a permutation
that keeps paths in order, with results and errors that do not depend on it.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.mechanisms import get
from compare.mechanisms.stewart.studies import random_states, trajectory_states
from pinmodel import ReferenceModel
from pinmodel.compiled import _visiting_order
from pinmodel.stewart import StewartReference
from urdf.errors import PoseError
from urdf.stewart import default_stewart_params

RTOL = 1e-12


def rel(c, p) -> float:
    c, p = np.asarray(c, float), np.asarray(p, float)
    assert c.shape == p.shape
    s = np.abs(p).max(initial=0.0)
    d = np.abs(c - p).max(initial=0.0)
    return float(d / s) if s > 0 else float(d)


@pytest.fixture(scope="module")
def stewart():
    return StewartReference.default()


@pytest.fixture(scope="module")
def stewart_states():
    p = default_stewart_params()
    _, x, xd, xdd = trajectory_states(p, 40)
    rx, rxd, rxdd = random_states(p, 20, seed=3)
    return np.vstack([x, rx]), np.vstack([xd, rxd]), np.vstack([xdd, rxdd])


def test_stewart_every_term(stewart, stewart_states):
    """All 30 terms (kinematics, forces, reactions, reduced terms, per-leg split) on the
    trajectory and random workspace states."""
    py = stewart.evaluate(*stewart_states, decompose=True)
    co = stewart.evaluate_compiled(*stewart_states, decompose=True)
    assert set(co) == set(py)
    bad = {k: rel(co[k], py[k]) for k in py if not rel(co[k], py[k]) <= RTOL}
    assert not bad, bad


def test_stewart_mechanism_backends_agree(stewart_states):
    mech = get("stewart")
    p = mech.default_params()
    a = mech.reference_batch(p, *stewart_states, backend="compiled")
    b = mech.reference_batch(p, *stewart_states, backend="python")
    for k in b.values:
        assert rel(a[k], b[k]) <= RTOL, k


def test_stewart_compiled_errors_name_the_leg(stewart):
    """Outside the workspace: the same exception and message from both backends."""
    x = np.array([[0.0, 0.0, 3.0, 0.0, 0.0, 0.0]])
    errs = []
    for fn in (lambda: stewart.evaluate(x, decompose=False), lambda: stewart.evaluate_compiled(x, decompose=False)):
        with pytest.raises(PoseError) as e:
            fn()
        errs.append(e.value)
    assert type(errs[0]) is type(errs[1]) and str(errs[0]) == str(errs[1])


def test_plugin_mechanism_builders_on_the_compiled_core(fivebar_installed):
    """A plugin's declared reference builders (five-bar) give the same values on both backends."""
    mech = fivebar_installed
    p = mech.default_params()
    st = mech.check_states(p, 30, 15, seed=2)
    a = mech.reference_batch(p, st.x, st.xdot, st.xddot, backend="compiled")
    b = mech.reference_batch(p, st.x, st.xdot, st.xddot, backend="python")
    assert set(a.values) == set(b.values) and len(b.values) >= 10
    for k in b.values:
        assert rel(a[k], b[k]) <= RTOL, k


def test_plugin_workspace_test_on_the_compiled_core(fivebar_installed):
    """The generic workspace test (random states of plugins) gives the Python loop's verdicts
    pose by pose, inside and outside the workspace and on its edge."""
    mech = fivebar_installed
    p = mech.default_params()
    lo, hi, _, _ = mech.random_box(p)
    rng = np.random.default_rng(5)
    x = rng.uniform(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo), (300, mech.nt))
    ref = mech.reference(p)
    a = mech.in_workspace(p, x, ref, backend="compiled")
    b = mech.in_workspace(p, x, ref, backend="python")
    assert 30 < b.sum() < 270  # both kinds of pose are exercised
    np.testing.assert_array_equal(a, b)


def test_generic_workspace_test_sees_every_limit():
    """The generic test (base class) on the paper's mechanism, whose limits the five-bar
    lacks: the compiled batch and the Python loop agree where poses fail by a stroke or a
    joint-angle limit (the paper overrides the test with Eq. 34; this is the generic one)."""
    from compare.mechanisms import Mechanism, get
    from pinmodel import compiled

    mech = get("3ups_up")
    p = mech.default_params()
    dyn = mech.reference(p).dyn
    x = np.random.default_rng(5).uniform([-0.8, -0.8, 0.6], [0.8, 0.8, 2.2], (400, 3))
    status = compiled.compiled_of(dyn, dyn.m, dyn).evaluate(x, reduced=False, warm="cold", on_error="skip").status
    assert {compiled.CONE_LIMIT, compiled.JOINT_LIMIT} <= set(status.tolist())
    a = Mechanism.in_workspace(mech, p, x, dyn, backend="compiled")
    b = Mechanism.in_workspace(mech, p, x, dyn, backend="python")
    assert 50 < b.sum() < 350
    np.testing.assert_array_equal(a, b)


# ----------------------------------------------------------------------------- visiting order
def test_visiting_order_is_a_permutation_that_keeps_paths():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (500, 3))
    o = _visiting_order(X)
    assert o.dtype == np.int64
    assert sorted(o) == list(range(500)) and list(o) != list(range(500))
    steps = np.abs(np.diff(X[o], axis=0)).max(axis=1)
    assert np.median(steps) < 0.5 * np.median(np.abs(np.diff(X, axis=0)).max(axis=1))
    path = np.linspace([0, 0, 1], [0.3, 0.1, 1.2], 400)
    assert _visiting_order(path) is None
    # a monotonic 1-D batch with long steps is already in Z order, its last state included
    line = np.linspace(0.0, 10.0, 50)[:, None]
    assert list(_visiting_order(line)) == list(range(50))
    assert _visiting_order(X[:2]) is None
    # blocks of consecutive input states are visited one after the other (the outputs of
    # a block stay close in memory), each along the Z curve
    o = _visiting_order(X, block=128)
    for b in range(0, 500, 128):
        assert sorted(o[b:b + 128]) == list(range(b, min(b + 128, 500)))
    inner = np.abs(np.diff(X[o[:128]], axis=0)).max(axis=1)
    assert np.median(inner) < np.median(np.abs(np.diff(X[:128], axis=0)).max(axis=1))


def test_reordered_batch_results_and_first_error(ref_model_states):
    """Random states visited in Z order: the same values, in input order, as cold starts;
    a bad state raises the error of the first failing state in input order."""
    ref, (r, v, a) = ref_model_states
    cm = ref.compiled()
    assert _visiting_order(r) is not None
    auto, cold = cm.evaluate(r, v, a), cm.evaluate(r, v, a, warm="cold")
    for key in ("q", "G", "F", "lam", "M_CI", "joint_force"):
        assert rel(auto[key], cold[key]) <= RTOL, key
    bad = r.copy()
    bad[[5, 30]] = [(1.0, 0.0, 1.3), (0.0, 0.0, 3.0)]
    with pytest.raises(PoseError) as e_auto:
        cm.evaluate(bad, v, a)
    with pytest.raises(PoseError) as e_cold:
        cm.evaluate(bad, v, a, warm="cold")
    assert str(e_auto.value) == str(e_cold.value)
    skip = cm.evaluate(bad, v, a, on_error="skip")
    assert np.flatnonzero(~skip.ok).tolist() == [5, 30]


@pytest.fixture(scope="module")
def ref_model_states():
    ref = ReferenceModel.default()
    rng = np.random.default_rng(4)
    cand = rng.uniform([-0.35, -0.35, 1.1], [0.35, 0.35, 1.55], size=(400, 3))
    ok = ref.batch(cand, kinematics=False, warm="cold", on_error="skip").ok
    r = cand[ok][:120]
    return ref, (r, rng.uniform(-0.5, 0.5, r.shape), rng.uniform(-2, 2, r.shape))


# ----------------------------------------------------------------------------- the two dynamics paths
@pytest.mark.parametrize("kw", [{}, {"friction": True}, {"wrench": [20.0, -10.0, 50.0, 1.0, -2.0, 3.0]},
                                {"gravity": False}, {"decompose": True}])
def test_world_pass_equals_pinocchio_passes(ref_model_states, kw):
    """The core's own passes (joint placements and Jacobians in every Newton step; then
    velocities, accelerations, subtree wrenches, C qdot, M, g over the solution's data.J)
    against Pinocchio's computeJointJacobians, RNEA and CRBA on the same states: the same
    outputs to rounding."""
    ref, (r, v, a) = ref_model_states
    cm = ref.compiled()
    assert cm.core.world_pass and cm.core.kinematics_pass  # revolute and prismatic joints only
    frames = [f.frame_id for f in ref.model.body_frames.values()]
    one = cm.evaluate(r, v, a, angular_frames=frames, point_frames=frames, **kw)
    two = cm.evaluate(r, v, a, angular_frames=frames, point_frames=frames, pinocchio_passes=True, **kw)
    assert set(one.values) == set(two.values)
    # the fixed point's last relative change is rounding noise below its 1e-12 tolerance,
    # and the iteration count can differ by one when that noise straddles the tolerance
    assert np.abs(one["friction_iterations"] - two["friction_iterations"]).max() <= 1
    assert one["friction_change"].max() <= 1e-12 and two["friction_change"].max() <= 1e-12
    # the closure residual is the Newton solution's rounding error, not a value
    assert one["closure_residual"].max() < 1e-13 and two["closure_residual"].max() < 1e-13
    for key in set(one.values) - {"friction_change", "friction_iterations", "closure_residual"}:
        assert rel(one[key], two[key]) <= RTOL, key


def test_stewart_world_pass_equals_pinocchio_passes(stewart, stewart_states):
    cm = stewart.compiled()
    assert cm.core.world_pass and cm.core.kinematics_pass
    one = cm.evaluate(*stewart_states, decompose=True)
    two = cm.evaluate(*stewart_states, decompose=True, pinocchio_passes=True)
    assert one["closure_residual"].max() < 1e-13 and two["closure_residual"].max() < 1e-13
    for key in set(one.values) - {"closure_residual"}:
        assert rel(one[key], two[key]) <= RTOL, key


# ----------------------------------------------------------------------------- block form of K
def test_paper_K_factors_in_four_blocks(ref_model_states):
    """The 3UPS/UP's K = [J_c; J_t] is block upper-triangular after permutation: each UPS
    leg's closure rows have entries in its own three joints and the UP leg's, the task
    rows (a platform point) in the UP leg's only: three 3 x 3 leg blocks, then the UP
    block. Checked on the numbers: K permuted by the blocks' rows and columns found from
    the pattern is exactly zero below the diagonal blocks at every state."""
    ref, (r, _, _) = ref_model_states
    cm = ref.compiled()
    assert cm.k_blocks == [3, 3, 3, 3]
    from pinmodel.kinematics import _residual_and_jacobian

    q = cm.evaluate(r[:10])["q"]
    m = ref.model
    leg_v = {n: [m.model.joints[m.model.getJointId(f"{n}_{j}")].idx_v for j in ("u1", "u2", "prismatic")]
             for n in ("L1", "L2", "L3")}  # closures S1-S3: rows 0-8 in that order
    up_v = sorted(set(range(m.model.nv)) - {c for v in leg_v.values() for c in v})
    assert len(up_v) == 3
    for qk, x in zip(q, r[:10], strict=True):
        K = _residual_and_jacobian(m, qk, x)[1]
        assert not np.any(K[m.nc:, [c for v in leg_v.values() for c in v]])  # task rows: UP columns only
        for i, cols in enumerate(leg_v.values()):
            others = [c for n, v in leg_v.items() if v is not cols for c in v]
            assert not np.any(K[3 * i:3 * i + 3, others])


@pytest.mark.parametrize("kw", [{}, {"friction": True}, {"decompose": True}])
def test_block_factorisation_equals_dense(ref_model_states, kw):
    """Newton steps, K^-1 and every output from the block factorisation against the one
    dense LU of K, random states and the circle: the same values to rounding, the same
    Newton iteration counts."""
    from compare.mechanisms.pkm_3ups_up.studies import circle_states

    ref, (r, v, a) = ref_model_states
    cm = ref.compiled()
    _, rc, vc, ac = circle_states(60)
    for X, XD, XDD in ((r, v, a), (rc, vc, ac)):
        one = cm.evaluate(X, XD, XDD, **kw)
        two = cm.evaluate(X, XD, XDD, dense_lu=True, **kw)
        np.testing.assert_array_equal(one["newton_iterations"], two["newton_iterations"])
        for key in set(one.values) - {"closure_residual", "friction_change", "friction_iterations"}:
            assert rel(one[key], two[key]) <= RTOL, key
        assert one["closure_residual"].max() <= 1e-13


def test_stewart_block_factorisation_equals_dense(stewart, stewart_states):
    cm = stewart.compiled()
    one = cm.evaluate(*stewart_states, decompose=True)
    two = cm.evaluate(*stewart_states, decompose=True, dense_lu=True)
    for key in set(one.values) - {"closure_residual"}:
        assert rel(one[key], two[key]) <= RTOL, key


@pytest.mark.parametrize("m_platform", [3.8, *np.round(np.geomspace(1.0, 100.0, 25), 6)])
def test_the_compiled_core_builds_for_any_platform_mass(m_platform):
    """The core checks that its own parse of the URDF is the Python model's, bit for bit. The
    Python model used to append each massless closure point's zero inertia to its joint,
    which rounded that joint's inertia (about 1 value in 8 of m_platform, 3.8 kg among them:
    'inertia of joint platform_roll differs'); the points are now added without inertia on
    both sides. (Up to 100 kg, 30 times the leg mass: from about 300 kg the legs' normal
    reactions F_n, small beside their axial forces, differ between the backends by 1.1e-12 of
    their own size at 316 kg and 2.2e-12 at 1000 kg: rounding of the whole-mechanism solve.)"""
    p = default_stewart_params().replace(m_platform=float(m_platform))
    ref = StewartReference.from_params(p)
    x, xd, xdd = random_states(p, 3, seed=1)
    co = ref.evaluate_compiled(x, xd, xdd)
    py = ref.evaluate(x, xd, xdd)
    assert all(rel(co[k], py[k]) <= RTOL for k in py)
