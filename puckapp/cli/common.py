"""Argument helpers shared by the subcommands: vectors, air conditions, model switches."""

from __future__ import annotations

import argparse
import math

from puckapp.errors import PuckappError


def finite(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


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
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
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
