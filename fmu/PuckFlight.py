"""PuckFlight: FMI 2.0 co-simulation slave of puckapp's 6-DOF puck flight model (pythonfmu protocol).

A thin map from FMI variables to puckapp.physics.cosim: no second copy of the equations. Inside the
FMU this file is `<package>.slave`, where `puckapp fmu build` puts it beside its own copies of
puckapp's physics and pythonfmu's runtime under one package name unique to the build (hence the
relative imports), so two different PuckFlight FMUs, or a host that imports puckapp itself, never
share code. No exception leaves an FMI entry point (slavebase.SafeSlave). See fmu/README.md.
"""

from __future__ import annotations

import numpy as np

from . import PUCKAPP_VERSION, START_VALUES  # written by the build: the version, the start values
from .puckapp.errors import PuckappError
from .puckapp.physics.cosim import OUTPUT_NAMES, CosimSetup, advance, output_values
from .pythonfmu.default_experiment import DefaultExperiment
from .slavebase import Param, SafeSlave

# In CosimSetup's field order; magnus_k is registered last so that older value references stay.
PARAMETERS = {
    "x0": Param("m", "launch centre of mass x (right of the shooter)", -100.0, 100.0),
    "y0": Param("m", "launch centre of mass y (toward the target)", -100.0, 100.0),
    "z0": Param("m", "launch centre of mass z (above the ice)", 0.0, 100.0),
    "speed": Param("m/s", "launch speed (0 < speed <= 100)", 0.0, 100.0, open=True, hi_closed=True),
    "elevation": Param("deg", "velocity angle above the horizontal (-90 < e < 90)", -90.0, 90.0, open=True),
    "azimuth": Param("deg", "velocity angle from +Y toward +X"),
    "aoa": Param("deg", "angle of attack, + when the air meets the bottom face", -90.0, 90.0),
    "spin": Param("rev/s", "spin about the face normal, + counter-clockwise seen from above", -200.0, 200.0),
    "rho": Param("kg/m3", "air density (0 < rho <= 5)", 0.0, 5.0, open=True, hi_closed=True),
    "mass": Param("kg", "puck mass (> 0)", 0.0, None, open=True),
    "radius": Param("m", "puck radius (> 0)", 0.0, None, open=True),
    "thickness": Param("m", "puck thickness (> 0)", 0.0, None, open=True),
    "aero": Param("", "aerodynamic forces and moments on (false: gravity only)", boolean=True),
    "magnus": Param("", "Magnus side force on", boolean=True),
    "cl_scale": Param("1", "lift coefficient factor", 0.0),
    "cd_scale": Param("1", "drag coefficient factor", 0.0),
    "cm_scale": Param("1", "pitch moment coefficient factor", 0.0),
    "max_step": Param("s", "longest internal integration piece; 0 = adaptive over the whole step", 0.0),
    "magnus_k": Param("1", "Magnus coefficient per unit advance ratio, C_Y = k r|w|/V", 0.0),
}
INPUTS = {f"wind_{a}": ("m/s", f"wind velocity {a}, global axes") for a in "xyz"}
OUTPUTS = {
    "x": ("m", "centre of mass x"), "y": ("m", "centre of mass y"), "z": ("m", "centre of mass z"),
    "vx": ("m/s", "velocity x"), "vy": ("m/s", "velocity y"), "vz": ("m/s", "velocity z"),
    "q0": ("1", "orientation quaternion body->global, scalar part (continuous in time)"),
    "q1": ("1", "orientation quaternion x"), "q2": ("1", "orientation quaternion y"),
    "q3": ("1", "orientation quaternion z"),
    "wx": ("rad/s", "angular velocity x, global"), "wy": ("rad/s", "angular velocity y, global"),
    "wz": ("rad/s", "angular velocity z, global"),
    "speed_out": ("m/s", "ground speed"), "alpha": ("deg", "angle of attack (air-relative)"),
}
QUATERNION = ("q0", "q1", "q2", "q3")
NOT_YET = -1.0  # impact_time until the rim touches the ice


