"""The Capture value (marker trajectories in metres) and the small shared helpers the readers use.

The helpers here (path, rate and label checks, the limits every reader enforces) are private to the
capture package: they exist so that the three readers validate input the same way. The streaming
text parser the Vicon CSV and QTM TSV readers share is in textio.
"""

from __future__ import annotations

import errno
import os
import unicodedata
from dataclasses import dataclass
from typing import Final

import numpy as np

from puckapp.errors import PuckappError

FORMATS: Final[tuple[str, ...]] = ("vicon-csv", "c3d", "qtm-tsv")
"""Capture file formats puckapp reads and writes."""

DEFAULT_MAX_FRAMES: Final[int] = 1_000_000
"""Readers refuse captures with more frames than this (a puck shot is ~1 s; this is a safety bound)."""

DEFAULT_MAX_BYTES: Final[int] = 256 << 20
"""Readers refuse files larger than this (256 MiB) before reading them (`--max-file-mb` raises it)."""

MAX_MARKERS: Final[int] = 10_000
"""Readers and marker identification refuse captures with more markers than this."""

RATE_RANGE_HZ: Final[tuple[float, float]] = (1.0, 100_000.0)
"""Capture rates outside this range are refused (motion-capture cameras run at ~50 Hz to ~10 kHz)."""

DEFAULT_VOLUME_M: Final[float] = 50.0
"""A marker coordinate farther than this from the origin (any axis, metres) is treated as missing."""

UNIT_SCALE: Final[dict[str, float]] = {"mm": 1e-3, "m": 1.0}
"""File length unit -> metres per unit."""


