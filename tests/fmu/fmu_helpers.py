"""Helpers of the FMU tests: a runner for host scripts in a child process (a crash there is a failed
test, not a dead test run), an fmpy driver for stepping one instance by hand, the reference flight."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from puckapp.physics import ModelParams, Puck, Stop, launch_from_angles, simulate

OUTPUTS = ("x", "y", "z", "vx", "vy", "vz", "q0", "q1", "q2", "q3", "wx", "wy", "wz", "speed_out",
           "alpha")


def has_compiler() -> bool:
    from puckapp.cli.fmu_build import _compiler, _platform_dir

    return _compiler() is not None and _platform_dir() is not None


def run_host(code: str, *args, cwd: Path | None = None, env: dict | None = None,
             timeout: float = 240) -> subprocess.CompletedProcess:
    """Run a host script in a fresh Python; it must end by itself with exit code 0, not by a signal."""
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code), *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=timeout,
                          env={**os.environ, **(env or {})})
    assert proc.returncode == 0, (f"host exited with {proc.returncode}"
                                  f"{' (signal %d)' % -proc.returncode if proc.returncode < 0 else ''}\n"
                                  f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}")
    return proc


def exit_for(fmu: Path) -> str:
    """Code ending a host script. With pythonfmu's binary the script leaves by os._exit(0) after its
    last FMI call: in about 1 of 60 runs under load that binary left the heap corrupted and the
    interpreter's finalisation aborted ("corrupted double-linked list"; fmu/README.md). With
    puckapp's binary the script ends normally, finalisation included."""
    import zipfile

    tool = zipfile.ZipFile(fmu).read("modelDescription.xml").decode()
    if "pythonfmu binary" not in tool:
        return ""
    return "\nimport os as _os, sys as _sys\n_sys.stdout.flush(); _sys.stderr.flush()\n_os._exit(0)\n"


def c_compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc")


class Driver:
    """One FMU instance driven with fmpy's FMU2Slave: set parameters, step, read outputs."""

    def __init__(self, unzipdir: Path, name: str = "puck", start: dict | None = None,
                 log: list | None = None, logging_on: bool | None = None) -> None:
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(unzipdir))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        callbacks = None
        if log is not None:
            def logger(_env, _inst, status, cat, message):
                log.append((status, cat.decode() if isinstance(cat, bytes) else cat,
                            message.decode() if isinstance(message, bytes) else message))
            callbacks = _callbacks(logger)
        self.fmu.instantiate(loggingOn=bool(logging_on), callbacks=callbacks)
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

    def get(self, name: str):
        if self.types[name] == "Boolean":
            return bool(self.fmu.getBoolean([self.vr[name]])[0])
        return self.fmu.getReal([self.vr[name]])[0]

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




def reference(case: dict, t: float | None = 0.3, wind=(0.0, 0.0, 0.0), gravity: float | None = None):
    """puckapp.physics.simulate for the same launch: what `puckapp simulate --time t` prints
    (t None: fly to the ice)."""
    c = {"x0": 0.0, "y0": 0.0, "z0": 0.0127, "speed": 30.0, "elevation": 7.0, "azimuth": 0.0,
         "aoa": 20.0, "spin": 25.0, **case}
    extra = {} if gravity is None else {"gravity": gravity}
    params = ModelParams(puck=Puck(c.get("mass", 0.170), c.get("radius", 0.0381), c.get("thickness", 0.0254)),
                         rho=c.get("rho", 1.29), aero=c.get("aero", True), magnus=c.get("magnus", False),
                         cl_scale=c.get("cl_scale", 1.0), cd_scale=c.get("cd_scale", 1.0),
                         cm_scale=c.get("cm_scale", 1.0), wind=wind, **extra)
    launch = launch_from_angles(c["speed"], c["elevation"], c["azimuth"], c["aoa"], c["spin"],
                                (c["x0"], c["y0"], c["z0"]))
    return simulate(launch, params, Stop(time=t) if t else Stop()), params, launch
