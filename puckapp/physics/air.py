"""Moist-air density from temperature, humidity and pressure (CIPM-2007, Picard et al. 2008)."""

from __future__ import annotations

import math

from puckapp.errors import PuckappError

_R = 8.314472  # J/(mol K), the value CIPM-2007 uses
_MV = 18.01528e-3  # kg/mol, water
_XCO2 = 0.0004  # mole fraction of CO2 assumed (400 ppm)


def _check(name: str, value: float, lo: float, hi: float, unit: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
        raise PuckappError(f"{name} must be between {lo:g} and {hi:g} {unit}, got {value!r}")


def air_density(temperature_c: float, humidity_pct: float, pressure_pa: float) -> float:
    """Density of moist air in kg/m^3 by the CIPM-2007 equation (enhancement factor, Z)."""
    _check("temperature", temperature_c, -40.0, 60.0, "degC")
    _check("relative humidity", humidity_pct, 0.0, 100.0, "%")
    _check("pressure", pressure_pa, 50_000.0, 120_000.0, "Pa")
    t = float(temperature_c)
    T = t + 273.15
    p = float(pressure_pa)
    ma = (28.96546 + 12.011 * (_XCO2 - 0.0004)) * 1e-3
    psv = math.exp(1.2378847e-5 * T * T - 1.9121316e-2 * T + 33.93711047 - 6.3431645e3 / T)
    f = 1.00062 + 3.14e-8 * p + 5.6e-7 * t * t
    xv = humidity_pct / 100.0 * f * psv / p
    z = (
        1.0
        - p / T * (1.58123e-6 - 2.9331e-8 * t + 1.1043e-10 * t * t
                   + (5.707e-6 - 2.051e-8 * t) * xv + (1.9898e-4 - 2.376e-6 * t) * xv * xv)
        + (p / T) ** 2 * (1.83e-11 - 0.765e-8 * xv * xv)
    )
    return p * ma / (z * _R * T) * (1.0 - xv * (1.0 - _MV / ma))
