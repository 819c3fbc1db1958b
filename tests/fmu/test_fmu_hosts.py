"""Hosts after an error: each crash reproduction of issue 12 runs in a child process that must exit 0
(never by a signal), in fmpy and libcosim, with puckapp's binary and with pythonfmu 0.7's; errors
reach the host's logger without debug logging; memory per instantiation; a native C host."""

from __future__ import annotations

import os
import sys
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import Driver, c_compiler, exit_for, reference, run_host

FMPY_PRELUDE = """
import math, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

unzipped = extract(sys.argv[1])
md = read_model_description(unzipped)
vr = {v.name: v.valueReference for v in md.modelVariables}

def slave(name):
    return FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                     modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)

def status(call, *args):
    try:
        call(*args)
        return 0
    except FMICallException as exc:
        return exc.status
"""

LIBCOSIM_PRELUDE = """
import math, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_step_size(step_size=1_000_000)
puck = ex.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="puck"))
vr = {v.name.decode(): v.reference for v in ex.slave_variables(puck)}
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
"""


def test_two_failed_steps_then_free_in_fmpy(any_fmu_path):
    out = run_host(FMPY_PRELUDE + """
for round in range(2):
    fmu = slave(f"a{round}")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    print("negative steps", status(fmu.doStep, 0.0, -1e-3), status(fmu.doStep, 0.0, -1e-3))
    print("nan steps", status(fmu.doStep, math.nan, 1e-3), status(fmu.doStep, 0.0, math.inf))
    fmu.freeInstance()
print("freed")
""" + exit_for(any_fmu_path), any_fmu_path)
    # puckapp's binary: fmi2Error (illegal arguments); pythonfmu's reads a failed step as fmi2Discard
    want = 2 if exit_for(any_fmu_path) else 3
    assert out.stdout.count(f"negative steps {want} {want}") == 2 and out.stdout.count(f"nan steps {want} {want}") == 2
    assert "freed" in out.stdout


def test_nan_wind_then_terminate_and_free_in_fmpy(any_fmu_path):
    out = run_host(FMPY_PRELUDE + """
fmu = slave("a")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
t = 0.0
for _ in range(100):
    fmu.doStep(t, 1e-3); t += 1e-3
y = fmu.getReal([vr["y"]])[0]
fmu.setReal([vr["wind_y"]], [math.nan])
print("nan steps", status(fmu.doStep, t, 1e-3), status(fmu.doStep, t, 1e-3))
print("unchanged", fmu.getReal([vr["y"]])[0] == y)
fmu.setReal([vr["wind_y"]], [-5.0])
print("good step", status(fmu.doStep, t, 1e-3), fmu.getReal([vr["y"]])[0] > y)
fmu.terminate()
fmu.freeInstance()
print("freed")
""" + exit_for(any_fmu_path), any_fmu_path)
    assert "nan steps 2 2" in out.stdout and "unchanged True" in out.stdout
    assert "good step 0 True" in out.stdout and "freed" in out.stdout


def test_nan_wind_in_libcosim_then_teardown(any_fmu_path):
    out = run_host(LIBCOSIM_PRELUDE + """
man = CosimManipulator.create_override()
ex.add_manipulator(man)
print("to 0.1 s", ex.simulate_until(100_000_000))
man.slave_real_values(puck, [vr["wind_y"]], [math.nan])
print("after NaN", ex.simulate_until(200_000_000), ex.status().current_time)
print("Y_AT_STOP", obs.last_real_values(puck, [vr["y"]])[0])
del ex  # terminate and free the instance here, not at interpreter exit
print("torn down")
""" + exit_for(any_fmu_path), any_fmu_path)
    assert "to 0.1 s True" in out.stdout and "after NaN False 100000000" in out.stdout
    assert "torn down" in out.stdout
    assert float(out.stdout.split("Y_AT_STOP ")[1].split()[0]) > 2.5  # the state up to the bad input


