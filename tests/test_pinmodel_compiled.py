"""The compiled core (pinmodel.compiled, C++) against the Python reference (the oracle).

Every output is compared as max |compiled - python| / max |python| over the states
of a case, <= 1e-12, on every mechanism the project ships: the 3UPS/UP (circle of
Eq. 31, random workspace states, friction on, an external wrench, gravity off, the
linear term split of compare.mechanisms.pkm_3ups_up.models.reference_batch), the planar four-bar (point
closure with a row subset, a joint coordinate as task coordinate, revolute actuator)
and the welded wheels (6D closure keeping one row). The same bad inputs raise the
same exception classes with the same messages.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from compare.mechanisms.pkm_3ups_up.models import KEYS, reference_batch, reference_batch_skipping
from compare.mechanisms.pkm_3ups_up.states import random_states as check_random_states
from compare.mechanisms.pkm_3ups_up.studies import circle_states
from pinmodel import ClosedLoopModel, Dynamics, FrictionOptions, ReferenceModel, solve_state
from pinmodel.compiled import BackendUnavailableError, CompiledModel, check_backend
from pinmodel.kinematics import POSITION_TOL
from urdf.closure import parse_closure_spec
from urdf.errors import AssemblyError, InputShapeError, PoseError, SingularPoseError, WorkspaceError

RTOL = 1e-12


def rel(c, p) -> float:
    """max |c - p| / max |p| (absolute if p is all zero); NaN anywhere fails."""
    c, p = np.asarray(c, float), np.asarray(p, float)
    assert c.shape == p.shape
    d = np.abs(c - p).max(initial=0.0)
    s = np.abs(p).max(initial=0.0)
    return float(d / s) if s > 0 else float(d)


def python_states(m: ClosedLoopModel, x, xd, xdd, *, friction=False, wrench=None, gravity=True, options=None):
    """Per-state Python reference with reference_batch's warm-start rule."""
    dyn = Dynamics(m)
    out = {k: [] for k in ("q", "qdot", "qddot", "G", "gamma", "J", "cond_K", "closure_residual", "F", "lam",
                           "tau_f", "joint_force", "joint_moment", "M_red", "h", "g", "M_CI", "lam_ci", "MCI",
                           "element_power", "friction_iterations")}
    st = None
    for k in range(len(x)):
        near = st is not None and np.abs(x[k] - st.x).max() < 0.05
        st = solve_state(m, x[k], xd[k], xdd[k], previous=st if near else None,
                         q_guess=None if near or st is None else st.q)
        inv = dyn.inverse(st, friction=friction, wrench=wrench, gravity=gravity, options=options)
        red = dyn.reduced(st)
        for key in ("q", "qdot", "qddot", "G", "gamma", "J", "cond_K", "closure_residual"):
            out[key].append(getattr(st, key))
        out["F"].append(inv.F)
        out["lam"].append(inv.lam)
        out["tau_f"].append(inv.tau_f)
        out["joint_force"].append(np.array(list(inv.joint_force.values())))
        out["joint_moment"].append(np.array(list(inv.joint_moment.values())))
        out["element_power"].append([inv.element_power.get(el.name, 0.0) for el in m.spec.friction])
        out["friction_iterations"].append(inv.friction_iterations)
        for key in ("M_red", "h", "g", "M_CI", "MCI"):
            out[key].append(getattr(red, key))
        out["lam_ci"].append(red.lam)
    return {k: np.array(v) for k, v in out.items()}


def assert_generic_match(m, x, xd, xdd, **kw):
    ref = python_states(m, x, xd, xdd, **kw)
    got = CompiledModel(m).evaluate(x, xd, xdd, **kw).values
    # the closure residual is Newton's last rounding error: both below the tolerance
    assert got["closure_residual"].max() < POSITION_TOL and ref.pop("closure_residual").max() < POSITION_TOL
    # the fixed point stops at the same iteration (its change is 1e-12 relative)
    assert np.abs(got["friction_iterations"] - ref.pop("friction_iterations")).max(initial=0) <= 1
    bad = {k: rel(got[k], v) for k, v in ref.items() if rel(got[k], v) > RTOL}
    assert not bad, bad
    return got, ref


