"""FMU section of `puckapp bench`: fmpy running PuckFlight.fmu 0.5 s at 1 ms steps, beside the bare
physics and beside the same FMU carrying pythonfmu 0.7's binary, all in this run."""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

STOP_TIME = 0.5
STEP = 0.001
REPEATS = 5


def bench_fmu(args=None) -> dict:
    """Build the FMU into a temp folder and time fmpy.simulate_fmu (first run, then the median of
    REPEATS more, interleaved with the pythonfmu-binary build so that both see the same load).

    References beside it: the same 500 communication steps through puckapp.physics.cosim directly
    (the difference is the FMI/binary/fmpy overhead), and the same slave behind pythonfmu's binary.
    """
    from fmpy import extract, simulate_fmu

    from puckapp.cli.fmu_build import PUCKFLIGHT, build
    from puckapp.physics.cosim import CosimSetup, advance

    n_steps = round(STOP_TIME / STEP)
    with tempfile.TemporaryDirectory(prefix="puckapp_bench_fmu_") as tmp:
        t0 = time.perf_counter()
        info = build(PUCKFLIGHT, Path(tmp) / "PuckFlight.fmu")
        t_build = time.perf_counter() - t0
        stock = build(PUCKFLIGHT, Path(tmp) / "PuckFlight_pythonfmu.fmu", wrapper="pythonfmu")
        unzipped = {k: extract(str(i.path), unzipdir=str(Path(tmp) / k))
                    for k, i in (("fmu", info), ("stock", stock))}

        def run(which: str) -> float:
            t1 = time.perf_counter()
            res = simulate_fmu(unzipped[which], stop_time=STOP_TIME, output_interval=STEP)
            dt = time.perf_counter() - t1
            if len(res) != n_steps + 1:
                raise RuntimeError(f"fmpy returned {len(res)} rows, expected {n_steps + 1}")
            return dt

        first = run("fmu")
        run("stock")
        times: dict[str, list[float]] = {"fmu": [], "stock": []}
        for _ in range(REPEATS):
            for which in times:
                times[which].append(run(which))

    setup = CosimSetup()
    params = setup.params()
    t1 = time.perf_counter()
    y, landed, t = setup.initial_state(params), False, 0.0
    for k in range(n_steps):
        r = advance(y, params, t, STEP, landed=landed)
        y, landed, t = r.state, r.landed, (k + 1) * STEP
    t_physics = time.perf_counter() - t1
    sim = statistics.median(times["fmu"])
    stock_sim = statistics.median(times["stock"])
    return {"fmu_sim_0p5s_1ms_s": sim, "fmu_sim_0p5s_1ms_min_s": min(times["fmu"]),
            "fmu_sim_0p5s_1ms_first_s": first,
            "fmu_sim_pythonfmu_binary_s": stock_sim,
            "fmu_speedup_vs_pythonfmu_bin": stock_sim / sim,
            "fmu_physics_only_0p5s_1ms_s": t_physics,
            "fmu_overhead_per_step_ms": (sim - t_physics) / n_steps * 1e3,
            "fmu_build_s": t_build, "fmu_binary": info.wrapper, "fmu_steps": n_steps}
