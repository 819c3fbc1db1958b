"""The flight model's parameters, declared once: name, unit, bounds, default, fittable, label.

Everything that lists model parameters derives from `PARAMETERS` instead of restating them: model
profiles (store.profiles.PARAMETER_KEYS = PROFILE_KEYS), calibration (analysis.profile_fit: FIT_NAMES,
BOUNDS, LABELS, MAX_HALF_WIDTH), the import/rerun `ModelOptions`, the export's `model_*` columns,
the reports' Model line, the TUI's parameter lists and the FMU's parameters (fmu/PuckFlight.py:
`Param(p.unit, p.description, p.lo, p.hi, open=p.lo_open, hi_closed=not p.hi_open, boolean=p.is_bool)`
for p in `cosim_parameters()`).

Bounds are what the model accepts (a value outside is refused with the range in the message);
`fit_bounds` are the narrower range a calibration searches, `max_half_width` the widest 95 %
half-interval that still counts as identified.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from puckapp.errors import PuckappError
from puckapp.physics.model import DEFAULT_MAGNUS_K, DEFAULT_POSITION, DEFAULT_RHO
from puckapp.physics.puck import Puck

Value = float | bool

# Groups: what a parameter belongs to (a profile stores the "model" group's fitted coefficients).
MODEL, PUCK, AIR, LAUNCH, SOLVER = "model", "puck", "air", "launch", "solver"


@dataclass(frozen=True)
class ParamSpec:
    """One model parameter: its name (the ModelParams / CosimSetup field), unit, bounds and role."""

    name: str
    unit: str  # SI; "1" for a factor, "" for a switch
    label: str  # short, for tables and forms ("C_L scale")
    description: str  # one line, for --help, the FMU's modelDescription and docs
    default: Value
    group: str = MODEL
    lo: float | None = None  # None: unbounded
    hi: float | None = None
    lo_open: bool = False  # True: lo itself is refused (e.g. rho > 0)
    hi_open: bool = False
    fittable: bool = False  # calibration can fit it (`puckapp calibrate --fit <fit_name>`)
    fit_name: str | None = None
    fit_bounds: tuple[float, float] | None = None
    max_half_width: float | None = None
    profile: bool = False  # stored in a model profile
    symbol: str = ""  # how a summary names it ("C_L" in "C_L x 1.236")

    @property
    def is_bool(self) -> bool:
        return isinstance(self.default, bool)

    def contains(self, value: Any) -> bool:
        """True if value is of the parameter's kind and within its bounds."""
        if self.is_bool:
            return isinstance(value, bool)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return False
        return not (self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)))

    def range_text(self) -> str:
        """'a finite number >= 0', 'within (0, 5]', 'true or false', 'a finite number'."""
        if self.is_bool:
            return "true or false"
        if self.lo is not None and self.hi is not None:
            return f"within {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        if self.lo is not None:
            return f"a finite number {'>' if self.lo_open else '>='} {self.lo:g}"
        if self.hi is not None:
            return f"a finite number {'<' if self.hi_open else '<='} {self.hi:g}"
        return "a finite number"

    def check(self, value: Any, what: str = "") -> Value:
        """The value as the parameter's type; PuckappError naming it and its range otherwise."""
        if not self.contains(value):
            unit = f" {self.unit}" if self.unit not in ("", "1") else ""
            raise PuckappError(f"{what or self.name} must be {self.range_text()}{unit}, got {value!r}")
        return bool(value) if self.is_bool else float(value)


_PUCK = Puck()
_FACTOR = dict(unit="1", lo=0.0, profile=True)

PARAMETERS: dict[str, ParamSpec] = {p.name: p for p in (
    ParamSpec("cl_scale", label="C_L scale", description="lift coefficient factor", default=1.0, symbol="C_L",
              fittable=True, fit_name="cl", fit_bounds=(0.2, 3.0), max_half_width=0.5, **_FACTOR),
    ParamSpec("cd_scale", label="C_D scale", description="drag coefficient factor", default=1.0, symbol="C_D",
              fittable=True, fit_name="cd", fit_bounds=(0.2, 3.0), max_half_width=0.75, **_FACTOR),
    ParamSpec("cm_scale", label="C_M scale", description="pitch moment coefficient factor", default=1.0,
              symbol="C_M", fittable=True, fit_name="cm", fit_bounds=(0.0, 5.0), max_half_width=1.5, **_FACTOR),
    ParamSpec("magnus", unit="", label="Magnus", description="Magnus side force on", default=False,
              profile=True),
    ParamSpec("magnus_k", label="Magnus k", description="Magnus coefficient per unit advance ratio, "
              "C_Y = k r|w|/V", default=DEFAULT_MAGNUS_K, symbol="Magnus k", fittable=True,
              fit_name="magnus", fit_bounds=(0.0, 1.5), max_half_width=0.3, **_FACTOR),
    ParamSpec("aero", unit="", label="Aerodynamics", description="aerodynamic forces and moments on "
              "(false: gravity only)", default=True),
    ParamSpec("rho", unit="kg/m3", label="Air density", description="air density (0 < rho <= 5)",
              default=DEFAULT_RHO, group=AIR, lo=0.0, hi=5.0, lo_open=True),
    ParamSpec("mass", unit="kg", label="Puck mass", description="puck mass (> 0)", default=_PUCK.mass,
              group=PUCK, lo=0.0, lo_open=True),
    ParamSpec("radius", unit="m", label="Puck radius", description="puck radius (> 0)", default=_PUCK.radius,
              group=PUCK, lo=0.0, lo_open=True),
    ParamSpec("thickness", unit="m", label="Puck thickness", description="puck thickness (> 0)",
              default=_PUCK.thickness, group=PUCK, lo=0.0, lo_open=True),
)}

