"""Qualisys Track Manager (QTM) 3D TSV export: reader and writer.

Layout (tab-separated; values in mm; a gap is an all-zero triple or empty cells):

    NO_OF_FRAMES    240
    NO_OF_CAMERAS   8
    NO_OF_MARKERS   4
    FREQUENCY       240
    NO_OF_ANALOG    0
    ANALOG_FREQUENCY        0
    DESCRIPTION     --
    TIME_STAMP      2022-06-03, 10:47:36.627    94247.45
    DATA_INCLUDED   3D
    MARKER_NAMES    a   b   c   d
    TRAJECTORY_TYPES        Measured    ...            (optional)
    Frame   Time    a X a Y a Z ...                    (optional column header row)
    1   0.00000 786.729 -34.016 1064.381 ...           (Frame and Time columns optional)
"""

from __future__ import annotations

import os
import re
from datetime import datetime

import numpy as np
import pandas as pd

from puckapp.capture.types import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_FRAMES,
    Capture,
    read_mapped,
    check_labels,
    check_rate,
    line_at,
    parse_numeric_block,
)
from puckapp.errors import PuckappError

FORMAT = "qtm-tsv"
HEADER_KEYS = (
    "NO_OF_FRAMES",
    "NO_OF_CAMERAS",
    "NO_OF_MARKERS",
    "FREQUENCY",
    "NO_OF_ANALOG",
    "ANALOG_FREQUENCY",
    "DESCRIPTION",
    "TIME_STAMP",
    "DATA_INCLUDED",
    "MARKER_NAMES",
    "TRAJECTORY_TYPES",
)
_KEY = re.compile(r"^[A-Z][A-Z0-9_]*$")


