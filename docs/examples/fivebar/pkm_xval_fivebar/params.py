"""Parameters of the five-bar linkage, SI, validated on construction.

Geometry in the vertical x-y plane of the world frame (gravity along -y): the two
cranks turn about z at B_1 = (-d/2, 0, 0) and B_2 = (d/2, 0, 0); crank i (length a)
carries distal link i (length b) at its elbow; the distal tips meet at the end
effector P, whose (x, y) are the task coordinates. Centroids lie on the link axes, at
c_a from the crank pivot and c_b from the elbow.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from urdf.errors import ParameterError


@dataclass(frozen=True)
class FiveBarParams:
    """Lengths (m), masses (kg), inertias about the centroid, z axis (kg m^2), gravity (m/s^2)."""

    d: float = 0.20
    a: float = 0.25
    b: float = 0.35
    c_a: float = 0.11
    c_b: float = 0.16
    m_a: float = 0.8
    m_b: float = 1.1
    I_a: float = 0.0045
    I_b: float = 0.0120
    g: float = 9.81

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f"{name} = {value!r}: must be a finite number")
            lo = 0.0 if name == "g" else 1e-6
            if not lo <= value <= 1e3:
                raise ParameterError(f"{name} = {value!r}: must lie in [{lo:g}, 1e3]")
        if not 0 < self.c_a < self.a or not 0 < self.c_b < self.b:
            raise ParameterError(f"centroids c_a = {self.c_a}, c_b = {self.c_b}: must lie inside the links "
                                 f"(0, a = {self.a}) and (0, b = {self.b})")

    def to_dict(self) -> dict:
        return asdict(self)
