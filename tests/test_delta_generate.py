"""Generated Delta description: committed files current, tree, closures and home as documented."""

import json

import numpy as np
import pinocchio as pin
import pytest

from pinmodel import ClosedLoopModel
from tests.descriptions import assert_same_description, assert_same_spec
from urdf.closure import load_closure_spec, parse_closure_spec
from urdf.delta import (
    DELTA_CLOSURE_NAME,
    DELTA_DEFAULT_DIR,
    DELTA_URDF_NAME,
    default_delta_params,
    make_delta_closure_spec,
    make_delta_urdf,
    write_delta_description,
)
from urdf.validate import link_inertials, load_urdf_checked


def test_committed_files_are_their_regeneration(tmp_path):
    write_delta_description(default_delta_params(), tmp_path)
    for name in (DELTA_URDF_NAME, DELTA_CLOSURE_NAME):
        assert_same_description(tmp_path / name, DELTA_DEFAULT_DIR / name)


def test_urdf_tree_21_dof_masses_and_thin_rods():
    p = default_delta_params()
    robot = load_urdf_checked(make_delta_urdf(p))
    assert len([j for j in robot.robot.joints if j.type != "fixed"]) == 6 + 3 * (1 + 2 * 2)
    ine = link_inertials(robot)
    assert sum(i.mass for i in ine.values()) == pytest.approx(p.m_platform + 3 * p.m_arm + 6 * p.m_rod)
    rod = ine["A2_b_rod"]
    # a thin line: zero moment about the rod's own axis, I_rod about the normals
    ev = np.linalg.eigvalsh(rod.inertia)
    assert ev == pytest.approx([0.0, p.I_rod, p.I_rod], abs=1e-15)


def test_closure_file_and_assembled_home():
    p = default_delta_params()
    spec = make_delta_closure_spec(p)
    assert parse_closure_spec(json.loads(spec.dumps())) == spec
    assert_same_spec(load_closure_spec(DELTA_DEFAULT_DIR / DELTA_CLOSURE_NAME), spec)
    m = ClosedLoopModel(make_delta_urdf(p), spec)
    assert (m.model.nv, m.nc, m.nt) == (21, 18, 3)
    assert m.model.armature[m.act_v] == pytest.approx(np.full(3, p.I_motor))
    pin.framesForwardKinematics(m.model, m.data, m.q_home)
    for _, f1, f2, _ in m.closure_frames:
        assert np.abs(m.data.oMf[f1.frame_id].translation - m.data.oMf[f2.frame_id].translation).max() < 1e-14
