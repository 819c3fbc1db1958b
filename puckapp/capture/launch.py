"""Release, initial flight phase, launch-state fit and the thesis's exclusion criteria (§4.3, §4.4.4).

Definitions (at capture rate f):
- release: the frame of maximum filtered centre-of-mass speed (the first frame within
  `release_tolerance_mps`, 0.2 m/s, of the maximum, and what a track gap right after release
  changes: see find_release);
- initial flight phase: frames release + L ... release + L + N - 1 with L = round(0.020 f) and
  N = max(round(0.054 f) + 1, 4): at 240 Hz L = 5 (20.8 ms) and N = 14 frames, whose first and last
  are 13 frame intervals = 54.2 ms apart (the thesis's "54 ms, 13 frames" read as 54 ms of flight
  between the phase's first and last samples);
- epoch te: the time of the phase's middle frame (N odd) or the midpoint of the two middle frames.
  All of the launch state is stated at te. Choosing the middle makes the gravity-only fit below
  unbiased to first order when drag also decelerates the puck (a straight-line fit's slope is the
  velocity at the middle of the fitted interval under any constant acceleration).

Fit (instead of the thesis's plain averages):
- centre of mass: least squares r(t) = r0 + v0 (t - te) - 1/2 g (t - te)^2 z over the phase's
  centre-of-mass positions (numpy lstsq), giving position r0 and velocity v0 at te. Each frame's
  centre of mass is its marker centroid minus the fitted orientation applied to the body centroid
  (not the per-frame pose's, whose tilt noise times the 20 mm marker height is ~0.4 mm); the
  13-point fit is itself the smoother, so these positions are not low-pass filtered (the filtered
  track serves release detection and the |v| check);
- angular velocity (global axes): the frame-to-frame relative rotations R[k+1] R[k]^-1 as rotation
  vectors, accumulated and fitted with a straight line in time (the slope is omega);
- orientation at te: the face normal is the mean of the phase frames' normals; the rotation about
  it (spin phase) is the `Rotation.mean` of the frames' poses rotated back to te with the fitted
  spin about that normal, exp(-[omega_s n] (t_k - te)) R_k, then swung onto the mean normal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from puckapp.capture.processing import PuckTrack
from puckapp.errors import PuckappError

RELEASE_LAG_S = 0.020
PHASE_S = 0.054
MIN_PHASE_FRAMES = 4


@dataclass(frozen=True)
class ExclusionThresholds:
    """Thesis §4.4.4 limits (and the aliasing guard)."""

    max_speed_change_mps: float = 4.5
    max_wobble_deg: float = 30.0
    max_spin_per_frame_deg: float = 150.0  # above this the frame-to-frame rotation may alias

    def __post_init__(self) -> None:
        for name in ("max_speed_change_mps", "max_wobble_deg", "max_spin_per_frame_deg"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise PuckappError(f"{name} must be a positive number, got {v!r}")
        if self.max_spin_per_frame_deg >= 180:
            raise PuckappError("max_spin_per_frame_deg must be below 180 (a rotation of 180 deg or more "
                               "a frame cannot be told from a slower one the other way)")


@dataclass(frozen=True)
class PhaseDefinition:
    """Release lag and phase length, seconds; frames follow from the capture rate."""

    lag_s: float = RELEASE_LAG_S
    duration_s: float = PHASE_S
    release_tolerance_mps: float = 0.2

    def frames(self, rate_hz: float) -> tuple[int, int]:
        """(lag frames L, phase frames N)."""
        return (int(round(self.lag_s * rate_hz)),
                max(int(round(self.duration_s * rate_hz)) + 1, MIN_PHASE_FRAMES))


@dataclass(frozen=True)
class PhaseFit:
    """The launch state fitted over the initial flight phase, and the phase's quality measures."""

    release_frame: int  # row index in the capture
    phase: tuple[int, int]  # [start, stop) rows
    epoch_s: float  # te, s since the capture's first frame
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    omega: tuple[float, float, float]
    fit_rms_m: float
    speed_change_mps: float  # max - min of |v| over the phase
    wobble_deg: float  # largest angle between the face normals of two phase frames
    max_rotation_per_frame_deg: float