class PuckFlight(SafeSlave):
    """The puck in flight from a launch state to the ice, wind as input, pose and rates as outputs."""

    PARAMETERS = PARAMETERS
    INPUTS = INPUTS
    author = "puckapp"
    description = "6-DOF ice-hockey puck flight (puckapp.physics): launch state -> pose, wind input"
    version = PUCKAPP_VERSION
    # stopTime is set by the build to cover the start-value shot's flight to the ice
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.1, step_size=0.001)
    # What the build's perturbation cannot see: a launch at or below z = 0 starts on the ice.
    INITIAL_DEPENDENCIES = {"hit_ice": ("z0",), "impact_time": ("z0",)}

    def __init__(self, **kwargs):
        defaults = CosimSetup()
        values = {n: getattr(defaults, n) for n in PARAMETERS}
        values.update(START_VALUES)
        values.update({n: 0.0 for n in INPUTS})
        super().__init__(values, **kwargs)
        self._y = None  # 14-state (puckapp/physics/dynamics.py), set when initialisation ends
        self._setup = None
        self._params = None
        self._landed = False
        self._impact = NOT_YET
        self._distance = 0.0
        self._parameters_changed()
        for name in PARAMETERS:
            if name != "magnus_k":
                self._register_parameter(name)
        for name in INPUTS:
            self._register_input(name)
        for name, (unit, text) in OUTPUTS.items():
            self._register_output(name, unit, text)
        self._register_output("hit_ice", "", "the puck's rim has touched the ice", boolean=True)
        self._register_output("impact_time", "s", "time the rim touched the ice, -1 until then",
                              discrete=True)
        self._register_output("distance", "m", "distance travelled by the centre of mass along its path")
        self._register_parameter("magnus_k")

    def _setup_now(self) -> CosimSetup:
        v = self._values
        return CosimSetup(**{n: (bool(v[n]) if PARAMETERS[n].boolean else float(v[n])) for n in PARAMETERS})

    def _parameters_changed(self) -> None:
        """Before initialisation ends the outputs show the launch state of the current parameters."""
        try:
            setup = self._setup_now()
            params = setup.params()
            self._out = self._outputs(setup.initial_state(params), params, None)
        except Exception:  # an invalid combination: NaN until it is fixed
            self._out = {n: float("nan") for n in OUTPUT_NAMES}
            self._out.update(hit_ice=False, impact_time=NOT_YET, distance=0.0)

    def _outputs(self, y, params, previous: dict | None) -> dict:
        out = dict(zip(OUTPUT_NAMES, output_values(y, params)))
        # Continuous quaternion: q and -q are one pose; keep the hemisphere of the previous output.
        if previous is not None and sum(out[k] * previous[k] for k in QUATERNION) < 0:
            for k in QUATERNION:
                out[k] = -out[k]
        out.update(hit_ice=self._landed, impact_time=self._impact, distance=self._distance)
        return out

    def _initialise(self) -> str | None:
        wind = tuple(float(self._values[n]) for n in INPUTS)
        if not all(np.isfinite(wind)):
            self._warning(f"input wind {wind} is not finite: the initial alpha uses calm air, and steps "
                        f"are discarded until it is finite")
            wind = (0.0, 0.0, 0.0)
        try:
            setup = self._setup_now()
            params = setup.params(wind)
            y = setup.initial_state(params)
        except PuckappError as exc:
            return str(exc)
        self._setup, self._params, self._y = setup, params, y
        self._landed = bool(y[2] <= 0.0)
        self._impact = self._t if self._landed else NOT_YET
        self._distance = 0.0
        self._out = self._outputs(y, params, None)
        return None

    def _advance(self, t: float, h: float):
        wind = (self._values["wind_x"], self._values["wind_y"], self._values["wind_z"])
        params = self._params if wind == self._params.wind else self._params.with_(wind=wind)
        r = advance(self._y, params, t, h, landed=self._landed, max_step=self._setup.max_step)
        self._params, self._y = params, r.state
        if r.landed and not self._landed:
            self._impact = r.t_impact if r.t_impact is not None else t
        self._landed = r.landed
        self._distance += r.path
        self._out = self._outputs(r.state, params, self._out)
        return True

    # --- FMU state: the whole model, restorable into any instance of this FMU --------------------
    def _get_fmu_state(self):
        state = self._base_state()
        state.update(y=None if self._y is None else self._y.tolist(), landed=self._landed,
                     impact=self._impact, distance=self._distance,
                     wind=None if self._params is None else list(self._params.wind))
        return state

    def _set_fmu_state(self, state):
        try:
            values = self._check_state(state)
            setup = params = y = None
            if state["y"] is not None:
                v = values
                setup = CosimSetup(**{n: (bool(v[n]) if PARAMETERS[n].boolean else float(v[n])) for n in PARAMETERS})
                params = setup.params(tuple(float(w) for w in state["wind"]))
                y = np.array(state["y"], dtype=float)
                if y.shape != (14,) or not np.all(np.isfinite(y)):
                    raise ValueError("the state vector is not 14 finite numbers")
            landed, impact, distance = bool(state["landed"]), float(state["impact"]), float(state["distance"])
        except Exception as exc:
            self._error(f"fmi2SetFMUstate: invalid state ({type(exc).__name__}: {exc}); nothing changed")
            return 3  # fmi2Error
        self._restore_base(state, values)
        self._setup, self._params, self._y = setup, params, y
        self._landed, self._impact, self._distance = landed, impact, distance
        return None
