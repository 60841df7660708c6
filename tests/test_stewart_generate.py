"""Generated Stewart description: committed files current, tree and closures as documented."""

import json

import numpy as np
import pytest

from pinmodel import ClosedLoopModel
from tests.descriptions import assert_same_description, assert_same_spec
from urdf.closure import load_closure_spec, parse_closure_spec
from urdf.stewart import (
    STEWART_CLOSURE_NAME,
    STEWART_DEFAULT_DIR,
    STEWART_URDF_NAME,
    TASK_JOINTS,
    default_stewart_params,
    make_stewart_closure_spec,
    make_stewart_urdf,
    write_stewart_description,
)
from urdf.validate import link_inertials, load_urdf_checked


def test_committed_files_are_their_regeneration(tmp_path):
    write_stewart_description(default_stewart_params(), tmp_path)
    for name in (STEWART_URDF_NAME, STEWART_CLOSURE_NAME):
        assert_same_description(tmp_path / name, STEWART_DEFAULT_DIR / name)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([STEWART_URDF_NAME, STEWART_CLOSURE_NAME])


def test_urdf_tree_24_dof_and_masses():
    p = default_stewart_params()
    robot = load_urdf_checked(make_stewart_urdf(p))
    moving = [j for j in robot.robot.joints if j.type != "fixed"]
    assert len(moving) == 6 + 6 * 3
    ine = link_inertials(robot)
    total = sum(i.mass for i in ine.values())
    assert total == pytest.approx(p.m_platform + 6 * (p.m_cylinder + p.m_rod))
    assert ine["platform"].com == pytest.approx(np.array(p.platform_com))
    assert ine["L3_rod"].com == pytest.approx([0, 0, -p.rod_com])


def test_closure_file_round_trip_and_dimensions():
    p = default_stewart_params()
    spec = make_stewart_closure_spec(p)
    assert parse_closure_spec(json.loads(spec.dumps())) == spec
    assert_same_spec(load_closure_spec(STEWART_DEFAULT_DIR / STEWART_CLOSURE_NAME), spec)
    assert len(spec.closures) == 6 and all(c.type == "point" for c in spec.closures)
    assert spec.coordinate_joints == TASK_JOINTS
    m = ClosedLoopModel(make_stewart_urdf(p), spec)
    assert (m.model.nv, m.nc, m.nt) == (24, 18, 6)
    assert m.model.armature[m.act_v] == pytest.approx(np.full(6, p.M_s))
    # home configuration is assembled: every sphere centre on its platform point
    import pinocchio as pin

    pin.framesForwardKinematics(m.model, m.data, m.q_home)
    for _, f1, f2, _ in m.closure_frames:
        assert np.abs(m.data.oMf[f1.frame_id].translation - m.data.oMf[f2.frame_id].translation).max() < 1e-14