MIN_SPEEDUP_MPS_PER_FRAME = 0.05
"""A segment ending faster than this is being sped up by the stick (in flight the puck slows)."""
MAX_DECELERATION_MPS2 = 30.0
"""Drag and gravity slow a flying puck by less than this; a steeper fitted slope is noise."""


@dataclass(frozen=True)
class Release:
    """Where the release was found, and whether the capture saw it."""

    row: int  # the release row (for a release not captured: the first row at flight speed)
    captured: bool = True  # False: the puck reached its flight speed out of view
    lost_after: tuple[int, int] | None = None  # [start, stop) rows of a track gap that starts at release


def find_release(track: PuckTrack, tolerance_mps: float = 0.2, edge_frames: int = 3) -> Release | None:
    """The release: the end of blade contact, where the puck's speed is highest (None: no speed at all).

    The release row is the first row whose filtered speed is within tolerance_mps of the maximum.
    Tolerance 0 is the thesis's strict "frame of maximum speed". After release a lofted puck slows
    by only 0.005-0.03 m/s a frame (gravity, drag), less than the speed noise (~0.05 m/s at 0.5 mm
    marker noise), so the strict maximum wanders many frames late; the stick's acceleration before
    release is ~0.25 m/s a frame or more, so the first frame within 0.2 m/s of the maximum is the
    release frame or a frame next to it. The edge_frames first and last frames of each tracked
    segment are not searched (one-sided derivatives and filter padding make their speed unreliable).

    Markers hidden right after release (by the stick, the shooter) end a segment there, and the
    puck comes back into view in flight: the speed at release is then only in the segment's last
    frames, which are not searched. So where a segment never reaches the flight speed of the next
    one (that speed carried back across the gap, drag slows the puck meanwhile), and the next one
    is in flight from its start, the segment before the gap decides: if it was still speeding up
    and, carried on at its last rate, reaches the flight speed at most 2 frames after its end, the
    release is in its last frames, where that line crosses the flight speed (the puck was lost at
    release or just after). The rate comes from straight lines through the raw centre of mass over
    its last 5 frames and the 5 before (the filter's padding bends the speed at a segment's end).
    Otherwise the release happened out of view: not captured. A capture that starts with the puck
    already in flight keeps the thesis's reading (release at the fastest frame).
    """
    speed = track.speed.copy()
    segs = track.segments
    for a, b in segs:
        if b - a > 2 * edge_frames + 1:
            speed[a:a + edge_frames] = np.nan
            speed[b - edge_frames:b] = np.nan
    if not np.isfinite(speed).any():
        return None
    top = float(np.nanmax(speed))
    with np.errstate(invalid="ignore"):
        row = int(np.flatnonzero(speed >= top - tolerance_mps)[0])

    def first_searchable(a: int, b: int) -> int:
        return a + (edge_frames if b - a > 2 * edge_frames + 1 else 0)

    for k in range(1, len(segs)):
        (pa, pb), (a, b) = segs[k - 1], segs[k]
        if pa > row:
            break
        first = first_searchable(a, b)
        if pb - pa < 10 or not np.isfinite(speed[first]):
            continue
        last = pb - 1
        v_end = _line_speed(track, pb - 5, pb)  # at last - 2
        rate = (v_end - _line_speed(track, pb - 10, pb - 5)) / 5.0  # per frame
        if not rate > MIN_SPEEDUP_MPS_PER_FRAME:
            continue  # not lost while the stick was speeding it up
        flight = _flight_speed_back(track, speed, first, b - edge_frames, float(track.t[last]))
        if not flight >= top - tolerance_mps:
            continue  # not the fastest part of the capture
        with np.errstate(invalid="ignore"):
            seen = speed[pa:pb][np.isfinite(speed[pa:pb])]
        if seen.size and seen.max() >= flight - tolerance_mps:
            # The segment before the gap reaches the flight speed: the release was seen, there.
            if row < pb:
                return Release(row)
            with np.errstate(invalid="ignore"):
                return Release(pa + int(np.flatnonzero(speed[pa:pb] >= flight - tolerance_mps)[0]))
        if speed[first] < _flight_speed_back(track, speed, first, b - edge_frames, float(track.t[first])) \
                - 2 * tolerance_mps:
            break  # the puck is seen speeding up after the gap: the release is there
        target = flight - tolerance_mps
        if v_end + 4.0 * rate >= target:
            cross = last - 2 + (target - v_end) / rate  # where the line reaches the flight speed
            return Release(int(min(last, max(last - edge_frames + 1, math.ceil(cross)))), True, (pb, a))
        with np.errstate(invalid="ignore"):
            hit = np.flatnonzero(speed[a:b] >= top - tolerance_mps)
        return Release(a + int(hit[0]) if hit.size else first, captured=False)
    k = next((i for i, (a, b) in enumerate(segs) if a <= row < b), None)
    if k is not None and segs[k][0] > 0:
        first = first_searchable(*segs[k])
        if speed[first] >= top - 2 * tolerance_mps:
            return Release(row, captured=False)  # first seen in flight, after the capture began
    return Release(row)


