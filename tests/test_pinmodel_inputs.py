"""Input validation of the reference at its entry points (load time and per state)."""

import pytest

from pinmodel import ClosedLoopModel
from urdf.errors import DescriptionError, InputShapeError
from urdf.pkm_3ups_up.generate import make_closure_spec, make_urdf


@pytest.mark.parametrize("pose", [["a", "b", "c"], None, [0.1, 0.2]])
def test_bad_pose_is_an_input_shape_error(ref, pose):
    with pytest.raises(InputShapeError):
        ref.state(pose)


def test_unknown_friction_joint_fails_when_the_model_is_built(params):
    spec = make_closure_spec(params).to_dict()
    spec["friction"][0]["joints"] = ["L1_u1", "no_such_joint"]
    from urdf.closure import parse_closure_spec

    with pytest.raises(DescriptionError, match="no_such_joint"):
        ClosedLoopModel(make_urdf(params), parse_closure_spec(spec))
