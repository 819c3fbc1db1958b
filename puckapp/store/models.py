"""Value types the store returns (frozen dataclasses) and the validation of their fields."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from datetime import date as _date
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store.records import (LaunchRecord, Measurement, Prediction, launch_record, measurement_or_none,
                                   prediction_or_none, stored)

HANDS: tuple[str, ...] = ("L", "R")
SHOT_TYPES: tuple[str, ...] = ("wrist", "slap")
STATUSES: tuple[str, ...] = ("ok", "excluded", "error")
DEFAULT_TARGET_DIAMETER_M = 0.327  # thesis: 32.7 cm foam pad
DEFAULT_TARGET_HEIGHT_M = 0.76  # thesis: centre 76 cm above the ice
# Plausible measurement ranges (same as puckapp.physics.air); outside them the unit is probably wrong.
TEMPERATURE_RANGE_C = (-40.0, 60.0)
HUMIDITY_RANGE_PCT = (0.0, 100.0)
PRESSURE_RANGE_PA = (50_000.0, 120_000.0)

_DATE_RE = re.compile(r"^\d{4}-\d{2}-\d{2}$")


@dataclass(frozen=True)
class Player:
    """A shooter; `hand` is 'L' or 'R' (the shooting side), `n_shots` the stored shots of this player."""

    id: int
    name: str
    hand: str
    notes: str = ""
    created_at: str = ""
    n_shots: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "name": self.name, "hand": self.hand, "notes": self.notes,
                "created_at": self.created_at, "n_shots": self.n_shots}


@dataclass(frozen=True)
class TargetSpec:
    """A target to create: name and offset c = (dx, dy, dz) in m from the reference marker to its centre."""

    name: str
    offset: tuple[float, float, float]
    diameter_m: float = DEFAULT_TARGET_DIAMETER_M
    height_m: float = DEFAULT_TARGET_HEIGHT_M


@dataclass(frozen=True)
class Target:
    """A stored target of one session (thesis Appendix C: target centre = reference marker + offset)."""

    id: int
    session_id: int
    name: str
    offset: tuple[float, float, float]
    diameter_m: float = DEFAULT_TARGET_DIAMETER_M
    height_m: float = DEFAULT_TARGET_HEIGHT_M

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "session_id": self.session_id, "name": self.name,
                "offset_m": list(self.offset), "diameter_m": self.diameter_m, "height_m": self.height_m}


@dataclass(frozen=True)
class Session:
    """One day of testing: conditions (SI units, density in kg/m^3), reference marker and targets."""

    id: int
    date: str
    facility: str = ""
    temperature_c: float | None = None
    humidity_pct: float | None = None
    pressure_pa: float | None = None
    air_density: float | None = None
    reference_marker: str | None = None
    notes: str = ""
    created_at: str = ""
    targets: tuple[Target, ...] = ()
    n_shots: int = 0
    # The model profile the session's imports, watch mode and re-runs use (None: the default model).
    profile_id: int | None = None
    profile: str | None = None  # its name

    def target(self, name: str) -> Target:
        """The target called `name` (case-insensitive), or PuckappError naming the known ones."""
        for t in self.targets:
            if t.name.casefold() == name.strip().casefold():
                return t
        known = ", ".join(t.name for t in self.targets) or "none"
        raise PuckappError(f"session {self.id} has no target '{name}'; its targets: {known}")

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "date": self.date, "facility": self.facility,
                "temperature_c": self.temperature_c, "humidity_pct": self.humidity_pct,
                "pressure_pa": self.pressure_pa, "air_density": self.air_density,
                "reference_marker": self.reference_marker, "notes": self.notes,
                "created_at": self.created_at, "n_shots": self.n_shots,
                "targets": [t.to_dict() for t in self.targets],
                "profile": self.profile, "profile_id": self.profile_id}


@dataclass(frozen=True)
class Shot:
    """A stored shot: who, where, the copied capture and the latest analysis results (JSON-decoded).

    `capture_file` is relative to the data directory (use `capture_path_for`). The dict fields are
    decoded JSON; treat them as read-only.
    """

    id: int
    player_id: int
    player: str
    session_id: int
    target_id: int
    target: str
    shot_type: str
    capture_sha256: str
    capture_file: str
    original_name: str
    format: str
    # Typed records (puckapp.store.records), read from any stored version; a dict given here is read as one.
    launch: LaunchRecord = field(default_factory=LaunchRecord, hash=False)
    prediction: Prediction | None = field(default=None, hash=False)
    measured: Measurement | None = field(default=None, hash=False)
    status: str = "ok"
    exclusions: tuple[str, ...] = ()
    model_options: dict[str, Any] = field(default_factory=dict, hash=False)
    extra: dict[str, Any] = field(default_factory=dict, hash=False)
    created_at: str = ""
    updated_at: str = ""
    # The staff's own exclusion (issue 9), kept apart from the automatic `exclusions`: the reason
    # typed by staff, or None. A shot excluded by staff has status "excluded" whatever the analysis
    # said; including it again restores the automatic status. Reports count it "excluded by staff".
    manual_exclusion: str | None = None
    manual_excluded_at: str | None = None
    batch_id: int | None = None  # the import batch that stored it (undo of the last import)

    def __post_init__(self) -> None:
        object.__setattr__(self, "launch", launch_record(self.launch))
        object.__setattr__(self, "prediction", prediction_or_none(self.prediction))
        object.__setattr__(self, "measured", measurement_or_none(self.measured))

    @property
    def excluded_by_staff(self) -> bool:
        return self.manual_exclusion is not None

    @property
    def automatic_status(self) -> str:
        """What the analysis alone says: "excluded" with automatic reasons, else the stored status."""
        if self.exclusions:
            return "excluded"
        return "ok" if self.status == "excluded" and self.excluded_by_staff else self.status

    @property
    def reasons(self) -> tuple[str, ...]:
        """Every reason the shot is not counted, the staff's first ("excluded by staff: ...")."""
        staff = (f"excluded by staff: {self.manual_exclusion}",) if self.excluded_by_staff else ()
        return staff + tuple(self.exclusions)

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "player_id": self.player_id, "player": self.player,
                "session_id": self.session_id, "target_id": self.target_id, "target": self.target,
                "shot_type": self.shot_type, "capture_sha256": self.capture_sha256,
                "capture_file": self.capture_file, "original_name": self.original_name,
                "format": self.format, "launch": stored(self.launch), "prediction": stored(self.prediction),
                "measured": stored(self.measured), "status": self.status, "exclusions": list(self.exclusions),
                "model_options": self.model_options, "extra": self.extra,
                "created_at": self.created_at, "updated_at": self.updated_at,
                "manual_exclusion": self.manual_exclusion, "excluded_by_staff": self.excluded_by_staff,
                "manual_excluded_at": self.manual_excluded_at, "automatic_status": self.automatic_status,
                "batch_id": self.batch_id}


