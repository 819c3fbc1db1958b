"""Argument helpers shared by the subcommands: vectors, air conditions, model switches."""

from __future__ import annotations

import argparse
import math

from puckapp.errors import PuckappError


MAX_MAGNITUDE = 1e12  # any number on the command line; options with physical limits are bounded tighter
MAX_WHOLE = 2 ** 53  # whole numbers (ids, counts): fit SQLite's integers and float arithmetic exactly
MAX_TEXT = 64  # characters of one number


def _shown(text: str) -> str:
    return repr(text if len(text) <= 40 else text[:37] + "...")


def finite(text: str) -> float:
    """argparse type: a finite float of at most MAX_MAGNITUDE."""
    if len(text) > MAX_TEXT:
        raise argparse.ArgumentTypeError(f"not a number: {_shown(text)} ({len(text)} characters)")
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {_shown(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {_shown(text)}")
    if abs(value) > MAX_MAGNITUDE:
        raise argparse.ArgumentTypeError(f"{value:g} is out of range (at most {MAX_MAGNITUDE:g} in size)")
    return value


def whole(text: str) -> int:
    """argparse type: a whole number of at most MAX_WHOLE in size (no 400-digit ids)."""
    stripped = text.strip()
    if len(stripped) > MAX_TEXT:
        raise argparse.ArgumentTypeError(f"not a whole number: {_shown(text)} ({len(stripped)} characters)")
    try:
        n = int(stripped)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {_shown(text)}") from None
    if abs(n) > MAX_WHOLE:
        raise argparse.ArgumentTypeError(f"{_shown(text)} is out of range (at most {MAX_WHOLE} in size)")
    return n


def bounded(lo: float, hi: float, unit: str = ""):
    """argparse type: a finite float in [lo, hi]."""
    def parse(text: str) -> float:
        value = finite(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value:g}{unit} is outside {lo:g}-{hi:g}{unit}")
        return value
    return parse


MAX_FILE_MB = float(2 ** 20)  # 1 TiB


def megabytes(text: str) -> float:
    """argparse type for --max-file-mb: a positive size in MiB, at most 1 TiB."""
    value = finite(text)
    if not 0 < value <= MAX_FILE_MB:
        raise argparse.ArgumentTypeError(f"{value:g} MiB is outside 0-{MAX_FILE_MB:g} MiB")
    return value


def bound_numeric_options(parser: argparse.ArgumentParser) -> None:
    """Give every option typed plain int or float (in every subcommand) the bounded parsers above."""
    for action in parser._actions:
        if action.type is int:
            action.type = whole
        elif action.type is float:
            action.type = finite
        choices = getattr(action, "choices", None)
        if isinstance(choices, dict):
            for sub in choices.values():
                if isinstance(sub, argparse.ArgumentParser):
                    bound_numeric_options(sub)


def positive(text: str) -> float:
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return value


def non_negative(text: str) -> float:
    value = finite(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative: {text!r}")
    return value


def whole_at_least(minimum: int, why: str):
    """argparse type: a whole number >= minimum (why: the message when it is smaller)."""
    def parse(text: str) -> int:
        n = whole(text)
        if n < minimum:
            raise argparse.ArgumentTypeError(why)
        return n
    return parse


def vector3(text: str) -> tuple[float, float, float]:
    """argparse type: 'X,Y,Z' as three finite floats."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers X,Y,Z, got {text!r}")
    return tuple(finite(p.strip()) for p in parts)  # type: ignore[return-value]


MAX_OFFSET_M = 100.0


def offset3(text: str) -> tuple[float, float, float]:
    """argparse type: a target offset 'DX,DY,DZ', m, within MAX_OFFSET_M of the reference."""
    v = vector3(text)
    if math.hypot(*v) > MAX_OFFSET_M:
        raise argparse.ArgumentTypeError(f"offset {text!r} is farther than {MAX_OFFSET_M:g} m")
    return v


def scales(text: str) -> dict[str, float]:
    """argparse type: 'CL=1.1,CD=0.9,CM=1.0' (any subset of CL, CD, CM)."""
    out: dict[str, float] = {}
    for item in text.split(","):
        key, sep, val = item.partition("=")
        key = key.strip().upper()
        if not sep or key not in ("CL", "CD", "CM"):
            raise argparse.ArgumentTypeError(
                f"unknown --scale entry {item!r}: use CL=, CD= or CM= followed by a factor")
        value = non_negative(val.strip())
        out[key] = value
    return out


def add_air_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("air (give temperature, humidity and pressure together, or --rho)")
    g.add_argument("--temperature", type=finite, metavar="C", help="air temperature, °C")
    g.add_argument("--humidity", type=finite, metavar="PCT", help="relative humidity, %%")
    g.add_argument("--pressure", type=finite, metavar="PA", help="air pressure, Pa")
    g.add_argument("--rho", type=positive, metavar="KG_M3",
                   help="air density directly, kg/m³ (default 1.29, the thesis's rink)")


def air_rho(args: argparse.Namespace) -> float | None:
    """Density from --rho or from T/RH/p (all three), None when nothing was given."""
    given = [args.temperature is not None, args.humidity is not None, args.pressure is not None]
    if args.rho is not None and any(given):
        raise PuckappError("give either --rho or --temperature/--humidity/--pressure, not both")
    if args.rho is not None:
        return args.rho
    if any(given) and not all(given):
        raise PuckappError("--temperature, --humidity and --pressure must be given together")
    if all(given):
        from puckapp.physics import air_density

        return air_density(args.temperature, args.humidity, args.pressure)
    return None


def add_model_options(p: argparse.ArgumentParser, *, scale: bool = True) -> None:
    g = p.add_argument_group("flight model")
    g.add_argument("--no-aero", action="store_true", help="gravity only (no aerodynamic forces)")
    g.add_argument("--magnus", action="store_true", help="add the Magnus side force (off by default)")
    if scale:
        g.add_argument("--scale", type=scales, metavar="CL=1.1,CD=0.9,CM=1.0", default={},
                       help="multiply the named coefficients")
        g.add_argument("--coefficients", metavar="FILE.csv",
                       help="coefficient table CSV with columns alpha_deg,cd,cl,cm")
        g.add_argument("--wind", type=vector3, metavar="X,Y,Z", default=(0.0, 0.0, 0.0),
                       help="wind velocity, m/s, global axes (default 0,0,0)")


def model_params(args: argparse.Namespace):
    """ModelParams from the parsed model and air options."""
    from puckapp.physics import ModelParams, default_table, load_table_csv
    from puckapp.physics.params import scale_values

    rho = air_rho(args)
    sc = getattr(args, "scale", {}) or {}
    coeff_file = getattr(args, "coefficients", None)
    table = load_table_csv(coeff_file) if coeff_file else default_table()
    kwargs = dict(aero=not args.no_aero, magnus=args.magnus, coefficients=table,
                  **scale_values(sc),
                  wind=tuple(getattr(args, "wind", (0.0, 0.0, 0.0))))
    if rho is not None:
        kwargs["rho"] = rho
    return ModelParams(**kwargs)