def _flight_speed_back(track: PuckTrack, speed: np.ndarray, a: int, b: int, t: float, frames: int = 30) -> float:
    """The flight speed of rows [a, a + frames) of one segment carried back to time t by a straight line
    through it (drag slows the puck by ~0.03 m/s a frame). A line rising backwards in time, or a
    segment of fewer than 10 frames, is held flat; the slope is at most MAX_DECELERATION_MPS2."""
    rows = np.arange(a, min(b, a + frames))
    v = speed[rows]
    keep = np.isfinite(v)
    if keep.sum() < 3:
        return float(np.nanmax(v)) if keep.any() else math.nan
    tt, v = track.t[rows][keep], v[keep]
    if keep.sum() < 10:  # too few frames for a slope: flat
        return float(v.max())
    slope, icpt = np.polyfit(tt - tt[0], v, 1)
    return float(icpt + min(max(slope, -MAX_DECELERATION_MPS2), 0.0) * (t - tt[0]))


def _line_speed(track: PuckTrack, a: int, b: int) -> float:
    """|slope| of a straight line through the raw centre of mass of rows [a, b) (m/s)."""
    t = track.t[a:b]
    design = np.column_stack([np.ones_like(t), t - t.mean()])
    coef, *_ = np.linalg.lstsq(design, track.com_raw[a:b], rcond=None)
    return float(np.linalg.norm(coef[1]))


def release_frame(track: PuckTrack, tolerance_mps: float = 0.2, edge_frames: int = 3) -> int | None:
    """The release row of find_release (None: the puck is never tracked)."""
    r = find_release(track, tolerance_mps, edge_frames)
    return None if r is None else r.row


def phase_rows(release: int, rate_hz: float, phase: PhaseDefinition = PhaseDefinition()) -> tuple[int, int]:
    lag, n = phase.frames(rate_hz)
    return release + lag, release + lag + n


