"""C3D files through ezc3d: reader and writer.

Reads POINT:RATE, POINT:LABELS (+ LABELS2, LABELS3, ...), POINT:UNITS ("mm" or "m") and the point
data; a point is missing where ezc3d gives NaN or its residual is negative. first_frame is ezc3d's
header first_frame, which is 0-based (a Nexus CSV numbers the same frame 1).
"""

from __future__ import annotations

import os
import struct

import numpy as np

from puckapp.capture.types import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_FRAMES,
    UNIT_SCALE,
    Capture,
    check_input_file,
    check_labels,
    check_rate,
)
from puckapp.errors import PuckappError

FORMAT = "c3d"
C3D_KEY = 0x50  # second byte of every C3D header


def read_c3d(
    path: str | os.PathLike[str],
    *,
    max_frames: int = DEFAULT_MAX_FRAMES,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> Capture:
    """Read the 3D points of a C3D file (positions converted to metres)."""
    import ezc3d  # imported here: loading ezc3d takes ~60 ms and only C3D files need it

    p, _ = check_input_file(path, max_bytes)
    with open(p, "rb") as f:
        head = f.read(512)
        if len(head) < 512 or head[1] != C3D_KEY:
            raise PuckappError(f"{p}: not a C3D file (no C3D header: byte 2 is not 0x50)")
        f.seek(max(head[0] - 1, 0) * 512)
        param_head = f.read(4)
    declared = _declared_frames(head, param_head)
    try:
        c3d = ezc3d.c3d(p)
    except Exception as exc:  # ezc3d raises RuntimeError, OSError, IndexError, ... on bad files
        raise PuckappError(f"{p}: cannot parse C3D file ({type(exc).__name__}: {_first_line(exc)})") from None

    point = c3d["parameters"].get("POINT")
    if point is None:
        raise PuckappError(f"{p}: C3D file has no POINT parameter group")
    labels = _labels(point)
    header = c3d["header"]["points"]
    rate_param = point.get("RATE", {}).get("value")
    rate_value = float(rate_param[0]) if rate_param is not None and len(rate_param) else header["frame_rate"]
    rate = check_rate(rate_value, p, "POINT:RATE")
    units = _units(point, p)

    points = np.asarray(c3d["data"]["points"], dtype=np.float64)
    n_frames = points.shape[2] if points.ndim == 3 else 0
    # ezc3d silently returns the frames it could read from a cut file (and rewrites its header
    # to match), so compare with the frame range stored in the file's own header.
    if declared is None and "TRIAL" in c3d["parameters"]:
        declared = _trial_frames(c3d["parameters"]["TRIAL"])
    if n_frames == 0:
        raise PuckappError(f"{p}: C3D file holds no point frames")
    if declared is not None and n_frames < declared:
        raise PuckappError(f"{p}: truncated C3D file: header declares {declared} frames, file holds {n_frames}")
    if n_frames > max_frames:
        raise PuckappError(
            f"{p}: {n_frames} frames, more than {max_frames}; refusing to read a capture this long "
            f"(raise max_frames if it is really wanted)"
        )
    n_points = points.shape[1] if points.ndim == 3 else 0
    if len(labels) < n_points:
        raise PuckappError(f"{p}: POINT:LABELS has {len(labels)} labels for {n_points} points")
    labels = labels[:n_points]
    check_labels(labels, p)

    xyz = points[:3].transpose(2, 1, 0) * UNIT_SCALE[units]  # (frames, markers, 3)
    residuals = c3d["data"]["meta_points"].get("residuals")
    if residuals is not None and np.size(residuals):
        missing = (np.asarray(residuals)[0] < 0).T
        xyz[missing] = np.nan
    xyz[np.isnan(xyz).any(axis=2)] = np.nan  # a point with any NaN coordinate is missing as a whole
    return Capture(
        path=p,
        format=FORMAT,
        rate_hz=rate,
        first_frame=int(header["first_frame"]),
        labels=tuple(labels),
        xyz=np.ascontiguousarray(xyz),
    )


def _declared_frames(head: bytes, param_head: bytes) -> int | None:
    """Frame count from the raw C3D header (words 4-5), or None when the 16-bit field overflowed."""
    big_endian = len(param_head) == 4 and param_head[3] == 86  # processor type 86 = MIPS
    first, last = struct.unpack(">HH" if big_endian else "<HH", head[6:10])
    if last == 0xFFFF or last < first:
        return None
    return last - first + 1


def _trial_frames(trial: dict) -> int | None:
    """Frame count from TRIAL:ACTUAL_START_FIELD/END_FIELD (two 16-bit words each), if present."""
    try:
        start, end = (
            np.asarray(trial[k]["value"], dtype=np.int64) & 0xFFFF for k in ("ACTUAL_START_FIELD", "ACTUAL_END_FIELD")
        )
        first = int(start[0] + (start[1] << 16))
        last = int(end[0] + (end[1] << 16))
    except (KeyError, IndexError, TypeError, ValueError):
        return None
    return last - first + 1 if last >= first else None


def _first_line(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else "no details"


def _labels(point: dict) -> list[str]:
    labels: list[str] = []
    groups = ["LABELS"] + sorted(
        (k for k in point if k.startswith("LABELS") and k[6:].isdigit()), key=lambda k: int(k[6:])
    )
    for key in groups:
        if key in point:
            labels.extend(str(v).strip() for v in point[key]["value"])
    return labels


def _units(point: dict, p: str) -> str:
    value = point.get("UNITS", {}).get("value")
    if value is None or not len(value):
        raise PuckappError(f"{p}: POINT:UNITS is missing (expected 'mm' or 'm')")
    unit = str(value[0]).strip()
    if unit not in UNIT_SCALE:
        raise PuckappError(f"{p}: POINT:UNITS {unit!r} is not supported (use mm or m)")
    return unit


def write_c3d(capture: Capture, path: str | os.PathLike[str], units: str = "mm") -> None:
    """Write a float C3D of the capture's points; a missing point gets zeros and residual -1."""
    import ezc3d

    p = os.fspath(path)
    if units not in UNIT_SCALE:
        raise PuckappError(f"{p}: unit {units!r} is not supported for C3D (use mm or m)")
    n, m = capture.n_frames, capture.n_markers
    if n == 0:
        raise PuckappError(f"{p}: cannot write a C3D file with no frames")
    missing = np.isnan(capture.xyz).any(axis=2)  # (frames, markers)
    coords = np.where(missing[:, :, None], 0.0, capture.xyz / UNIT_SCALE[units])
    points = np.ones((4, m, n))
    points[:3] = coords.transpose(2, 1, 0)
    residuals = np.where(missing.T, -1.0, 0.0)[None, :, :]

    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [capture.rate_hz]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(capture.labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [units]
    c3d["header"]["points"]["first_frame"] = capture.first_frame
    c3d["data"]["points"] = points
    c3d["data"]["meta_points"]["residuals"] = residuals
    try:
        c3d.write(p)
    except Exception as exc:
        raise PuckappError(f"{p}: cannot write C3D ({_first_line(exc)})") from None
