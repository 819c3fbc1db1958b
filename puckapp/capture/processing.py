"""Thesis §4.3 processing: rigid-body pose per frame, short-gap filling, zero-phase Butterworth filter.

Order of operations (and why):

0. Outliers: in each frame, a puck marker whose distances to the other visible puck markers differ
   from the marker set's by more than `outlier_tolerance_m` (10 mm, ~20x the marker noise, 3x the
   identification tolerance) is treated as missing in that frame (the marker breaking the most
   distances goes first). A ghost reconstruction or a swapped label then costs one frame, which the
   gap filling and the thesis's coverage rules handle honestly, instead of bending the pose.
1. Pose per frame by least squares (Kabsch, scipy `Rotation.align_vectors`) from the visible puck
   markers; a pose needs >= 3 visible markers (with 2 the rotation about their line is free).
2. Short gaps (<= `max_gap_frames` frames without a pose, with poses on both sides) are filled at
   the pose level: centre of mass by `scipy.interpolate.CubicSpline`, orientation by
   `scipy.spatial.transform.RotationSpline` after removing the spin estimated beside the gap (a puck
   spinning at 30 rev/s turns ~45 deg a frame at 240 Hz, so a plain spline across a 4-frame gap
   would take the short way round). Filling markers one by one would interpolate their 30 Hz
   circles with cubics; the rigid body is the better model of what happened in the gap.
3. The centre-of-mass track is low-pass filtered, each contiguous segment separately (never across a
   long gap): `scipy.signal.butter(2, 50 Hz)` as second-order sections run forward and backward
   with `sosfiltfilt` (odd padding, scipy's default pad length 9). "4th order" means exactly this:
   a 2nd-order Butterworth applied twice, zero phase, overall gain |H(f)|^2 =
   1 / (1 + (tan(pi f / fs) / tan(pi 50 / fs))^4) (the digital, bilinear form), i.e. -6 dB at 50 Hz (no Winter correction of the cutoff for the double pass: it is what a
   MATLAB `butter(2, ...)` + `filtfilt` analysis like the thesis's does). Segments of fewer than
   `min_filter_frames` (10) frames are too short for the padding and are left unfiltered.
   The filter is applied to the centre of mass, not to the raw markers: each marker circles the
   centre at the spin rate (25-35 Hz), which a 50 Hz low-pass would shrink by 10-20 % and so
   distort the rigid body; the centre of mass carries no spin. Orientation is not filtered: the
   launch fit (launch.py) averages it over the initial flight phase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt
from scipy.spatial.transform import Rotation, RotationSpline

from puckapp.errors import PuckappError


@dataclass(frozen=True)
class ProcessingOptions:
    """Filter and gap-filling settings (thesis defaults)."""

    cutoff_hz: float = 50.0
    pass_order: int = 2  # Butterworth order of one pass; forward + backward = 4th-order response
    max_gap_frames: int = 3
    min_filter_frames: int = 10
    outlier_tolerance_m: float = 0.010  # per-frame rigid-body distance tolerance (see step 0)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.outlier_tolerance_m) and self.outlier_tolerance_m > 0):
            raise PuckappError(f"outlier tolerance must be positive, got {self.outlier_tolerance_m!r}")
        if not (np.isfinite(self.cutoff_hz) and self.cutoff_hz > 0):
            raise PuckappError(f"filter cutoff must be positive, got {self.cutoff_hz!r}")
        if self.pass_order < 1:
            raise PuckappError(f"filter order must be >= 1, got {self.pass_order!r}")
        if self.max_gap_frames < 0:
            raise PuckappError(f"max gap frames must be >= 0, got {self.max_gap_frames!r}")


@dataclass(frozen=True, eq=False)
class PuckTrack:
    """The puck's rigid-body track: one row per capture frame, NaN where no pose."""

    t: np.ndarray  # (n,) s since the capture's first frame
    measured: np.ndarray  # (n,) bool: pose from >= 3 visible markers
    valid: np.ndarray  # (n,) bool: measured or gap-filled
    com_raw: np.ndarray  # (n, 3) m, unfiltered centre of mass
    com: np.ndarray  # (n, 3) m, filtered centre of mass
    quat: np.ndarray  # (n, 4) body->global (x, y, z, w)
    velocity: np.ndarray  # (n, 3) m/s, derivative of the filtered centre of mass
    segments: tuple[tuple[int, int], ...]  # [start, stop) runs of valid frames
    visible: np.ndarray  # (n, k) bool: which puck markers were seen
    filtered: np.ndarray  # (n,) bool: frame belongs to a filtered segment
    rejected: np.ndarray | None = None  # (n, k) bool: marker seen but treated as missing (outlier)

    @property
    def n_rejected(self) -> int:
        return 0 if self.rejected is None else int(self.rejected.sum())

    @property
    def speed(self) -> np.ndarray:
        return np.linalg.norm(self.velocity, axis=1)

    def rotations(self, frames: np.ndarray) -> Rotation:
        return Rotation.from_quat(self.quat[frames])