# The launch state as the FMU and `simulate` take it (angles), and the co-simulation's solver setting.
LAUNCH_PARAMETERS: dict[str, ParamSpec] = {p.name: p for p in (
    ParamSpec("x0", unit="m", label="x0", description="launch centre of mass x (right of the shooter)",
              default=DEFAULT_POSITION[0], group=LAUNCH),
    ParamSpec("y0", unit="m", label="y0", description="launch centre of mass y (toward the target)",
              default=DEFAULT_POSITION[1], group=LAUNCH),
    ParamSpec("z0", unit="m", label="z0", description="launch centre of mass z (above the ice)",
              default=DEFAULT_POSITION[2], group=LAUNCH),
    ParamSpec("speed", unit="m/s", label="Speed", description="launch speed (> 0)", default=30.0, group=LAUNCH,
              lo=0.0, lo_open=True),
    ParamSpec("elevation", unit="deg", label="Elevation", description="velocity angle above the horizontal "
              "(-90 < e < 90)", default=7.0, group=LAUNCH, lo=-90.0, hi=90.0, lo_open=True, hi_open=True),
    ParamSpec("azimuth", unit="deg", label="Azimuth", description="velocity angle from +Y toward +X",
              default=0.0, group=LAUNCH),
    ParamSpec("aoa", unit="deg", label="Angle of attack", description="angle of attack, + when the air meets "
              "the bottom face", default=20.0, group=LAUNCH, lo=-90.0, hi=90.0),
    ParamSpec("spin", unit="rev/s", label="Spin", description="spin about the face normal, + counter-clockwise "
              "seen from above", default=25.0, group=LAUNCH),
    ParamSpec("max_step", unit="s", label="Max step", description="longest internal integration piece; "
              "0 = adaptive over the whole step", default=0.0, group=SOLVER, lo=0.0),
)}

PROFILE_KEYS: tuple[str, ...] = tuple(n for n, p in PARAMETERS.items() if p.profile)
SCALE_KEYS: tuple[str, ...] = tuple(n for n in PARAMETERS if n.endswith("_scale"))
FITTABLE: tuple[ParamSpec, ...] = tuple(p for p in PARAMETERS.values() if p.fittable)
FIT_NAMES: tuple[str, ...] = tuple(p.fit_name for p in FITTABLE)  # type: ignore[misc]


def spec(name: str) -> ParamSpec:
    """The spec of a model or launch parameter by name; PuckappError listing the known names."""
    found = PARAMETERS.get(name) or LAUNCH_PARAMETERS.get(name)
    if found is None:
        raise PuckappError(f"unknown model parameter {name!r} (known: {', '.join([*PARAMETERS, *LAUNCH_PARAMETERS])})")
    return found


def by_fit_name(fit_name: str) -> ParamSpec:
    """The fittable parameter a `--fit` name stands for ('cl' -> cl_scale)."""
    for p in FITTABLE:
        if p.fit_name == fit_name:
            return p
    raise PuckappError(f"--fit takes a comma list of {', '.join(FIT_NAMES)}; got {fit_name!r}")


def defaults(names: tuple[str, ...] | None = None) -> dict[str, Value]:
    """The default value of each named parameter (all model parameters when None)."""
    return {n: spec(n).default for n in (names if names is not None else tuple(PARAMETERS))}


def profile_defaults() -> dict[str, Value]:
    """A profile's parameters for the shipped model (what a profile stores, in PROFILE_KEYS order)."""
    return defaults(PROFILE_KEYS)


def check_values(values: Mapping[str, Any], names: tuple[str, ...], what: str = "parameter") -> dict[str, Value]:
    """Each named value checked against its spec (missing names are an error): the typed dict."""
    missing = [n for n in names if n not in values]
    if missing:
        raise PuckappError(f"{what}s lack {', '.join(missing)}")
    return {n: spec(n).check(values[n], f"{what} {n}") for n in names}


def scale_values(by_symbol: Mapping[str, float] | None) -> dict[str, float]:
    """The coefficient factors from `--scale CL=1.1,CM=0.9` ({"CL": 1.1, ...}): every *_scale, default 1."""
    given = {str(k).upper(): v for k, v in (by_symbol or {}).items()}
    return {k: float(given.get(spec(k).symbol.replace("_", ""), spec(k).default)) for k in SCALE_KEYS}


def cosim_parameters() -> dict[str, ParamSpec]:
    """The co-simulation's (and the FMU's) parameters: launch, air, puck, model switches and factors,
    solver; magnus_k last so that an FMU's older value references stay."""
    order = ("x0", "y0", "z0", "speed", "elevation", "azimuth", "aoa", "spin", "rho", "mass", "radius",
             "thickness", "aero", "magnus", "cl_scale", "cd_scale", "cm_scale", "max_step", "magnus_k")
    return {n: spec(n) for n in order}


__all__ = ["ParamSpec", "PARAMETERS", "LAUNCH_PARAMETERS", "PROFILE_KEYS", "SCALE_KEYS", "FITTABLE",
           "FIT_NAMES", "spec", "by_fit_name", "defaults", "profile_defaults", "check_values", "scale_values",
           "cosim_parameters", "MODEL", "PUCK", "AIR", "LAUNCH", "SOLVER"]