# ---------------------------------------------------------------- validation (shared by API and CLI)

MAX_NAME_CHARS = 1000
MAX_TEXT_CHARS = 10_000


def check_text(value: str | None, what: str = "notes", limit: int = MAX_TEXT_CHARS) -> str:
    """Free text (notes, facility): stripped, NFC, no control characters, at most `limit` characters."""
    import unicodedata

    from puckapp.display import first_unsafe, printable

    raw = value or ""
    if not isinstance(raw, str):
        raise PuckappError(f"{what} must be text, got {type(raw).__name__}")
    if any("\ud800" <= ch <= "\udfff" for ch in raw):  # argv bytes that were not UTF-8 (surrogateescape)
        shown = raw.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
        raise PuckappError(f"{what} '{printable(shown[:60])}' holds bytes that are not UTF-8 text; "
                           f"type it again in UTF-8")
    text = unicodedata.normalize("NFC", raw.strip())
    bad = first_unsafe(text)
    if bad is not None:
        raise PuckappError(f"{what} must not contain control characters (found {printable(bad)!r} in "
                           f"{printable(text[:60])!r})")
    if len(text) > limit:
        raise PuckappError(f"{what} must be at most {limit} characters, got {len(text)}")
    return text


def normalised_note(given: str | None, stored: str | None) -> str:
    """" (stored as 'Alex')" when puckapp changed what was typed (spaces trimmed, NFC), else ""."""
    if given is None or stored is None or given == stored:
        return ""
    return f" (stored as {stored!r})"


def check_name(value: str, what: str = "name") -> str:
    """A stripped, non-empty single-line name in NFC, without control characters."""
    if "\n" in (value or "").strip() or "\r" in (value or "").strip():
        raise PuckappError(f"{what} must be one line, got {value!r}")
    name = check_text(value, what, MAX_NAME_CHARS)
    if not name:
        raise PuckappError(f"{what} must not be empty")
    return name


def check_hand(value: str) -> str:
    """'L' or 'R' (case-insensitive input)."""
    hand = (value or "").strip().upper()
    if hand not in HANDS:
        raise PuckappError(f"hand must be L or R, got {value!r}")
    return hand


def check_shot_type(value: str) -> str:
    kind = (value or "").strip().lower()
    if kind not in SHOT_TYPES:
        raise PuckappError(f"shot type must be one of {', '.join(SHOT_TYPES)}, got {value!r}")
    return kind


def check_status(value: str) -> str:
    if value not in STATUSES:
        raise PuckappError(f"shot status must be one of {', '.join(STATUSES)}, got {value!r}")
    return value