def assert_batch_match(ref, r, v, a, **kw):
    P = reference_batch(ref, r, v, a, backend="python", **kw)
    C = reference_batch(ref, r, v, a, backend="compiled", **kw)
    assert sorted(P.values) == sorted(C.values)
    bad = {k: rel(C[k], P[k]) for k in P.values if rel(C[k], P[k]) > RTOL}
    assert not bad, bad


# ----------------------------------------------------------------------------- 3UPS/UP
@pytest.fixture(scope="module")
def circle():
    _, r, v, a = circle_states(120)
    return r, v, a


@pytest.fixture(scope="module")
def random_ws(params):
    return check_random_states(params, 40, 3)


@pytest.mark.parametrize("friction", [False, True])
def test_circle_every_term(ref, circle, friction):
    """reference_batch's 30 keys, term split included, friction off and on."""
    assert_batch_match(ref, *circle, friction=friction)


@pytest.mark.parametrize("friction", [False, True])
def test_random_states_every_term(ref, random_ws, friction):
    """Random workspace states (cold starts from the previous state's q)."""
    assert_batch_match(ref, *random_ws, friction=friction)


def test_wrench_gravity_off_and_friction_options(ref, random_ws):
    """Generic outputs (q .. MCI, joint reactions) with an external wrench, gravity off,
    and smoothed friction."""
    r, v, a = (x[:15] for x in random_ws)
    w = [30.0, -20.0, 50.0, 4.0, -3.0, 2.0]
    assert_generic_match(ref.model, r, v, a, wrench=w)
    assert_generic_match(ref.model, r, v, a, gravity=False)
    assert_generic_match(ref.model, r, v, a, friction=True, wrench=w, gravity=False)
    assert_generic_match(ref.model, r, v, a, friction=True, options=FrictionOptions(smooth=1e-3))


def test_wrench_in_the_term_split(ref, circle):
    assert_batch_match(ref, *(x[:40] for x in circle), friction=True, wrench=[10.0, 5.0, -40.0, 1.0, 2.0, -1.0])


@pytest.mark.filterwarnings("ignore")
def test_other_parameters(params):
    """A non-default mechanism (gravity along -Z, rotor inertia off, smaller platform)."""
    p = params.replace(gravity=(0.0, 0.0, -9.81), I_mi=1e-12 * params.I_mi, a=0.9 * params.a)
    ref2 = ReferenceModel.from_params(p)
    _, r, v, a = circle_states(30)
    assert_batch_match(ref2, r, v, a, friction=True)


def test_warm_start_modes_and_threads_agree(ref, circle):
    """Path predictor (first or second order), previous q, cold starts and 2 threads: the
    same states to rounding (the Newton tolerance is 1e-13)."""
    cm = ref.compiled()
    base = cm.evaluate(*circle)
    for kw in ({"predictor": 1}, {"warm": "path"}, {"warm": "previous"}, {"warm": "cold"}, {"threads": 2}):
        b = cm.evaluate(*circle, **kw)
        for key in ("q", "G", "F", "lam", "M_CI", "joint_force"):
            assert rel(b[key], base[key]) <= RTOL, (kw, key)
    # the predictor saves Newton iterations along the path
    cold = cm.evaluate(*circle, warm="cold")["newton_iterations"]
    assert base["newton_iterations"][1:].mean() < cold[1:].mean()


def test_random_states_nearest_start(ref, random_ws):
    """warm="auto" starts a random state from the nearest solved one: the same states as
    cold starts from home, in fewer Newton iterations."""
    cm = ref.compiled()
    cold = cm.evaluate(*random_ws, warm="cold")
    auto = cm.evaluate(*random_ws, warm="auto")
    for key in ("q", "G", "F", "lam", "M_CI", "joint_force"):
        assert rel(auto[key], cold[key]) <= RTOL, key
    assert auto["newton_iterations"][20:].mean() < cold["newton_iterations"][20:].mean()


def test_per_state_results_do_not_depend_on_the_batch(ref, random_ws):
    r, v, a = random_ws
    cm = ref.compiled()
    full = cm.evaluate(r, v, a, warm="cold")
    one = cm.evaluate(r[7:8], v[7:8], a[7:8])
    for key in ("q", "F", "M_CI"):
        np.testing.assert_array_equal(one[key][0], full[key][7])


