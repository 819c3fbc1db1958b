"""Single-shot and batch flights as typed results: the thin layer over the stacked integrator."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from puckapp.physics.dynamics import N_STATE
from puckapp.physics.integrate import (DEFAULT_CHUNK, DEFAULT_RTOL, STOP_CODES, Stop, _hermite_states,
                                       face_normals, fly_batch, fly_one, initial_state, initial_states)
from puckapp.physics.model import LaunchState, ModelParams


@dataclass(frozen=True)
class Observables:
    """What a user reads off states (N rows): pose, rates, angle of attack."""

    position: np.ndarray  # (N, 3) m
    velocity: np.ndarray  # (N, 3) m/s
    quaternion: np.ndarray  # (N, 4) body->global, scalar last (x, y, z, w)
    omega: np.ndarray  # (N, 3) rad/s, global
    normal: np.ndarray  # (N, 3) face normal Z'
    alpha_deg: np.ndarray  # (N,)
    speed: np.ndarray  # (N,) m/s, ground speed
    spin_rps: np.ndarray  # (N,) rev/s about the face normal


def observables(states: np.ndarray, params: ModelParams) -> Observables:
    """Derived quantities of stacked states (14, N): the body quaternion is p * Rz(psi)."""
    s = np.asarray(states, float).reshape(N_STATE, -1)
    px, py, pz, pw = s[6:10] / np.sqrt(np.sum(s[6:10] ** 2, axis=0))  # normalised, as Rotation does
    # q = p * Rz(psi): the quaternion product with (0, 0, sin(psi/2), cos(psi/2))
    sh, ch = np.sin(0.5 * s[13]), np.cos(0.5 * s[13])
    quat = np.column_stack([ch * px + sh * py, ch * py - sh * px, pw * sh + ch * pz, pw * ch - pz * sh])
    n = face_normals(np.column_stack([px, py, pz, pw]))
    h = s[10:13].T
    hn = np.einsum("ij,ij->i", h, n)
    ws = hn / params.puck.inertia_axial
    omega = (h - hn[:, None] * n) / params.puck.inertia_transverse + ws[:, None] * n
    v = s[3:6].T
    u = v - np.asarray(params.wind, float)
    us = np.linalg.norm(u, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        sin_a = np.where(us > 0, -np.einsum("ij,ij->i", u, n) / np.where(us > 0, us, 1.0), 0.0)
    # One sign convention for the output quaternion: scalar part >= 0.
    quat *= np.where(quat[:, 3:4] < 0, -1.0, 1.0)
    return Observables(s[0:3].T.copy(), v.copy(), quat, omega, n,
                       np.degrees(np.arcsin(np.clip(sin_a, -1, 1))), np.linalg.norm(v, axis=1),
                       ws / (2 * math.pi))


@dataclass(frozen=True)
class Trajectory:
    """A flight sampled at fixed time steps (for plots and CSV), last row at the stop."""

    t: np.ndarray
    obs: Observables

    def csv_rows(self) -> list[list[float]]:
        o = self.obs
        quat_wxyz = o.quaternion[:, [3, 0, 1, 2]]
        return np.column_stack([self.t, o.position, o.velocity, quat_wxyz, o.omega,
                                o.alpha_deg]).tolist()

    CSV_HEADER = ("t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "qw", "qx", "qy", "qz",
                  "wx_radps", "wy_radps", "wz_radps", "alpha_deg")


@dataclass(frozen=True)
class Flight:
    """One shot's end state and how it stopped ("plane" | "ice" | "time")."""

    t: float
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    omega: tuple[float, float, float]
    alpha_deg: float
    speed: float
    spin_rps: float
    stopped_by: str
    trajectory: Trajectory | None = None

    @property
    def hit_ice(self) -> bool:
        return self.stopped_by == "ice"

    def to_json(self) -> dict:
        """The contract keys of `puckapp simulate --json` (and a few more)."""
        return {
            "t_s": self.t,
            "position_m": list(self.position),
            "velocity_mps": list(self.velocity),
            "speed_mps": self.speed,
            "aoa_deg": self.alpha_deg,
            "spin_rps": self.spin_rps,
            "quaternion_wxyz": [self.quaternion[3], *self.quaternion[:3]],
            "omega_radps": list(self.omega),
            "hit_ice": self.hit_ice,
            "stopped_by": self.stopped_by,
        }


