"""Model parameters (puck, air, coefficients, switches) and the launch state: plain frozen values."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from puckapp.errors import PuckappError
from puckapp.physics.coefficients import CoefficientTable, default_table
from puckapp.physics.puck import Puck

GRAVITY = 9.81  # m/s^2, as in the thesis
DEFAULT_RHO = 1.29  # kg/m^3, the thesis's rink (0.23 degC, 40.8 % RH, 101325 Pa)
# Magnus coefficient per unit advance ratio, C_Y = k * (r omega / V): fitted in docs/physics.md
# (analysis.magnus_default.fit_magnus_k) so that puckapp with Magnus reproduces the thesis's lateral bias
# (1.46 cm LHS, 1.78 cm RHS at the 6 m / 10 m planes) against the thesis's own model, its eq. 1 as
# written (which precesses 1.74x too fast): k = 0.17 +/- 0.04.
DEFAULT_MAGNUS_K = 0.17
DEFAULT_POSITION = (0.0, 0.0, 0.0127)  # centre of mass of a puck lying on the ice
# The physical range the model flies (a slap shot is ~50 m/s, spin ~30 rev/s); beyond it the inputs are
# refused with the range in the message instead of integrating for minutes.
MAX_SPEED_MPS = 100.0
MAX_SPIN_RPS = 200.0
MAX_START_M = 100.0
MAX_STOP_TIME_S = 60.0


def check_launch_ranges(position, speed: float, spin_rps: float) -> None:
    """Refuse a launch outside the model's physical range (messages state the range)."""
    if not speed <= MAX_SPEED_MPS:
        raise PuckappError(f"launch speed must be at most {MAX_SPEED_MPS:g} m/s, got {speed:.6g}")
    if not abs(spin_rps) <= MAX_SPIN_RPS:
        raise PuckappError(f"spin must be within +-{MAX_SPIN_RPS:g} rev/s, got {spin_rps:.6g}")
    for axis, c in zip("xyz", position):
        if not abs(c) <= MAX_START_M:
            raise PuckappError(f"start position {axis} must be within +-{MAX_START_M:g} m, got {c:.6g}")
    if not position[2] >= 0.0:
        raise PuckappError(f"start height z must be >= 0 m (the ice is z = 0), got {position[2]:.6g}")


@dataclass(frozen=True)
class ModelParams:
    """Everything the equations of motion need besides the state."""

    puck: Puck = field(default_factory=Puck)
    rho: float = DEFAULT_RHO
    coefficients: CoefficientTable = field(default_factory=default_table)
    aero: bool = True
    magnus: bool = False
    magnus_k: float = DEFAULT_MAGNUS_K
    cl_scale: float = 1.0
    cd_scale: float = 1.0
    cm_scale: float = 1.0
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: float = GRAVITY

    def __post_init__(self) -> None:
        for name in ("rho", "cl_scale", "cd_scale", "cm_scale", "magnus_k", "gravity"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise PuckappError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.rho <= 0 or self.rho > 5:
            raise PuckappError(f"air density must be in (0, 5] kg/m^3, got {self.rho!r}")
        if len(self.wind) != 3 or not all(math.isfinite(w) for w in self.wind):
            raise PuckappError(f"wind must be three finite numbers, got {self.wind!r}")

    def with_(self, **changes) -> "ModelParams":
        """A copy with some fields changed."""
        return replace(self, **changes)


@dataclass(frozen=True)
class LaunchState:
    """Rigid-body state at launch: centre of mass (m), velocity (m/s), orientation, omega (rad/s).

    orientation is a unit quaternion (x, y, z, w; scipy's order) taking body to global axes, with
    body Z' the face normal; omega is the angular velocity in global axes.
    """

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    omega: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name, n in (("position", 3), ("velocity", 3), ("orientation", 4), ("omega", 3)):
            v = getattr(self, name)
            if len(v) != n or not all(math.isfinite(float(c)) for c in v):
                raise PuckappError(f"launch {name} must be {n} finite numbers, got {v!r}")
        if np.linalg.norm(self.orientation) < 1e-9:
            raise PuckappError("launch orientation quaternion must not be zero")

    @property
    def normal(self) -> np.ndarray:
        """Face normal Z' in global axes."""
        return Rotation.from_quat(self.orientation).apply([0.0, 0.0, 1.0])

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self.velocity))

    @property
    def spin_rps(self) -> float:
        """Spin about the face normal in rev/s (positive counter-clockwise seen from +Z')."""
        return float(np.dot(self.omega, self.normal) / (2 * math.pi))


def launch_from_angles(speed: float, elevation_deg: float, azimuth_deg: float, aoa_deg: float,
                       spin_rps: float, position=DEFAULT_POSITION) -> LaunchState:
    """Launch state from the `simulate` parameters.

    elevation: velocity above horizontal; azimuth: from +Y toward +X; aoa: angle between velocity
    and face plane, positive when the air meets the bottom face, face normal in the vertical plane
    through the velocity; spin: rev/s about the face normal (+ = counter-clockwise from above).
    """
    for name, v in (("speed", speed), ("elevation", elevation_deg), ("azimuth", azimuth_deg),
                    ("aoa", aoa_deg), ("spin", spin_rps)):
        if not math.isfinite(v):
            raise PuckappError(f"{name} must be a finite number, got {v!r}")
    if speed <= 0:
        raise PuckappError(f"speed must be positive, got {speed!r}")
    if len(position) != 3 or not all(math.isfinite(float(c)) for c in position):
        raise PuckappError(f"start position must be three finite numbers, got {position!r}")
    check_launch_ranges(tuple(map(float, position)), speed, spin_rps)
    if not -90 < elevation_deg < 90:
        raise PuckappError(f"elevation must be between -90 and 90 deg, got {elevation_deg!r}")
    if not -90 <= aoa_deg <= 90:
        raise PuckappError(f"aoa must be between -90 and 90 deg, got {aoa_deg!r}")
    e, a, al = (math.radians(x) for x in (elevation_deg, azimuth_deg, aoa_deg))
    d = np.array([math.cos(e) * math.sin(a), math.cos(e) * math.cos(a), math.sin(e)])
    up = np.array([-math.sin(e) * math.sin(a), -math.sin(e) * math.cos(a), math.cos(e)])
    n = math.cos(al) * up - math.sin(al) * d
    y_body = math.cos(al) * d + math.sin(al) * up
    x_body = np.cross(y_body, n)
    rot = Rotation.from_matrix(np.column_stack([x_body, y_body, n]))
    omega = 2 * math.pi * spin_rps * n
    return LaunchState(tuple(map(float, position)), tuple(map(float, speed * d)),
                       tuple(map(float, rot.as_quat())), tuple(map(float, omega)))