# ----------------------------------------------------------------------------- other mechanisms
def test_fourbar(fourbar_files):
    """Point closure with rows [0, 2], crank coordinate as task coordinate (a full turn)."""
    m = ClosedLoopModel.from_files(*fourbar_files)
    t = np.linspace(1.05, 1.05 + 2 * math.pi, 90)[:, None]
    rate = 2.0 + np.sin(t)
    acc = np.cos(3 * t)
    assert_generic_match(m, t, rate, acc)
    assert_generic_match(m, t[::7], rate[::7], acc[::7], wrench=[1.0, 0.0, -2.0, 0.0, 0.3, 0.0], gravity=False)


def _wheel(name, izz, x, axis="0 0 1"):
    return (f'  <joint name="{name}_joint" type="revolute"><parent link="ground"/><child link="{name}"/>'
            f'<origin xyz="{x} 0 0" rpy="0 0 0"/><axis xyz="{axis}"/>'
            '<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>\n'
            f'  <link name="{name}"><inertial><origin xyz="0.01 0 0" rpy="0.1 0 0"/><mass value="2.0"/>'
            f'<inertia ixx="1.0" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="{izz}"/></inertial></link>\n')


def _wheels(axis="0 0 1"):
    """tests/test_pinmodel_6d.py's welded wheels (6D closure, axes [5]), off-centre masses."""
    text = ('<?xml version="1.0"?>\n<robot name="wheels">\n  <link name="ground"/>\n'
            + _wheel("wheel_a", 0.3, 0.0, axis) + _wheel("wheel_b", 0.7, 0.5, axis) + "</robot>\n")
    spec = parse_closure_spec({
        "format": "pkm-xval-closures", "version": 1, "name": "welded wheels",
        "closures": [{"name": "weld", "type": "6d", "link1": "wheel_a", "link2": "wheel_b", "axes": [5]}],
        "actuated_joints": ["wheel_b_joint"], "coordinate_joints": ["wheel_a_joint"],
        "reference_point": {"link": "wheel_a"}, "gravity": [0.0, 0.0, -9.81],
        "home": {"wheel_a_joint": 0.0, "wheel_b_joint": 0.4},
    })
    return ClosedLoopModel(text, spec)


@pytest.fixture(scope="module")
def wheels():
    return _wheels()


def test_six_d_closure(wheels):
    th = np.linspace(-2.0, 2.0, 25)[:, None]
    got, _ = assert_generic_match(wheels, th, 1.3 + 0 * th, -2.0 + th)
    assert rel(got["q"][:, 1:2], th) <= RTOL  # theta_b = theta_a


def test_unaligned_revolute_axes():
    """The wheels turning about a tilted axis (Pinocchio's RevoluteUnaligned joint: the
    core's kinematics pass by Rodrigues' formula) against the Python reference."""
    m = _wheels("0.6 0 0.8")
    assert {m.model.joints[j].shortname() for j in (1, 2)} == {"JointModelRevoluteUnaligned"}
    assert CompiledModel(m).core.kinematics_pass
    th = np.linspace(-2.0, 2.0, 25)[:, None]
    x, xd, xdd = th, 1.3 + 0 * th, -2.0 + th
    ref = python_states(m, x, xd, xdd)
    got = CompiledModel(m).evaluate(x, xd, xdd).values
    assert got["closure_residual"].max() < POSITION_TOL and ref.pop("closure_residual").max() < POSITION_TOL
    # about a fixed axis the velocity terms vanish (gamma, h): both zero to rounding there
    zero = {k for k, v in ref.items() if np.abs(v).max(initial=0.0) < 1e-12}
    assert {"gamma", "h"} <= zero
    assert all(np.abs(got[k]).max(initial=0.0) < 1e-12 for k in zero)
    bad = {k: rel(got[k], v) for k, v in ref.items() if k not in zero and rel(got[k], v) > RTOL}
    assert not bad, bad
    assert rel(got["q"][:, 1:2], th) <= RTOL


# ----------------------------------------------------------------------------- errors
def _cond_masked(msg: str) -> tuple[str, float]:
    m = re.search(r"condition number (\S+) ", msg)
    return (msg, math.nan) if m is None else (msg.replace(m.group(1), "#"), float(m.group(1)))


