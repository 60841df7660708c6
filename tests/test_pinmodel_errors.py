"""Bad input: every refusal is the documented exception and names what is wrong.

Workspace limits (Eq. 34) are checked against the docs/mechanism.md closed-form kinematics
(``indep``): the reported value is the true leg length / joint angle.
"""

from __future__ import annotations

import copy
import json
import math
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest

import urdf
from pinmodel import ClosedLoopModel, ReferenceModel, solve_state
from urdf.closure import parse_closure_spec
from urdf.errors import (
    AssemblyError,
    DescriptionError,
    InputShapeError,
    ParameterError,
    PoseError,
    SingularPoseError,
    WorkspaceError,
)
from urdf.pkm_3ups_up.generate import make_closure_spec


@pytest.fixture(scope="module")
def spec_dict(params):
    return make_closure_spec(params).to_dict()


def _edited(d, edit):
    d = copy.deepcopy(d)
    edit(d)
    return d


# ----------------------------------------------------------------------------- workspace
@pytest.mark.parametrize("r, leg, which", [((0.0, 0.0, 3.0), 0, "max"), ((0.0, 0.0, 0.9), 0, "min"),
                                           ((1.0, 0.0, 1.3), 0, "max"), ((0.4, 0.4, 0.9), 2, "min")])
def test_stroke_limit_names_the_leg(ref, indep, r, leg, which):
    """Too long / too short legs: WorkspaceError naming the leg and the stroke limit,
    carrying the true leg length (closed form of docs/mechanism.md) and the interval [l_min, l_max]."""
    L = indep.lengths(np.array(r))
    assert (L[leg] > 1.77) if which == "max" else (L[leg] < 0.95)
    with pytest.raises(WorkspaceError) as info:
        ref.state(r)
    e = info.value
    assert isinstance(e, PoseError) and isinstance(e, ValueError)
    assert e.element.startswith(f"L{leg + 1}") and "stroke" in e.element
    assert f"L{leg + 1}" in str(e) and "stroke" in str(e)
    assert e.value == pytest.approx(L[leg], abs=1e-12)
    assert e.valid == pytest.approx((0.95, 1.77), abs=1e-15)
    st = ref.state(r, check=False)  # the limit check can be switched off
    np.testing.assert_allclose(st.L, L, rtol=0, atol=1e-12)


def test_universal_joint_angle_limit(ref, indep):
    """|beta_B| > pi/4 at leg 1 (strokes inside the limits): WorkspaceError naming the
    U-joint angle of L1 with the true cone angle acos(e_1 . Z)."""
    r = np.array([0.9, 0.0, 1.0])
    legs = indep.legs(r)
    assert all(0.95 <= l <= 1.77 for l, _, _ in legs)
    beta = math.acos(legs[0][1][2])
    assert beta > math.pi / 4
    with pytest.raises(WorkspaceError) as info:
        ref.state(r)
    assert info.value.element.startswith("L1") and "universal" in info.value.element
    assert info.value.value == pytest.approx(beta, abs=1e-12)
    assert info.value.valid == pytest.approx((0.0, math.pi / 4), abs=1e-15)


@pytest.mark.filterwarnings("ignore:I_u")
def test_spherical_joint_angle_limit(params):
    """With alpha_A_max = 0.2 rad the centred pose at Z = 1.0 m (alpha_A = atan(0.25/1.0)
    = 0.245 rad at every leg, beta_B the same, below beta_B_max) violates the spherical
    joint angle of L1 first."""
    ref2 = ReferenceModel.from_params(params.replace(alpha_A_max=0.2))
    with pytest.raises(WorkspaceError) as info:
        ref2.state([0.0, 0.0, 1.0])
    assert info.value.element.startswith("L1") and "spherical" in info.value.element
    assert info.value.value == pytest.approx(math.atan(0.25 / 1.0), abs=1e-12)
    ref2.state([0.0, 0.0, 1.3], check=True)  # alpha = 0.19 < 0.2 is accepted


BOUNDARY_POSE = np.array([0.21, -0.13, 1.36])  # asymmetric: L1 longest and most tilted, L2 shortest


