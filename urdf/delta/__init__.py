"""The Delta robot: parameters -> URDF of the open tree + closure file.

Per-mechanism part of :mod:`urdf` (the generic closure-file schema, URDF checks and
errors live one level up). No Pinocchio here.
"""

from urdf.delta.params import (
    ARM_NAMES,
    DEFAULT_DELTA_FILE,
    N_ARMS,
    ROD_SIDES,
    DeltaParams,
    default_delta_params,
    delta_params_from_mapping,
    load_delta_params,
)

__all__ = ["ARM_NAMES", "DEFAULT_DELTA_FILE", "N_ARMS", "ROD_SIDES", "DeltaParams", "default_delta_params",
           "delta_params_from_mapping", "load_delta_params"]
from urdf.delta.generate import (  # noqa: E402
    DELTA_CLOSURE_NAME,
    DELTA_DEFAULT_DIR,
    DELTA_URDF_NAME,
    PLATFORM_CHAIN,
    TASK_NAMES,
    make_delta_closure_spec,
    make_delta_urdf,
    rod_names,
    write_delta_description,
)

__all__ += ["DELTA_CLOSURE_NAME", "DELTA_DEFAULT_DIR", "DELTA_URDF_NAME", "PLATFORM_CHAIN", "TASK_NAMES",
            "make_delta_closure_spec", "make_delta_urdf", "rod_names", "write_delta_description"]