def _same_error(fn_python, fn_compiled):
    with pytest.raises(Exception) as ep:
        fn_python()
    with pytest.raises(Exception) as ec:
        fn_compiled()
    assert type(ec.value) is type(ep.value)
    if isinstance(ep.value, SingularPoseError):
        # an exactly singular matrix: Eigen's LU may meet an exact zero pivot (cond = inf)
        # where LAPACK's rounds to a tiny one (cond ~ 1e23); both far above 1e9
        (mc, cc), (mp, cp) = _cond_masked(str(ec.value)), _cond_masked(str(ep.value))
        assert mc == mp and cc > 1e9 and cp > 1e9
    else:
        assert str(ec.value) == str(ep.value)
    if isinstance(ep.value, WorkspaceError):
        assert (ec.value.element, ec.value.limit, ec.value.valid) == (ep.value.element, ep.value.limit,
                                                                       ep.value.valid)
        assert ec.value.value == pytest.approx(ep.value.value, rel=1e-12)
    return ec.value


@pytest.mark.parametrize("r", [(0.0, 0.0, 3.0), (0.0, 0.0, 0.9), (1.0, 0.0, 1.3), (0.4, 0.4, 0.9),
                               (0.9, 0.0, 1.0), (0.0, 0.0, 0.0)])
def test_workspace_and_singular_errors(ref, r):
    """Stroke and cone limits naming the leg and value; r_A = 0 (singular at l4 = 0)."""
    x = np.array([r])
    e = _same_error(lambda: reference_batch(ref, x, backend="python"),
                    lambda: reference_batch(ref, x, backend="compiled"))
    assert isinstance(e, PoseError)


def test_check_off_gives_the_singular_pose(ref):
    x = np.zeros((1, 3))
    _same_error(lambda: ref.state(x[0], check=False), lambda: ref.compiled().evaluate(x, check=False))


def test_first_failing_state_of_a_batch(ref, circle):
    """A bad state in the middle of a batch: the same (first) error as state by state."""
    r = circle[0].copy()
    r[50] = (1.0, 0.0, 1.3)
    r[70] = (0.0, 0.0, 3.0)
    e = _same_error(lambda: reference_batch(ref, r, backend="python"),
                    lambda: reference_batch(ref, r, backend="compiled"))
    assert "1.3" in str(e) or "L" in e.element


def test_skipping_batches(ref, circle):
    r = circle[0][:30].copy()
    r[[4, 9]] = (1.0, 0.0, 1.3)
    b, ok = reference_batch_skipping(ref, r)
    assert ok.sum() == 28 and not ok[4] and not ok[9]
    P = reference_batch(ref, r[ok], backend="python", decompose=False)
    assert max(rel(b[k], P[k]) for k in P.values) <= RTOL
    pk = ref.batch(r, on_error="skip")
    assert np.isnan(pk["F"][4]).all() and isinstance(pk.raw.error(4), WorkspaceError)


@pytest.mark.parametrize("kind", ["change point", "non-assembling"])
def test_fourbar_errors(fourbar_text, fourbar_closure, kind):
    """The four-bar at a change point (SingularPoseError) and where it cannot close
    (AssemblyError after 60 Newton iterations)."""
    if kind == "change point":
        r, L = 0.15, 0.40
        m = ClosedLoopModel(fourbar_text(r, L, r, L, 1.0, 1.0, 1.0), parse_closure_spec(fourbar_closure(L, r)))
        x, q0 = [0.0], np.zeros(3)
        saved = m.q_home
        m.q_home = q0  # the compiled core starts from home: start both from q = 0
        try:
            cm = CompiledModel(m)
        finally:
            m.q_home = saved
        e = _same_error(lambda: solve_state(m, x, q_guess=q0), lambda: cm.evaluate([x]))
        assert isinstance(e, SingularPoseError)
    else:
        home = {"crank_joint": 1.0, "coupler_joint": -0.5, "rocker_joint": 1.5}
        m = ClosedLoopModel(fourbar_text(0.3, 0.3, 0.25, 0.35, 1.0, 1.0, 1.0),
                            parse_closure_spec(fourbar_closure(0.3, 0.25, home=home)))
        e = _same_error(lambda: solve_state(m, [3.0]), lambda: CompiledModel(m).evaluate([[3.0]]))
        assert isinstance(e, AssemblyError) and "cannot be assembled" in str(e)