def test_invalid_parameters_in_fmpy(any_fmu_path):
    out = run_host(FMPY_PRELUDE + """
from fmpy import simulate_fmu
for name, value in (("mass", -0.17), ("speed", math.nan), ("rho", 0.0)):
    fmu = slave(name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr[name]], [value])
    print(name, "exit", status(fmu.exitInitializationMode))
    print(name, "steps", status(fmu.doStep, 0.0, 1e-3), status(fmu.doStep, 0.0, 1e-3))
    fmu.freeInstance()
try:
    rows = simulate_fmu(sys.argv[1], stop_time=0.1, start_values={"mass": -1.0})
    print("simulate_fmu stopped at", rows[-1]["time"])
except Exception as exc:
    print("simulate_fmu raised", type(exc).__name__)
print("done")
""" + exit_for(any_fmu_path), any_fmu_path)
    own = not exit_for(any_fmu_path)
    for name in ("mass", "speed", "rho"):
        # puckapp's binary: fmi2Error at the end of initialisation, then every call out of sequence;
        # pythonfmu's binary drops the status: its steps are discarded and fmpy stops at once
        assert f"{name} exit {3 if own else 0}" in out.stdout
        assert f"{name} steps {'3 3' if own else '2 2'}" in out.stdout
    assert ("simulate_fmu raised FMICallException" if own else "simulate_fmu stopped at 0.0") in out.stdout
    assert "done" in out.stdout


def test_invalid_parameters_in_libcosim(any_fmu_path):
    """With puckapp's binary the invalid parameter is fmi2Error at fmi2ExitInitializationMode, as FMI asks;
    libcosimpy 0.0.6 then throws cosim::error out of its initialisation and the process aborts
    (libcosim's choice, measured; fmu/README.md). pythonfmu's binary drops the status instead."""
    code = LIBCOSIM_PRELUDE + """
ex.real_initial_value(puck, vr["mass"], -0.17)
print("simulate", ex.simulate_until(100_000_000), ex.status().current_time, flush=True)
del ex
print("torn down")
""" + exit_for(any_fmu_path)
    if exit_for(any_fmu_path):
        out = run_host(code, any_fmu_path)
        assert "simulate False 0" in out.stdout and "torn down" in out.stdout
    else:
        import textwrap

        out = subprocess.run([sys.executable, "-c", textwrap.dedent(code), str(any_fmu_path)],
                             capture_output=True, text=True, timeout=240)
        assert "Model error" in out.stderr and "cosim::error" in out.stderr, out.stderr[-2000:]
        assert "category=logStatusError" in out.stdout
    assert "invalid parameter" in out.stdout + out.stderr and "mass = -0.17 kg" in out.stdout + out.stderr


def test_errors_reach_the_host_logger_without_debug_logging(own_fmu_path, tmp_path):
    from fmpy import extract

    unzipped = Path(extract(str(own_fmu_path), unzipdir=str(tmp_path / "u")))
    log = []
    d = Driver(unzipped, log=log, logging_on=False)
    d.set("wind_x", float("nan"))
    with pytest.raises(Exception):
        d.step(0.001)
    d.set("wind_x", 0.0)
    d.step(0.001)
    with pytest.raises(Exception):
        d.set("aoa", 10.0)
    d.close()
    refusals = [(status, cat, msg) for status, cat, msg in log if status >= 1]
    assert [(status, cat) for status, cat, _ in refusals] == [(2, "logStatusDiscard"), (3, "logStatusError")]
    assert "wind_x = nan" in refusals[0][2] and "discarded" in refusals[0][2]
    assert "aoa is a fixed parameter" in refusals[1][2]
    assert not [m for status, _, m in log if status == 0]  # OK-level chatter only with debug logging


def test_garbage_fmu_state_is_refused_and_the_instance_lives_on(own_fmu_path, tmp_path):
    from fmpy import extract
    from fmpy.fmi1 import FMICallException

    d = Driver(Path(extract(str(own_fmu_path), unzipdir=str(tmp_path / "u"))), log=[])
    d.step(0.01)
    y = d.get("y")
    state = d.fmu.deSerializeFMUstate(b"not a state")
    with pytest.raises(FMICallException) as exc:
        d.fmu.setFMUstate(state)
    assert exc.value.status == 3
    d.fmu.freeFMUstate(state)
    assert d.get("y") == y
    d.step(0.01)
    assert d.get("y") > y
    d.fmu.reset()  # fmi2Reset: a fresh instance that initialises again
    d.fmu.setupExperiment(startTime=0.0)
    d.fmu.enterInitializationMode()
    d.set("speed", 20.0)
    d.fmu.exitInitializationMode()
    d.t = 0.0
    d.step(0.01)
    assert 0.15 < d.get("y") < 0.25
    d.close()