def _reference(params, **changes):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented Table 3 I_u warning
        return ReferenceModel.from_params(params.replace(**changes))


@pytest.mark.parametrize("field, pick, step", [("l_max", np.argmax, -np.inf), ("l_min", np.argmin, np.inf)])
def test_stroke_limits_are_inclusive_to_the_last_bit(params, ref, field, pick, step):
    """The stroke interval of Eq. (34) is closed: with the limit set to the solved leg
    length itself (Newton starts from the same home pose whatever the limit, so the
    solved q is the same to the last bit) the pose is accepted; with the limit moved
    twice the workspace rule's LIMIT_TOL (urdf/workspace.py) inwards it is rejected,
    naming the leg."""
    from urdf.workspace import LIMIT_TOL

    L = ref.state(BOUNDARY_POSE, check=False).L
    i = int(pick(L))
    on = _reference(params, **{field: float(L[i])})
    np.testing.assert_array_equal(on.state(BOUNDARY_POSE).L, L)  # on the limit: accepted
    inward = _reference(params, **{field: float(L[i] + 2 * LIMIT_TOL * np.sign(step))})
    with pytest.raises(WorkspaceError) as info:
        inward.state(BOUNDARY_POSE)
    assert info.value.element.startswith(f"L{i + 1}") and "stroke" in info.value.element
    assert info.value.value == L[i]


def test_cone_limits_are_inclusive_to_the_last_bit(params, ref, pin_tree):
    """The universal-joint cone angle of Eq. (34) is a closed limit: the reference
    compares cos(angle) = Z . z_cylinder (= R_cyl[2, 2], exact in floating point) with
    cos(beta_B_max). With beta_B_max chosen so that its cosine equals the solved
    R_cyl[2, 2] of the most tilted leg to the last bit, the pose is accepted; with the
    limit twice the workspace rule's LIMIT_TOL smaller, it is rejected."""
    from urdf.workspace import LIMIT_TOL

    st = ref.state(BOUNDARY_POSE, check=False)
    model, data = pin_tree
    pin.forwardKinematics(model, data, st.q)
    pin.updateFramePlacements(model, data)
    cz = np.array([data.oMf[model.getFrameId(f"L{i + 1}_cylinder")].rotation[2, 2] for i in range(3)])
    i = int(np.argmin(cz))
    beta = math.acos(cz[i])
    k = 0
    while np.cos(beta) != cz[i] and k < 200:  # the float angle whose cosine is R_cyl[2, 2] exactly
        beta = float(np.nextafter(beta, np.inf if np.cos(beta) > cz[i] else -np.inf))
        k += 1
    on = _reference(params, beta_B_max=beta)
    on.state(BOUNDARY_POSE)  # on the limit: accepted
    inner = beta - 2 * LIMIT_TOL
    with pytest.raises(WorkspaceError) as info:
        _reference(params, beta_B_max=inner).state(BOUNDARY_POSE)
    assert info.value.element.startswith(f"L{i + 1}") and "universal" in info.value.element


def test_singular_and_non_assembling_poses(ref, fourbar_text, fourbar_closure, fourbar_files):
    """r_A = 0 (l4 = 0, e4 undefined): a PoseError; with the limit check off,
    SingularPoseError (K is singular there). The four-bar at a change point
    (parallelogram, theta = 0, all links collinear): SingularPoseError. A triple-rocker
    (a = 0.3, b = 0.3, c = 0.25, d = 0.35) at a crank angle where |O4 - A| > b + c cannot
    close: AssemblyError; where |O4 - A| < b + c it assembles."""
    with pytest.raises(PoseError):
        ref.state([0.0, 0.0, 0.0])
    with pytest.raises(SingularPoseError):
        ref.state([0.0, 0.0, 0.0], check=False)
    r, L = 0.15, 0.40
    m = ClosedLoopModel(fourbar_text(r, L, r, L, 1.0, 1.0, 1.0), parse_closure_spec(fourbar_closure(L, r)))
    with pytest.raises(SingularPoseError):
        solve_state(m, [0.0], q_guess=np.zeros(3))
    a, b, c, d = 0.3, 0.3, 0.25, 0.35
    home = {"crank_joint": 1.0, "coupler_joint": -0.5, "rocker_joint": 1.5}
    m = ClosedLoopModel(fourbar_text(a, b, c, d, 1.0, 1.0, 1.0),
                        parse_closure_spec(fourbar_closure(b, c, home=home)))
    for t2, closes in [(1.0, True), (2.0, True), (2.5, False), (3.0, False)]:
        assert (math.hypot(d - a * math.cos(t2), a * math.sin(t2)) <= b + c) == closes
        if closes:
            assert solve_state(m, [t2]).closure_residual <= 1e-12
        else:
            with pytest.raises(AssemblyError, match="cannot be assembled"):
                solve_state(m, [t2])


