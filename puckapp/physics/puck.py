"""The puck as a rigid body: mass, size, and the uniform-cylinder inertia it implies."""

from __future__ import annotations

import math
from dataclasses import dataclass

from puckapp.errors import PuckappError


@dataclass(frozen=True)
class Puck:
    """A regulation puck by default (0.170 kg, 76.2 mm x 25.4 mm); every field overridable."""

    mass: float = 0.170
    radius: float = 0.0381
    thickness: float = 0.0254

    def __post_init__(self) -> None:
        for name in ("mass", "radius", "thickness"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise PuckappError(f"puck {name} must be a positive finite number, got {value!r}")

    @property
    def area(self) -> float:
        """Reference area A = pi r^2 (face area), as in the thesis's eqs. 2-4."""
        return math.pi * self.radius**2

    @property
    def chord(self) -> float:
        """4r/pi, the pitch moment's reference length (eq. 4): the mean distance between two random
        points on the rim, as the thesis and Bohm define C_M with it (not the face's mean chord, pi r/2)."""
        return 4.0 * self.radius / math.pi

    @property
    def inertia_axial(self) -> float:
        """Moment of inertia about the face normal Z' (uniform cylinder): m r^2 / 2."""
        return 0.5 * self.mass * self.radius**2

    @property
    def inertia_transverse(self) -> float:
        """Moment of inertia about a diameter through the centre: m (3 r^2 + h^2) / 12."""
        return self.mass * (3.0 * self.radius**2 + self.thickness**2) / 12.0