def check_coverage(track: PuckTrack, release: int | Release, rows: tuple[int, int],
                   labels: tuple[str, ...]) -> list[str]:
    """Insufficient-data reasons for this phase (empty when the release was seen and the phase is covered)."""
    rel = release if isinstance(release, Release) else Release(int(release))
    a, b = rows
    n = len(track.t)
    reasons = []
    if not rel.captured:
        reasons.append("insufficient data: release not captured (the puck comes into view already at its "
                       "flight speed)")
    if b > n:
        last = int(np.flatnonzero(track.valid)[-1]) if track.valid.any() else -1
        reasons.append(f"insufficient data: the capture ends {(b - n) / _rate(track):.3f} s before the "
                       f"end of the initial flight phase (puck seen until row {last})")
        return reasons
    bad = ~track.valid[a:b]
    if bad.any():
        miss = ~track.visible[a:b] & bad[:, None]
        names = [labels[j] for j in range(len(labels)) if miss[:, j].any()]
        if names:
            lost = (f"; the puck is lost at release for {rel.lost_after[1] - rel.lost_after[0]} frames"
                    if rel.lost_after else "")
            reasons.append(f"insufficient data: puck marker(s) {', '.join(names)} missing in "
                           f"{int(bad.sum())} of {b - a} frames of the initial flight phase "
                           f"(gaps too long to fill{lost})")
        else:
            reasons.append(f"insufficient data: no puck pose in {int(bad.sum())} frames of the "
                           f"initial flight phase")
    return reasons


LATE_WINDOW_MAX_S = 0.25
"""A later window (AnalysisOptions.late_window) must start within this of the initial flight phase."""


def late_window(track: PuckTrack, rows: tuple[int, int], max_delay_s: float = LATE_WINDOW_MAX_S) -> tuple[int, int] | None:
    """The first window of the phase's length, fully tracked, that starts at rows[0] or at most
    max_delay_s later ([start, stop) rows), or None. Only used when staff ask for it: the thesis
    excludes the shot instead."""
    a, b = rows
    n = b - a
    ok = np.concatenate(([0], np.cumsum(track.valid.astype(np.int64))))
    last = min(len(track.valid) - n, a + int(round(max_delay_s * _rate(track))))
    for start in range(max(a, 0), last + 1):
        if ok[start + n] - ok[start] == n:
            return start, start + n
    return None


def _rate(track: PuckTrack) -> float:
    return 1.0 / (track.t[1] - track.t[0]) if len(track.t) > 1 else 1.0


