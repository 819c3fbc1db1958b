"""Capture synthesiser: a known rigid-body flight -> marker trajectories, for tests, bench and demos.

The puck's flight after release is the flight model's own trajectory (`simulate` with the given
ModelParams, by default gravity only, whose centre of mass is closed-form), sampled at the capture
rate. Before release the puck slides along the ice in the release direction, accelerated by the
stick: its speed ramps linearly from `start_speed_fraction` of the release speed to the release
speed (so the maximum speed is at release) and it spins up the same way. Markers are the marker
set's body points placed by the pose, with Gaussian noise; a static reference marker (noisy) and
optional extra static markers are added; gaps (NaN), spikes and wobble on request. The puck is
seen for `flight_s` after release (or until it passes `visible_until_y`), the static markers for
the whole capture.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from puckapp.capture.io import write_capture
from puckapp.capture.markerset import THESIS_TRIANGLE, MarkerSet
from puckapp.capture.formats import short_names
from puckapp.capture.types import Capture
from puckapp.errors import PuckappError
from puckapp.physics import LaunchState, ModelParams, Stop, Trajectory, launch_from_angles, simulate

EXTENSIONS = {name: short for short, name in short_names().items()}  # "vicon-csv" -> "csv" (capture.formats)


@dataclass(frozen=True)
class SynthTruth:
    """What the synthetic capture was made from."""

    launch: LaunchState  # at release
    release_row: int  # capture row of release
    release_time_s: float  # s since the capture's first frame
    params: ModelParams
    flight: Trajectory  # truth flight from release, sampled at the capture's frames
    puck_labels: tuple[str, ...]  # recorded label of each marker-set marker
    reference_label: str
    reference_position: tuple[float, float, float]  # true (noise-free) position

    def position_at(self, t_since_release: float) -> np.ndarray:
        """Closed-form ballistic centre of mass (exact when params.aero is False)."""
        if self.params.aero:
            raise PuckappError("closed-form position only for a gravity-only truth")
        p, v = np.array(self.launch.position), np.array(self.launch.velocity)
        return p + v * t_since_release - 0.5 * self.params.gravity * t_since_release**2 * np.array([0, 0, 1.0])

    def state_at(self, t_since_release: float) -> LaunchState:
        """The truth's rigid-body state t seconds after release (the flight model flown from release)."""
        if t_since_release <= 0:
            return self.launch
        f = simulate(self.launch, self.params, Stop(time=t_since_release))
        return LaunchState(f.position, f.velocity, f.quaternion, f.omega)

    def at_plane(self, plane_y: float) -> tuple[np.ndarray, float]:
        """(centre of mass, time since release) where the truth crosses y = plane_y.

        Closed-form for a gravity-only truth (ice ignored: the plane crossing of the parabola);
        otherwise the flight model flown from the truth launch (stops at the ice as the model does).
        """
        if not self.params.aero:
            t = (plane_y - self.launch.position[1]) / self.launch.velocity[1]
            return self.position_at(t), float(t)
        f = simulate(self.launch, self.params, Stop(plane_y=plane_y))
        return np.array(f.position), f.t


@dataclass(frozen=True, eq=False)
class SynthCapture:
    capture: Capture
    truth: SynthTruth


def shot_launch(speed: float = 30.0, elevation_deg: float = 7.0, azimuth_deg: float = 0.0,
                aoa_deg: float = 20.0, spin_rps: float = 25.0,
                position=(0.0, 0.0, 0.0127)) -> LaunchState:
    """A launch state from the simulate parameters (shorthand for launch_from_angles)."""
    return launch_from_angles(speed, elevation_deg, azimuth_deg, aoa_deg, spin_rps, position)


