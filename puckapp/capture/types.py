"""The Capture value (marker trajectories in metres) and the small shared helpers the readers use.

The helpers here (path checks, a chunked numeric-table parser) are private to the capture package:
they exist so that the Vicon CSV and QTM TSV readers validate input the same way and never build
per-cell Python objects for large files.
"""

from __future__ import annotations

import csv
import io as _io
import mmap
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

import numpy as np
import pandas as pd

from puckapp.errors import PuckappError

FORMATS: Final[tuple[str, ...]] = ("vicon-csv", "c3d", "qtm-tsv")
"""Capture file formats puckapp reads and writes."""

DEFAULT_MAX_FRAMES: Final[int] = 1_000_000
"""Readers refuse captures with more frames than this (a puck shot is ~1 s; this is a safety bound)."""

DEFAULT_MAX_BYTES: Final[int] = 1 << 30
"""Readers refuse files larger than this (1 GiB) before reading them."""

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
        if self.format not in FORMATS:
            raise ValueError(f"format must be one of {FORMATS}, got {self.format!r}")
        if np.isinf(xyz).any():
            raise ValueError("xyz holds infinite values (use NaN for missing markers)")
        view = xyz.view()  # read-only view: the dataclass is frozen, so is its data
        view.flags.writeable = False
        object.__setattr__(self, "xyz", view)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "rate_hz", float(self.rate_hz))
        object.__setattr__(self, "first_frame", int(self.first_frame))
        object.__setattr__(self, "path", str(self.path))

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
    """Refuse empty or duplicated marker labels, naming the file."""
    for i, label in enumerate(labels):
        if not label:
            raise PuckappError(f"{path}: marker {i + 1} has an empty label")
    if len(set(labels)) != len(labels):
        raise PuckappError(f"{path}: duplicated marker labels {_duplicates(labels)}")
    return tuple(labels)


def check_rate(value: str | float | None, path: str, what: str) -> float:
    """Parse a capture rate; refuse missing, non-numeric, zero, negative or infinite rates."""
    if value is None or (isinstance(value, str) and not value.strip()):
        raise PuckappError(f"{path}: capture rate is missing ({what})")
    try:
        rate = float(value)
    except ValueError:
        raise PuckappError(f"{path}: capture rate {value!r} is not a number ({what})") from None
    if not np.isfinite(rate) or rate <= 0:
        raise PuckappError(f"{path}: capture rate must be positive, got {value!r} ({what})")
    return rate


def check_input_file(path: str | os.PathLike[str], max_bytes: int = DEFAULT_MAX_BYTES) -> tuple[str, int]:
    """Return (path as str, size) for a readable, non-empty regular file no larger than max_bytes."""
    p = os.fspath(path)
    if not os.path.exists(p):
        raise PuckappError(f"{p}: no such file")
    if os.path.isdir(p):
        raise PuckappError(f"{p}: is a directory, not a capture file")
    if not os.path.isfile(p):
        raise PuckappError(f"{p}: not a regular file")
    size = os.path.getsize(p)
    if size == 0:
        raise PuckappError(f"{p}: file is empty")
    if size > max_bytes:
        raise PuckappError(f"{p}: file is {size / 2**20:.0f} MiB, above the {max_bytes / 2**20:.0f} MiB limit")
    if not os.access(p, os.R_OK):
        raise PuckappError(f"{p}: permission denied")
    return p, size


def read_mapped(path, max_bytes: int, parse, max_frames: int):
    """Check the file, memory-map it and parse(buf, path, max_frames) it; the map is always closed."""
    p, _ = check_input_file(path, max_bytes)
    buf = open_mapped(p)
    try:
        return parse(buf, p, max_frames)
    finally:
        buf.close()


def open_mapped(path: str) -> mmap.mmap:
    """Memory-map a file read-only (so large files are paged in, not copied)."""
    try:
        with open(path, "rb") as f:
            return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    except OSError as exc:
        raise PuckappError(f"{path}: cannot read ({exc.strerror or exc})") from None


def decode(raw: bytes) -> str:
    """Text of a header line: UTF-8 (BOM dropped), else Latin-1, without the line ending."""
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return text.rstrip("\r\n")


def line_at(buf: mmap.mmap | bytes, pos: int) -> tuple[str | None, int]:
    """(decoded line starting at pos or None at end of file, offset of the next line)."""
    if pos >= len(buf):
        return None, pos
    nl = buf.find(b"\n", pos)
    end = len(buf) if nl < 0 else nl + 1
    return decode(buf[pos:end]), end


_CHUNK_BYTES: Final[int] = 1 << 22
_LETTERS: Final[np.ndarray] = np.zeros(256, dtype=bool)
_LETTERS[ord("A") : ord("Z") + 1] = True
_LETTERS[ord("a") : ord("z") + 1] = True


