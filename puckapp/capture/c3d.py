"""C3D files through ezc3d: reader and writer.

Reading is in two steps, because ezc3d is native code that a damaged file can crash or hang:
1. c3d_layout checks the header and parameter section in Python (every offset and count against the
   file size) and gives the labels, units and rate; most damaged files stop here with a precise
   message;
2. ezc3d reads the point data in a child process (isolate) with a time limit; a reader that crashes
   or passes the limit becomes a one-line error for this file only.
A point is missing where ezc3d gives NaN or its residual is negative. first_frame is ezc3d's header
first_frame, which is 0-based (a Nexus CSV numbers the same frame 1).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile

import numpy as np

from puckapp.capture import isolate
from puckapp.capture.c3d_layout import C3D_KEY, C3DLayout, read_layout
from puckapp.capture.types import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_FRAMES,
    MAX_MARKERS,
    UNIT_SCALE,
    Capture,
    check_input_file,
    check_labels,
    check_rate,
)
from puckapp.errors import PuckappError

FORMAT = "c3d"
TIME_LIMIT_S = isolate.DEFAULT_TIME_LIMIT_S

__all__ = ["C3D_KEY", "FORMAT", "TIME_LIMIT_S", "read_c3d", "write_c3d"]


def read_c3d(
    path: str | os.PathLike[str],
    *,
    max_frames: int = DEFAULT_MAX_FRAMES,
    max_bytes: int = DEFAULT_MAX_BYTES,
    time_limit_s: float = TIME_LIMIT_S,
) -> Capture:
    """Read the 3D points of a C3D file (positions converted to metres)."""
    p, size = check_input_file(path, max_bytes)
    layout = read_layout(p, size, max_frames=max_frames)
    labels, units, rate = _point_info(layout, p)
    if layout.frames == 0 or layout.points == 0:
        raise PuckappError(f"{p}: C3D file holds no point frames")
    data = _read_points(p, time_limit_s)
    points = np.asarray(data["points"], dtype=np.float64)
    n_frames = points.shape[2] if points.ndim == 3 else 0
    n_points = points.shape[1] if points.ndim == 3 else 0
    if n_frames == 0:
        raise PuckappError(f"{p}: C3D file holds no point frames")
    if n_frames < layout.frames:
        raise PuckappError(f"{p}: truncated C3D file: header declares {layout.frames} frames, file holds {n_frames}")
    if n_frames > layout.frames:  # a cut file: ezc3d may give a last, partly read frame; keep the whole ones
        points = points[:, :, :layout.frames]
        n_frames = layout.frames
        residuals = data.get("residuals")
        if residuals is not None and np.ndim(residuals) == 3:
            data = {**data, "residuals": np.asarray(residuals)[:, :, :layout.frames]}
    if n_points != layout.points or points.shape[0] < 3:
        raise PuckappError(f"{p}: C3D reader returned {n_points} points, the header declares {layout.points}")
    labels = labels[:n_points]

    with np.errstate(invalid="ignore", over="ignore"):
        xyz = points[:3].transpose(2, 1, 0) * UNIT_SCALE[units]  # (frames, markers, 3)
        residuals = data.get("residuals")
        if residuals is not None and np.shape(residuals)[1:] == (n_points, n_frames):
            xyz[(np.asarray(residuals)[0] < 0).T] = np.nan
        xyz[~np.isfinite(xyz).all(axis=2)] = np.nan  # a point with a NaN or infinite coordinate is missing
    notes: tuple[str, ...] = ()
    if layout.declared_frames > layout.frames:
        notes = (f"the file is cut short: read the {layout.frames} whole frames of the {layout.declared_frames} "
                 f"it declares",)
    return Capture(
        path=p,
        format=FORMAT,
        rate_hz=rate,
        first_frame=int(data["first_frame"]),
        labels=tuple(labels),
        xyz=np.ascontiguousarray(xyz),
        notes=notes,
    )


def _point_info(layout: C3DLayout, p: str) -> tuple[list[str], str, float]:
    """Marker labels (POINT:LABELS, LABELS2, ...), unit and rate, checked before any data is read."""
    if "POINT" not in layout.params:
        raise PuckappError(f"{p}: C3D file has no POINT parameter group")
    if layout.points > MAX_MARKERS:
        raise PuckappError(f"{p}: {layout.points} markers; puckapp reads at most {MAX_MARKERS} markers per capture")
    point = layout.params["POINT"]
    labels: list[str] = []
    extra = sorted((k for k in point if k.startswith("LABELS") and k[6:].isdigit()), key=lambda k: int(k[6:]))
    for key in ["LABELS", *extra]:
        if key in point:
            labels.extend(point[key].strings())
    if len(labels) < layout.points:
        raise PuckappError(f"{p}: POINT:LABELS has {len(labels)} labels for {layout.points} points")
    check_labels(labels[:layout.points], p)
    unit_param = point.get("UNITS")
    units = unit_param.strings() if unit_param is not None else []
    if not units:
        raise PuckappError(f"{p}: POINT:UNITS is missing (expected 'mm' or 'm')")
    unit = units[0].strip()
    if unit not in UNIT_SCALE:
        raise PuckappError(f"{p}: POINT:UNITS {unit[:20]!r} is not supported (use mm or m)")
    rate = check_rate(layout.rate_hz, p, "POINT:RATE")
    return labels, unit, rate


@contextlib.contextmanager
def _reader_path(p: str):
    """A path ezc3d can open: the file's own when it is UTF-8 text, else a temporary symlink to it.

    A file name may hold any bytes (Linux); ezc3d's Python binding takes only text that is UTF-8."""
    path = os.path.abspath(p)
    try:
        path.encode("utf-8")
        yield path
        return
    except UnicodeEncodeError:
        pass
    folder = tempfile.mkdtemp(prefix="puckapp-c3d-")
    link = os.path.join(folder, "capture.c3d")
    try:
        os.symlink(path, link)
        yield link
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _read_points(p: str, time_limit_s: float) -> dict:
    """ezc3d's point data, read in the isolated worker; every failure is one line naming the file."""
    try:
        with _reader_path(p) as safe:
            data = isolate.call("read_c3d_points", safe, time_limit_s=time_limit_s)
    except OSError as exc:
        raise PuckappError(f"{p}: cannot read ({exc.strerror or exc})") from None
    except isolate.IsolatedFailure as exc:
        if exc.kind == "crashed":
            raise PuckappError(f"{p}: could not read C3D (the reader crashed); {exc.detail}") from None
        if exc.kind == "timeout":
            raise PuckappError(f"{p}: could not read C3D (took over {time_limit_s:g} s)") from None
        if exc.kind == "memory" or "bad_alloc" in exc.detail:
            raise PuckappError(f"{p}: could not read C3D (the reader ran out of memory)") from None
        raise PuckappError(f"{p}: cannot parse C3D file ({exc.detail})") from None
    if not isinstance(data, dict) or "points" not in data:
        raise PuckappError(f"{p}: could not read C3D (the reader gave no point data)")
    return data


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
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(folder):
        raise PuckappError(f"{p}: cannot write C3D (folder {folder} does not exist)")
    try:
        c3d.write(p)
    except Exception as exc:
        raise PuckappError(f"{p}: cannot write C3D ({_first_line(exc)})") from None
    if not os.path.isfile(p):
        raise PuckappError(f"{p}: cannot write C3D (ezc3d wrote nothing)")


def _first_line(exc: BaseException) -> str:
    """An exception as one short line: its type and the first line of its message."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:200]}" if text else type(exc).__name__
