"""FMU section of `puckapp bench`: the native PuckFlight.fmu (the default build) beside the Python one.

Keys (all measured in this run): `fmu_sim_0p5s_1ms_s` (the contract: the native FMU simulating 0.5 s
at 1 ms communication steps in fmpy, median of REPEATS), its doStep time in microseconds, its first
instantiation in a fresh process, and the same for `--kind python`; the landing of the default
shot (impact time, distance) that fmu/README.md quotes.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STOP_TIME = 0.5
STEP = 0.001
REPEATS = 5

# Time one FMU's first load + fmi2Instantiate in a fresh Python (fmpy's FMU2Slave), then its doSteps.
_FIRST = r"""
import json, sys, time
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
d = sys.argv[1]
md = read_model_description(d)
t0 = time.perf_counter()
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="PuckFlight", instanceName="bench")
s.instantiate()
t1 = time.perf_counter()
s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
n = 500
t2 = time.perf_counter()
for k in range(n):
    s.doStep(currentCommunicationPoint=k * 0.001, communicationStepSize=0.001)
t3 = time.perf_counter()
s.terminate(); s.freeInstance()
print(json.dumps({"first_instantiate_s": t1 - t0, "do_step_us": (t3 - t2) / n * 1e6}))
"""


def _fresh(unzipped: str) -> dict:
    r = subprocess.run([sys.executable, "-c", _FIRST, unzipped], capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise RuntimeError(f"FMU timing host failed: {r.stderr.strip()[-500:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def bench_fmu(args=None) -> dict:
    """Build both kinds into a temp folder and time them in fmpy, interleaved so both see the same load."""
    from fmpy import extract, simulate_fmu

    from puckapp.cli.fmu_build import PUCKFLIGHT, build
    from puckapp.cli.fmu_native import build_native

    n_steps = round(STOP_TIME / STEP)
    with tempfile.TemporaryDirectory(prefix="puckapp_bench_fmu_") as tmp:
        t0 = time.perf_counter()
        native = build_native(Path(tmp) / "PuckFlight.fmu")
        t_build = time.perf_counter() - t0
        python = build(PUCKFLIGHT, Path(tmp) / "PuckFlight_python.fmu")
        unzipped = {"native": extract(str(native.path), unzipdir=str(Path(tmp) / "native")),
                    "python": extract(str(python.path), unzipdir=str(Path(tmp) / "python"))}

        def run(which: str, stop: float = STOP_TIME):
            t1 = time.perf_counter()
            res = simulate_fmu(unzipped[which], stop_time=stop, output_interval=STEP)
            dt = time.perf_counter() - t1
            if len(res) != round(stop / STEP) + 1:
                raise RuntimeError(f"fmpy returned {len(res)} rows, expected {round(stop / STEP) + 1}")
            return dt, res

        first = run("native")[0]
        run("python")
        times: dict[str, list[float]] = {"native": [], "python": []}
        for _ in range(REPEATS):
            for which in times:
                times[which].append(run(which)[0])
        _, landing = run("native", 1.1)
        fresh = {k: _fresh(v) for k, v in unzipped.items()}
    sim, py_sim = statistics.median(times["native"]), statistics.median(times["python"])
    last = landing[-1]
    return {"fmu_sim_0p5s_1ms_s": sim, "fmu_sim_0p5s_1ms_min_s": min(times["native"]),
            "fmu_sim_0p5s_1ms_first_s": first,
            "fmu_do_step_us": fresh["native"]["do_step_us"],
            "fmu_first_instantiate_ms": fresh["native"]["first_instantiate_s"] * 1e3,
            "fmu_python_sim_0p5s_1ms_s": py_sim,
            "fmu_python_do_step_us": fresh["python"]["do_step_us"],
            "fmu_python_first_instantiate_ms": fresh["python"]["first_instantiate_s"] * 1e3,
            "fmu_native_speedup_vs_python": py_sim / sim,
            "fmu_impact_time_s": float(last["impact_time"]), "fmu_distance_m": float(last["distance"]),
            "fmu_build_s": t_build, "fmu_binaries": ",".join(native.platforms), "fmu_steps": n_steps}