def parse_numeric_block(
    buf: mmap.mmap | bytes,
    start: int,
    sep: str,
    n_cols: int,
    path: str,
    *,
    max_rows: int,
    stop_at_title: bool,
) -> tuple[np.ndarray, int]:
    """Parse separator-delimited numeric rows from byte offset `start` up to a blank line or EOF.

    Returns (values float64 of shape (rows, n_cols), byte offset where the block ended). Empty cells
    (or "nan") become NaN. A row with fewer than n_cols cells, a non-numeric or infinite cell, or
    non-empty cells beyond n_cols raise PuckappError naming the file line. With stop_at_title, a
    line that starts with a letter and holds nothing else (a Vicon section title such as "Devices")
    also ends the block. Works in chunks of a few MiB so memory stays bounded; refuses more than
    max_rows rows as soon as they are counted.
    """
    sep_byte = ord(sep)
    blank = np.zeros(256, dtype=bool)
    blank[[sep_byte, ord(" "), ord("\t"), ord("\r"), ord("\n")]] = True
    size = len(buf)

    def line_no(offset: int) -> int:
        return buf[:offset].count(b"\n") + 1

    parts: list[np.ndarray] = []
    n_rows = 0
    pos = start
    while pos < size:
        end = min(pos + _CHUNK_BYTES, size)
        if end < size:
            nl = buf.find(b"\n", end)
            end = size if nl < 0 else nl + 1
        raw = buf[pos:end]
        arr = np.frombuffer(raw, dtype=np.uint8)
        starts = np.concatenate(([0], np.flatnonzero(arr == 10) + 1))
        if starts[-1] == len(arr):
            starts = starts[:-1]
        nonblank = np.add.reduceat(~blank[arr], starts, dtype=np.int64)
        stop = nonblank == 0
        if stop_at_title:
            stop |= _LETTERS[arr[starts]]
        stops = np.flatnonzero(stop)
        k = int(stops[0]) if stops.size else len(starts)
        block_end = pos + (int(starts[k]) if k < len(starts) else len(arr))
        if stops.size and nonblank[k] > 0:
            # A line starting with a letter: a section title only if nothing follows its first cell.
            title, _ = line_at(buf, block_end)
            cells = [c.strip() for c in (title or "").split(sep)]
            extra = [c for c in cells[1:] if c]
            if extra:
                raise PuckappError(
                    f"{path}: line {line_no(block_end)}: non-numeric cell {cells[0]!r} in the data rows"
                )
        if n_rows + k > max_rows:
            raise PuckappError(
                f"{path}: more than {max_rows} frames; refusing to read a capture this long "
                f"(raise max_frames if it is really wanted)"
            )
        if k:
            data = raw[: block_end - pos]
            counts = np.add.reduceat((arr[: len(data)] == sep_byte), starts[:k], dtype=np.int64) + 1
            short = np.flatnonzero(counts < n_cols)
            if short.size:
                i = int(short[0])
                raise PuckappError(
                    f"{path}: line {line_no(pos + int(starts[i]))} has {int(counts[i])} columns, "
                    f"expected {n_cols}"
                )
            def line_of(i: int, base: int = pos, offsets: np.ndarray = starts) -> int:
                return line_no(base + int(offsets[i]))

            parts.append(_parse_rows(data, sep, n_cols, int(counts.max()), path, line_of))
            n_rows += k
        if stops.size:
            return _stack(parts, n_cols), block_end
        pos = end
    return _stack(parts, n_cols), size


def _stack(parts: list[np.ndarray], n_cols: int) -> np.ndarray:
    if not parts:
        return np.empty((0, n_cols), dtype=np.float64)
    return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=0)


def _parse_rows(
    data: bytes, sep: str, n_cols: int, max_cols: int, path: str, line_of: Callable[[int], int]
) -> np.ndarray:
    """Rows of `data` (no blank lines, each with >= n_cols cells) as a (rows, n_cols) float array."""
    frame = pd.read_csv(
        _io.BytesIO(data),
        sep=sep,
        header=None,
        names=range(max_cols),
        quoting=csv.QUOTE_NONE,
        keep_default_na=False,
        na_values=[""],
        skip_blank_lines=False,
        engine="c",
        encoding="latin-1",
    )
    if all(pd.api.types.is_numeric_dtype(t) for t in frame.dtypes):  # the usual case: one conversion
        table = frame.to_numpy(dtype=np.float64, na_value=np.nan)
        if max_cols > n_cols and not np.isnan(table[:, n_cols:]).all():
            i, j = np.argwhere(~np.isnan(table[:, n_cols:]))[0]
            raise PuckappError(
                f"{path}: line {line_of(int(i))} has a value in column {n_cols + int(j) + 1}, beyond the "
                f"{n_cols} columns the header declares"
            )
        table = table[:, :n_cols]
        if np.isinf(table).any():
            i, j = np.argwhere(np.isinf(table))[0]
            raise PuckappError(f"{path}: line {line_of(int(i))}, column {int(j) + 1}: infinite value")
        return table
    out = np.empty((len(frame), n_cols), dtype=np.float64)
    for j in range(max_cols):
        col = frame[j]
        if pd.api.types.is_numeric_dtype(col.dtype):
            values = col.to_numpy(dtype=np.float64, na_value=np.nan)
        else:
            text = col.astype("string").str.strip()
            num = pd.to_numeric(text, errors="coerce")
            bad = num.isna() & text.notna() & (text != "") & (text.str.lower() != "nan")
            if bad.any():
                i = int(np.flatnonzero(bad.to_numpy(dtype=bool))[0])
                raise PuckappError(
                    f"{path}: line {line_of(i)}, column {j + 1}: non-numeric cell {str(text.iloc[i])!r}"
                )
            values = num.to_numpy(dtype=np.float64, na_value=np.nan)
        if j >= n_cols:
            filled = np.flatnonzero(~np.isnan(values))
            if filled.size:
                i = int(filled[0])
                raise PuckappError(
                    f"{path}: line {line_of(i)} has a value in column {j + 1}, beyond the {n_cols} columns "
                    f"the header declares"
                )
            continue
        inf = np.flatnonzero(np.isinf(values))
        if inf.size:
            i = int(inf[0])
            raise PuckappError(f"{path}: line {line_of(i)}, column {j + 1}: infinite value")
        out[:, j] = values
    return out