def reject_outliers(points: np.ndarray, body: np.ndarray, tolerance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(points with outliers set missing, (n, k) bool of the markers removed), per frame.

    A visible pair of markers is broken when its distance differs from the marker set's by more
    than tolerance_m; while a frame has broken pairs, the marker in the most of them (then the one
    with the largest summed error) is removed.
    """
    n, k = points.shape[:2]
    vis = ~np.isnan(points).any(axis=2)
    bd = np.linalg.norm(body[:, None, :] - body[None, :, :], axis=2)
    with np.errstate(invalid="ignore", over="ignore"):
        err = np.abs(np.linalg.norm(points[:, :, None, :] - points[:, None, :, :], axis=3) - bd)
    err = np.where(vis[:, :, None] & vis[:, None, :], err, 0.0)
    err = np.where(np.isfinite(err), err, np.inf)
    bad = err > tolerance_m
    removed = np.zeros((n, k), dtype=bool)
    for _ in range(k):
        count = bad.sum(axis=2)
        frames = np.flatnonzero(count.max(axis=1) > 0)
        if not frames.size:
            break
        c, e = count[frames], np.where(bad[frames], np.minimum(err[frames], 1e6), 0.0).sum(axis=2)
        worst = np.argmax(c * 1e9 + e, axis=1)
        removed[frames, worst] = True
        bad[frames, worst, :] = False
        bad[frames, :, worst] = False
    if not removed.any():
        return points, removed
    out = points.copy()
    out[removed] = np.nan
    return out, removed


def rigid_body_poses(points: np.ndarray, body: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares pose per frame: (ok (n,), centre of mass (n, 3), quaternion (n, 4)).

    points (n, k, 3) global marker positions (NaN = not seen), body (k, 3) the marker set; the pose
    maps body to global: x_global = R x_body + r. Frames with < 3 visible markers get no pose.
    """
    n = points.shape[0]
    com = np.full((n, 3), np.nan)
    quat = np.full((n, 4), np.nan)
    vis = ~np.isnan(points).any(axis=2)
    ok = vis.sum(axis=1) >= 3
    full = vis.all(axis=1)
    cb_all = body.mean(axis=0)
    b_all = body - cb_all
    # Frames with every marker seen: one batched Kabsch fit (what Rotation.align_vectors does per frame:
    # SVD of sum a b^T, last singular vector flipped for a proper rotation), ~100x faster than a loop.
    idx = np.flatnonzero(ok & full)
    if idx.size:
        a = points[idx]
        ca = a.mean(axis=1)
        m = np.einsum("nki,kj->nij", a - ca[:, None, :], b_all)
        u, _, vh = np.linalg.svd(m)
        neg = np.linalg.det(u @ vh) < 0
        u[neg, :, -1] *= -1.0
        rot = Rotation.from_matrix(u @ vh)
        com[idx] = ca - rot.apply(cb_all)
        quat[idx] = rot.as_quat()
    for i in np.flatnonzero(ok & ~full):
        a, bb = points[i][vis[i]], body[vis[i]]
        cb = bb.mean(axis=0)
        b = bb - cb
        ca = a.mean(axis=0)
        rot, _ = Rotation.align_vectors(a - ca, b)
        com[i] = ca - rot.apply(cb)
        quat[i] = rot.as_quat()
    return ok, com, quat


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the True runs of a bool array."""
    m = np.concatenate(([False], np.asarray(mask, bool), [False]))
    d = np.diff(m.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def fill_pose_gaps(t: np.ndarray, ok: np.ndarray, com: np.ndarray, quat: np.ndarray,
                   max_gap: int, context: int = 4) -> np.ndarray:
    """Fill gaps of <= max_gap frames between poses in place; returns the new valid mask."""
    valid = ok.copy()
    if max_gap <= 0:
        return valid
    holes = [(a, b) for a, b in runs(~ok) if a > 0 and b < len(ok) and b - a <= max_gap]
    for a, b in holes:
        left = [i for i in range(a - 1, max(a - 1 - context, -1), -1) if ok[i]]
        right = [i for i in range(b, min(b + context, len(ok))) if ok[i]]
        # Only the consecutive valid frames next to the gap.
        left = [i for k, i in enumerate(left) if i == a - 1 - k]
        right = [i for k, i in enumerate(right) if i == b + k]
        keys = np.array(sorted(left + right))
        if len(keys) < 2:
            continue
        steps = []
        for side in (left, right):
            side = sorted(side)
            if len(side) >= 2:
                r = Rotation.from_quat(quat[side])
                steps.append((r[1:] * r[:-1].inv()).as_rotvec() / np.diff(t[side])[:, None])
        omega = np.concatenate(steps).mean(axis=0) if steps else np.zeros(3)
        t0 = t[a - 1]
        despin = Rotation.from_rotvec(-np.outer(t[keys] - t0, omega)) * Rotation.from_quat(quat[keys])
        gap_t = t[a:b]
        rot = RotationSpline(t[keys], despin)(gap_t)
        quat[a:b] = (Rotation.from_rotvec(np.outer(gap_t - t0, omega)) * rot).as_quat()
        com[a:b] = CubicSpline(t[keys], com[keys], axis=0)(gap_t)
        valid[a:b] = True
    return valid


def lowpass(x: np.ndarray, rate_hz: float, options: ProcessingOptions) -> np.ndarray | None:
    """Zero-phase Butterworth low-pass of (n, d) samples; None when the segment is too short."""
    if options.cutoff_hz >= rate_hz / 2:
        raise PuckappError(f"filter cutoff {options.cutoff_hz:g} Hz is not below the Nyquist "
                           f"frequency of a {rate_hz:g} Hz capture")
    sos = butter(options.pass_order, options.cutoff_hz, btype="low", fs=rate_hz, output="sos")
    padlen = 3 * (2 * len(sos) + 1)
    if len(x) <= max(padlen, options.min_filter_frames - 1):
        return None
    return sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=padlen)


def track_puck(points: np.ndarray, body: np.ndarray, rate_hz: float,
               options: ProcessingOptions = ProcessingOptions()) -> PuckTrack:
    """Pose, gap fill, filter and differentiate the puck (points (n, k, 3) in marker-set order)."""
    n = points.shape[0]
    t = np.arange(n) / rate_hz
    points, rejected = reject_outliers(points, body, options.outlier_tolerance_m)
    ok, com_raw, quat = rigid_body_poses(points, body)
    valid = fill_pose_gaps(t, ok, com_raw, quat, options.max_gap_frames)
    com = np.full_like(com_raw, np.nan)
    vel = np.full_like(com_raw, np.nan)
    filtered = np.zeros(n, bool)
    segments = tuple(runs(valid))
    for a, b in segments:
        seg = lowpass(com_raw[a:b], rate_hz, options)
        if seg is None:
            seg = com_raw[a:b]
        else:
            filtered[a:b] = True
        com[a:b] = seg
        if b - a >= 2:
            vel[a:b] = np.gradient(seg, 1.0 / rate_hz, axis=0)
    com_raw = np.where(valid[:, None], com_raw, np.nan)
    return PuckTrack(t, ok, valid, com_raw, com, quat, vel, segments,
                     ~np.isnan(points).any(axis=2), filtered, rejected)
