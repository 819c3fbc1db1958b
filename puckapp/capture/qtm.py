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

from puckapp.capture.textio import (TextSource, check_frame_numbers, cut_note, decode, parse_numeric_block,
                                    read_text_capture)
from puckapp.capture.types import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_FRAMES,
    MAX_MARKERS,
    Capture,
    check_labels,
    check_rate,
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
MAX_HEADER_LINES = 1000


def read_qtm_tsv(
    path: str | os.PathLike[str],
    *,
    max_frames: int = DEFAULT_MAX_FRAMES,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> Capture:
    """Read a QTM 3D TSV export (positions converted from mm to metres)."""
    return read_text_capture(path, max_bytes, _read, max_frames)


def _int_key(header: dict[str, list[str]], key: str, p: str, limit: int) -> int | None:
    if key not in header:
        return None
    cells = header[key]
    try:
        value = int(cells[0]) if cells else None
    except ValueError:
        value = None
    if value is None or value < 0:
        raise PuckappError(f"{p}: {key} is {(cells or [''])[0][:40]!r}, not a count")
    if value > limit:
        raise PuckappError(f"{p}: {key} is {value}, more than the {limit} puckapp reads")
    return value


def _read(src: TextSource, p: str, max_frames: int, max_values: int) -> Capture:
    header: dict[str, list[str]] = {}
    while True:
        raw = src.readline_raw()
        if raw is None:
            break
        cells = decode(raw).split("\t")
        key = cells[0].strip()
        if not _KEY.match(key):
            src.push_back(raw)
            break
        if src.line_no > MAX_HEADER_LINES:
            raise PuckappError(f"{p}: more than {MAX_HEADER_LINES} header lines; not a QTM 3D export")
        values = [c.strip() for c in cells[1:]]
        while values and not values[-1]:
            values.pop()
        header.setdefault(key, values)  # first occurrence wins (TIME_STAMP may repeat)
    line_no = src.line_no
    if "MARKER_NAMES" not in header and "NO_OF_FRAMES" not in header:
        raise PuckappError(f"{p}: not a QTM TSV export (no NO_OF_FRAMES / MARKER_NAMES header)")
    if "MARKER_NAMES" not in header:
        raise PuckappError(f"{p}: QTM header has no MARKER_NAMES line")
    included = header.get("DATA_INCLUDED", ["3D"])
    if included and included[0].upper() != "3D":
        raise PuckappError(f"{p}: DATA_INCLUDED is {included[0][:20]!r}; only 3D marker exports are supported")
    freq = header.get("FREQUENCY")
    rate = check_rate(freq[0] if freq else None, p, "FREQUENCY")
    labels = check_labels(header["MARKER_NAMES"], p)
    n_markers = len(labels)
    declared_markers = _int_key(header, "NO_OF_MARKERS", p, MAX_MARKERS)
    if declared_markers is not None and declared_markers != n_markers:
        raise PuckappError(f"{p}: NO_OF_MARKERS is {declared_markers} but MARKER_NAMES lists {n_markers}")
    declared_frames = _int_key(header, "NO_OF_FRAMES", p, max_frames)

    # Optional column header row ("Frame  Time  a X  a Y  a Z ...").
    line = src.peekline()
    frame_col: int | None = None
    if line is not None and line.strip() and not _is_number(line.split("\t")[0]):
        src.readline()
        names = [c.strip() for c in line.split("\t")]
        while names and not names[-1]:
            names.pop()
        where = {name: j for j, name in enumerate(names)}
        columns = []
        for label in labels:
            for axis in "XYZ":
                name = f"{label} {axis}"
                if name not in where:
                    raise PuckappError(f"{p}: line {line_no + 1}: column header has no {name[:60]!r} column")
                columns.append(where[name])
        frame_col = where.get("Frame")
        n_cols = len(names)
        line_no += 1
    else:
        # No column header: 3 columns per marker, optionally preceded by Frame and Time.
        n_fields = len(line.rstrip("\r\n").split("\t")) if line is not None else 0
        lead = 2 if n_fields in (3 * n_markers + 2, 3 * n_markers + 3) else 0
        n_cols = 3 * n_markers + lead
        columns = list(range(lead, n_cols))
        frame_col = 0 if lead else None

    values = parse_numeric_block(src, "\t", n_cols, max_rows=max_frames, max_values=max_values,
                                 stop_at_title=False)
    notes = cut_note(src)
    extra = src.rest_is_blank()
    if extra is not None:
        raise PuckappError(f"{p}: line {extra}: data continues after a blank line")
    if len(values) == 0:
        raise PuckappError(f"{p}: no data rows" + (" (its only row has no line ending and was dropped)"
                                                   if notes else ""))
    if declared_frames is not None and declared_frames != len(values):
        if not (notes and declared_frames == len(values) + 1):
            raise PuckappError(f"{p}: NO_OF_FRAMES is {declared_frames} but the file holds {len(values)} data rows"
                               + (" (and a last row cut short)" if notes else ""))

    first_frame = 1
    if frame_col is not None:
        first_frame = check_frame_numbers(values[:, frame_col], p, line_no + 1)

    xyz = values[:, columns].reshape(len(values), n_markers, 3) * 1e-3
    gap = np.isnan(xyz).any(axis=2) | (xyz == 0.0).all(axis=2)
    xyz[gap] = np.nan
    return Capture(path=p, format=FORMAT, rate_hz=rate, first_frame=first_frame, labels=labels, xyz=xyz,
                   notes=notes)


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
