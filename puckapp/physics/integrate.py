"""Fly a batch of launch states to a stop (target plane, ice, or time) with scipy's DOP853.

Two implementations of the same integrator: the compiled core (physics/native, through physics.compiled),
used whenever it can be built, and this module's numpy code, the reference the tests compare the core
against and the fallback where no C compiler is available (`engine` chooses; doctor and bench say which).

In the numpy reference, all shots of a chunk are one stacked ODE system, integrated with scipy.integrate.DOP853 (8th order) step by step;
after each step the shots whose centre of mass crossed the target plane, or whose rim touched the ice,
are located inside the step on the cubic Hermite interpolant of their state (values and derivatives at
both step ends), so the stop is exact to the interpolant, not the nearest step. Chunks bound the memory
use.

Ice contact is the rim touching the ice: z <= (h/2)|n_z| + r sqrt(1 - n_z^2), the height of the lowest
point of a tilted cylinder's rim above its centre (see `rim_clearance`). A launch whose rim starts below
the ice (the idealised launch from the ice of `simulate`, centre at h/2 and face tilted) arms the rim
contact once the rim has cleared the ice; the centre of mass reaching z = 0 always stops a shot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import DOP853
from scipy.interpolate import CubicHermiteSpline

from puckapp.errors import PuckappError
from puckapp.physics.dynamics import N_STATE, Derivative
from puckapp.physics.model import (MAX_SPEED_MPS, MAX_SPIN_RPS, MAX_START_M, MAX_STOP_TIME_S, LaunchState,
                                   ModelParams)

DEFAULT_RTOL = 1e-5
DEFAULT_CHUNK = 2048
FIRST_STEP = 0.005  # s; the flight has no faster scale at launch than the ~40 Hz nutation
RESTART_FRACTION = 0.5  # go on with a smaller system once half of the chunk has stopped
STOP_CODES = ("plane", "ice", "time")
MAX_STEPS = 200_000  # integrator steps per chunk; a normal flight takes a few hundred
ENGINES = ("compiled", "numpy")


@dataclass(frozen=True)
class Stop:
    """When to stop: centre of mass crossing y = plane_y, the rim touching the ice, or time.

    max_steps guards the computation itself, deterministically: a flight (a chunk, in the numpy
    reference) that needs more integrator steps ends in a PuckappError instead of running on. There is
    no wall-clock limit in the physics; time limits belong to the CLI and TUI callers.
    """

    plane_y: float | None = None
    time: float | None = None
    max_time: float = 10.0
    max_steps: int = MAX_STEPS

    def __post_init__(self) -> None:
        if self.plane_y is not None and not math.isfinite(self.plane_y):
            raise PuckappError(f"target distance must be finite, got {self.plane_y!r}")
        if self.time is not None and not (math.isfinite(self.time) and self.time > 0):
            raise PuckappError(f"stop time must be a positive finite number, got {self.time!r}")
        if self.time is not None and self.time > MAX_STOP_TIME_S:
            raise PuckappError(f"stop time must be at most {MAX_STOP_TIME_S:g} s, got {self.time:.6g}")
        if not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise PuckappError(f"max_steps must be a whole number >= 1, got {self.max_steps!r}")
        if self.plane_y is not None and self.time is not None:
            raise PuckappError("give either a target plane or a stop time, not both")

    @property
    def t_bound(self) -> float:
        return self.time if self.time is not None else self.max_time


ORIENT_RTOL_FACTOR = 100.0  # orientation rtol = min(1e-3, 100 * rtol)


def _tolerances(n: int, rtol: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-row (rtol, atol) for n stacked shots.

    Position, velocity and angular momentum get the caller's rtol. The frame quaternion and spin
    phase only steer the forces: an orientation error of 1e-4 rad moves the impact by ~20 um at 10 m,
    so they get a 100x looser rtol (at most 1e-3) and the 8th-order steps need not follow the tiny
    (~1e-3 rad), fast (~40 Hz) torque-driven nutation in detail. At the default rtol the impact at
    10 m differs from DOP853 at rtol 1e-11 by < 1e-6 m (tests/physics and `puckapp bench`).
    """
    ro = min(1e-3, ORIENT_RTOL_FACTOR * rtol)
    r = np.array([rtol] * 6 + [ro] * 4 + [rtol] * 3 + [ro])
    a = np.array([min(1e-9, rtol * 1e-4)] * 6 + [ro / 10] * 4 + [ro * 1e-4] * 3 + [ro * 10])
    return np.repeat(r, n), np.repeat(a, n)