def fit_phase(track: PuckTrack, release: int, rows: tuple[int, int], gravity: float,
              points: np.ndarray | None = None, body: np.ndarray | None = None, *,
              acceleration: np.ndarray | None = None,
              precession: np.ndarray | None = None) -> PhaseFit:
    """Least-squares launch state at the phase's mid time from a fully covered phase.

    points (n_frames, k, 3) / body (k, 3): the raw puck markers and the marker set; with them the
    centre of mass of each phase frame is recomputed from the marker centroid and the fitted (smooth)
    orientation, which removes the per-frame orientation noise the 20 mm marker height puts into a
    per-frame pose's centre of mass. Without them the track's filtered centre of mass is fitted.

    acceleration (3,): the known acceleration of the centre of mass over the phase (default gravity
    only, (0, 0, -g)); precession (3,): the angular velocity at which the face normal turns (default
    none). The smooth orientation turns the face normal at that rate: the pitch moment precesses a
    spinning puck's normal at ~0.4 rad/s, which moves markers 20 mm above the centre sideways at
    ~9 mm/s; a fixed normal would put that motion into the centre of mass's velocity, sideways and
    with the sign of the spin (analyze_loaded takes both from the flight model at a first fit).
    """
    a, b = rows
    idx = np.arange(a, b)
    t = track.t[idx]
    te = 0.5 * (t[0] + t[-1])
    dt = t - te

    rots = Rotation.from_quat(track.quat[idx])
    steps = (rots[1:] * rots[:-1].inv()).as_rotvec()
    per_frame = np.degrees(np.linalg.norm(steps, axis=1))
    cum = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    design = np.column_stack([np.ones_like(dt), dt])
    slope, *_ = np.linalg.lstsq(design, cum, rcond=None)
    omega = slope[1]
    # Back-rotate with the spin about the mean face normal only: the transverse part of a fitted
    # omega is noise-dominated (~1 rad/s at 0.5 mm marker noise), and rotating the ~45 deg frame
    # steps about a slightly wrong axis would tilt the normals it should leave alone.
    normals = rots.apply([0.0, 0.0, 1.0])
    n_mean = normals.mean(axis=0)
    n_mean /= np.linalg.norm(n_mean)
    spin_axis = float(np.dot(omega, n_mean)) * n_mean
    back = Rotation.from_rotvec(-np.outer(dt, spin_axis)) * rots
    orient = back.mean()
    # The face normal is the plain mean of the frames' normals (constant in global axes over the
    # phase); back-rotating would turn each frame's normal error about n_mean and spoil that mean.
    n_back = orient.apply([0.0, 0.0, 1.0])
    swing, _ = Rotation.align_vectors(n_mean[None, :], n_back[None, :])
    orient = swing * orient
    q = orient.as_quat()
    if q[3] < 0:
        q = -q

    pos = track.com[idx].copy()
    if points is not None and body is not None:
        smooth = Rotation.from_rotvec(np.outer(dt, spin_axis)) * orient
        if precession is not None:  # the normal itself turns (global frame), on top of the spin
            smooth = Rotation.from_rotvec(np.outer(dt, np.asarray(precession, float))) * smooth
        vis_all = ~np.isnan(points[idx]).any(axis=2)  # (frames, k)
        full = vis_all.all(axis=1)
        if full.any():  # every marker seen: one batched rotation of the marker set's centre
            pos[full] = points[idx[full]].mean(axis=1) - smooth[np.flatnonzero(full)].apply(body.mean(axis=0))
        for i in np.flatnonzero(~full & (vis_all.sum(axis=1) >= 3)):
            vis = vis_all[i]
            pos[i] = points[idx[i]][vis].mean(axis=0) - smooth[int(i)].apply(body[vis].mean(axis=0))
    acc = np.array([0.0, 0.0, -gravity]) if acceleration is None else np.asarray(acceleration, float)
    pos -= 0.5 * np.outer(dt**2, acc)
    coef, *_ = np.linalg.lstsq(design, pos, rcond=None)
    r0, v0 = coef[0], coef[1]
    resid = pos - design @ coef
    fit_rms = float(np.sqrt(np.mean(np.sum(resid**2, axis=1))))

    cosines = np.clip(normals @ normals.T, -1.0, 1.0)
    wobble = float(np.degrees(np.arccos(cosines.min())))
    speed = track.speed[idx]
    return PhaseFit(release, (a, b), float(te), tuple(map(float, r0)), tuple(map(float, v0)),
                    tuple(map(float, q)), tuple(map(float, omega)), fit_rms,
                    float(np.nanmax(speed) - np.nanmin(speed)), wobble, float(per_frame.max()))


def quality_reasons(fit: PhaseFit, thresholds: ExclusionThresholds) -> list[str]:
    """Measurement-error, wobble and aliasing reasons for a fitted phase."""
    reasons = []
    if fit.speed_change_mps > thresholds.max_speed_change_mps:
        reasons.append(f"measurement error: |v| varied by {fit.speed_change_mps:.2f} m/s in the initial "
                       f"flight phase (limit {thresholds.max_speed_change_mps:g} m/s)")
    if fit.wobble_deg > thresholds.max_wobble_deg:
        reasons.append(f"excessive wobble: Z' varied by {fit.wobble_deg:.1f} deg in the initial flight "
                       f"phase (limit {thresholds.max_wobble_deg:g} deg)")
    if fit.max_rotation_per_frame_deg > thresholds.max_spin_per_frame_deg:
        reasons.append(f"insufficient data: the puck turns up to {fit.max_rotation_per_frame_deg:.0f} deg "
                       f"between frames (limit {thresholds.max_spin_per_frame_deg:g}); the capture rate "
                       f"is too low to measure the spin without aliasing")
    return reasons


REASON_CODES = {"insufficient data": "insufficient_data", "measurement error": "measurement_error",
                "excessive wobble": "excessive_wobble"}


def reason_code(reason: str) -> str:
    """Short machine-readable code of a reason string ("insufficient_data", ...)."""
    head = reason.split(":", 1)[0]
    return REASON_CODES.get(head, head.replace(" ", "_"))