def check_date(value: str) -> str:
    """An ISO calendar date YYYY-MM-DD that exists (2024-02-30 is refused)."""
    text = (value or "").strip()
    try:
        if not _DATE_RE.match(text):
            raise ValueError
        return _date.fromisoformat(text).isoformat()
    except ValueError:
        raise PuckappError(f"date must be an ISO date YYYY-MM-DD, got {value!r}") from None


def _finite(value: Any, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise PuckappError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise PuckappError(f"{what} must be finite, got {value!r}")
    return x


def _in_range(value: Any, what: str, lo: float, hi: float, unit: str, hint: str = "") -> float:
    x = _finite(value, what)
    if not lo <= x <= hi:
        raise PuckappError(f"{what} must be between {lo:g} and {hi:g} {unit}, got {x:g}{hint}")
    return x


def check_conditions(temperature_c: float | None, humidity_pct: float | None,
                     pressure_pa: float | None) -> tuple[float | None, float | None, float | None]:
    """All three air conditions or none; each within its plausible range (SI units)."""
    given = [v is not None for v in (temperature_c, humidity_pct, pressure_pa)]
    if not any(given):
        return None, None, None
    if not all(given):
        missing = [n for n, g in zip(("temperature", "humidity", "pressure"), given) if not g]
        raise PuckappError("give temperature, humidity and pressure together; missing: " + ", ".join(missing))
    if _finite(pressure_pa, "pressure") <= 0:
        raise PuckappError(f"pressure must be > 0 Pa, got {pressure_pa!r}")
    t = _in_range(temperature_c, "temperature", *TEMPERATURE_RANGE_C, "°C")
    rh = _in_range(humidity_pct, "humidity", *HUMIDITY_RANGE_PCT, "%")
    p = _in_range(pressure_pa, "pressure", *PRESSURE_RANGE_PA, "Pa", " (give pascals, e.g. 101325)")
    return t, rh, p


def check_density(value: float | None) -> float | None:
    if value is None:
        return None
    rho = _finite(value, "air density")
    if not 0.5 <= rho <= 2.0:
        raise PuckappError(f"air density must be between 0.5 and 2 kg/m³, got {rho:g}")
    return rho


def check_target_spec(spec: TargetSpec) -> TargetSpec:
    """A target spec with a valid name, finite offset (m) and positive diameter and height (m)."""
    name = check_name(spec.name, "target name")
    if len(spec.offset) != 3:
        raise PuckappError(f"target '{name}' offset must be (dx, dy, dz), got {spec.offset!r}")
    offset = tuple(_finite(v, f"target '{name}' offset") for v in spec.offset)
    dia = _finite(spec.diameter_m, "target diameter")
    height = _finite(spec.height_m, "target height")
    if dia <= 0 or height <= 0:
        raise PuckappError(f"target '{name}' diameter and height must be > 0 m")
    if math.hypot(*offset) > MAX_TARGET_OFFSET_M:
        raise PuckappError(f"target '{name}' offset {_g3(offset)} m is farther than {MAX_TARGET_OFFSET_M:g} m "
                           f"from the reference marker")
    if not MIN_TARGET_DIAMETER_M <= dia <= MAX_TARGET_DIAMETER_M:
        raise PuckappError(f"target '{name}' diameter {dia:g} m is outside {MIN_TARGET_DIAMETER_M:g}-"
                           f"{MAX_TARGET_DIAMETER_M:g} m")
    if height > MAX_TARGET_HEIGHT_M:
        raise PuckappError(f"target '{name}' height {height:g} m is outside 0-{MAX_TARGET_HEIGHT_M:g} m")
    return TargetSpec(name, offset, dia, height)  # type: ignore[arg-type]


MAX_TARGET_OFFSET_M = 100.0  # physical bounds of a target (issue 22): a rink is 61 m long
MIN_TARGET_DIAMETER_M = 0.01
MAX_TARGET_DIAMETER_M = 10.0
MAX_TARGET_HEIGHT_M = 5.0


def _g3(v) -> str:
    return ",".join(f"{x:.6g}" for x in v)


def parse_target(text: str, diameter_m: float = DEFAULT_TARGET_DIAMETER_M,
                 height_m: float = DEFAULT_TARGET_HEIGHT_M) -> TargetSpec:
    """Parse the CLI form NAME:DX,DY,DZ (metres) into a TargetSpec."""
    name, sep, rest = (text or "").partition(":")
    parts = rest.split(",")
    if not sep or not name.strip() or len(parts) != 3:
        raise PuckappError(f"target must look like NAME:DX,DY,DZ (metres), got {text!r}")
    try:
        offset = tuple(float(p) for p in parts)
    except ValueError:
        raise PuckappError(f"target must look like NAME:DX,DY,DZ (metres), got {text!r}") from None
    return check_target_spec(TargetSpec(name.strip(), offset, diameter_m, height_m))  # type: ignore[arg-type]
