"""WindSource: a small FMI 2.0 co-simulation FMU giving a wind velocity over time, for PuckFlight's
wind inputs (fmu/examples: puck_wind.ssp and the OSP system structure connect the two).

A steady wind plus one "1 - cosine" gust along y, the standard discrete-gust shape: from gust_start
the y wind changes smoothly by up to gust_y and is back after gust_length. Built like PuckFlight
(`puckapp fmu examples`): the same SafeSlave base, binary and isolation; Python's standard library only.
"""

from __future__ import annotations

import math

from .pythonfmu.default_experiment import DefaultExperiment
from . import PUCKAPP_VERSION  # written by the build
from .slavebase import Param, SafeSlave


PARAMETERS = {
    "mean_x": Param("m/s", "steady wind x, global axes"),
    "mean_y": Param("m/s", "steady wind y, global axes (negative: a head wind for a shot toward +Y)"),
    "mean_z": Param("m/s", "steady wind z, global axes"),
    "gust_y": Param("m/s", "largest change of the y wind during the gust"),
    "gust_start": Param("s", "time the gust begins"),
    "gust_length": Param("s", "duration of the gust (> 0)", 0.0, None, open=True),
}
DEFAULTS = {"mean_x": 0.0, "mean_y": -4.0, "mean_z": 0.0, "gust_y": -6.0, "gust_start": 0.2,
            "gust_length": 0.5}


def wind_at(values: dict, t: float) -> tuple[float, float, float]:
    """The wind velocity (m/s) at time t for these parameter values."""
    s = (t - values["gust_start"]) / values["gust_length"]
    gust = 0.5 * values["gust_y"] * (1.0 - math.cos(2.0 * math.pi * s)) if 0.0 < s < 1.0 else 0.0
    return values["mean_x"], values["mean_y"] + gust, values["mean_z"]


class WindSource(SafeSlave):
    """Outputs wind_x, wind_y, wind_z: the wind at the end of each communication step."""

    PARAMETERS = PARAMETERS
    author = "puckapp"
    description = "Wind velocity over time: steady wind and one 1-cosine gust along y (example source)"
    version = PUCKAPP_VERSION
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.1, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(dict(DEFAULTS), **kwargs)
        for name in PARAMETERS:
            self._register_parameter(name)
        for axis in "xyz":
            self._register_output(f"wind_{axis}", "m/s", f"wind velocity {axis}, global axes")
        self._parameters_changed()

    def _parameters_changed(self) -> None:
        self._out = dict(zip(("wind_x", "wind_y", "wind_z"), self._wind(self._t)))

    def _wind(self, t: float) -> tuple[float, float, float]:
        try:
            return wind_at(self._values, t)
        except Exception:
            return (math.nan, math.nan, math.nan)

    def _initialise(self) -> str | None:
        self._parameters_changed()
        return None

    def _advance(self, t: float, h: float):
        self._out = dict(zip(("wind_x", "wind_y", "wind_z"), self._wind(t + h)))
        return True

    def _get_fmu_state(self):
        return self._base_state()

    def _set_fmu_state(self, state):
        try:
            values = self._check_state(state)
        except Exception as exc:
            self._error(f"fmi2SetFMUstate: invalid state ({type(exc).__name__}: {exc}); nothing changed")
            return 3  # fmi2Error
        self._restore_base(state, values)
        return None
