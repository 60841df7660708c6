"""The paper's 3UPS/UP manipulator: parameters, URDF + closure generator."""
