"""Capture file entry points: format detection from content, read_capture and write_capture."""

from __future__ import annotations

import os
from collections.abc import Callable

from puckapp.capture.c3d import C3D_KEY, read_c3d, write_c3d
from puckapp.capture.qtm import HEADER_KEYS, read_qtm_tsv, write_qtm_tsv
from puckapp.capture.types import (DEFAULT_MAX_BYTES, DEFAULT_MAX_FRAMES, DEFAULT_VOLUME_M, FORMATS, Capture,
                                   check_input_file, mask_outside)
from puckapp.capture.vicon import SECTION_TITLES, read_vicon_csv, write_vicon_csv
from puckapp.errors import PuckappError

_READERS: dict[str, Callable[..., Capture]] = {
    "vicon-csv": read_vicon_csv,
    "c3d": read_c3d,
    "qtm-tsv": read_qtm_tsv,
}
_EXTENSIONS = {".csv": "vicon-csv", ".c3d": "c3d", ".tsv": "qtm-tsv"}
_SNIFF_BYTES = 1 << 16


def detect_format(path: str | os.PathLike[str]) -> str:
    """Tell "vicon-csv", "c3d" or "qtm-tsv" from the file's first bytes.

    C3D: byte 2 of the header is 0x50. Vicon: the first non-blank line is a Nexus section title
    ("Trajectories", "Devices", ...) or a "Trajectories" line appears early. QTM: the first line is a
    QTM header key (NO_OF_FRAMES, MARKER_NAMES, ...). Only when the content says nothing does the
    extension decide, so that reader can report what is wrong with the file.
    """
    p, _ = check_input_file(path, max_bytes=1 << 62)
    try:
        with open(p, "rb") as f:
            head = f.read(_SNIFF_BYTES)
    except OSError as exc:
        raise PuckappError(f"{p}: cannot read ({exc.strerror or exc})") from None
    if len(head) >= 2 and head[1] == C3D_KEY:
        return "c3d"
    if head[:2] in (b"\xff\xfe", b"\xfe\xff"):  # UTF-16 with a byte-order mark (Excel's "Unicode text")
        text = head[:len(head) // 2 * 2].decode("utf-16", errors="replace")
    else:
        text = head.removeprefix(b"\xef\xbb\xbf").decode("latin-1")
    lines = text.splitlines()
    if len(head) == _SNIFF_BYTES and lines:
        lines = lines[:-1]  # the last line may be cut
    for line in lines:
        if not line.strip(" \t,;"):
            continue
        first_csv = line.split(",")[0].strip()
        first_tsv = line.split("\t")[0].strip()
        if first_csv in SECTION_TITLES:
            return "vicon-csv"
        if first_tsv in HEADER_KEYS:
            return "qtm-tsv"
        break
    if any(line.split(",")[0].strip() == "Trajectories" for line in lines):
        return "vicon-csv"
    ext = os.path.splitext(p)[1].lower()
    if ext in _EXTENSIONS:
        return _EXTENSIONS[ext]
    raise PuckappError(
        f"{p}: cannot tell the capture format from the content (expected a Vicon Trajectories CSV, "
        f"a C3D or a QTM 3D TSV); pass --format"
    )


def read_capture(
    path: str | os.PathLike[str],
    fmt: str = "auto",
    *,
    max_frames: int = DEFAULT_MAX_FRAMES,
    max_bytes: int = DEFAULT_MAX_BYTES,
    volume_m: float | None = DEFAULT_VOLUME_M,
) -> Capture:
    """Read a capture file; fmt "auto" detects the format from the content, otherwise it is forced.

    Marker positions beyond +-volume_m (any axis) are set missing, with a note (None keeps them).
    """
    p = os.fspath(path)
    if fmt == "auto":
        fmt = detect_format(p)
    reader = _READERS.get(fmt)
    if reader is None:
        raise PuckappError(f"{p}: unknown capture format {str(fmt)[:40]!r} (choose auto, {', '.join(FORMATS)})")
    capture = reader(p, max_frames=max_frames, max_bytes=max_bytes)
    return capture if volume_m is None else mask_outside(capture, volume_m)


def write_capture(capture: Capture, path: str | os.PathLike[str], fmt: str, *, units: str = "mm") -> None:
    """Write a capture as "vicon-csv" or "c3d" (units "mm" or "m") or "qtm-tsv" (always mm)."""
    p = os.fspath(path)
    if fmt == "vicon-csv":
        write_vicon_csv(capture, p, units=units)
    elif fmt == "c3d":
        write_c3d(capture, p, units=units)
    elif fmt == "qtm-tsv":
        if units != "mm":
            raise PuckappError(f"{p}: QTM TSV files are always in mm, not {units!r}")
        write_qtm_tsv(capture, p)
    else:
        raise PuckappError(f"{p}: unknown capture format {fmt!r} (choose {', '.join(FORMATS)})")
