"""Co-simulation stepping for hosts that own the clock (the FMU): sub-stepped advance, landing, outputs.

The FMU slave (fmu/PuckFlight.py) is a thin variable map over these functions, so the FMU and
`puckapp simulate` share one set of equations.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from puckapp.errors import PuckappError
from puckapp.physics.coefficients import CoefficientTable, default_table
from puckapp.physics.flight import observables
from puckapp.physics.integrate import DEFAULT_RTOL, advance_state, initial_state
from puckapp.physics.model import DEFAULT_POSITION, DEFAULT_RHO, ModelParams, launch_from_angles
from puckapp.physics.puck import Puck

# Launch defaults of the FMU (a typical slap/wrist shot of the thesis); the rest are ModelParams's.
DEFAULT_LAUNCH = {"speed": 30.0, "elevation": 7.0, "azimuth": 0.0, "aoa": 20.0, "spin": 25.0}


@functools.cache
def cosim_table() -> CoefficientTable:
    """The default coefficient table, read once per process.

    An FMU host may delete an FMU's unpacked folder while its Python modules stay imported; reading
    the shipped CSV once means later instances do not need the file again.
    """
    return default_table()


@dataclass(frozen=True)
class CosimSetup:
    """The fixed parameters of one co-simulation instance (names as the FMU's parameters)."""

    x0: float = DEFAULT_POSITION[0]
    y0: float = DEFAULT_POSITION[1]
    z0: float = DEFAULT_POSITION[2]
    speed: float = DEFAULT_LAUNCH["speed"]
    elevation: float = DEFAULT_LAUNCH["elevation"]
    azimuth: float = DEFAULT_LAUNCH["azimuth"]
    aoa: float = DEFAULT_LAUNCH["aoa"]
    spin: float = DEFAULT_LAUNCH["spin"]
    rho: float = DEFAULT_RHO
    mass: float = Puck.mass
    radius: float = Puck.radius
    thickness: float = Puck.thickness
    aero: bool = True
    magnus: bool = False
    cl_scale: float = 1.0
    cd_scale: float = 1.0
    cm_scale: float = 1.0
    max_step: float = 0.0  # s; 0 = the integrator's own adaptive steps within each communication step

    def params(self, wind=(0.0, 0.0, 0.0)) -> ModelParams:
        """ModelParams of this setup (raises PuckappError on an invalid value)."""
        return ModelParams(puck=Puck(float(self.mass), float(self.radius), float(self.thickness)),
                           rho=float(self.rho), coefficients=cosim_table(), aero=bool(self.aero),
                           magnus=bool(self.magnus),
                           cl_scale=float(self.cl_scale), cd_scale=float(self.cd_scale),
                           cm_scale=float(self.cm_scale), wind=tuple(float(w) for w in wind))

    def initial_state(self, params: ModelParams) -> np.ndarray:
        """The 14-row launch state (validates the launch parameters and max_step)."""
        if not (math.isfinite(self.max_step) and self.max_step >= 0):
            raise PuckappError(f"max_step must be a finite number >= 0 s, got {self.max_step!r}")
        for name in ("x0", "y0", "z0"):
            if not math.isfinite(getattr(self, name)):
                raise PuckappError(f"{name} must be a finite number, got {getattr(self, name)!r}")
        launch = launch_from_angles(float(self.speed), float(self.elevation), float(self.azimuth),
                                    float(self.aoa), float(self.spin),
                                    (float(self.x0), float(self.y0), float(self.z0)))
        return initial_state(launch, params)


def step_state(y: np.ndarray, params: ModelParams, t0: float, h: float, *, landed: bool = False,
               max_step: float = 0.0, rtol: float = DEFAULT_RTOL) -> tuple[np.ndarray, bool]:
    """Advance state y (14,) over one communication step [t0, t0 + h]; returns (state, landed).

    The step is split into pieces of at most max_step (if > 0), each integrated adaptively with
    advance_state. Once the centre of mass reaches the ice the state stays at the impact state
    (as `simulate` reports it) and landed is True: the model does not slide the puck on the ice.
    """
    if not (math.isfinite(t0) and math.isfinite(h) and h >= 0):
        raise PuckappError(f"communication step needs a finite t and h >= 0, got {t0!r}, {h!r}")
    y = np.asarray(y, float)
    if landed or h == 0:
        return y.copy(), landed
    t_end = t0 + h
    n = max(1, math.ceil(h / max_step - 1e-9)) if max_step > 0 else 1
    t = t0
    for i in range(n):
        t1 = t_end if i == n - 1 else t0 + (i + 1) * h / n
        _, y, stopped_by = advance_state(y, params, t, t1, rtol=rtol)
        if stopped_by == "ice":
            return y, True
        t = t1
    if not np.all(np.isfinite(y)):
        raise PuckappError("the flight integration produced a non-finite state")
    return y, False


# Output names of the FMU in their order.
OUTPUT_NAMES = ("x", "y", "z", "vx", "vy", "vz", "q0", "q1", "q2", "q3", "wx", "wy", "wz",
                "speed_out", "alpha")


def output_values(y: np.ndarray, params: ModelParams) -> dict[str, float]:
    """The FMU's real outputs from one state: pose, velocity, quaternion (scalar first), omega, ..."""
    o = observables(np.asarray(y, float)[:, None], params)
    qx, qy, qz, qw = o.quaternion[0]
    vals = (*o.position[0], *o.velocity[0], qw, qx, qy, qz, *o.omega[0], o.speed[0], o.alpha_deg[0])
    return dict(zip(OUTPUT_NAMES, map(float, vals)))
