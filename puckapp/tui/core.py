"""The TUI's link to the core: one open Store guarded by a lock, plus fresh Stores for long jobs.

Threading: the Store does not serialise access, so every short call (lists, add/edit/delete, a shot
lookup) goes through `Core.run`, which holds `Core.lock` around one call on the shared Store. Long
jobs (an import, the watch loop, writing a PDF) open their own Store with `Core.fresh()` (a second
SQLite connection; WAL lets the UI keep reading while they write), so they never block the UI's
short calls. No textual import here: this module is plain Python, called from worker threads.
"""

from __future__ import annotations

import math
import re
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

from puckapp.store import Store, open_store

T = TypeVar("T")


class Core:
    """The data directory, its shared Store and the lock that serialises use of that Store."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self.data_dir: Path = store.data_dir
        self.target = store.target  # the data directory, or the PostgreSQL URI (no password)
        self.where = str(store.data_dir) if store.url is None else store.where.removeprefix("database ")
        self.lock = threading.Lock()

    def health(self) -> str | None:
        """None if the store answers now, else why not (a PostgreSQL server stopped or unreachable)."""
        from puckapp.store.db import store_health

        with self.lock:
            return store_health(self.store)

    @classmethod
    def open(cls, data_dir: str | Path, *, create_parents: bool = False) -> "Core":
        """Open (creating if needed) the store in data_dir; PuckappError if it cannot be used."""
        return cls(open_store(data_dir, create=True, create_parents=create_parents))

    def run(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """fn(store, *args, **kwargs) on the shared Store, one caller at a time."""
        with self.lock:
            return fn(self.store, *args, **kwargs)

    @contextmanager
    def fresh(self) -> Iterator[Store]:
        """A Store of its own for a long job (import, watch, report), closed afterwards."""
        store = open_store(self.target, create=True)
        try:
            yield store
        finally:
            store.close()

    def close(self) -> None:
        with self.lock:
            self.store.close()


# ------------------------------------------------------------------ display helpers (pure, no I/O)

def fmt(value: Any, spec: str = ".1f", missing: str = "–") -> str:
    """A number formatted for a table cell; None / NaN become a dash."""
    if value is None:
        return missing
    try:
        x = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(x):
        return missing
    return format(int(round(x)), spec) if spec.endswith("d") else format(x, spec)


def _finite(v: Any) -> float | None:
    """A stored value as a finite float, or None (damaged: text, a bool, NaN, inf, a 400-digit integer)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        x = float(v)
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


def impact_cm(shot: Any) -> tuple[float, float] | None:
    """(x, z) of a shot's predicted impact relative to the target centre in cm, or None."""
    p = getattr(shot, "prediction", None)  # a store.records.Prediction (any stored version, in cm) or a dict
    if p is None:
        return None
    xz = getattr(p, "xz_cm", None)
    if xz is not None:
        x, z = _finite(xz[0]), _finite(xz[1])
        return (x, z) if x is not None and z is not None else None
    if not hasattr(p, "get"):
        return None
    x, z = _finite(p.get("x_cm")), _finite(p.get("z_cm"))
    if x is not None and z is not None:
        return x, z
    x, z = _finite(p.get("x_m")), _finite(p.get("z_m"))
    if x is not None and z is not None and abs(x) < 1e300 and abs(z) < 1e300:
        return 100.0 * x, 100.0 * z
    return None


def radial_cm(shot: Any) -> float | None:
    p = getattr(shot, "prediction", None)   # a record (attributes) or a plain dict
    r = _finite(getattr(p, "radial_cm") if hasattr(p, "radial_cm") else p.get("radial_cm")
                if hasattr(p, "get") else None)
    if r is not None:
        return r
    xz = impact_cm(shot)
    if xz is None:
        return None
    r = math.hypot(*xz)
    return r if math.isfinite(r) else None


def shot_flight(shot: Any, rho: float | None = None):
    """The shot's launch state flown to its target plane with its stored model options (a Flight
    with trajectory), or None if the shot has no usable launch state. Runs the physics: call it
    in a worker."""
    from puckapp.physics import LaunchState, ModelParams, Stop, launch_from_angles, simulate

    launch = getattr(shot, "launch", None) or {}
    state = launch.get("state")
    try:
        if state:
            ls = LaunchState(**{k: tuple(map(float, v)) for k, v in state.items()})
        elif launch.get("speed_mps"):
            ls = launch_from_angles(float(launch["speed_mps"]), float(launch.get("elevation_deg", 0.0)),
                                    float(launch.get("azimuth_deg", 0.0)), float(launch.get("aoa_deg", 0.0)),
                                    float(launch.get("spin_rps", 0.0)),
                                    tuple(launch.get("position_m") or (0.0, 0.0, 0.0127)))
        else:
            return None
    except (TypeError, ValueError):
        return None
    opts = getattr(shot, "model_options", None) or {}
    try:
        from puckapp.store.importer import ModelOptions

        params = ModelOptions.from_json(opts).params(rho or opts.get("rho"))
    except ImportError:  # pragma: no cover - importer missing
        params = ModelParams(**({"rho": rho} if rho else {}))
    centre = (getattr(shot, "prediction", None) or {}).get("target_centre_m")
    stop = Stop(plane_y=float(centre[1])) if centre else Stop()
    return simulate(ls, params, stop, trajectory=True, sample_dt=0.004)


_TAIL = re.compile(r"(\d+)?(\.[A-Za-z0-9]{1,5})?$")


def middle_truncate(name: str, width: int) -> str:
    """`name` in at most `width` cells, cut in the middle so the end (take number and extension,
    e.g. "…near_07.c3d") stays readable: the part that tells files apart."""
    if width <= 0:
        return ""
    if len(name) <= width:
        return name
    if width == 1:
        return "…"
    m = _TAIL.search(name)
    tail = m.group(0) if m else ""
    keep_end = max(len(tail) + 1, (width - 1) // 2)
    keep_end = min(keep_end, width - 1)
    keep_start = width - 1 - keep_end
    return name[:keep_start] + "…" + name[len(name) - keep_end:]


def end_truncate(text: str, width: int) -> str:
    """`text` in at most `width` cells, cut at the end with an ellipsis."""
    if width <= 0:
        return ""
    return text if len(text) <= width else text[: max(width - 1, 0)] + "…"
