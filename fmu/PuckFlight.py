"""PuckFlight: FMI 2.0 co-simulation slave of the puckapp 6-DOF puck flight model (pythonfmu).

A thin map from FMI variables to puckapp.physics (puckapp/physics/cosim.py does the stepping): no
second copy of the equations. Build with `puckapp fmu build`; see fmu/README.md for the variables.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, fields

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.default_experiment import DefaultExperiment

from puckapp.errors import PuckappError
from puckapp.physics.cosim import OUTPUT_NAMES, CosimSetup, output_values, step_state

# name -> (unit, description) of the parameters, in CosimSetup's field order.
PARAMETERS = {
    "x0": ("m", "launch centre of mass x (right of the shooter)"),
    "y0": ("m", "launch centre of mass y (toward the target)"),
    "z0": ("m", "launch centre of mass z (above the ice)"),
    "speed": ("m/s", "launch speed"),
    "elevation": ("deg", "velocity angle above the horizontal"),
    "azimuth": ("deg", "velocity angle from +Y toward +X"),
    "aoa": ("deg", "angle of attack, + when the air meets the bottom face"),
    "spin": ("rev/s", "spin about the face normal, + counter-clockwise seen from above"),
    "rho": ("kg/m3", "air density"),
    "mass": ("kg", "puck mass"),
    "radius": ("m", "puck radius"),
    "thickness": ("m", "puck thickness"),
    "aero": ("", "aerodynamic forces and moments on (false: gravity only)"),
    "magnus": ("", "Magnus side force on"),
    "cl_scale": ("1", "lift coefficient factor"),
    "cd_scale": ("1", "drag coefficient factor"),
    "cm_scale": ("1", "pitch moment coefficient factor"),
    "max_step": ("s", "longest internal integration piece; 0 = adaptive over the whole step"),
}
INPUTS = {"wind_x": "wind velocity x", "wind_y": "wind velocity y", "wind_z": "wind velocity z"}
OUTPUTS = {
    "x": ("m", "centre of mass x"), "y": ("m", "centre of mass y"), "z": ("m", "centre of mass z"),
    "vx": ("m/s", "velocity x"), "vy": ("m/s", "velocity y"), "vz": ("m/s", "velocity z"),
    "q0": ("1", "orientation quaternion body->global, scalar part"),
    "q1": ("1", "orientation quaternion x"), "q2": ("1", "orientation quaternion y"),
    "q3": ("1", "orientation quaternion z"),
    "wx": ("rad/s", "angular velocity x, global"), "wy": ("rad/s", "angular velocity y, global"),
    "wz": ("rad/s", "angular velocity z, global"),
    "speed_out": ("m/s", "ground speed"), "alpha": ("deg", "angle of attack (air-relative)"),
}
_BOOLEANS = ("aero", "magnus")


class PuckFlight(Fmi2Slave):
    """The puck in flight from a launch state to the ice, wind as input, pose and rates as outputs."""

    author = "puckapp"
    description = "6-DOF ice-hockey puck flight (puckapp.physics): launch state -> pose, wind input"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.5, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = CosimSetup()
        for name in PARAMETERS:
            setattr(self, name, getattr(defaults, name))
        self.wind_x = self.wind_y = self.wind_z = 0.0
        self.hit_ice = False
        self._t = 0.0
        self._y = None  # 14-state (puckapp/physics/dynamics.py), set at exit of initialisation
        self._setup = None
        self._params = None
        self._out = output_values(defaults.initial_state(defaults.params()), defaults.params())
        for name, (unit, text) in PARAMETERS.items():
            cls = Boolean if name in _BOOLEANS else Real
            self.register_variable(cls(name, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description=f"{text} [{unit}]" if unit else text))
        for name, text in INPUTS.items():
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous,
                                        description=f"{text} [m/s], global axes"))
        for name, (unit, text) in OUTPUTS.items():
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated, description=f"{text} [{unit}]",
                                        getter=(lambda n=name: self._out[n]), setter=_read_only(name)))
        self.register_variable(Boolean("hit_ice", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.calculated,
                                       description="the puck's rim has touched the ice",
                                       setter=_read_only("hit_ice")))

    # --- FMI life cycle -------------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        self._t = float(start_time)

    def exit_initialization_mode(self):
        try:
            setup = CosimSetup(**{n: (bool(getattr(self, n)) if n in _BOOLEANS else float(getattr(self, n)))
                                  for n in PARAMETERS})
            params = setup.params(self._wind())
            y = setup.initial_state(params)
        except (PuckappError, TypeError, ValueError) as exc:
            self.log(f"invalid parameters: {exc}", Fmi2Status.error)
            raise PuckappError(f"PuckFlight: invalid parameters: {exc}") from None
        self._setup, self._params, self._y = setup, params, y
        self.hit_ice = bool(y[2] <= 0.0)
        self._out = output_values(y, params)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._y is None:
            raise PuckappError("PuckFlight: doStep before initialisation finished")
        wind = self._wind()
        if wind != self._params.wind:
            self._params = self._params.with_(wind=wind)
        self._y, self.hit_ice = step_state(self._y, self._params, float(current_time), float(step_size),
                                           landed=self.hit_ice, max_step=self._setup.max_step)
        self._t = float(current_time) + float(step_size)
        self._out = output_values(self._y, self._params)
        return True

    def _wind(self) -> tuple[float, float, float]:
        wind = (float(self.wind_x), float(self.wind_y), float(self.wind_z))
        if not all(math.isfinite(w) for w in wind):
            raise PuckappError(f"PuckFlight: wind input must be finite, got {wind}")
        return wind

    # --- FMU state: the whole model state, not only the registered variables ---------------------
    def _get_fmu_state(self):
        state = {n: getattr(self, n) for n in (*PARAMETERS, *INPUTS, "hit_ice")}
        state["_model"] = {
            "t": self._t,
            "y": None if self._y is None else self._y.tolist(),
            "setup": None if self._setup is None else asdict(self._setup),
            "wind": None if self._params is None else list(self._params.wind),
            "out": dict(self._out),
        }
        return state

    def _set_fmu_state(self, state):
        model = state["_model"]
        for n in (*PARAMETERS, *INPUTS, "hit_ice"):
            setattr(self, n, state[n])
        self._t = float(model["t"])
        self._y = None if model["y"] is None else np.array(model["y"], dtype=float)
        if model["setup"] is None:
            self._setup = self._params = None
        else:
            self._setup = CosimSetup(**{f.name: model["setup"][f.name] for f in fields(CosimSetup)})
            self._params = self._setup.params(tuple(model["wind"]))
        self._out = dict(model["out"])

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return json.dumps(state).encode("utf-8")  # floats as repr: exact round trip

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        return json.loads(data.decode("utf-8"))


def _read_only(name: str):
    def setter(_value):
        raise PuckappError(f"PuckFlight: {name} is an output and cannot be set")
    return setter
