"""Which way round the puck's markers are: a marker set and its mirror image have the same distances.

Three markers always lie in a plane, and a planar set's mirror image is the same set turned over
(a half turn about a line in its plane). So a puck whose 30-40-50 mm triangle was placed the other
way round is identified by the distances and fitted with zero residual, but with the face normal
flipped: the centre of mass then lands twice the marker height (40 mm) away, on the wrong side of
the markers, and spin and angle of attack change sign. Nothing in the flight shows it, and the model
error D = E - M cannot, because E and M move together.

The pose before release decides: the puck is on the ice with its face up, so under the right
handedness the face normal points up (within 60 deg of vertical) and the centre of mass is where a
puck resting on the ice has it, about h/2 above z = 0 (up to the rim-contact height of a tilted puck,
(h/2)|n_z| + r sqrt(1 - n_z^2), within 10 mm). Under the wrong one the normal points down and the
centre sits 2 x 20 mm higher. Each pre-release frame with a pose votes for the handedness that puts
the puck on the ice face up; frames that fit neither (the puck lifted on the blade, on its edge) do
not vote. No votes, or votes on both sides, and the shot is excluded as insufficient data, with the
puck markers named as the capture labels them.

A marker set that is not planar (four or more markers off one plane by more than the identification
tolerance) can tell its mirror image from the fit itself: the handedness with the smaller rigid-body
residual wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from scipy.spatial.transform import Rotation

from puckapp.capture.markerset import MarkerSet
from puckapp.capture.processing import PuckTrack
from puckapp.physics import Puck

MIN_NORMAL_UP: Final[float] = 0.5
"""A pre-release frame can vote only if one handedness has its face normal within 60 deg of vertical."""
ICE_TOLERANCE_M: Final[float] = 0.010
"""How far the centre of mass may sit from where a puck resting on the ice has it."""
MIN_VOTES: Final[int] = 3
MAX_MINORITY: Final[float] = 0.1
"""Votes against the majority beyond this share make the pose before release ambiguous."""
MAX_FRAMES: Final[int] = 120
"""At most this many pre-release frames (evenly spread) are examined."""
STATED = ("auto", "as-given", "mirrored")


@dataclass(frozen=True)
class Handedness:
    """Whether the recorded markers are the marker set's mirror image, and what decided it."""

    mirrored: bool | None  # None: it could not be told (reason says why)
    decided_by: str  # "pre-release pose", "fit residual" or "stated"
    frames: int = 0  # pre-release frames examined
    votes: tuple[int, int] = (0, 0)  # frames on the ice face up as given / mirrored
    reason: str | None = None

    def to_json(self) -> dict:
        return {"mirrored": self.mirrored, "decided_by": self.decided_by, "frames": self.frames,
                "votes_as_given": self.votes[0], "votes_mirrored": self.votes[1]}


def mirror_ambiguous(marker_set: MarkerSet) -> bool:
    """True when the mirror image fits the set's own shape within its tolerance (any planar set)."""
    b = marker_set.body - marker_set.body.mean(axis=0)
    m = marker_set.mirrored().body
    m = m - m.mean(axis=0)
    _, rssd = Rotation.align_vectors(m, b)
    return float(rssd) <= marker_set.tolerance_m


def mirror_offset_m(marker_set: MarkerSet) -> float:
    """How far apart the two handednesses put the centre of mass: twice its distance from the markers' plane."""
    b = marker_set.body
    c = b.mean(axis=0)
    normal = np.linalg.svd(b - c)[2][-1]
    return 2.0 * abs(float(np.dot(normal, c)))


def on_ice(normal_z: np.ndarray, com_z: np.ndarray, puck: Puck, tol: float = ICE_TOLERANCE_M) -> np.ndarray:
    """Frames whose pose is a puck resting on the ice face up (normal up, centre of mass at rest height)."""
    nz = np.asarray(normal_z, float)
    z = np.asarray(com_z, float)
    half = 0.5 * puck.thickness
    rest = half * np.abs(nz) + puck.radius * np.sqrt(np.clip(1.0 - nz**2, 0.0, 1.0))
    with np.errstate(invalid="ignore"):
        return (nz >= MIN_NORMAL_UP) & (z >= half * nz - tol) & (z <= rest + tol)


