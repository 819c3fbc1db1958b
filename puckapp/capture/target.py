"""Target from a reference marker (thesis Appendix C), the model's impact and the measured position (§4.4.3).

Target centre = a + c: a the reference marker's mean position over the frames it is seen, c the
offset measured along the global axes. The target plane is y = centre y. Impact and measured
positions are given relative to the centre: x right-positive, z up-positive, in cm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from puckapp.capture.types import Capture
from puckapp.errors import PuckappError

MAX_REFERENCE_MOTION_M = 0.05  # a "static" reference marker moving more than this is refused


@dataclass(frozen=True)
class Reference:
    """The static reference marker: which column, its label, mean position and spread."""

    column: int
    label: str
    position: tuple[float, float, float]
    motion_m: float  # RMS distance from its mean position
    frames_seen: int


def find_reference(capture: Capture, exclude: tuple[int, ...], name: str | None = None) -> Reference:
    """The named marker, else the stillest marker seen in >= half the frames, not a puck marker."""
    where = capture.path or "capture"
    present = capture.present()
    if name is not None:
        col = capture.index(name)
        if col in exclude:
            raise PuckappError(f"{where}: reference marker {name!r} is one of the puck markers")
        cands = [col]
    else:
        cands = [j for j in range(capture.n_markers) if j not in exclude]
        if not cands:
            raise PuckappError(f"{where}: no reference marker: the file holds only the puck markers")
        well_seen = [j for j in cands if present[:, j].sum() >= max(1, capture.n_frames // 2)]
        cands = well_seen or [j for j in cands if present[:, j].any()]
    best: Reference | None = None
    for j in cands:
        seen = present[:, j]
        if not seen.any():
            raise PuckappError(f"{where}: reference marker {capture.labels[j]!r} is never seen")
        pts = capture.xyz[seen, j, :]
        mean = pts.mean(axis=0)
        motion = float(np.sqrt(np.mean(np.sum((pts - mean) ** 2, axis=1))))
        ref = Reference(j, capture.labels[j], tuple(map(float, mean)), motion, int(seen.sum()))
        if best is None or ref.motion_m < best.motion_m:
            best = ref
    if best is None:
        raise PuckappError(f"{where}: no reference marker (no other marker is ever seen)")
    if name is None and best.motion_m > MAX_REFERENCE_MOTION_M:
        raise PuckappError(f"{where}: no static reference marker (the stillest, {best.label!r}, moves "
                           f"{best.motion_m * 100:.1f} cm RMS); name it with --reference-marker")
    return best


@dataclass(frozen=True)
class Impact:
    """Where the model's flight stops, relative to the target centre (cm), and when (s from the epoch)."""

    x_cm: float
    z_cm: float
    radial_cm: float
    time_s: float  # from the launch epoch (the initial flight phase's mid time)
    hit_ice: bool
    stopped_by: str  # "plane" | "ice" | "time"
    plane_y_m: float
    position_m: tuple[float, float, float]
    target_centre_m: tuple[float, float, float]

    def to_json(self) -> dict:
        return {"x_cm": self.x_cm, "z_cm": self.z_cm, "radial_cm": self.radial_cm, "time_s": self.time_s,
                "hit_ice": self.hit_ice, "stopped_by": self.stopped_by, "plane_y_m": self.plane_y_m,
                "position_m": list(self.position_m), "target_centre_m": list(self.target_centre_m)}


def relative_cm(position, centre) -> tuple[float, float]:
    """(x, z) of a global position relative to the target centre, cm."""
    return (float(position[0] - centre[0]) * 100.0, float(position[2] - centre[2]) * 100.0)


def make_impact(position, time_s: float, stopped_by: str, plane_y: float, centre) -> Impact:
    x, z = relative_cm(position, centre)
    return Impact(x, z, math.hypot(x, z), float(time_s), stopped_by == "ice", stopped_by, float(plane_y),
                  tuple(map(float, position)), tuple(map(float, centre)))


def plane_crossing(t: np.ndarray, com: np.ndarray, valid: np.ndarray, plane_y: float,
                   after: int) -> tuple[float, np.ndarray] | None:
    """First crossing of y = plane_y (upward in y) by the track after row `after`, between two
    consecutive valid rows, linearly interpolated; None if the capture never sees it."""
    y = com[:, 1]
    ok = valid[after:-1] & valid[after + 1:]
    lo = y[after:-1]
    hi = y[after + 1:]
    hits = np.flatnonzero(ok & (lo < plane_y) & (hi >= plane_y))
    if not hits.size:
        return None
    k = after + int(hits[0])
    f = (plane_y - y[k]) / (y[k + 1] - y[k])
    return float(t[k] + f * (t[k + 1] - t[k])), com[k] + f * (com[k + 1] - com[k])