def read_qtm_tsv(
    path: str | os.PathLike[str],
    *,
    max_frames: int = DEFAULT_MAX_FRAMES,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> Capture:
    """Read a QTM 3D TSV export (positions converted from mm to metres)."""
    return read_mapped(path, max_bytes, _read, max_frames)


def _int_key(header: dict[str, list[str]], key: str, p: str) -> int | None:
    if key not in header:
        return None
    cells = header[key]
    try:
        value = int(cells[0]) if cells else None
    except ValueError:
        value = None
    if value is None or value < 0:
        raise PuckappError(f"{p}: {key} is {(cells or [''])[0]!r}, not a count")
    return value


def _read(buf, p: str, max_frames: int) -> Capture:
    header: dict[str, list[str]] = {}
    pos, line_no = 0, 0
    while True:
        line, nxt = line_at(buf, pos)
        if line is None:
            break
        cells = line.split("\t")
        key = cells[0].strip()
        if not _KEY.match(key):
            break
        values = [c.strip() for c in cells[1:]]
        while values and not values[-1]:
            values.pop()
        header.setdefault(key, values)  # first occurrence wins (TIME_STAMP may repeat)
        pos, line_no = nxt, line_no + 1
    if "MARKER_NAMES" not in header and "NO_OF_FRAMES" not in header:
        raise PuckappError(f"{p}: not a QTM TSV export (no NO_OF_FRAMES / MARKER_NAMES header)")
    if "MARKER_NAMES" not in header:
        raise PuckappError(f"{p}: QTM header has no MARKER_NAMES line")
    included = header.get("DATA_INCLUDED", ["3D"])
    if included and included[0].upper() != "3D":
        raise PuckappError(f"{p}: DATA_INCLUDED is {included[0]!r}; only 3D marker exports are supported")
    freq = header.get("FREQUENCY")
    rate = check_rate(freq[0] if freq else None, p, "FREQUENCY")
    labels = check_labels(header["MARKER_NAMES"], p)
    n_markers = len(labels)
    declared_markers = _int_key(header, "NO_OF_MARKERS", p)
    if declared_markers is not None and declared_markers != n_markers:
        raise PuckappError(f"{p}: NO_OF_MARKERS is {declared_markers} but MARKER_NAMES lists {n_markers}")
    declared_frames = _int_key(header, "NO_OF_FRAMES", p)

    # Optional column header row ("Frame  Time  a X  a Y  a Z ...").
    line, nxt = line_at(buf, pos)
    frame_col: int | None = None
    if line is not None and line.strip() and not _is_number(line.split("\t")[0]):
        names = [c.strip() for c in line.split("\t")]
        while names and not names[-1]:
            names.pop()
        where = {name: j for j, name in enumerate(names)}
        columns = []
        for label in labels:
            for axis in "XYZ":
                name = f"{label} {axis}"
                if name not in where:
                    raise PuckappError(f"{p}: line {line_no + 1}: column header has no {name!r} column")
                columns.append(where[name])
        frame_col = where.get("Frame")
        n_cols = len(names)
        pos, line_no = nxt, line_no + 1
    else:
        # No column header: 3 columns per marker, optionally preceded by Frame and Time.
        n_fields = len(line.rstrip("\r\n").split("\t")) if line is not None else 0
        lead = 2 if n_fields in (3 * n_markers + 2, 3 * n_markers + 3) else 0
        n_cols = 3 * n_markers + lead
        columns = list(range(lead, n_cols))
        frame_col = 0 if lead else None

    values, end = parse_numeric_block(buf, pos, "\t", n_cols, p, max_rows=max_frames, stop_at_title=False)
    rest = buf[end:]
    if rest.strip(b" \t\r\n"):
        extra = buf[:end].count(b"\n") + 1 + next(i for i, ln in enumerate(rest.splitlines()) if ln.strip())
        raise PuckappError(f"{p}: line {extra}: data continues after a blank line")
    if len(values) == 0:
        raise PuckappError(f"{p}: no data rows")
    if declared_frames is not None and declared_frames != len(values):
        raise PuckappError(f"{p}: NO_OF_FRAMES is {declared_frames} but the file holds {len(values)} data rows")

    first_frame = 1
    if frame_col is not None:
        frames = values[:, frame_col]
        first_line = line_no + 1
        if np.isnan(frames).any() or not np.array_equal(frames, np.round(frames)):
            i = int(np.flatnonzero(np.isnan(frames) | (frames != np.round(frames)))[0])
            raise PuckappError(f"{p}: line {first_line + i}: frame number is missing or not an integer")
        jumps = np.flatnonzero(np.diff(frames) != 1)
        if jumps.size:
            i = int(jumps[0])
            raise PuckappError(
                f"{p}: line {first_line + i + 1}: frame numbers jump from {frames[i]:g} to {frames[i + 1]:g}"
            )
        first_frame = int(frames[0])

    xyz = values[:, columns].reshape(len(values), n_markers, 3) * 1e-3
    gap = np.isnan(xyz).any(axis=2) | (xyz == 0.0).all(axis=2)
    xyz[gap] = np.nan
    return Capture(path=p, format=FORMAT, rate_hz=rate, first_frame=first_frame, labels=labels, xyz=xyz)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def write_qtm_tsv(
    capture: Capture, path: str | os.PathLike[str], *, time_stamp: datetime | None = None, n_cameras: int = 0
) -> None:
    """Write a QTM 3D TSV with Frame/Time columns, values in mm and gaps as 0,0,0 triples.

    TIME_STAMP is written only when given (a synthesised capture has no recording time).
    A real marker exactly at (0, 0, 0) would read back as a gap: that is the format's convention.
    """
    p = os.fspath(path)
    for label in capture.labels:
        if any(ch in label for ch in "\t\r\n") or label != label.strip():
            raise PuckappError(f"{p}: marker label {label!r} cannot be written to a QTM TSV")
    n, m = capture.n_frames, capture.n_markers
    lines = [
        f"NO_OF_FRAMES\t{n}",
        f"NO_OF_CAMERAS\t{n_cameras}",
        f"NO_OF_MARKERS\t{m}",
        f"FREQUENCY\t{capture.rate_hz:.10g}",
        "NO_OF_ANALOG\t0",
        "ANALOG_FREQUENCY\t0",
        "DESCRIPTION\t--",
    ]
    if time_stamp is not None:
        lines.append(f"TIME_STAMP\t{time_stamp.strftime('%Y-%m-%d, %H:%M:%S.%f')[:-3]}")
    lines += [
        "DATA_INCLUDED\t3D",
        "MARKER_NAMES\t" + "\t".join(capture.labels),
        "TRAJECTORY_TYPES\t" + "\t".join(["Measured"] * m),
        "Frame\tTime\t" + "\t".join(f"{label} {axis}" for label in capture.labels for axis in "XYZ"),
    ]
    missing = np.isnan(capture.xyz).any(axis=2, keepdims=True)
    coords = np.where(missing, 0.0, capture.xyz * 1e3).reshape(n, 3 * m)
    table = pd.DataFrame(coords)
    table.insert(0, "time", np.round(capture.times, 6))
    table.insert(0, "frame", capture.frames)
    try:
        with open(p, "w", newline="", encoding="utf-8") as f:
            f.write("\n".join(lines) + "\n")
            table.to_csv(f, sep="\t", header=False, index=False, float_format="%.6f", lineterminator="\n")
    except OSError as exc:
        raise PuckappError(f"{p}: cannot write ({exc.strerror or exc})") from None