def test_friction_diverged(ref):
    from pinmodel import FrictionDivergedError

    st = ref.state([0.1, 0.1, 1.3], [0.3, -0.2, 0.1], [1.0, 0.5, -0.5])
    opts = FrictionOptions(max_iter=2)
    e = _same_error(lambda: ref.dyn.inverse(st, friction=True, options=opts),
                    lambda: ref.compiled().evaluate([st.x], [st.xdot], [st.xddot], friction=True, options=opts))
    assert isinstance(e, FrictionDivergedError)


@pytest.mark.parametrize("kw", [dict(x=np.zeros((2, 2))), dict(x=[[0.0, np.nan, 1.3]]),
                                dict(x=[[0.0, 0.0, 1.3]], xdot=[[0.0, 0.0]]),
                                dict(x=[[0.0, 0.0, 1.3]], xddot=[[0.0, np.inf, 0.0]]),
                                dict(x=[[0.0, 0.0, 1.3]], wrench=[0.0] * 5),
                                dict(x=[[0.0, 0.0, 1.3]], warm="hot"), dict(x=[[0.0, 0.0, 1.3]], on_error="ignore"),
                                dict(x=[[0.0, 0.0, 1.3 + 0.1j]]), dict(x=[[0.0, 0.0, 1.3]], xdot=[[0.0, 0.0, 1j]]),
                                *(dict(x=[[0.0, 0.0, 1.3]], threads=t) for t in (0, -1, 1.5, "2", None, True, 2**40))])
def test_bad_arrays(ref, kw):
    kw = dict(kw)
    x = kw.pop("x")
    with pytest.raises(InputShapeError):
        ref.compiled().evaluate(x, **kw)