def initial_state(launch: LaunchState, params: ModelParams) -> np.ndarray:
    """The 14-row state vector of one launch (see dynamics for the layout)."""
    return initial_states(np.array([launch.position]), np.array([launch.velocity]),
                          np.array([launch.orientation]), np.array([launch.omega]), params)[:, 0]


def initial_states(position: np.ndarray, velocity: np.ndarray, quaternion: np.ndarray,
                   omega: np.ndarray, params: ModelParams) -> np.ndarray:
    """Stacked (14, N) states from launch arrays (N,3), (N,3), (N,4 xyzw), (N,3 global rad/s)."""
    position, velocity, omega = (np.asarray(a, float).reshape(-1, 3) for a in (position, velocity, omega))
    quaternion = np.asarray(quaternion, float).reshape(-1, 4)
    n_shots = len(position)
    if not (len(velocity) == len(quaternion) == len(omega) == n_shots):
        raise PuckappError("launch arrays must all have the same number of shots")
    for name, arr in (("position", position), ("velocity", velocity),
                      ("orientation", quaternion), ("omega", omega)):
        if not np.all(np.isfinite(arr)):
            raise PuckappError(f"launch {name} contains a non-finite value")
    _check_ranges(position, velocity, omega)
    if np.any(np.linalg.norm(quaternion, axis=1) < 1e-9):
        raise PuckappError("launch orientation quaternion must not be zero")
    q = quaternion / np.linalg.norm(quaternion, axis=1)[:, None]  # as scipy's Rotation normalises
    n = face_normals(q)
    ws = np.einsum("ij,ij->i", omega, n)
    wt = omega - ws[:, None] * n
    h = params.puck.inertia_transverse * wt + params.puck.inertia_axial * ws[:, None] * n
    y = np.empty((N_STATE, n_shots))
    y[0:3] = position.T
    y[3:6] = velocity.T
    y[6:10] = q.T
    y[10:13] = h.T
    y[13] = 0.0
    return y


def face_normals(q: np.ndarray) -> np.ndarray:
    """Third body axis in global axes, (N, 3), of unit quaternions q (N, 4; x, y, z, w)."""
    x, y, z, w = q.T
    return np.column_stack([2.0 * (x * z + y * w), 2.0 * (y * z - x * w), w * w - x * x - y * y + z * z])


def _check_ranges(position: np.ndarray, velocity: np.ndarray, omega: np.ndarray) -> None:
    """Refuse launches outside the model's physical range, naming the first shot that is."""
    def first(bad: np.ndarray) -> str:
        i = int(np.flatnonzero(bad)[0])
        return f" (shot {i + 1})" if len(bad) > 1 else ""

    slack = 1.0 + 1e-9  # rounding: a launch of exactly the limit passes
    speed = np.linalg.norm(velocity, axis=1)
    if np.any(speed > MAX_SPEED_MPS * slack):
        bad = speed > MAX_SPEED_MPS * slack
        raise PuckappError(f"launch speed must be at most {MAX_SPEED_MPS:g} m/s, got "
                           f"{speed[bad][0]:.6g}{first(bad)}")
    rate = np.linalg.norm(omega, axis=1) / (2 * math.pi)
    if np.any(rate > MAX_SPIN_RPS * slack):
        bad = rate > MAX_SPIN_RPS * slack
        raise PuckappError(f"launch angular velocity must be at most {MAX_SPIN_RPS:g} rev/s, got "
                           f"{rate[bad][0]:.6g}{first(bad)}")
    far = np.abs(position) > MAX_START_M
    if np.any(far):
        bad = far.any(axis=1)
        raise PuckappError(f"start position must be within +-{MAX_START_M:g} m on each axis{first(bad)}")
    if np.any(position[:, 2] < 0.0):
        bad = position[:, 2] < 0.0
        raise PuckappError(f"start height z must be >= 0 m (the ice is z = 0), got {position[bad][0, 2]:.6g}"
                           f"{first(bad)}")