# ----------------------------------------------------------------------------- shapes
@pytest.mark.parametrize("args", [
    ([0.0, 1.3],), (np.zeros((3, 1)) + 1.3,), ([0.0, 0.0, 1.3, 0.0],), ([0.0, np.nan, 1.3],),
    ([0.0, 0.0, np.inf],), ([0.0, 0.0, 1.3], [0.1, 0.0]), ([0.0, 0.0, 1.3], [np.nan, 0.0, 0.0]),
    ([0.0, 0.0, 1.3], None, [0.0, 0.0, 0.0, 0.0]), ([0.0, 0.0, 1.3], None, [0.0, np.inf, 0.0]),
])
def test_state_rejects_bad_arrays(ref, args):
    with pytest.raises(InputShapeError):
        ref.state(*args)


def test_dynamics_rejects_bad_arrays(ref):
    st = ref.state([0.0, 0.1, 1.3], [0.1, 0.0, 0.0])
    for kw in (dict(wrench=np.zeros(5)), dict(wrench=[0, 0, np.nan, 0, 0, 0]), dict(wrench=np.zeros((2, 3)))):
        with pytest.raises(InputShapeError, match="wrench"):
            ref.inverse_dynamics(st, **kw)
    with pytest.raises(InputShapeError, match="F"):
        ref.forward_dynamics(st, [1.0, 2.0])
    with pytest.raises(InputShapeError, match="F"):
        ref.forward_dynamics(st, [1.0, np.nan, 2.0])
    with pytest.raises(InputShapeError, match="tau_extra"):
        ref.forward_dynamics(st, [1.0, 2.0, 3.0], tau_extra=np.zeros(3))
    with pytest.raises(InputShapeError, match="wrench"):
        ref.forward_dynamics(st, [1.0, 2.0, 3.0], wrench=np.zeros(3))


def test_fourbar_rejects_bad_arrays(fourbar_files):
    m = ClosedLoopModel.from_files(*fourbar_files)
    for x in ([0.1, 0.2], [np.nan], 0.5):
        with pytest.raises(InputShapeError):
            solve_state(m, x)


