"""Capture file entry points: format detection from content, read_capture and write_capture."""

from __future__ import annotations

import os

from puckapp.capture import formats as registry
from puckapp.capture.types import (DEFAULT_MAX_BYTES, DEFAULT_MAX_FRAMES, DEFAULT_VOLUME_M, Capture,
                                   check_input_file, mask_outside)
from puckapp.errors import PuckappError


def detect_format(path: str | os.PathLike[str]) -> str:
    """Tell the format ("vicon-csv", "c3d", "qtm-tsv", ...) from the file's first bytes.

    Each registered format sniffs the head (capture.formats): C3D: byte 2 of the header is 0x50.
    Vicon: the first non-blank line is a Nexus section title ("Trajectories", "Devices", ...) or a
    "Trajectories" line appears early. QTM: the first line is a QTM header key (NO_OF_FRAMES,
    MARKER_NAMES, ...). Only when the content says nothing does the extension decide, so that
    reader can report what is wrong with the file.
    """
    p, _ = check_input_file(path, max_bytes=1 << 62)
    try:
        with open(p, "rb") as f:
            head = f.read(registry.SNIFF_BYTES)
    except OSError as exc:
        raise PuckappError(f"{p}: cannot read ({exc.strerror or exc})") from None
    found = registry.sniff(registry.read_head(str(p), head)) or registry.by_suffix(p)
    if found is not None:
        return found.name
    kinds = ", ".join(f.label for f in registry.formats())
    raise PuckappError(
        f"{p}: cannot tell the capture format from the content (expected one of: {kinds}); pass --format"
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
    capture = registry.get(fmt, p).read(p, max_frames=max_frames, max_bytes=max_bytes)
    return capture if volume_m is None else mask_outside(capture, volume_m)


def write_capture(capture: Capture, path: str | os.PathLike[str], fmt: str, *, units: str = "mm") -> None:
    """Write a capture in a registered format: "vicon-csv" or "c3d" (units "mm" or "m") or "qtm-tsv" (always mm)."""
    p = os.fspath(path)
    if fmt not in registry.names():
        raise PuckappError(f"{p}: unknown capture format {fmt!r} (choose {', '.join(registry.names())})")
    registry.get(fmt, p).write(capture, p, units=units)
