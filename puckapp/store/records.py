"""Typed, versioned records of a shot's stored results: launch, prediction (with its uncertainty), measurement.

Each record is a frozen dataclass with a `version`, `to_json()` (the current layout, version
RECORD_VERSION) and `from_json(d)`, which reads every layout puckapp has stored:

- version 0 (the first store, schema 1): prediction {x_m, z_m, radial, time, hit_ice} in metres and
  seconds, measured {x_m, z_m};
- version 1 (import and launch extraction): prediction {x_cm, z_cm, radial_cm, time_s, hit_ice,
  stopped_by, plane_y_m, position_m, target_centre_m}; measured {x_cm, z_cm, y_m, time_s,
  error_x_cm, error_z_cm}; launch {speed_mps, spin_rps, aoa_deg, ..., state {position, velocity,
  orientation, omega}}. A model re-run stored only x_cm, z_cm, radial_cm, time_s, hit_ice and
  target_centre_m;
- version 2 (calibration): the prediction's 1 sigma ellipse, sigma_x_cm, sigma_z_cm, corr (None
  when not computed); the launch's marker_noise_mm;
- version 3 (these records): the same keys plus "version": 3.

A stored JSON without "version" is told by its keys. Keys a record does not know are kept in
`extra` and written back, so reading and writing a record loses nothing.

Callers read attributes (`shot.prediction.x_cm`); a record also reads as the mapping it was stored
as (`shot.prediction["x_cm"]`), for code not yet moved to the attributes.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

RECORD_VERSION = 3


def _num(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v) if math.isfinite(v) else None


def _vec(v: Any, n: int = 3) -> tuple[float, ...] | None:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        return None
    out = tuple(_num(c) for c in v)
    return None if any(c is None for c in out) else out  # type: ignore[return-value]


def _json_value(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


class _Record(Mapping):
    """Shared behaviour: the raw stored mapping as a read-only Mapping view, to_json, and equality."""

    _KNOWN: ClassVar[tuple[str, ...]] = ()

    # Mapping view of what was stored (not of the normalised record): old code keeps working.
    def __getitem__(self, key: str) -> Any:
        return self.raw[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.raw)

    def __len__(self) -> int:
        return len(self.raw)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, _Record):
            return type(self) is type(other) and self.to_json() == other.to_json()
        if isinstance(other, Mapping):
            return dict(self.raw) == dict(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __bool__(self) -> bool:
        return True

    def to_json(self) -> dict[str, Any]:
        """The current layout (version RECORD_VERSION), unknown stored keys included."""
        out: dict[str, Any] = {"version": RECORD_VERSION}
        out.update(self.extra)
        for f in fields(self):  # type: ignore[arg-type]
            if f.name in ("version", "_raw", "extra"):
                continue
            out[f.name] = _json_value(getattr(self, f.name))
        return out

    @property
    def raw(self) -> Mapping[str, Any]:
        """What was stored (read from the store), else the record's JSON (a record made in code)."""
        return self._raw or self.to_json()  # type: ignore[attr-defined]


def _stored_version(d: Mapping[str, Any], newer_keys: tuple[str, ...], old_keys: tuple[str, ...] = ()) -> int:
    v = d.get("version")
    if isinstance(v, int) and not isinstance(v, bool):
        if v > RECORD_VERSION:
            from puckapp.errors import PuckappError
            raise PuckappError(f"stored record version {v} is newer than this puckapp reads ({RECORD_VERSION}); "
                               "upgrade puckapp")
        return v
    if old_keys and any(k in d for k in old_keys) and "x_cm" not in d:
        return 0
    return 2 if any(k in d for k in newer_keys) else 1


@dataclass(frozen=True, eq=False)
class Uncertainty(_Record):
    """The predicted impact's 1 sigma ellipse (cm) and the correlation of x and z."""

    sigma_x_cm: float
    sigma_z_cm: float
    corr: float
    version: int = RECORD_VERSION
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)
    _raw: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Uncertainty | None":
        sx, sz, c = _num(d.get("sigma_x_cm")), _num(d.get("sigma_z_cm")), _num(d.get("corr"))
        if sx is None or sz is None:
            return None
        return cls(sx, sz, c if c is not None else 0.0, _raw=dict(d))


