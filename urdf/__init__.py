"""Mechanism description: parameters -> URDF of the open tree + loop-closure file.

No Pinocchio here: this package only writes and reads the description.
"""

from urdf.closure import ClosureSpec, load_closure_spec, parse_closure_spec
from urdf.errors import (
    AssemblyError,
    DescriptionError,
    InputShapeError,
    NonFiniteResultError,
    ParameterError,
    PkmXvalError,
    PoseError,
    SingularPoseError,
    WorkspaceError,
)
from urdf.pkm_3ups_up.generate import (
    CLOSURE_NAME,
    DEFAULT_DIR,
    URDF_NAME,
    make_closure_spec,
    make_urdf,
    write_description,
)
from urdf.pkm_3ups_up.params import DEFAULT_PARAMS_FILE, MechanismParams, default_params, load_params

__all__ = [
    "CLOSURE_NAME", "DEFAULT_DIR", "DEFAULT_PARAMS_FILE", "URDF_NAME", "AssemblyError", "ClosureSpec",
    "DescriptionError", "InputShapeError", "MechanismParams", "NonFiniteResultError", "ParameterError", "PkmXvalError",
    "PoseError", "SingularPoseError", "WorkspaceError", "default_params", "load_closure_spec",
    "load_params", "make_closure_spec", "make_urdf", "parse_closure_spec", "write_description",
]