@dataclass(frozen=True)
class BatchFlight:
    """End states of a batch: time (N,), state (14, N), stop reason codes (N,) into STOP_CODES."""

    t: np.ndarray
    state: np.ndarray
    stop_code: np.ndarray
    params: ModelParams

    @property
    def position(self) -> np.ndarray:
        return self.state[0:3].T

    @property
    def velocity(self) -> np.ndarray:
        return self.state[3:6].T

    @property
    def stopped_by(self) -> list[str]:
        return [STOP_CODES[c] for c in self.stop_code]

    @property
    def hit_ice(self) -> np.ndarray:
        return self.stop_code == 1

    def __len__(self) -> int:
        return len(self.t)


def use_compiled(params: ModelParams, engine: str | None = None) -> bool:
    """True if this flight runs on the compiled core: engine None picks it whenever it is available."""
    if engine not in (None, *ENGINES):
        raise PuckappError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "numpy":
        return False
    from puckapp.physics import compiled

    if compiled.fits(params):
        return True
    if engine == "compiled":
        st = compiled.status()
        raise PuckappError(st.line() if not st.available else
                           f"the compiled core holds at most {compiled.MAX_ROWS} coefficient rows")
    return False


def fly_batch(y0: np.ndarray, params: ModelParams, stop: Stop, *, rtol: float = DEFAULT_RTOL,
              chunk: int = DEFAULT_CHUNK, engine: str | None = None) -> BatchFlight:
    """Integrate stacked states y0 (14, N) until each shot stops.

    On the compiled core every shot is flown on its own on every processor (results independent of
    chunk and thread count); on the numpy reference, as one stacked system per chunk of `chunk` shots.
    """
    y0 = np.asarray(y0, dtype=float).reshape(N_STATE, -1)
    n = y0.shape[1]
    if chunk < 1:
        raise PuckappError(f"chunk must be at least 1 shot, got {chunk!r}")
    if use_compiled(params, engine):
        from puckapp.physics import compiled

        t_out, y_out, code = compiled.fly_batch(y0, params, stop, rtol)
        return BatchFlight(t_out, y_out, code, params)
    t_out = np.empty(n)
    y_out = np.empty((N_STATE, n))
    code = np.empty(n, dtype=np.int8)
    for start in range(0, n, chunk):
        sl = slice(start, min(n, start + chunk))
        t_out[sl], y_out[:, sl], code[sl] = _fly_chunk(y0[:, sl], params, stop, rtol)
    return BatchFlight(t_out, y_out, code, params)


