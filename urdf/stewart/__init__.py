"""The 6-UPS Gough-Stewart platform: parameters -> URDF of the open tree + closure file.

Per-mechanism part of :mod:`urdf` (the generic closure-file schema, URDF checks and
errors live one level up). No Pinocchio here.
"""

from urdf.stewart.generate import (
    PLATFORM_CHAIN,
    STEWART_CLOSURE_NAME,
    STEWART_DEFAULT_DIR,
    STEWART_URDF_NAME,
    TASK_JOINTS,
    TASK_NAMES,
    TASK_UNITS,
    leg_joint_angles,
    make_stewart_closure_spec,
    make_stewart_urdf,
    write_stewart_description,
)
from urdf.stewart.params import (
    DEFAULT_STEWART_FILE,
    LEG_NAMES,
    N_LEGS,
    StewartParams,
    default_stewart_params,
    load_stewart_params,
    stewart_params_from_mapping,
)

__all__ = [
    "DEFAULT_STEWART_FILE", "LEG_NAMES", "N_LEGS", "PLATFORM_CHAIN", "STEWART_CLOSURE_NAME", "STEWART_DEFAULT_DIR",
    "STEWART_URDF_NAME", "TASK_JOINTS", "TASK_NAMES", "TASK_UNITS", "StewartParams",
    "default_stewart_params", "leg_joint_angles", "load_stewart_params", "make_stewart_closure_spec",
    "make_stewart_urdf", "stewart_params_from_mapping", "write_stewart_description",
]