def _with_wobble(launch: LaunchState, wobble_deg: float, params: ModelParams) -> LaunchState:
    """Add a transverse angular velocity so that Z' nutates by wobble_deg peak to peak (free top)."""
    if wobble_deg <= 0:
        return launch
    rot = Rotation.from_quat(launch.orientation)
    n = rot.apply([0.0, 0.0, 1.0])
    e = rot.apply([1.0, 0.0, 0.0])
    ws = float(np.dot(launch.omega, n))
    ws_mag = max(abs(ws), 2 * math.pi * 5.0)
    theta = math.radians(wobble_deg) / 2.0
    w_perp = math.tan(theta) * params.puck.inertia_axial * ws_mag / params.puck.inertia_transverse
    omega = np.asarray(launch.omega) + w_perp * e
    return LaunchState(launch.position, launch.velocity, launch.orientation, tuple(map(float, omega)))


def synthesize_shot(
    launch: LaunchState | None = None,
    *,
    rate_hz: float = 240.0,
    params: ModelParams | None = None,
    noise_m: float = 0.0005,
    seed: int = 0,
    marker_set: MarkerSet = THESIS_TRIANGLE,
    puck_labels: tuple[str, ...] | None = None,
    shuffle_columns: bool = True,
    reference_position: tuple[float, float, float] = (-2.0, 3.0, 0.0),
    reference_label: str = "ref",
    extra_markers: dict[str, tuple[float, float, float]] | None = None,
    pre_release_s: float = 0.25,
    start_speed_fraction: float = 0.3,
    flight_s: float = 0.12,
    visible_until_y: float | None = None,
    gaps: tuple[tuple[int, int, int], ...] = (),
    spikes: tuple[tuple[int, int, tuple[float, float, float]], ...] = (),
    wobble_deg: float = 0.0,
    first_frame: int = 1,
    fmt: str = "vicon-csv",
    path: str = "",
) -> SynthCapture:
    """A synthetic capture of one shot and its truth.

    gaps: (marker index in the marker set, first row relative to release, number of rows) -> NaN.
    spikes: (marker index, row relative to release, offset in m) added to that marker sample.
    wobble_deg: Z' nutation (peak to peak) from a transverse angular velocity added at release.
    """
    params = params if params is not None else ModelParams(aero=False)
    launch = launch if launch is not None else shot_launch()
    launch = _with_wobble(launch, wobble_deg, params)
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise PuckappError(f"rate must be positive, got {rate_hz!r}")
    rng = np.random.default_rng(seed)
    n_pre = int(round(pre_release_s * rate_hz))
    n_after = int(round(flight_s * rate_hz))
    n = n_pre + 1 + n_after
    dt = 1.0 / rate_hz

    # Truth flight sampled at the frames after release.
    flight = simulate(launch, params, Stop(time=(n_after + 0.5) * dt), trajectory=True, sample_dt=dt)
    traj = flight.trajectory
    m = min(n_after + 1, len(traj.t) - 1)  # the last sample is the stop itself, not a frame
    com = np.full((n, 3), np.nan)
    quat = np.full((n, 4), np.nan)
    com[n_pre:n_pre + m] = traj.obs.position[:m]
    quat[n_pre:n_pre + m] = traj.obs.quaternion[:m]

    com[:n_pre], quat[:n_pre] = pre_release_poses(launch, n_pre, dt, pre_release_s, start_speed_fraction)

    seen = np.isfinite(com[:, 0])
    seen[n_pre + m:] = False
    if visible_until_y is not None:
        seen &= ~(com[:, 1] > visible_until_y)
    capture, labels = render_capture(
        com, quat, seen, rng, marker_set=marker_set, noise_m=noise_m, n_pre=n_pre, gaps=gaps,
        spikes=spikes, statics={reference_label: tuple(reference_position), **(extra_markers or {})},
        puck_labels=puck_labels, shuffle_columns=shuffle_columns, rate_hz=rate_hz,
        first_frame=first_frame, fmt=fmt, path=path)
    truth_traj = Trajectory(traj.t[:m], _slice_obs(traj.obs, m))
    truth = SynthTruth(launch, n_pre, n_pre * dt, params, truth_traj, labels, reference_label,
                       tuple(map(float, reference_position)))
    return SynthCapture(capture, truth)