@dataclass(frozen=True, eq=False)
class Capture:
    """Marker trajectories of one capture: xyz[frame, marker, axis] in metres, NaN where missing."""

    path: str
    format: str
    rate_hz: float
    first_frame: int
    labels: tuple[str, ...]
    xyz: np.ndarray
    notes: tuple[str, ...] = ()  # what the reader changed or dropped, one line each (e.g. a cut last row)

    def __post_init__(self) -> None:
        labels = tuple(str(label) for label in self.labels)
        xyz = np.asarray(self.xyz, dtype=np.float64)
        if xyz.ndim != 3 or xyz.shape[2] != 3:
            raise ValueError(f"xyz must have shape (n_frames, n_markers, 3), got {xyz.shape}")
        if xyz.shape[1] != len(labels):
            raise ValueError(f"{len(labels)} labels for {xyz.shape[1]} markers")
        if len(set(labels)) != len(labels):
            raise ValueError(f"duplicated marker labels: {_duplicates(labels)}")
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be positive and finite, got {self.rate_hz}")
        from puckapp.capture.formats import names

        if self.format not in names():
            raise ValueError(f"format must be one of {names()}, got {self.format!r}")
        if np.isinf(xyz).any():
            raise ValueError("xyz holds infinite values (use NaN for missing markers)")
        view = xyz.view()  # read-only view: the dataclass is frozen, so is its data
        view.flags.writeable = False
        object.__setattr__(self, "xyz", view)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "rate_hz", float(self.rate_hz))
        object.__setattr__(self, "first_frame", int(self.first_frame))
        object.__setattr__(self, "path", str(self.path))
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))

    @property
    def n_frames(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def n_markers(self) -> int:
        return int(self.xyz.shape[1])

    @property
    def times(self) -> np.ndarray:
        """Seconds since row 0, one per frame."""
        return np.arange(self.n_frames, dtype=np.float64) / self.rate_hz

    @property
    def frames(self) -> np.ndarray:
        """Frame numbers as the file numbers them."""
        return np.arange(self.first_frame, self.first_frame + self.n_frames, dtype=np.int64)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last frame."""
        return (self.n_frames - 1) / self.rate_hz if self.n_frames else 0.0

    def index(self, label: str) -> int:
        """Column of a marker: the exact label, else the unique label whose part after ':' matches.

        Vicon keeps "Subject:Marker"; other tools may drop the subject, so "gauche_ext" finds
        "boite:gauche_ext" when no other subject has that marker.
        """
        try:
            return self.labels.index(label)
        except ValueError:
            pass
        bare = label.rsplit(":", 1)[-1]
        hits = [i for i, lab in enumerate(self.labels) if lab.rsplit(":", 1)[-1] == bare]
        if len(hits) == 1:
            return hits[0]
        where = f" in {self.path}" if self.path else ""
        if hits:
            names = ", ".join(self.labels[i] for i in hits)
            raise PuckappError(f"marker {label!r} is ambiguous{where}: {names}")
        raise PuckappError(f"no marker {label!r}{where} (markers: {', '.join(self.labels)})")

    def marker(self, label: str) -> np.ndarray:
        """(n_frames, 3) positions of one marker in metres (read-only view)."""
        return self.xyz[:, self.index(label), :]

    def present(self) -> np.ndarray:
        """(n_frames, n_markers) bool: True where the marker was seen."""
        return ~np.isnan(self.xyz).any(axis=2)


def _duplicates(labels: tuple[str, ...] | list[str]) -> str:
    seen: set[str] = set()
    dups: list[str] = []
    for label in labels:
        if label in seen and label not in dups:
            dups.append(label)
        seen.add(label)
    return ", ".join(repr(d) for d in dups)


def check_labels(labels: list[str] | tuple[str, ...], path: str) -> tuple[str, ...]:
    """Refuse empty, duplicated or control-character marker labels and more than MAX_MARKERS, naming the file."""
    if len(labels) > MAX_MARKERS:
        raise PuckappError(f"{path}: {len(labels)} markers; puckapp reads at most {MAX_MARKERS} markers per capture")
    for i, label in enumerate(labels):
        if not label:
            raise PuckappError(f"{path}: marker {i + 1} has an empty label")
        bad = next((ch for ch in label if unicodedata.category(ch) == "Cc"), None)
        if bad is not None:
            raise PuckappError(f"{path}: marker {i + 1} label {label[:40]!r} holds a control character")
    if len(set(labels)) != len(labels):
        raise PuckappError(f"{path}: duplicated marker labels {_duplicates(labels)[:200]}")
    return tuple(labels)


def check_rate(value: str | float | None, path: str, what: str) -> float:
    """Parse a capture rate; refuse missing, non-numeric or non-finite rates and rates outside RATE_RANGE_HZ."""
    if value is None or (isinstance(value, str) and not value.strip()):
        raise PuckappError(f"{path}: capture rate is missing ({what})")
    try:
        rate = float(value)
    except (TypeError, ValueError):
        raise PuckappError(f"{path}: capture rate {str(value)[:40]!r} is not a number ({what})") from None
    if not np.isfinite(rate) or rate <= 0:
        raise PuckappError(f"{path}: capture rate must be positive, got {str(value)[:40]!r} ({what})")
    lo, hi = RATE_RANGE_HZ
    if not lo <= rate <= hi:
        raise PuckappError(f"{path}: capture rate {rate:g} Hz is outside {lo:g}-{hi:g} Hz ({what})")
    return rate


def _path_error(p: str, exc: OSError) -> PuckappError:
    if exc.errno == errno.ENAMETOOLONG:
        longest = max((len(os.fsencode(part)) for part in p.split(os.sep)), default=0)
        limit = (f"a file or folder name is {longest} bytes, above the system limit of 255"
                 if longest > 255 else f"the path is {len(os.fsencode(p))} bytes, above the system "
                                       f"limit (PATH_MAX {os.pathconf('/', 'PC_PATH_MAX')} bytes)")
        return PuckappError(f"{p}: path too long: {limit}")
    return PuckappError(f"{p}: cannot read ({exc.strerror or exc})")


def check_input_file(path: str | os.PathLike[str], max_bytes: int = DEFAULT_MAX_BYTES) -> tuple[str, int]:
    """Return (path as str, size) for a readable, non-empty regular file no larger than max_bytes."""
    import stat

    p = os.fspath(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise PuckappError(f"{p}: no such file") from None
    except NotADirectoryError:
        raise PuckappError(f"{p}: no such file (a parent is not a folder)") from None
    except OSError as exc:
        raise _path_error(p, exc) from None
    if stat.S_ISDIR(st.st_mode):
        raise PuckappError(f"{p}: is a directory, not a capture file")
    if not stat.S_ISREG(st.st_mode):
        raise PuckappError(f"{p}: not a regular file")
    size = st.st_size
    if size == 0:
        raise PuckappError(f"{p}: file is empty")
    if size > max_bytes:
        raise PuckappError(f"{p}: file is {_size(size)}, above the {_size(max_bytes)} limit "
                           f"(raise it with --max-file-mb)")
    if not os.access(p, os.R_OK):
        raise PuckappError(f"{p}: permission denied")
    return p, size


def _size(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n / 2**10:.1f} KiB" if n >= 2**10 else f"{n} bytes"


def mask_outside(capture: Capture, volume_m: float = DEFAULT_VOLUME_M) -> Capture:
    """The capture with every marker position beyond +-volume_m on any axis set missing (with a note)."""
    if not (np.isfinite(volume_m) and volume_m > 0):
        raise PuckappError(f"capture volume must be a positive number of metres, got {volume_m!r}")
    with np.errstate(invalid="ignore"):
        outside = (np.abs(capture.xyz) > volume_m).any(axis=2)
    n = int(outside.sum())
    if not n:
        return capture
    xyz = capture.xyz.copy()
    xyz[outside] = np.nan
    note = (f"{n} marker position(s) outside the capture volume (+-{volume_m:g} m on an axis) "
            f"treated as missing")
    return Capture(capture.path, capture.format, capture.rate_hz, capture.first_frame, capture.labels, xyz,
                   capture.notes + (note,))
