"""FMU section of `puckapp bench`: fmpy running PuckFlight.fmu 0.5 s at 1 ms steps, beside the bare physics."""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

STOP_TIME = 0.5
STEP = 0.001


def bench_fmu(args=None) -> dict:
    """Build the FMU into a temp folder and time fmpy.simulate_fmu (first run and median of 3 more).

    The reference beside it is the same 500 communication steps through puckapp.physics.cosim
    directly, so the difference is the FMI/pythonfmu/fmpy overhead.
    """
    from fmpy import extract, simulate_fmu

    from puckapp.cli.fmu_cmd import build_fmu
    from puckapp.physics.cosim import CosimSetup, step_state

    n_steps = round(STOP_TIME / STEP)
    with tempfile.TemporaryDirectory(prefix="puckapp_bench_fmu_") as tmp:
        t0 = time.perf_counter()
        fmu = build_fmu(Path(tmp) / "PuckFlight.fmu")
        t_build = time.perf_counter() - t0
        unzipped = extract(str(fmu), unzipdir=str(Path(tmp) / "unzipped"))

        def run() -> float:
            t1 = time.perf_counter()
            res = simulate_fmu(unzipped, stop_time=STOP_TIME, output_interval=STEP)
            dt = time.perf_counter() - t1
            if len(res) != n_steps + 1:
                raise RuntimeError(f"fmpy returned {len(res)} rows, expected {n_steps + 1}")
            return dt

        first = run()
        warm = [run() for _ in range(3)]

    setup = CosimSetup()
    params = setup.params()
    t1 = time.perf_counter()
    y, landed, t = setup.initial_state(params), False, 0.0
    for k in range(n_steps):
        y, landed = step_state(y, params, t, STEP, landed=landed)
        t = (k + 1) * STEP
    t_physics = time.perf_counter() - t1
    sim = statistics.median(warm)
    return {"fmu_sim_0p5s_1ms_s": sim, "fmu_sim_0p5s_1ms_first_s": first,
            "fmu_physics_only_0p5s_1ms_s": t_physics,
            "fmu_overhead_per_step_ms": (sim - t_physics) / n_steps * 1e3,
            "fmu_build_s": t_build, "fmu_steps": n_steps}
