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
from puckapp.physics.dynamics import N_STATE
from puckapp.physics.integrate import DEFAULT_RTOL, STOP_CODES, Stop, _fly_chunk, initial_state
from puckapp.physics.model import (DEFAULT_MAGNUS_K, DEFAULT_POSITION, DEFAULT_RHO, ModelParams,
                                   launch_from_angles)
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
    magnus_k: float = DEFAULT_MAGNUS_K
    cl_scale: float = 1.0
    cd_scale: float = 1.0
    cm_scale: float = 1.0
    max_step: float = 0.0  # s; 0 = the integrator's own adaptive steps within each communication step

    def params(self, wind=(0.0, 0.0, 0.0)) -> ModelParams:
        """ModelParams of this setup (raises PuckappError on an invalid value)."""
        return ModelParams(puck=Puck(float(self.mass), float(self.radius), float(self.thickness)),
                           rho=float(self.rho), coefficients=cosim_table(), aero=bool(self.aero),
                           magnus=bool(self.magnus), magnus_k=float(self.magnus_k),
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


@dataclass(frozen=True)
class CosimStep:
    """One communication step's result: the new state, whether it is on the ice, when it got there,
    and the distance the centre of mass travelled along its path in this step."""

    state: np.ndarray
    landed: bool
    t_impact: float | None  # s, set only by the step that reached the ice
    path: float  # m


def advance(y: np.ndarray, params: ModelParams, t0: float, h: float, *, landed: bool = False,
            max_step: float = 0.0, rtol: float = DEFAULT_RTOL) -> CosimStep:
    """Advance state y (14,) over one communication step [t0, t0 + h].

    The step is split into pieces of at most max_step (if > 0), each integrated adaptively (DOP853,
    the same integrator and stop handling as `simulate`). Once the centre of mass reaches the ice
    the state stays at the impact state (as `simulate` reports it): the model does not slide the
    puck on the ice. The path length is integrated over every accepted integrator step on its cubic
    Hermite interpolant (5-point Gauss-Legendre on the speed), so it does not depend on h.
    """
    if not (math.isfinite(t0) and math.isfinite(h) and h >= 0):
        raise PuckappError(f"communication step needs a finite t and h >= 0, got {t0!r}, {h!r}")
    y = np.asarray(y, float)
    if landed or h == 0:
        return CosimStep(y.copy(), landed, None, 0.0)
    t_end = t0 + h
    n = max(1, math.ceil(h / max_step - 1e-9)) if max_step > 0 else 1
    t, path = t0, 0.0
    for i in range(n):
        t1 = t_end if i == n - 1 else t0 + (i + 1) * h / n
        records: list = []
        stop = Stop(plane_y=None, time=None, max_time=t1)
        ts, out, code = _fly_chunk(y.reshape(N_STATE, 1), params, stop, rtol, t, recorder=records)
        y, t_stop = out[:, 0], float(ts[0])
        path += _path_length(records, t_stop)
        if STOP_CODES[int(code[0])] == "ice":
            return CosimStep(y, True, t_stop, path)
        t = t1
    if not np.all(np.isfinite(y)):
        raise PuckappError("the flight integration produced a non-finite state")
    return CosimStep(y, False, None, path)


def step_state(y: np.ndarray, params: ModelParams, t0: float, h: float, *, landed: bool = False,
               max_step: float = 0.0, rtol: float = DEFAULT_RTOL) -> tuple[np.ndarray, bool]:
    """advance() reduced to (state, landed)."""
    r = advance(y, params, t0, h, landed=landed, max_step=max_step, rtol=rtol)
    return r.state, r.landed


# Gauss-Legendre nodes and weights on [0, 1], 5 points (exact for polynomials of degree 9).
_GL_X = tuple(0.5 + 0.5 * x for x in (-0.906179845938664, -0.5384693101056831, 0.0,
                                       0.5384693101056831, 0.906179845938664))
_GL_W = tuple(0.5 * w for w in (0.23692688505618908, 0.47862867049936647, 0.5688888888888889,
                                0.47862867049936647, 0.23692688505618908))


def _path_length(records: list, t_stop: float) -> float:
    """Length of the centre of mass's path over the recorded integrator steps, up to t_stop."""
    total = 0.0
    for (ta, ya, fa), (tb, yb, fb) in zip(records, records[1:]):
        if ta >= t_stop:
            break
        h = tb - ta
        if h <= 0:
            continue
        frac = min(1.0, (t_stop - ta) / h)
        v0, v1 = ya[3:6, 0].tolist(), yb[3:6, 0].tolist()
        a0, a1 = fa[3:6, 0].tolist(), fb[3:6, 0].tolist()
        acc = 0.0
        for x, w in zip(_GL_X, _GL_W):
            s = x * frac
            s2, s3 = s * s, s * s * s
            h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, (s3 - 2 * s2 + s) * h, -2 * s3 + 3 * s2, (s3 - s2) * h
            vx = h00 * v0[0] + h10 * a0[0] + h01 * v1[0] + h11 * a1[0]
            vy = h00 * v0[1] + h10 * a0[1] + h01 * v1[1] + h11 * a1[1]
            vz = h00 * v0[2] + h10 * a0[2] + h01 * v1[2] + h11 * a1[2]
            acc += w * math.sqrt(vx * vx + vy * vy + vz * vz)
        total += acc * frac * h
    return total


# Output names of the FMU in their order.
OUTPUT_NAMES = ("x", "y", "z", "vx", "vy", "vz", "q0", "q1", "q2", "q3", "wx", "wy", "wz",
                "speed_out", "alpha")


def output_values(y: np.ndarray, params: ModelParams) -> tuple[float, ...]:
    """The FMU's real outputs of one state, in OUTPUT_NAMES order (quaternion scalar first, q0 >= 0).

    The same quantities as flight.observables (tests/fmu check they agree to 1e-12), computed on
    Python floats: one state per communication step does not need scipy's batch rotations, and this
    is ~20x faster.
    """
    x, yy, z, vx, vy, vz, px, py, pz, pw, hx, hy, hz, psi = np.asarray(y, float).tolist()
    inv = 1.0 / math.sqrt(px * px + py * py + pz * pz + pw * pw)
    px, py, pz, pw = px * inv, py * inv, pz * inv, pw * inv
    # body orientation q = p * Rz(psi), Hamilton product in (x, y, z, w)
    s, c = math.sin(0.5 * psi), math.cos(0.5 * psi)
    qx, qy, qz, qw = px * c + py * s, py * c - px * s, pw * s + pz * c, pw * c - pz * s
    qn = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if qw < 0:
        qn = -qn
    qx, qy, qz, qw = qx * qn, qy * qn, qz * qn, qw * qn
    nx, ny, nz = 2.0 * (px * pz + pw * py), 2.0 * (py * pz - pw * px), pw * pw - px * px - py * py + pz * pz
    puck = params.puck
    hn = hx * nx + hy * ny + hz * nz
    ws = hn / puck.inertia_axial
    ix = puck.inertia_transverse
    wx, wy, wz = (hx - hn * nx) / ix + ws * nx, (hy - hn * ny) / ix + ws * ny, (hz - hn * nz) / ix + ws * nz
    ux, uy, uz = vx - params.wind[0], vy - params.wind[1], vz - params.wind[2]
    us = math.sqrt(ux * ux + uy * uy + uz * uz)
    sin_a = -(ux * nx + uy * ny + uz * nz) / us if us > 0 else 0.0
    alpha = math.degrees(math.asin(min(1.0, max(-1.0, sin_a))))
    return (x, yy, z, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, math.sqrt(vx * vx + vy * vy + vz * vz), alpha)
