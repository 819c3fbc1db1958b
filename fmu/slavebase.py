"""SafeSlave: a pythonfmu Fmi2Slave whose FMI entry points never raise (shipped in every puckapp FMU).

Inside an FMU this file is `<package>.slavebase`, beside `<package>.pythonfmu` (the build puts both
there). It keeps every variable's value in one place, answers get/set itself, refuses a fixed
parameter after initialisation and a value outside the declared range, and reports every problem
through the FMU logger at error level. Statuses go back as return values: None means fmi2OK, an
Fmi2Status the status (puckapp's binary passes it on; pythonfmu 0.7's binary ignores it, see
fmu/README.md).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass

from . import FMU_GUID  # written by the build: FMU states are tied to it
from .pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from .pythonfmu.enums import Fmi2Initial, Fmi2Status

ERROR = int(Fmi2Status.error)
TIME_TOLERANCE = 1e-9  # relative: a communication point this close to the FMU's time is that time


@dataclass(frozen=True)
class Param:
    """A fixed parameter: unit, description, declared range; open=True when the bounds themselves
    are invalid (e.g. a speed must be > 0, so min is 0 but 0 is refused)."""

    unit: str
    text: str
    lo: float | None = None
    hi: float | None = None
    open: bool = False
    boolean: bool = False
    hi_closed: bool = False  # with open=True: the upper bound itself is valid (0 < rho <= 5)

    def bounds_text(self, name: str) -> str:
        lo_op = "<" if self.open else "<="
        hi_op = "<=" if (not self.open or self.hi_closed) else "<"
        return " ".join(([f"{self.lo:g} {lo_op}"] if self.lo is not None else []) + [name]
                        + ([f"{hi_op} {self.hi:g}"] if self.hi is not None else []))

    def problem(self, name: str, value) -> str | None:
        """Why value is not valid for this parameter, or None."""
        if self.boolean:
            return None
        shown = f"{name} = {value!r}" + (f" {self.unit}" if self.unit not in ("", "1") else "")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"{shown}: must be a finite number"
        lo_ok = self.lo is None or (value > self.lo if self.open else value >= self.lo)
        hi_ok = self.hi is None or (value <= self.hi if (not self.open or self.hi_closed) else value < self.hi)
        return None if lo_ok and hi_ok else f"{shown}: out of range, needs {self.bounds_text(name)}"


class SafeSlave(Fmi2Slave):
    """Base of puckapp's slaves. Subclasses declare PARAMETERS (name -> Param) and INPUTS
    (name -> (unit, text)), register outputs with _register_output, and implement the model in
    _initialise() (returns None or a reason it cannot start) and _advance(t, h) (True or a reason)."""

    PARAMETERS: dict[str, Param] = {}
    INPUTS: dict[str, tuple[str, str]] = {}

    def __init__(self, defaults: dict, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu 0.7's own binary puts resources/ on sys.path at every instantiation: take it off.
        if self.resources and sys.path and sys.path[0] == self.resources:
            del sys.path[0]
        self.wants_to_terminate = False
        # puckapp's binary sets this: it passes a returned status on. pythonfmu 0.7's binary reads
        # do_step's result as a bool (and ignores other methods' results): give it False there.
        self.statuses_reach_host = False
        self._mode = "instantiated"  # -> "init" -> "step" -> "terminated"
        self._problems: dict[str, str] = {}
        self._invalid: str | None = None
        self._t = 0.0
        self._values: dict[str, object] = dict(defaults)
        self._out: dict[str, object] = {}
        self._kind: dict[int, tuple[str, str]] = {}  # vr -> (name, "param" | "input" | "output")
        self._real_vr: dict[int, str] = {}
        self._bool_vr: dict[int, str] = {}
        for name, value in defaults.items():
            if name in self.PARAMETERS and (p := self.check_parameter(name, value)):
                self._problems[name] = p

    @classmethod
    def check_parameter(cls, name: str, value) -> str | None:
        return cls.PARAMETERS[name].problem(name, value)

    # --- registration ---------------------------------------------------------------------------
    def _register_parameter(self, name: str) -> None:
        p = self.PARAMETERS[name]
        cls = Boolean if p.boolean else Real
        self._register(cls(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                           description=f"{p.text} [{p.unit}]" if p.unit else p.text, getter=_nothing), "param")

    def _register_input(self, name: str) -> None:
        unit, text = self.INPUTS[name]
        self._register(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                            description=f"{text} [{unit}]", getter=_nothing), "input")

    def _register_output(self, name: str, unit: str, text: str, *, boolean: bool = False,
                         discrete: bool = False) -> None:
        cls = Boolean if boolean else Real
        var = Fmi2Variability.discrete if (boolean or discrete) else Fmi2Variability.continuous
        desc = f"{text} [{unit}]" if unit else text
        self._register(cls(name, causality=Fmi2Causality.output, variability=var,
                           initial=Fmi2Initial.calculated, description=desc, getter=_nothing), "output")

    def _register(self, var, kind: str) -> None:
        self.register_variable(var)
        vr = var.value_reference
        self._kind[vr] = (var.name, kind)
        (self._bool_vr if isinstance(var, Boolean) else self._real_vr)[vr] = var.name

    # --- get and set ----------------------------------------------------------------------------
    def _value(self, name: str):
        out = self._out
        return out[name] if name in out else self._values[name]

    def get_real(self, vrs):
        try:
            names = self._real_vr
            return [self._value(names[vr]) for vr in vrs]
        except Exception:
            return self._get_slow(vrs, self._real_vr, "Real", math.nan)

    def get_boolean(self, vrs):
        try:
            names = self._bool_vr
            return [bool(self._value(names[vr])) for vr in vrs]
        except Exception:
            return self._get_slow(vrs, self._bool_vr, "Boolean", False)

    def get_integer(self, vrs):
        return self._get_slow(vrs, {}, "Integer", 0)

    def get_string(self, vrs):
        return self._get_slow(vrs, {}, "String", "")

    def _get_slow(self, vrs, names: dict, type_name: str, missing):
        out = []
        for vr in vrs:
            try:
                out.append(self._value(names[vr]))
            except Exception:
                self._error(f"get{type_name}: no {type_name} variable with value reference {vr!r}")
                out.append(missing)
        return out

    def set_real(self, vrs, values):
        return self._set_many(vrs, values, self._real_vr, "Real")

    def set_boolean(self, vrs, values):
        return self._set_many(vrs, values, self._bool_vr, "Boolean")

    def set_integer(self, vrs, values):
        return self._set_many(vrs, values, {}, "Integer")

    def set_string(self, vrs, values):
        return self._set_many(vrs, values, {}, "String")

    def _set_many(self, vrs, values, names: dict, type_name: str):
        worst = Fmi2Status.ok
        try:
            for vr, value in zip(vrs, values):
                worst = max(worst, self._set_one(vr, value, names, type_name))
        except Exception as exc:  # never raise into the host
            self._error(f"set{type_name}: unexpected {type(exc).__name__}: {exc}")
            worst = Fmi2Status.error
        return int(worst) if worst != Fmi2Status.ok else None

    def _set_one(self, vr, value, names: dict, type_name: str) -> Fmi2Status:
        name = names.get(vr)
        if name is None:
            self._error(f"set{type_name}: no {type_name} variable with value reference {vr!r}")
            return Fmi2Status.error
        kind = self._kind[vr][1]
        if kind == "output":
            self._error(f"{name} is an output and cannot be set (value {value!r} not applied)")
            return Fmi2Status.error
        if kind == "input":
            self._values[name] = float(value)  # checked when a step uses it
            return Fmi2Status.ok
        if self._mode in ("step", "terminated"):
            self._error(f"{name} is a fixed parameter: set it before fmi2ExitInitializationMode; "
                        f"the value {value!r} was not applied (it stays {self._values[name]!r})")
            return Fmi2Status.error
        value = bool(value) if self.PARAMETERS[name].boolean else float(value)
        problem = self.check_parameter(name, value)
        if problem:
            self._problems[name] = problem
            self._warning(f"invalid parameter {problem}; not applied (it stays {self._values[name]!r}); "
                          f"fmi2ExitInitializationMode will refuse the instance")
            return Fmi2Status.warning
        self._problems.pop(name, None)
        self._values[name] = value
        self._parameters_changed()
        return Fmi2Status.ok

    def _parameters_changed(self) -> None:
        """Hook: a parameter got a new valid value before initialisation ended."""

    # --- life cycle -----------------------------------------------------------------------------
    def _sequence_error(self, call: str, allowed: tuple[str, ...]):
        """fmi2Error for a call the FMI 2.0 state machine does not allow in the current mode."""
        if self._mode in allowed:
            return None
        self._error(f"{call} is not allowed in mode {self._mode} (FMI 2.0 call sequence)")
        return ERROR

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        if (bad := self._sequence_error("fmi2SetupExperiment", ("instantiated",))) is not None:
            return bad
        try:
            start = float(start_time)
        except Exception:
            start = math.nan
        if not math.isfinite(start):
            self._error(f"fmi2SetupExperiment: start time must be finite, got {start_time!r}")
            return ERROR
        self._t = start
        return None

    def enter_initialization_mode(self):
        if (bad := self._sequence_error("fmi2EnterInitializationMode", ("instantiated",))) is not None:
            return bad
        self._mode = "init"
        return None

    def exit_initialization_mode(self):
        if (bad := self._sequence_error("fmi2ExitInitializationMode", ("init",))) is not None:
            return bad
        try:
            reason = "; ".join(self._problems.values()) or self._initialise()
        except Exception as exc:
            reason = f"unexpected {type(exc).__name__}: {exc}"
        if reason:
            self._invalid = reason
            self._mode = "error"
            self.wants_to_terminate = True
            self._error(f"invalid parameters: {reason}. fmi2Reset and valid values start over")
            return ERROR
        self._mode = "step"
        self._invalid = None
        return None

    def terminate(self):
        if (bad := self._sequence_error("fmi2Terminate", ("step",))) is not None:
            return bad
        self._mode = "terminated"
        return None

    def do_step(self, current_time: float, step_size: float):
        """True (fmi2OK), fmi2Discard for a non-finite input (state unchanged), fmi2Error for a call
        out of sequence, a communication point that is not the FMU's time, or a bad step size."""
        try:
            if (bad := self._sequence_error("fmi2DoStep", ("step",))) is not None:
                return self._step_failed(bad)
            t, h = float(current_time), float(step_size)
            if not math.isfinite(t) or abs(t - self._t) > TIME_TOLERANCE * max(1.0, abs(self._t)):
                self._error(f"fmi2DoStep: the communication point {current_time!r} is not the FMU's time {self._t!r}")
                return self._step_failed(ERROR)
            if not (math.isfinite(h) and h >= 0):
                self._error(f"fmi2DoStep: the step size must be finite and >= 0, got {step_size!r}")
                return self._step_failed(ERROR)
            bad_inputs = [f"{n} = {self._values[n]!r}" for n in self.INPUTS if not math.isfinite(self._values[n])]
            why = f"input {', '.join(bad_inputs)} is not finite" if bad_inputs else self._advance(t, h)
            if why is True:
                self._t = t + h
                return True
            self._discard(f"step from t={current_time!r} discarded: {why}; the state is unchanged")
        except Exception as exc:  # never raise into the host: discard the step, keep the state
            self._discard(f"step from t={current_time!r} discarded: {type(exc).__name__}: {exc}")
        return self._step_failed(int(Fmi2Status.discard))

    def _step_failed(self, status: int):
        return status if self.statuses_reach_host else False

    def _initialise(self) -> str | None:
        raise NotImplementedError

    def _advance(self, t: float, h: float):
        raise NotImplementedError

    def _error(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error, "logStatusError")

    def _warning(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.warning, "logStatusWarning")

    def _discard(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.discard, "logStatusDiscard")

    # --- FMU state ------------------------------------------------------------------------------
    STATE_VERSION = 1

    def _base_state(self) -> dict:
        return {"v": self.STATE_VERSION, "model": type(self).__name__, "guid": FMU_GUID, "mode": self._mode, "t": self._t,
                "values": dict(self._values), "out": dict(self._out), "problems": dict(self._problems),
                "invalid": self._invalid, "terminate": self.wants_to_terminate}

    def _check_state(self, state) -> dict:
        if not isinstance(state, dict):
            raise ValueError("not a state of this FMU")
        if state.get("v") != self.STATE_VERSION or state.get("model") != type(self).__name__:
            raise ValueError(state.get("error") or "not a state of this FMU and version")
        if state.get("guid") != FMU_GUID:
            raise ValueError(f"the state belongs to another build (GUID {state.get('guid')}, this one is {FMU_GUID})")
        return {n: state["values"][n] for n in self._values}

    def _restore_base(self, state: dict, values: dict) -> None:
        self._values, self._mode, self._t = values, state["mode"], float(state["t"])
        self._out, self._problems, self._invalid = dict(state["out"]), dict(state["problems"]), state["invalid"]
        self.wants_to_terminate = bool(state["terminate"])

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return json.dumps(state).encode("utf-8")  # floats as repr: exact round trip

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        try:
            return json.loads(bytes(data).decode("utf-8"))
        except Exception as exc:  # reported when the state is set
            return {"v": None, "error": f"cannot read the serialised state: {type(exc).__name__}: {exc}"}


def _nothing():
    """Placeholder getter: the slave answers get_* itself (pythonfmu wants a callable)."""
    return None