def _fly_chunk(y0: np.ndarray, params: ModelParams, stop: Stop, rtol: float, t0: float = 0.0,
               recorder: list | None = None, first_step: float | None = None):
    """Fly the shots of one chunk from time t0; returns (t, states, stop codes)."""
    n = y0.shape[1]
    t_out = np.full(n, np.nan)
    y_out = np.full((N_STATE, n), np.nan)
    code = np.full(n, 2, dtype=np.int8)
    active = np.arange(n)
    # Shots starting at or beyond the plane, or at or below the ice, stop at once.
    if stop.plane_y is not None:
        past = y0[1] >= stop.plane_y
        _finish(active[past], t0, y0[:, past], 0, t_out, y_out, code)
        active = active[~past]
    under = y0[2, active] <= 0.0
    _finish(active[under], t0, y0[:, active[under]], 1, t_out, y_out, code)
    active = active[~under]
    if not active.size:
        return t_out, y_out, code
    radius, thickness = params.puck.radius, params.puck.thickness
    reach = math.hypot(radius, 0.5 * thickness)  # no rim point is further below the centre
    # Rim contact is armed once the rim is clear of the ice (a launch from the ice starts below it).
    armed = rim_clearance(y0[:, active], radius, thickness) > 0.0
    fun = Derivative(params)
    rt, at = _tolerances(active.size, rtol)
    solver = DOP853(fun, t0, y0[:, active].ravel(), stop.t_bound, rtol=rt, atol=at,
                    first_step=min(first_step or FIRST_STEP, stop.t_bound - t0))
    t_prev, y_prev = solver.t, y0[:, active]
    f_prev = solver.f.reshape(N_STATE, -1).copy()
    if recorder is not None:
        recorder.append((t_prev, y_prev.copy(), f_prev.copy()))
    live = np.ones(active.size, dtype=bool)
    n_live = live.size
    steps = 0
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            raise PuckappError(f"integration failed: {msg}")
        steps += 1
        if steps >= stop.max_steps:
            raise PuckappError(f"flight integration stopped: more than {stop.max_steps} integrator steps "
                               f"(t = {solver.t:.4g} s of flight); the launch is outside what the model "
                               f"can fly")
        t_new = solver.t
        y_new = solver.y.reshape(N_STATE, -1)
        f_new = solver.f.reshape(N_STATE, -1)
        if recorder is not None:
            recorder.append((t_new, y_new.copy(), f_new.copy()))
        # Cheap test first: is any live shot near the ice, or has any crossed the plane?
        z_live = y_new[2] if n_live == live.size else y_new[2, live]
        near_ice = z_live.min() <= reach
        if not near_ice:
            armed[:] = True
        crossing = near_ice
        if not crossing and stop.plane_y is not None:
            y_live = y_new[1] if n_live == live.size else y_new[1, live]
            crossing = y_live.max() >= stop.plane_y
        if not crossing:
            t_prev, y_prev, f_prev = t_new, y_new.copy(), f_new.copy()
            continue
        ev_t = np.full(active.size, np.inf)
        ev_code = np.zeros(active.size, dtype=np.int8)

        def _earliest(idx, tc, c):
            better = tc < ev_t[idx]
            ev_t[idx[better]] = tc[better]
            ev_code[idx[better]] = c

        if stop.plane_y is not None:
            hit = live & (y_prev[1] < stop.plane_y) & (y_new[1] >= stop.plane_y)
            if np.any(hit):
                idx = np.flatnonzero(hit)
                _earliest(idx, _hermite_root(t_prev, t_new, y_prev[1, idx], y_new[1, idx],
                                             f_prev[1, idx], f_new[1, idx], stop.plane_y), 0)
        if near_ice:
            # The centre reaching the ice always stops a shot (a rim that never cleared the ice).
            hit = live & (y_prev[2] > 0.0) & (y_new[2] <= 0.0)
            if np.any(hit):
                idx = np.flatnonzero(hit)
                _earliest(idx, _hermite_root(t_prev, t_new, y_prev[2, idx], y_new[2, idx],
                                             f_prev[2, idx], f_new[2, idx], 0.0), 1)
            g_new = rim_clearance(y_new, radius, thickness)
            hit = live & armed & (g_new <= 0.0)
            if np.any(hit):
                idx = np.flatnonzero(hit)
                _earliest(idx, _rim_root(t_prev, t_new, y_prev[:, idx], y_new[:, idx],
                                         f_prev[:, idx], f_new[:, idx], radius, thickness), 1)
            armed |= g_new > 0.0
        hit = np.isfinite(ev_t)
        if np.any(hit):
            idx = np.flatnonzero(hit)
            states = _hermite_states(t_prev, t_new, y_prev[:, idx], y_new[:, idx],
                                     f_prev[:, idx], f_new[:, idx], ev_t[idx])
            for c in (0, 1):
                sel = ev_code[idx] == c
                _finish(active[idx[sel]], ev_t[idx[sel]], states[:, sel], c, t_out, y_out, code)
            live[idx] = False
            n_live = int(live.sum())
        if not n_live:
            return t_out, y_out, code
        if recorder is None and n_live < RESTART_FRACTION * live.size and live.size > 64:
            # Most shots have stopped: go on with the rest as a smaller system.
            keep = active[live]
            t_r, y_r, c_r = _fly_chunk(y_new[:, live].copy(), params, stop, rtol, t_new,
                                       first_step=solver.h_abs)
            t_out[keep], y_out[:, keep], code[keep] = t_r, y_r, c_r
            return t_out, y_out, code
        t_prev, y_prev, f_prev = t_new, y_new.copy(), f_new.copy()
    _finish(active[live], solver.t, solver.y.reshape(N_STATE, -1)[:, live], 2, t_out, y_out, code)
    return t_out, y_out, code


