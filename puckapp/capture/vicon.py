"""Vicon Nexus "Trajectories" CSV export: reader and writer.

Layout of the section (other sections such as "Devices" or "Model Outputs" may come before or after,
separated by blank lines; header lines may be padded with commas):

    Trajectories
    100
    ,,Subject:Marker1,,,Subject:Marker2,,,...
    Frame,Sub Frame,X,Y,Z,X,Y,Z,...
    ,,mm,mm,mm,mm,mm,mm,...
    1,0,44.16,-276.86,675.70,,,,...      <- empty cells are gaps

The section ends at a blank line, the next section title, or the end of the file.
"""

from __future__ import annotations

import os
import re

import numpy as np
import pandas as pd

from puckapp.capture.textio import (TextSource, check_frame_numbers, cut_note, parse_numeric_block,
                                    read_text_capture)
from puckapp.capture.types import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_FRAMES,
    MAX_MARKERS,
    UNIT_SCALE,
    Capture,
    check_labels,
    check_rate,
)
from puckapp.errors import PuckappError

FORMAT = "vicon-csv"
SECTION_TITLES = ("Trajectories", "Devices", "Model Outputs", "Segments", "Joints")

_SECTION = re.compile(rb"[ \t]*Trajectories[ \t]*(?:,[, \t]*)?\r?\n?$")


def read_vicon_csv(
    path: str | os.PathLike[str],
    *,
    max_frames: int = DEFAULT_MAX_FRAMES,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> Capture:
    """Read the Trajectories section of a Vicon Nexus CSV export (positions converted to metres)."""
    return read_text_capture(path, max_bytes, _read, max_frames)


def _cells(line: str | None) -> list[str]:
    return [c.strip() for c in line.split(",")] if line is not None else []


def _trim(cells: list[str]) -> list[str]:
    while cells and not cells[-1]:
        cells.pop()
    return cells


def _read(src: TextSource, p: str, max_frames: int, max_values: int) -> Capture:
    if not src.skip_to_line(lambda raw: _SECTION.match(raw) is not None, b"T"):
        raise PuckappError(f"{p}: no 'Trajectories' section (not a Vicon Nexus trajectories CSV export)")
    src.readline()
    section_line = src.line_no

    rate_line = src.readline()
    rate_cells = _cells(rate_line)
    rate = check_rate(rate_cells[0] if rate_cells else None, p, f"line {section_line + 1}, after 'Trajectories'")

    label_line = src.readline()
    header_line = src.readline()
    units_line = src.readline()
    if units_line is None:
        raise PuckappError(f"{p}: Trajectories section ends before its header rows (labels, columns, units)")

    header = _trim(_cells(header_line))
    if len(header) < 2 or header[0].lower() != "frame" or header[1].lower() != "sub frame":
        shown = ",".join(header[:5])[:60]
        raise PuckappError(
            f"{p}: line {section_line + 3}: expected the column header 'Frame,Sub Frame,X,Y,Z,...', got {shown!r}"
        )
    axes = header[2:]
    if len(axes) > 3 * MAX_MARKERS:
        raise PuckappError(f"{p}: line {section_line + 3}: {len(axes) // 3} markers; puckapp reads at most "
                           f"{MAX_MARKERS} markers per capture")
    if not axes or len(axes) % 3:
        raise PuckappError(f"{p}: line {section_line + 3}: {len(axes)} coordinate columns, not a multiple of 3")
    for j, name in enumerate(axes):
        if name.upper() != "XYZ"[j % 3]:
            raise PuckappError(
                f"{p}: line {section_line + 3}, column {j + 3}: expected {'XYZ'[j % 3]!r}, got {name[:40]!r}"
            )
    n_markers = len(axes) // 3
    n_cols = 2 + 3 * n_markers

    label_cells = _cells(label_line)
    label_cells += [""] * max(0, n_cols - len(label_cells))
    labels = [label_cells[2 + 3 * k] for k in range(n_markers)]
    stray = [c for j, c in enumerate(label_cells) if c and (j < 2 or (j - 2) % 3 or j >= n_cols)]
    if stray:
        raise PuckappError(f"{p}: line {section_line + 2}: label {stray[0][:40]!r} is not above an X column")
    check_labels(labels, p)

    unit_cells = _cells(units_line)
    unit_cells += [""] * max(0, n_cols - len(unit_cells))
    scale = np.empty(3 * n_markers)
    for j in range(3 * n_markers):
        unit = unit_cells[2 + j]
        if unit not in UNIT_SCALE:
            raise PuckappError(
                f"{p}: line {section_line + 4}, column {j + 3}: unit {unit[:20]!r} is not supported (use mm or m)"
            )
        scale[j] = UNIT_SCALE[unit]

    values = parse_numeric_block(src, ",", n_cols, max_rows=max_frames, max_values=max_values, stop_at_title=True)
    notes = cut_note(src)
    if len(values) == 0:
        extra = " (its only row has no line ending and was dropped)" if notes else ""
        raise PuckappError(f"{p}: Trajectories section has no data rows{extra}")
    first_frame = check_frame_numbers(values[:, 0], p, section_line + 5)
    xyz = (values[:, 2:n_cols] * scale).reshape(len(values), n_markers, 3)
    xyz[np.isnan(xyz).any(axis=2)] = np.nan  # a marker with any empty coordinate is missing as a whole
    return Capture(path=p, format=FORMAT, rate_hz=rate, first_frame=first_frame, labels=tuple(labels), xyz=xyz,
                   notes=notes)


def write_vicon_csv(capture: Capture, path: str | os.PathLike[str], units: str = "mm") -> None:
    """Write a Nexus-style Trajectories CSV (header padded like Nexus, gaps as empty cells)."""
    p = os.fspath(path)
    if units not in UNIT_SCALE:
        raise PuckappError(f"{p}: unit {units!r} is not supported for Vicon CSV (use mm or m)")
    for label in capture.labels:
        if any(ch in label for ch in ",\r\n"):
            raise PuckappError(f"{p}: marker label {label!r} cannot be written to a CSV (comma or newline)")
    m = capture.n_markers
    width = 2 + 3 * m
    pad = "," * (width - 1)
    label_row = ",," + ",".join(f"{label},," for label in capture.labels)
    head = [
        "Trajectories" + pad,
        f"{capture.rate_hz:.10g}" + pad,
        label_row[:-2] if m else ",",
        "Frame,Sub Frame" + ",X,Y,Z" * m,
        ",," + ",".join([units] * (3 * m)),
    ]
    coords = capture.xyz.reshape(capture.n_frames, 3 * m) / UNIT_SCALE[units]
    table = pd.DataFrame(coords)
    table.insert(0, "sub", np.zeros(capture.n_frames, dtype=np.int64))
    table.insert(0, "frame", capture.frames)
    try:
        with open(p, "w", newline="", encoding="utf-8") as f:
            f.write("\n".join(head) + "\n")
            table.to_csv(f, header=False, index=False, na_rep="", float_format="%.10g", lineterminator="\n")
            f.write("\n")
    except OSError as exc:
        raise PuckappError(f"{p}: cannot write ({exc.strerror or exc})") from None