def simulate(launch: LaunchState, params: ModelParams | None = None, stop: Stop | None = None, *,
             trajectory: bool = False, sample_dt: float = 0.001, rtol: float = DEFAULT_RTOL,
             engine: str | None = None) -> Flight:
    """Fly one launch state until it stops; optionally keep the trajectory sampled at sample_dt.

    engine: None (the compiled core where available, else the numpy reference), "compiled" or "numpy".
    """
    params = params or ModelParams()
    stop = stop or Stop()
    y0 = initial_state(launch, params)
    records: list | None = [] if trajectory else None
    t, y1, code = fly_one(y0, params, stop, rtol, recorder=records, engine=engine)
    y = y1[:, None]
    obs = observables(y, params)
    traj = _sample(records, t, y, sample_dt, params) if trajectory else None
    return Flight(t, tuple(obs.position[0].tolist()), tuple(obs.velocity[0].tolist()),
                  tuple(obs.quaternion[0].tolist()), tuple(obs.omega[0].tolist()), float(obs.alpha_deg[0]),
                  float(obs.speed[0]), float(obs.spin_rps[0]), STOP_CODES[code], traj)


def _sample(records: list, t_end: float, y_end: np.ndarray, dt: float, params: ModelParams) -> Trajectory:
    """Resample the accepted steps on a fixed grid with the step's Hermite interpolant."""
    times = np.arange(0.0, t_end, dt)
    states = np.empty((N_STATE, len(times) + 1))
    k = 0
    for (t0, y0, f0), (t1, y1, f1) in zip(records, records[1:]):
        j = k
        while j < len(times) and times[j] <= t1:
            j += 1
        if j > k:
            states[:, k:j] = _hermite_states(t0, t1, y0, y1, f0, f1, times[k:j])
            k = j
    if k < len(times):  # the start record alone (a shot stopped at once)
        states[:, k:len(times)] = records[0][1]
    states[:, -1] = y_end[:, 0]
    return Trajectory(np.append(times, t_end), observables(states, params))


@dataclass(frozen=True)
class BatchResult:
    """End states of many shots as arrays (N rows)."""

    t: np.ndarray
    obs: Observables
    stopped_by: tuple[str, ...]

    @property
    def hit_ice(self) -> np.ndarray:
        return np.array([s == "ice" for s in self.stopped_by])


def simulate_batch(position: np.ndarray, velocity: np.ndarray, quaternion: np.ndarray,
                   omega: np.ndarray, params: ModelParams | None = None, stop: Stop | None = None,
                   *, rtol: float = DEFAULT_RTOL, chunk: int = DEFAULT_CHUNK,
                   engine: str | None = None) -> BatchResult:
    """Fly N launch states (arrays (N,3), (N,3), (N,4 xyzw), (N,3)) in chunks; arrays out."""
    params = params or ModelParams()
    stop = stop or Stop()
    out = fly_batch(initial_states(position, velocity, quaternion, omega, params), params, stop,
                    rtol=rtol, chunk=chunk, engine=engine)
    return BatchResult(out.t, observables(out.state, params), tuple(out.stopped_by))


def launches_to_arrays(launches: list[LaunchState]) -> tuple[np.ndarray, ...]:
    """(position, velocity, quaternion, omega) arrays from a list of launch states."""
    return (np.array([l.position for l in launches], float), np.array([l.velocity for l in launches], float),
            np.array([l.orientation for l in launches], float), np.array([l.omega for l in launches], float))