@dataclass(frozen=True, eq=False)
class Prediction(_Record):
    """Where the model says the puck crossed the target plane (cm from the target centre, + right / up)."""

    x_cm: float | None
    z_cm: float | None
    radial_cm: float | None = None
    time_s: float | None = None
    hit_ice: bool = False
    stopped_by: str | None = None  # "plane" | "ice" | "time"
    plane_y_m: float | None = None
    position_m: tuple[float, float, float] | None = None
    target_centre_m: tuple[float, float, float] | None = None
    sigma_x_cm: float | None = None
    sigma_z_cm: float | None = None
    corr: float | None = None
    version: int = RECORD_VERSION
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)
    _raw: Mapping[str, Any] = field(default_factory=dict, repr=False)

    KEYS: ClassVar[tuple[str, ...]] = ("x_cm", "z_cm", "radial_cm", "time_s", "hit_ice", "stopped_by", "plane_y_m",
                                       "position_m", "target_centre_m", "sigma_x_cm", "sigma_z_cm", "corr")

    @property
    def uncertainty(self) -> Uncertainty | None:
        """The 1 sigma ellipse, None when the shot has none."""
        if self.sigma_x_cm is None or self.sigma_z_cm is None:
            return None
        return Uncertainty(self.sigma_x_cm, self.sigma_z_cm, self.corr if self.corr is not None else 0.0)

    @property
    def xz_cm(self) -> tuple[float, float] | None:
        """(x, z) in cm, or None if either is unknown."""
        return None if self.x_cm is None or self.z_cm is None else (self.x_cm, self.z_cm)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Prediction":
        version = _stored_version(d, ("sigma_x_cm", "sigma_z_cm", "corr"), ("x_m", "z_m"))
        if version == 0:
            x, z, r, t = (_num(d.get(k)) for k in ("x_m", "z_m", "radial", "time"))
            known = ("x_m", "z_m", "radial", "time", "hit_ice")
            return cls(x_cm=None if x is None else 100.0 * x, z_cm=None if z is None else 100.0 * z,
                       radial_cm=None if r is None else 100.0 * r, time_s=t, hit_ice=bool(d.get("hit_ice", False)),
                       version=0, extra={k: v for k, v in d.items() if k not in known}, _raw=dict(d))
        stopped = d.get("stopped_by")
        return cls(x_cm=_num(d.get("x_cm")), z_cm=_num(d.get("z_cm")), radial_cm=_num(d.get("radial_cm")),
                   time_s=_num(d.get("time_s")), hit_ice=bool(d.get("hit_ice", False)),
                   stopped_by=str(stopped) if stopped is not None else None, plane_y_m=_num(d.get("plane_y_m")),
                   position_m=_vec(d.get("position_m")), target_centre_m=_vec(d.get("target_centre_m")),
                   sigma_x_cm=_num(d.get("sigma_x_cm")), sigma_z_cm=_num(d.get("sigma_z_cm")),
                   corr=_num(d.get("corr")), version=version,
                   extra={k: v for k, v in d.items() if k not in cls.KEYS and k != "version"}, _raw=dict(d))


@dataclass(frozen=True, eq=False)
class Measurement(_Record):
    """Where the capture saw the puck at the evaluation plane (cm from the target centre) and the model's
    error there, E - M (cm)."""

    x_cm: float | None
    z_cm: float | None
    y_m: float | None = None
    time_s: float | None = None
    error_x_cm: float | None = None
    error_z_cm: float | None = None
    version: int = RECORD_VERSION
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)
    _raw: Mapping[str, Any] = field(default_factory=dict, repr=False)

    KEYS: ClassVar[tuple[str, ...]] = ("x_cm", "z_cm", "y_m", "time_s", "error_x_cm", "error_z_cm")

    @property
    def error_xz_cm(self) -> tuple[float, float] | None:
        return None if self.error_x_cm is None or self.error_z_cm is None else (self.error_x_cm, self.error_z_cm)

    def with_error(self, error_x_cm: float, error_z_cm: float) -> "Measurement":
        """A copy with a new model error (a model re-run)."""
        d = {**self.to_json(), "error_x_cm": float(error_x_cm), "error_z_cm": float(error_z_cm)}
        return Measurement.from_json(d)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Measurement":
        version = _stored_version(d, (), ("x_m", "z_m"))
        if version == 0:
            x, z = _num(d.get("x_m")), _num(d.get("z_m"))
            return cls(None if x is None else 100.0 * x, None if z is None else 100.0 * z, version=0,
                       extra={k: v for k, v in d.items() if k not in ("x_m", "z_m")}, _raw=dict(d))
        return cls(**{k: _num(d.get(k)) for k in cls.KEYS}, version=version,
                   extra={k: v for k, v in d.items() if k not in cls.KEYS and k != "version"}, _raw=dict(d))