def rim_clearance(states: np.ndarray, radius: float, thickness: float) -> np.ndarray:
    """Height of the centre of mass above the rim's lowest point, z - (h/2)|n_z| - r sqrt(1 - n_z^2).

    states (14, M) or (14,); n_z is the face normal's vertical component from the frame quaternion.
    Zero or less means the rim touches (or is below) the ice.
    """
    px, py, pz, pw = states[6], states[7], states[8], states[9]
    nz = (pw * pw - px * px - py * py + pz * pz) / (px * px + py * py + pz * pz + pw * pw)
    nz = np.clip(nz, -1.0, 1.0)
    return states[2] - 0.5 * thickness * np.abs(nz) - radius * np.sqrt(1.0 - nz * nz)


def _rim_root(t0, t1, y0, y1, f0, f1, radius, thickness) -> np.ndarray:
    """Per-shot time in [t0, t1] where the rim clearance on the Hermite interpolant reaches zero.

    Bracketed regula falsi with the Illinois modification: clearance > 0 at t0, <= 0 at t1.
    """
    h = t1 - t0
    lo = np.zeros(y0.shape[1])
    hi = np.full(y0.shape[1], h)
    g_lo = rim_clearance(y0, radius, thickness)
    g_hi = rim_clearance(y1, radius, thickness)
    side = np.zeros(y0.shape[1], dtype=np.int8)
    s = hi.copy()
    for _ in range(100):
        denom = g_hi - g_lo
        s = np.where(denom != 0, (lo * g_hi - hi * g_lo) / np.where(denom != 0, denom, 1.0),
                     0.5 * (lo + hi))
        s = np.clip(s, lo, hi)
        g = rim_clearance(_hermite_states(t0, t1, y0, y1, f0, f1, t0 + s), radius, thickness)
        above = g > 0
        # Illinois: halve the end value that stays put twice in a row.
        g_hi = np.where(above & (side == 1), 0.5 * g_hi, g_hi)
        g_lo = np.where(~above & (side == -1), 0.5 * g_lo, g_lo)
        lo, g_lo = np.where(above, s, lo), np.where(above, g, g_lo)
        hi, g_hi = np.where(above, hi, s), np.where(above, g_hi, g)
        side = np.where(above, 1, -1).astype(np.int8)
        if np.all((hi - lo <= 1e-12 * h) | (np.abs(g) <= 1e-12)):
            break
    return t0 + s


def _finish(idx, t, states, c, t_out, y_out, code) -> None:
    if np.size(idx) == 0:
        return
    t_out[idx] = t
    y_out[:, idx] = states
    code[idx] = c


