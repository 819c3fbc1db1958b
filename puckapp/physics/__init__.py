"""6-DOF puck flight: pure equations of motion, coefficient tables, single and batch integration."""

from puckapp.physics.air import air_density
from puckapp.physics.coefficients import CoefficientTable, default_table, load_table_csv
from puckapp.physics.dynamics import N_STATE, Derivative
from puckapp.physics.flight import (BatchResult, Flight, Observables, Trajectory, launches_to_arrays,
                                    observables, simulate, simulate_batch)
from puckapp.physics.integrate import Stop, advance_state, fly_batch, initial_state, initial_states
from puckapp.physics.model import (DEFAULT_POSITION, DEFAULT_RHO, GRAVITY, LaunchState, ModelParams,
                                   launch_from_angles)
from puckapp.physics.puck import Puck

__all__ = [
    "air_density", "CoefficientTable", "default_table", "load_table_csv", "N_STATE", "Derivative",
    "BatchResult", "Flight", "Observables", "Trajectory", "launches_to_arrays", "observables",
    "simulate", "simulate_batch", "Stop", "advance_state", "fly_batch", "initial_state", "initial_states",
    "DEFAULT_POSITION", "DEFAULT_RHO", "GRAVITY", "LaunchState", "ModelParams",
    "launch_from_angles", "Puck",
]
