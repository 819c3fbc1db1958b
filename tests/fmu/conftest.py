"""PuckFlight.fmu built once per test session, and a small fmpy driver for stepping it by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

OUTPUTS = ("x", "y", "z", "vx", "vy", "vz", "q0", "q1", "q2", "q3", "wx", "wy", "wz", "speed_out",
           "alpha")


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    from puckapp.cli.fmu_cmd import build_fmu

    return build_fmu(tmp_path_factory.mktemp("fmu") / "PuckFlight.fmu")


@pytest.fixture(scope="session")
def fmu_dir(fmu_path, tmp_path_factory) -> Path:
    from fmpy import extract

    return Path(extract(str(fmu_path), unzipdir=str(tmp_path_factory.mktemp("fmu_unzipped"))))


class Driver:
    """One FMU instance driven with fmpy's FMU2Slave: set parameters, step, read outputs."""

    def __init__(self, unzipdir: Path, name: str = "puck", start: dict | None = None,
                 log: list | None = None) -> None:
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(unzipdir))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        callbacks = None
        if log is not None:
            def logger(_env, _inst, status, _cat, message):
                log.append((status, message.decode() if isinstance(message, bytes) else message))
            callbacks = _callbacks(logger)
        self.fmu.instantiate(loggingOn=log is not None, callbacks=callbacks)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for k, v in (start or {}).items():
            self.set(k, v)
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set(self, name: str, value) -> None:
        if self.types[name] == "Boolean":
            self.fmu.setBoolean([self.vr[name]], [bool(value)])
        else:
            self.fmu.setReal([self.vr[name]], [float(value)])

    def step(self, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def outputs(self) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in OUTPUTS]))

    def hit_ice(self) -> bool:
        return bool(self.fmu.getBoolean([self.vr["hit_ice"]])[0])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def _callbacks(logger):
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    _callbacks.keep.append(cb)  # the FMU holds these pointers: keep them alive
    return cb


_callbacks.keep = []


@pytest.fixture()
def driver(fmu_dir):
    made = []

    def make(**kw) -> Driver:
        d = Driver(fmu_dir, **kw)
        made.append(d)
        return d

    yield make
    for d in made:
        try:
            d.close()
        except Exception:  # an instance left in the fatal state by a test
            pass