def _mirror_pose(marker_set: MarkerSet) -> tuple[Rotation, np.ndarray]:
    """The mirror image's pose relative to the set's own, for a planar set: (turn, shift) such that a
    pose (R, c) of the set fits the same markers as the pose (R turn, c + R shift) of its mirror image.

    With the markers' plane m.b = d (body frame) the reflection b -> (I - 2 m m^T) b + 2 d m fixes
    every marker, so R b = R (I - 2 m m^T) S (S b) + 2 d R m with S the mirror (x -> -x): turn is the
    proper rotation (I - 2 m m^T) S, shift is 2 d m (for the thesis triangle a half turn about Y'
    and 40 mm along Z').
    """
    b = marker_set.body
    c = b.mean(axis=0)
    m = np.linalg.svd(b - c)[2][-1]
    d = float(np.dot(m, c))
    turn = (np.eye(3) - 2.0 * np.outer(m, m)) @ np.diag([-1.0, 1.0, 1.0])
    return Rotation.from_matrix(turn), 2.0 * d * m


def _residual(points: np.ndarray, body: np.ndarray) -> float:
    """Mean rigid-body fit residual (root sum of squares, m) over the frames with every marker seen."""
    full = np.flatnonzero(~np.isnan(points).any(axis=(1, 2)))
    if not full.size:
        return math.nan
    rows = full[np.unique(np.linspace(0, len(full) - 1, min(len(full), MAX_FRAMES)).round().astype(int))]
    b = body - body.mean(axis=0)
    out = []
    for k in rows:
        a = points[k] - points[k].mean(axis=0)
        out.append(float(Rotation.align_vectors(a, b)[1]))
    return float(np.mean(out))


def resolve_handedness(points: np.ndarray, marker_set: MarkerSet, track: PuckTrack, release: int,
                       labels: tuple[str, ...], puck: Puck, stated: str = "auto") -> Handedness:
    """Decide between the marker set and its mirror image for this capture.

    points (n, k, 3): the puck markers in marker-set order; track: tracked with the marker set as
    given; release: the release row; labels: the puck markers as the capture labels them (named in
    the reason); stated: "auto", or "as-given" / "mirrored" when staff know the puck.
    """
    if stated != "auto":
        return Handedness(stated == "mirrored", "stated")
    mirror = marker_set.mirrored()
    if not mirror_ambiguous(marker_set):
        given, other = _residual(points, marker_set.body), _residual(points, mirror.body)
        return Handedness(bool(other < given), "fit residual")
    names = ", ".join(labels)
    head = (f"insufficient data: the puck markers {names} fit the marker set and its mirror image "
            f"equally well (their centres of mass {mirror_offset_m(marker_set) * 1e3:.0f} mm apart)")
    rows = np.flatnonzero(track.measured[:max(release, 0)])
    if not rows.size:
        return Handedness(None, "pre-release pose", reason=head + ", and the puck is not seen before release "
                          "to tell which (give --marker-handedness if the puck is known)")
    rows = rows[np.unique(np.linspace(0, len(rows) - 1, min(len(rows), MAX_FRAMES)).round().astype(int))]
    rot_a = Rotation.from_quat(track.quat[rows])
    nz_a = rot_a.apply([0.0, 0.0, 1.0])[:, 2]
    turn, shift = _mirror_pose(marker_set)
    nz_b = (rot_a * turn).apply([0.0, 0.0, 1.0])[:, 2]
    com_b = track.com_raw[rows] + rot_a.apply(shift)
    ok_b = np.isfinite(com_b).all(axis=1)
    a = int(on_ice(nz_a, track.com_raw[rows, 2], puck).sum())
    b = int(on_ice(nz_b, com_b[:, 2], puck).sum())
    votes = (a, b)
    if a + b < MIN_VOTES:
        za = float(np.nanmedian(track.com_raw[rows, 2]))
        zb = float(np.nanmedian(com_b[:, 2])) if ok_b.any() else math.nan
        return Handedness(None, "pre-release pose", len(rows), votes, head + (
            f", and before release the puck is not on the ice face up to tell which (in {len(rows)} "
            f"frame(s) its centre of mass is {za * 1e3:.0f} mm above z = 0, or {zb * 1e3:.0f} mm mirrored; "
            f"on the ice it is about {puck.thickness * 500:.1f} mm: is z = 0 the ice?)"))
    if min(a, b) > MAX_MINORITY * (a + b):
        return Handedness(None, "pre-release pose", len(rows), votes, head + (
            f", and the pose before release is ambiguous ({a} frame(s) on the ice face up one way, "
            f"{b} the other)"))
    return Handedness(b > a, "pre-release pose", len(rows), votes)


__all__ = ["Handedness", "mirror_ambiguous", "mirror_offset_m", "on_ice", "resolve_handedness"]
