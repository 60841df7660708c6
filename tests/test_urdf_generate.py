"""Generated description: committed files are current; closure-file schema errors."""

import copy
import json

import pytest

from tests.descriptions import assert_same_description, assert_same_spec
from urdf.closure import load_closure_spec, parse_closure_spec
from urdf.errors import DescriptionError
from urdf.pkm_3ups_up.generate import (
    CLOSURE_NAME,
    DEFAULT_DIR,
    URDF_NAME,
    make_closure_spec,
    make_urdf,
    write_description,
)
from urdf.pkm_3ups_up.params import default_params
from urdf.validate import load_urdf_checked


def test_committed_default_files_are_their_regeneration(tmp_path):
    write_description(default_params(), tmp_path)
    for name in (URDF_NAME, CLOSURE_NAME):
        assert_same_description(tmp_path / name, DEFAULT_DIR / name)


def test_generated_urdf_is_valid_for_yourdfpy_and_has_12_dof():
    robot = load_urdf_checked(make_urdf(default_params()))
    moving = [j for j in robot.robot.joints if j.type != "fixed"]
    assert len(moving) == 12


def test_closure_file_round_trip():
    spec = make_closure_spec(default_params())
    assert parse_closure_spec(json.loads(spec.dumps())) == spec
    assert_same_spec(load_closure_spec(DEFAULT_DIR / CLOSURE_NAME), spec)
    assert len(spec.closures) == 3 and spec.actuated_joints == ("L1_prismatic", "L2_prismatic", "L3_prismatic")


def _mutations():
    base = make_closure_spec(default_params()).to_dict()
    cases = []

    def mut(desc, f):
        d = copy.deepcopy(base)
        f(d)
        cases.append(pytest.param(d, desc, id=desc))

    mut("format", lambda d: d.update(format="other"))
    mut("closures", lambda d: d.pop("closures"))
    mut("type", lambda d: d["closures"][0].update(type="hinge"))
    mut("xyz2", lambda d: d["closures"][0].update(xyz2=[0, 1]))
    mut("actuated_joints", lambda d: d.update(actuated_joints=[]))
    mut("armature", lambda d: d["armature"].update(L1_prismatic=-3.0))
    mut("gravity", lambda d: d.update(gravity=[0, 0, "down"]))
    mut("radii", lambda d: d["friction"][0].update(radii=[0.1]))
    mut("closure", lambda d: d["friction"][1].update(closure="S9"))
    mut("max", lambda d: d["limits"][3].update(max=5.0))
    mut("axes", lambda d: d["closures"][1].update(axes=[0, 0]))
    return cases


@pytest.mark.parametrize("data, key", _mutations())
def test_malformed_closure_data_names_the_key(data, key):
    with pytest.raises(DescriptionError, match=key):
        parse_closure_spec(data)


def test_malformed_files(tmp_path):
    p = tmp_path / "c.json"
    p.write_text("{not json")
    with pytest.raises(DescriptionError, match="not valid JSON"):
        load_closure_spec(p)
    with pytest.raises(DescriptionError, match="cannot read"):
        load_closure_spec(tmp_path / "none.json")
    with pytest.raises(DescriptionError, match="URDF"):
        load_urdf_checked("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