def _spline(t0, t1, a0, a1, d0, d1) -> CubicHermiteSpline:
    return CubicHermiteSpline([t0, t1], np.stack([a0, a1]), np.stack([d0, d1]), axis=0)


def _hermite_root(t0, t1, a0, a1, d0, d1, level) -> np.ndarray:
    """Per-shot time in [t0, t1] where the Hermite interpolant reaches `level` (Newton, bracketed)."""
    c = _spline(t0, t1, a0, a1, d0, d1).c[:, 0]  # (4, M): c0 s^3 + c1 s^2 + c2 s + c3, s = t - t0
    c3 = c[3] - level
    h = t1 - t0
    lo = np.zeros_like(c3)
    hi = np.full_like(c3, h)
    s = np.clip(-c3 / np.where((a1 - a0) != 0, (a1 - a0) / h, 1.0), 0.0, h)
    sign = np.sign(a1 - a0)
    for _ in range(60):
        g = ((c[0] * s + c[1]) * s + c[2]) * s + c3
        dg = (3 * c[0] * s + 2 * c[1]) * s + c[2]
        # Keep a bracket [lo, hi] with g(lo) < 0 <= g(hi) in the direction of motion; Newton steps
        # that leave it fall back to bisection.
        below = sign * g < 0
        lo = np.where(below, s, lo)
        hi = np.where(below, hi, s)
        s_new = s - g / np.where(dg != 0, dg, np.inf)
        out = (s_new < lo) | (s_new > hi) | ~np.isfinite(s_new)
        s_new = np.where(out, 0.5 * (lo + hi), s_new)
        done = np.abs(s_new - s) <= 1e-12 * h
        s = s_new
        if done.all():
            break
    return t0 + s


def _hermite_states(t0, t1, y0, y1, f0, f1, t) -> np.ndarray:
    """Full states (14, M) at per-shot times t inside [t0, t1] on the cubic Hermite interpolant."""
    c = _spline(t0, t1, y0, y1, f0, f1).c[:, 0]  # (4, 14, M)
    s = np.asarray(t) - t0
    return ((c[0] * s + c[1]) * s + c[2]) * s + c[3]


def fly_one(y0: np.ndarray, params: ModelParams, stop: Stop, rtol: float = DEFAULT_RTOL, t0: float = 0.0, *,
            recorder: list | None = None, engine: str | None = None) -> tuple[float, np.ndarray, int]:
    """One state (14,) from t0 to its stop: (t, state (14,), stop code); recorder gets the steps."""
    if use_compiled(params, engine):
        from puckapp.physics import compiled

        t, y, code, records = compiled.fly(y0, params, stop, rtol, t0, record=recorder is not None)
        if recorder is not None:
            recorder.extend(records)
        return float(t), y, code
    t, y, code = _fly_chunk(np.asarray(y0, float).reshape(N_STATE, 1), params, stop, rtol, t0, recorder=recorder)
    return float(t[0]), y[:, 0], int(code[0])


def advance_state(y: np.ndarray, params: ModelParams, t0: float, t1: float, *,
                  plane_y: float | None = None, rtol: float = DEFAULT_RTOL,
                  engine: str | None = None) -> tuple[float, np.ndarray, str]:
    """Advance one state (14,) from t0 to t1, stopping early at the ice (or the plane if given).

    Returns (t_stop, state, stopped_by) with stopped_by "time" when t1 was reached. This is the
    stepping primitive for co-simulation (the FMU) and other callers that own the clock.
    """
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise PuckappError(f"advance_state needs finite t1 > t0, got {t0!r}, {t1!r}")
    stop = Stop(plane_y=plane_y, time=None, max_time=t1)
    if not (np.all(np.isfinite(np.asarray(y, float)))):
        raise PuckappError("advance_state needs a finite state")
    t, out, code = fly_one(np.asarray(y, float), params, stop, rtol, t0, engine=engine)
    return t, out, STOP_CODES[code]