def pre_release_poses(launch: LaunchState, n_pre: int, dt: float, pre_release_s: float,
                      start_speed_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass (n_pre, 3) and quaternions (n_pre, 4) of the frames before release.

    The puck slides along the ice in the horizontal release direction, its speed ramping linearly
    from start_speed_fraction of the release speed up to it, spinning up the same way.
    """
    t_pre = (np.arange(n_pre) - n_pre) * dt  # < 0
    v = np.array(launch.velocity)
    d_h = np.array([v[0], v[1], 0.0])
    d_h /= max(np.linalg.norm(d_h), 1e-12)
    span = max(pre_release_s, dt)
    phi = t_pre + (1.0 - start_speed_fraction) * t_pre**2 / (2.0 * span)  # integral of the speed ramp
    p0 = np.array(launch.position)
    com = p0 + np.outer(phi * launch.speed, d_h)
    quat = (Rotation.from_rotvec(np.outer(phi, launch.omega))
            * Rotation.from_quat(launch.orientation)).as_quat()
    return com.reshape(n_pre, 3), quat.reshape(n_pre, 4)


def render_capture(com: np.ndarray, quat: np.ndarray, seen: np.ndarray, rng: np.random.Generator, *,
                   marker_set: MarkerSet = THESIS_TRIANGLE, noise_m: float = 0.0005, n_pre: int = 0,
                   gaps: tuple = (), spikes: tuple = (), statics: dict | None = None,
                   puck_labels: tuple[str, ...] | None = None, shuffle_columns: bool = True,
                   rate_hz: float = 240.0, first_frame: int = 1, fmt: str = "vicon-csv",
                   path: str = "") -> tuple[Capture, tuple[str, ...]]:
    """A capture of the marker set placed by the poses (com, quat per frame) where `seen`, with
    Gaussian noise, gaps and spikes (rows relative to n_pre), and static markers; (capture, labels)."""
    n = len(com)
    body = marker_set.body
    k = marker_set.n
    rot = Rotation.from_quat(np.where(seen[:, None], quat, [0, 0, 0, 1.0]))
    pts = np.full((n, k, 3), np.nan)
    for j in range(k):
        pts[:, j] = np.where(seen[:, None], com + rot.apply(body[j]), np.nan)
    pts += rng.normal(0.0, noise_m, size=pts.shape)
    for j, row, length in gaps:
        pts[max(n_pre + row, 0):max(n_pre + row + length, 0), j] = np.nan
    for j, row, offset in spikes:
        pts[n_pre + row, j] += np.asarray(offset, float)

    labels = tuple(puck_labels) if puck_labels else tuple(f"puck:m{j + 1}" for j in range(k))
    if len(labels) != k:
        raise PuckappError(f"{len(labels)} puck labels for {k} marker-set markers")
    columns = [pts[:, j] for j in range(k)]
    all_labels = list(labels)
    for label, pos in (statics or {}).items():
        columns.append(np.asarray(pos, float) + rng.normal(0.0, noise_m, size=(n, 3)))
        all_labels.append(label)
    order = rng.permutation(len(all_labels)) if shuffle_columns else np.arange(len(all_labels))
    xyz = np.stack([columns[i] for i in order], axis=1)
    return Capture(path, fmt, rate_hz, first_frame, tuple(all_labels[i] for i in order), xyz), labels


def _slice_obs(obs, m: int):
    from dataclasses import fields, replace

    return replace(obs, **{f.name: getattr(obs, f.name)[:m] for f in fields(obs)})


def write_formats(capture: Capture, directory: str | os.PathLike[str], stem: str = "shot",
                  formats: tuple[str, ...] = ("vicon-csv", "c3d", "qtm-tsv")) -> dict[str, Path]:
    """Write one capture in each format (mm) as directory/stem.{csv,c3d,tsv}; returns format -> path."""
    out = {}
    for fmt in formats:
        p = Path(directory) / f"{stem}.{EXTENSIONS[fmt]}"
        write_capture(capture, p, fmt, units="mm")
        out[fmt] = p
    return out


__all__ = ["SynthTruth", "SynthCapture", "pre_release_poses", "render_capture", "shot_launch",
           "synthesize_shot", "write_formats"]