@dataclass(frozen=True, eq=False)
class LaunchRecord(_Record):
    """The launch the capture gave: summary numbers for people and the rigid-body state the model flies."""

    speed_mps: float | None = None
    spin_rps: float | None = None
    aoa_deg: float | None = None
    elevation_deg: float | None = None
    azimuth_deg: float | None = None
    advance_ratio: float | None = None
    position_m: tuple[float, float, float] | None = None
    velocity_mps: tuple[float, float, float] | None = None
    epoch_s: float | None = None
    release_time_s: float | None = None
    speed_change_mps: float | None = None
    wobble_deg: float | None = None
    fit_rms_mm: float | None = None
    marker_noise_mm: float | None = None
    # The state the model flies: {position, velocity, orientation (x, y, z, w), omega} (SI).
    state: Mapping[str, tuple[float, ...]] | None = None
    version: int = RECORD_VERSION
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)
    _raw: Mapping[str, Any] = field(default_factory=dict, repr=False)

    NUMBERS: ClassVar[tuple[str, ...]] = ("speed_mps", "spin_rps", "aoa_deg", "elevation_deg", "azimuth_deg",
                                          "advance_ratio", "epoch_s", "release_time_s", "speed_change_mps",
                                          "wobble_deg", "fit_rms_mm", "marker_noise_mm")

    def launch_state(self):
        """The physics LaunchState to fly, or None when the shot has none (or it is not readable)."""
        if not self.state:
            return None
        from puckapp.errors import PuckappError
        from puckapp.physics.model import LaunchState

        try:
            return LaunchState(**{k: tuple(v) for k, v in self.state.items()})
        except (TypeError, PuckappError):
            return None

    def to_json(self) -> dict[str, Any]:
        out = super().to_json()
        out["state"] = {k: list(v) for k, v in self.state.items()} if self.state else None
        if out["state"] is None:
            del out["state"]
        return out

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "LaunchRecord":
        version = _stored_version(d, ("marker_noise_mm",))
        st = d.get("state")
        state = None
        if isinstance(st, Mapping):
            parts = {k: _vec(st.get(k), 4 if k == "orientation" else 3)
                     for k in ("position", "velocity", "orientation", "omega")}
            state = parts if all(v is not None for v in parts.values()) else None
        known = (*cls.NUMBERS, "position_m", "velocity_mps", "state", "version")
        return cls(**{k: _num(d.get(k)) for k in cls.NUMBERS}, position_m=_vec(d.get("position_m")),
                   velocity_mps=_vec(d.get("velocity_mps")), state=state, version=version,
                   extra={k: v for k, v in d.items() if k not in known}, _raw=dict(d))


def prediction_or_none(d: Mapping[str, Any] | None) -> Prediction | None:
    return None if d is None else d if isinstance(d, Prediction) else Prediction.from_json(d)


def measurement_or_none(d: Mapping[str, Any] | None) -> Measurement | None:
    return None if d is None else d if isinstance(d, Measurement) else Measurement.from_json(d)


def launch_record(d: Mapping[str, Any] | None) -> LaunchRecord:
    return d if isinstance(d, LaunchRecord) else LaunchRecord.from_json(d or {})


def is_record(value: Any) -> bool:
    """True for a stored record (LaunchRecord, Prediction, Measurement, Uncertainty)."""
    return isinstance(value, _Record)


def stored(value: Any) -> Any:
    """A record as the JSON it is stored as (its to_json); anything else unchanged."""
    return value.to_json() if isinstance(value, _Record) else value


__all__ = ["RECORD_VERSION", "Uncertainty", "Prediction", "Measurement", "LaunchRecord", "prediction_or_none",
           "measurement_or_none", "launch_record", "is_record", "stored"]