# ----------------------------------------------------------------------------- URDF text
@pytest.mark.parametrize("mangle, why", [
    (lambda t: "not xml at all", "not XML"),
    (lambda t: t[: len(t) // 2], "truncated"),
    (lambda t: t.replace('<parent link="L1_cross"/>', '<parent link="ghost"/>'), "unknown parent link"),
    (lambda t: t.replace('name="L1_u1" type="revolute"', 'name="L1_u1" type="continuous"'),
     "2-coordinate joint"),
    (lambda t: t.replace('name="L1_u1" type="revolute"', 'name="L1_u1" type="floating"'), "floating joint"),
    (lambda t: t.replace('name="L2_u1"', 'name="L1_u1"'), "duplicate joint name"),
    (lambda t: t.replace(
        '<limit lower="0.9500000000000001" upper="1.77" effort="1000000.0" velocity="10.0"/>', "", 1),
     "prismatic without limit"),
])
def test_malformed_urdf(params, urdf_text, mangle, why):
    text = mangle(urdf_text)
    assert text != urdf_text, why
    with pytest.raises(DescriptionError):
        ClosedLoopModel(text, make_closure_spec(params))


def test_unreadable_files(tmp_path, fourbar_files):
    with pytest.raises(DescriptionError, match="cannot read URDF"):
        ClosedLoopModel.from_files(tmp_path / "missing.urdf", fourbar_files[1])
    with pytest.raises(DescriptionError, match="cannot read closure file"):
        ClosedLoopModel.from_files(fourbar_files[0], tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(DescriptionError, match="not valid JSON"):
        ClosedLoopModel.from_files(fourbar_files[0], bad)
    bad.write_text(json.dumps({"format": "pkm-xval-closures", "version": 1}))
    with pytest.raises(DescriptionError, match="closures"):
        ClosedLoopModel.from_files(fourbar_files[0], bad)


# ----------------------------------------------------------------------------- closure files
def _set(path, value):
    def edit(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return edit


def _delete(path):
    def edit(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]
    return edit


@pytest.mark.parametrize("edit, needle", [
    (_delete(["closures"]), "closures"),
    (_delete(["actuated_joints"]), "actuated_joints"),
    (_delete(["reference_point"]), "reference_point"),
    (_delete(["gravity"]), "gravity"),
    (_delete(["closures", 0, "link1"]), "link1"),
    (_set(["format"], "urdf-closures"), "format"),
    (_set(["version"], 2), "version"),
    (_set(["closures"], []), "closures"),
    (_set(["closures", 0, "type"], "hinge"), "type"),
    (_set(["closures", 0, "xyz2"], [0.1, 0.0]), "xyz2"),
    (_set(["closures", 0, "xyz2"], [0.1, "a", 0.0]), "xyz2"),
    (_set(["closures", 0, "axes"], [0, 3]), "axes"),
    (_set(["closures", 0, "axes"], [1, 1]), "axes"),
    (_set(["closures", 1, "name"], "S1"), "unique"),
    (_set(["actuated_joints"], []), "actuated_joints"),
    (_set(["gravity"], [0.0, float("nan"), 9.81]), "gravity"),
    (_set(["armature", "L1_prismatic"], -1.0), "armature"),
    (_set(["friction", 0, "joints"], ["L1_u1"]), "friction[0]"),
    (_set(["friction", 0, "radii"], [0.025, 0.025, 0.01]), "friction[0]"),
    (_set(["friction", 1, "closure"], "S9"), "friction[1].closure"),
    (_set(["friction", 1, "mode"], "sideways"), "mode"),
    (_set(["friction", 2, "mu_c"], -0.05), "mu_c"),
    (_set(["friction", 2, "type"], "hydraulic"), "type"),
    (_set(["limits", 0, "min"], 2.0), "limits[0]"),
    (_set(["limits", 3, "max"], 4.0), "limits[3]"),
    (_set(["limits", 3, "type"], "box"), "type"),
])
def test_malformed_closure_dicts(spec_dict, edit, needle):
    """parse_closure_spec refuses schema violations with DescriptionError naming the key."""
    with pytest.raises(DescriptionError, match=r".*" + re.escape(needle)):
        parse_closure_spec(_edited(spec_dict, edit))


@pytest.mark.parametrize("edit, needle", [
    (_set(["closures", 1, "link1"], "L9_rod"), "L9_rod"),
    (_set(["closures", 1, "link2"], "plate"), "plate"),
    (_set(["reference_point", "link"], "nowhere"), "nowhere"),
    (_set(["actuated_joints", 0], "L1_motor"), "L1_motor"),
    (_set(["actuated_joints", 0], "platform_fixed"), "platform_fixed"),
    (_set(["actuated_joints"], ["L1_prismatic", "L2_prismatic"]), "2 actuated joints"),
    (_set(["armature", "L4_prismatic"], 1.0), "L4_prismatic"),
    (_set(["home", "L1_elbow"], 0.0), "L1_elbow"),
    (_set(["limits", 0, "joint"], "L1_screw"), "L1_screw"),
    (_set(["limits", 4, "link2"], "L2_tube"), "L2_tube"),
    (lambda d: d.update(closures=d["closures"][:2],
                        friction=[f for f in d["friction"] if f.get("closure") != "S3"]),
     "must equal the tree DOF"),
    (lambda d: d["closures"][0].update(axes=[0, 1]), "must equal the tree DOF"),
])
def test_closure_file_inconsistent_with_urdf(urdf_text, spec_dict, edit, needle):
    """Structurally valid closure files that do not fit the URDF (unknown names, wrong
    counts): ClosedLoopModel raises DescriptionError naming the culprit."""
    spec = parse_closure_spec(_edited(spec_dict, edit))
    with pytest.raises(DescriptionError, match=re.escape(needle)):
        ClosedLoopModel(urdf_text, spec)


def test_duplicate_actuated_joints_are_a_description_error(urdf_text, spec_dict):
    """Regression: duplicate actuated joints used to pass parsing and model building and
    surface only as a SingularPoseError ("actuators do not control the platform")."""
    d = _edited(spec_dict, _set(["actuated_joints"], ["L1_prismatic", "L1_prismatic", "L2_prismatic"]))
    with pytest.raises(DescriptionError):
        ClosedLoopModel(urdf_text, parse_closure_spec(d))


# ----------------------------------------------------------------------------- parameters
@pytest.mark.filterwarnings("ignore:I_u")
@pytest.mark.parametrize("changes, field", [
    (dict(m_l=-1.0), "m_l"), (dict(m_u=0.0), "m_u"), (dict(a=float("nan")), "a"),
    (dict(l_u2=float("inf")), "l_u2"),
    (dict(p=0.0), "p"), (dict(m=True), "m"), (dict(I_mi=float("nan")), "I_mi"), (dict(mu_cs=-0.1), "mu_cs"),
    (dict(R_ax=-0.01), "R_ax"), (dict(I_l=(1.0, 1.0, 3.0)), "I_l"), (dict(I_c=(1.0, -1.0, 1.0)), "I_c"),
    (dict(I_m=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "I_m"), (dict(I_m=(1.0, float("nan"), 1.0)), "I_m"),
    (dict(I_l=(1.0, 2.0)), "I_l"), (dict(nonphysical_inertia_ok=()), "I_u"),
    (dict(gravity=(0.0, 9.81)), "gravity"),
    (dict(gravity=(0.0, 0.0, float("inf"))), "gravity"), (dict(u_axis="diagonal"), "u_axis"),
    (dict(spherical_friction_frame="world"), "spherical_friction_frame"), (dict(l_min=2.0), "l_min"),
    (dict(l_r1=1.3), "l_r1"), (dict(alpha_A_max=2.0), "alpha_A_max"), (dict(beta_B_max=0.0), "beta_B_max"),
    (dict(b=5.0), "geometry cannot assemble"),
])
def test_invalid_parameters_name_the_field(params, changes, field):
    with pytest.raises(ParameterError, match=r"(?<![A-Za-z_])" + re.escape(field) + r"(?![A-Za-z_])"):
        params.replace(**changes)


def test_nonphysical_inertia_is_accepted_only_knowingly(params):
    """Table 3's I_u violates the triangle inequality (I_yy > I_xx + I_zz by 0.9 %): the
    default accepts it with a warning because it is listed; I_l listed too is fine."""
    Iu = np.diag(params.I_u)
    assert Iu[1] > Iu[0] + Iu[2]
    with pytest.warns(UserWarning, match="I_u"):
        params.replace(m_l=30.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ok = params.replace(I_l=(1.0, 1.0, 3.0), nonphysical_inertia_ok=("I_u", "I_l"))
    assert ok.I_l[2][2] == 3.0


def test_parameter_files(tmp_path, params):
    """load_params: unknown key, missing key, non-TOML -> ParameterError naming it; the
    SI round trip through to_toml returns the same parameters."""
    text = params.to_toml()
    path = tmp_path / "p.toml"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert urdf.load_params(path) == params
    path.write_text(text.replace("m_l_kg", "m_rod_kg"))
    with pytest.raises(ParameterError, match="m_rod_kg"):
        urdf.load_params(path)
    path.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("l_c1_m")))
    with pytest.raises(ParameterError, match="l_c1"):
        urdf.load_params(path)
    path.write_text("a_mm = = 3")
    with pytest.raises(ParameterError, match="TOML"):
        urdf.load_params(path)
    with pytest.raises(ParameterError, match="cannot read"):
        urdf.load_params(tmp_path / "missing.toml")