# ----------------------------------------------------------------------------- backend selection
def test_backend_names_and_unavailable_backend(monkeypatch, ref, capsys):
    from compare.cli import main
    from pinmodel import compiled

    assert check_backend("python") == "python" and check_backend("compiled") == "compiled"
    with pytest.raises(InputShapeError):
        check_backend("fortran")
    monkeypatch.setattr(compiled, "_core", None)
    monkeypatch.setattr(compiled, "_IMPORT_ERROR", "the compiled core pinmodel._core cannot be imported (test)")
    with pytest.raises(BackendUnavailableError, match="use --backend python"):
        check_backend("compiled")
    with pytest.raises(BackendUnavailableError):
        CompiledModel(ref.model)
    assert main(["inverse", "--pose", "0", "0", "1.3", "--backend", "compiled"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "backend 'compiled'" in err and "--backend python" in err
    assert main(["inverse", "--pose", "0", "0", "1.3", "--backend", "python", "--json"]) == 0


@pytest.mark.parametrize("argv", [
    ["check", "--no-progress"], ["dataset", "--trajectory", "circle", "--samples", "3", "--out", "{tmp}/d.parquet"],
    ["sensitivity", "--only", "m"], ["inverse", "--pose", "0", "0", "1.3"],
])
def test_every_command_refuses_an_unavailable_compiled_backend(monkeypatch, tmp_path, capsys, argv):
    """Default backend compiled but not importable: one line, exit 2, before any work."""
    from compare.cli import main
    from pinmodel import compiled

    monkeypatch.setattr(compiled, "_core", None)
    monkeypatch.setattr(compiled, "_IMPORT_ERROR", "the compiled core pinmodel._core cannot be imported (test)")
    monkeypatch.chdir(tmp_path)
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--backend python" in err, err
    assert not (tmp_path / "d.parquet").exists() and not (tmp_path / "report").exists()


def test_inverse_command_backends_agree(capsys):
    import json

    from compare.cli import main

    outs = []
    for b in ("python", "compiled"):
        assert main(["inverse", "--pose", "0.1", "0.05", "1.3", "--velocity", "0.2", "0", "0.1", "--friction",
                     "--json", "--backend", b]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    for key in ("F", "M_CI", "MCI"):
        assert rel(outs[1][key], outs[0][key]) <= RTOL, key
    for key in ("L", "F_a", "F_b", "F_n"):  # the paper's own outputs: under extras
        assert rel(outs[1]["extras"][key], outs[0]["extras"][key]) <= RTOL, key


def test_keys_are_complete(ref, circle):
    C = reference_batch(ref, *(x[:3] for x in circle))
    assert tuple(C.values) == KEYS


@pytest.mark.parametrize("field, pick", [("l_max", np.argmax), ("l_min", np.argmin)])
def test_both_backends_apply_the_one_workspace_rule_on_a_stroke_limit(ref, field, pick):
    """urdf/workspace.py: limits are inclusive within LIMIT_TOL in every model. With the
    stroke limit half the tolerance inside the solved leg length both backends accept the
    pose; twice the tolerance inside, both reject it with the same error."""
    import warnings

    from pinmodel import ReferenceModel
    from urdf.workspace import LIMIT_TOL

    x = np.array([[0.25, 0.1, 1.25]])
    L = ref.state(x[0], check=False).L
    i = int(pick(L))
    sign = -1.0 if field == "l_max" else 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        inside = ReferenceModel.from_params(ref.params.replace(**{field: float(L[i] + 0.5 * sign * LIMIT_TOL)}))
        beyond = ReferenceModel.from_params(ref.params.replace(**{field: float(L[i] + 2.0 * sign * LIMIT_TOL)}))
    for backend in ("python", "compiled"):
        reference_batch(inside, x, backend=backend, decompose=False)
    _same_error(lambda: reference_batch(beyond, x, backend="python", decompose=False),
                lambda: reference_batch(beyond, x, backend="compiled", decompose=False))


# ----------------------------------------------------------------------------- output memory
def _separate(arrays: dict, contiguous: bool = True) -> list:
    """Pairs of named arrays that share memory, and (``contiguous``) arrays that are not
    plain writable C-contiguous arrays."""
    bad = [k for k, x in arrays.items() if contiguous and not (x.flags.c_contiguous and x.flags.writeable)]
    names = sorted(arrays)
    bad += [(a, b) for i, a in enumerate(names) for b in names[i + 1:]
            if np.shares_memory(arrays[a], arrays[b])]
    return bad


def test_core_outputs_are_separate_arrays_of_one_allocation(ref, random_ws):
    m = ref.model
    b = ref.compiled().evaluate(*random_ws, decompose=True, friction=True,
                                angular_frames=[m.body_frames["platform"].frame_id],
                                point_frames=[m.com_points["UP_leg"].frame_id],
                                rotation_frames=[m.body_frames["UP_leg"].frame_id])
    arrays = {**b.values, "status": b.status, "detail": b.detail, "value": b.value}
    assert len(arrays) > 30 and not _separate(arrays)
    # one allocation (the arena): the fault count is what it is for
    assert len({id(x.base) for x in arrays.values()}) == 1 and all(x.base is not None for x in arrays.values())
    for k, x in arrays.items():
        assert x.shape[0] == len(random_ws[0]), k
    # an output kept alone keeps its values when the batch and the other outputs are gone
    mci, want = b.values["MCI"], b.values["MCI"].copy()
    del b, arrays
    import gc

    gc.collect()
    ref.compiled().evaluate(*random_ws)  # reuses freed memory, if any was freed
    np.testing.assert_array_equal(mci, want)


def test_mapped_outputs_are_separate_arrays(ref, random_ws):
    # the frames' outputs are slices of the core's arrays (J_w, J_wi, ...): no overlap
    pk = ref.batch(*random_ws)
    assert not _separate(pk.values, contiguous=False)
    C = reference_batch(ref, *random_ws, decompose=False)
    assert not _separate(C.values, contiguous=False)


def test_output_block():
    from pinmodel.compiled import output_block

    blk = output_block(5, {"a": (3, 3), "b": (), "c": (2,)})
    assert {k: x.shape for k, x in blk.items()} == {"a": (5, 3, 3), "b": (5,), "c": (5, 2)}
    assert all(x.dtype == np.float64 for x in blk.values()) and not _separate(blk)
    for i, x in enumerate(blk.values()):
        x[...] = i
    assert [float(x.mean()) for x in blk.values()] == [0.0, 1.0, 2.0]
    assert output_block(0, {"a": (3,)})["a"].shape == (0, 3)