def test_missing_runtime_module_is_a_clear_error_at_error_level(own_fmu_path):
    """A host Python without scipy: the host's logger says what is missing, without debug logging."""
    out = run_host(FMPY_PRELUDE + """
sys.modules["scipy"] = None  # as if scipy were not installed
from fmpy import calloc, free
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
seen = []
def logger(env, inst, st, cat, msg):
    seen.append((st, cat.decode(), msg.decode()))
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(logger)
cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
fmu = slave("a")
try:
    fmu.instantiate(loggingOn=False, callbacks=cb)
    print("instantiated")
except Exception as exc:
    print("refused:", exc)
for st, cat, msg in seen:
    print("LOG", st, cat, msg)
""", own_fmu_path)
    assert "refused:" in out.stdout
    line = next(l for l in out.stdout.splitlines() if l.startswith("LOG"))
    assert line.startswith("LOG 3 logStatusError")
    assert "PuckFlight.fmu cannot start" in line and "scipy" in line and "requirements.txt" in line


def test_1000_instantiate_free_cycles_do_not_grow_memory(own_fmu_path):
    out = run_host(FMPY_PRELUDE + """
import gc
def rss_kb():
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS:"))
def cycle():
    fmu = slave("a")  # loads the binary; freeInstance unloads it
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-3)
    fmu.terminate()
    fmu.freeInstance()
path = list(sys.path)
for _ in range(1000):  # warm-up: interpreter caches and allocator pools settle (seen: ~1000 cycles)
    cycle()
gc.collect()
before = rss_kb()
for _ in range(1000):
    cycle()
gc.collect()
print("growth_kb", rss_kb() - before)
print("sys.path unchanged", sys.path == path)
""", own_fmu_path)
    growth = int(out.stdout.split("growth_kb ")[1].split()[0])
    print(f"RSS growth over 1000 instantiate/free cycles: {growth} kB")
    assert growth < 1024  # < 1 kB per cycle (pythonfmu 0.7 as shipped before: ~32 kB per cycle)
    assert "sys.path unchanged True" in out.stdout


@pytest.fixture(scope="module")
def native_host(tmp_path_factory) -> Path:
    cc = c_compiler()
    if cc is None:
        pytest.skip("needs a C compiler")
    fmi_headers = Path(__file__).resolve().parents[2] / "fmu" / "native"
    host = tmp_path_factory.mktemp("native") / "native_host"
    subprocess.run([cc, "-O1", "-I", str(fmi_headers), "-o", str(host),
                    str(Path(__file__).with_name("native_host.c")), "-ldl", "-lm"], check=True)
    return host


def test_native_host_runs_20_times_without_preloading_and_exits_cleanly(own_fmu_path, native_host, tmp_path):
    """A C host with no Python: the FMU loads libpython itself, and the process exits normally."""
    import sysconfig

    from fmpy import extract, read_model_description

    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        pytest.skip("this Python has no shared libpython to embed")
    unzipped = extract(str(own_fmu_path), unzipdir=str(tmp_path / "u"))
    md = read_model_description(unzipped)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cmd = [str(native_host), unzipped, md.guid, *(str(vr[n]) for n in ("x", "wind_y", "speed", "mass"))]
    # no Python environment at all: the wrapper finds its Python's home from libpython (dladdr)
    env = {"PATH": "/usr/bin:/bin"}
    ref, _, _ = reference({})
    codes = []
    for _ in range(20):
        run = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
        codes.append(run.returncode)
        assert run.returncode == 0, f"exit {run.returncode}\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}"
    line = next(l for l in run.stdout.splitlines() if l.startswith("t=0.3"))
    xyz = np.array([float(part.split("=")[1]) for part in line.split()[1:]])
    assert np.max(np.abs(xyz - ref.position)) < 2e-6  # printed with 9 decimals
    assert "errors logged: 6" in run.stdout  # every error reached the logger (loggingOn false)
    assert codes == [0] * 20


def test_the_wrapper_logs_which_python_runs_the_slave(own_fmu_path, tmp_path):
    from fmpy import extract

    unzipped = Path(extract(str(own_fmu_path), unzipdir=str(tmp_path / "u")))
    log = []
    d = Driver(unzipped, log=log, logging_on=True)
    d.close()
    chosen = [m for status, cat, m in log if status == 0 and "Python running the slave" in m]
    assert chosen and "site-packages" in chosen[0] and sys.prefix in chosen[0], log[:3]
