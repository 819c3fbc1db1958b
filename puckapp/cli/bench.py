"""`puckapp bench`: speed figures measured in this run, each against a reference run beside it."""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from puckapp import jsontext
from puckapp.cli.common import finite, whole_at_least

def _sections() -> dict:
    """Bench sections beyond the flight model: name -> function(args) -> dict of figures."""
    from puckapp.cli.bench_capture import bench_capture
    from puckapp.cli.bench_fmu import bench_fmu
    from puckapp.cli.bench_report import bench_report
    from puckapp.cli.bench_study import bench_study
    from puckapp.cli.bench_store import bench_store
    from puckapp.cli.bench_watch import bench_watch

    return {"capture": bench_capture, "study": bench_study, "fmu": bench_fmu, "report": bench_report,
            "watch": bench_watch, "store": bench_store}


SECTIONS: dict = _sections()


_count = whole_at_least(100, "need at least 100 shots")


def register(sub) -> None:
    p = sub.add_parser("bench", help="measure speed (batch vs per-shot solve_ivp, latency, ...)",
                       description="Measure the flight model's throughput against a per-shot "
                                   "scipy solve_ivp (RK45, rtol 1e-6, atol 1e-9) reference over the same "
                                   "equations, in the same run, plus the single-shot latency.")
    p.add_argument("--shots", type=_count, default=2000, metavar="N",
                   help="launch states drawn from thesis Table 2 (default 2000)")
    p.add_argument("--distance", type=finite, default=10.0, metavar="Y", help="target plane, m (10)")
    p.add_argument("--reference-shots", type=_count, default=200, metavar="M",
                   help="shots timed with the per-shot reference (>= 100, default 200)")
    p.add_argument("--only", choices=["flight", "cold", *SECTIONS, "million"], default=None,
                   help="run one section only (cold: start-up times; million: 10^6 shots in chunks, peak "
                        "memory; minutes)")
    p.add_argument("--json", action="store_true", help="print one JSON line")
    p.set_defaults(func=run)


def _median_s(cmd: list[str], runs: int = 5) -> float:
    """Median wall time of a fresh process running cmd (cold start: a new interpreter every time)."""
    import subprocess

    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_cold_start() -> dict:
    """Cold start of `puckapp --version` and `puckapp analyze` on one capture, beside `python -c pass`."""
    import shutil
    import sys
    import tempfile
    from pathlib import Path

    from puckapp.capture.io import write_capture
    from puckapp.capture.synth import shot_launch, synthesize_shot

    exe = shutil.which("puckapp", path=str(Path(sys.executable).parent)) or shutil.which("puckapp")
    base = [exe] if exe else [sys.executable, "-m", "puckapp.cli.main"]
    with tempfile.TemporaryDirectory(prefix="puckapp_bench_cold_") as tmp:
        path = Path(tmp) / "one.csv"
        sc = synthesize_shot(shot_launch(30.0, 7.0, 1.0, 20.0, 25.0), rate_hz=240.0, seed=1)
        write_capture(sc.capture, path, "vicon-csv")
        ref = sc.truth.reference_position
        analyze = [*base, "analyze", str(path), "--target-offset",
                   f"{0.0 - ref[0]:g},{10.0 - ref[1]:g},{0.9 - ref[2]:g}"]
        import subprocess

        # once first: the compiled core's first build is not a start-up, and a failing command no figure
        subprocess.run(analyze, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        return {"cold_python_s": _median_s([sys.executable, "-c", "pass"]),
                "cold_version_s": _median_s([*base, "--version"]),
                "cold_analyze_s": _median_s(analyze)}


def bench_flight(n: int, distance: float, n_ref: int) -> dict:
    """The compiled core against the references, same shots, same run.

    batch: the compiled batch (every core); numpy batch: the numpy reference's stacked batch; reference:
    per-shot scipy solve_ivp (RK45, rtol 1e-6, atol 1e-9). max_impact_diff_m: the compiled batch
    against the numpy reference flown shot by shot (same integrator and tolerances) on the reference
    shots; max_impact_diff_rk45_m against the solve_ivp reference.
    """
    from scipy.integrate import solve_ivp

    from puckapp.physics import (Derivative, ModelParams, Stop, compiled, initial_state, launches_to_arrays,
                                 simulate, simulate_batch)
    from puckapp.physics.integrate import _fly_chunk
    from puckapp.physics.launchset import draw_shots

    core = compiled.status()
    engine = "compiled" if core.available else "numpy"
    params = ModelParams()
    shots = draw_shots(n, seed=7)
    arrays = launches_to_arrays([s.launch for s in shots])
    stop = Stop(plane_y=distance)
    simulate_batch(*(a[:64] for a in arrays), params=params, stop=stop, engine=engine)  # warm-up
    t0 = time.perf_counter()
    batch = simulate_batch(*arrays, params=params, stop=stop, engine=engine)
    t_batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_batch(*arrays, params=params, stop=stop, engine="numpy")
    t_numpy = time.perf_counter() - t0

    fun = Derivative(params)

    def plane(t, y):
        return y[1] - distance

    def ice(t, y):
        return y[2]

    plane.terminal, plane.direction = True, 1.0
    ice.terminal, ice.direction = True, -1.0
    m = min(n_ref, n)
    ref_pos = np.full((m, 3), np.nan)
    t0 = time.perf_counter()
    for i in range(m):
        sol = solve_ivp(fun, (0.0, stop.max_time), initial_state(shots[i].launch, params),
                        method="RK45", rtol=1e-6, atol=1e-9, events=(plane, ice))
        if sol.t_events[0].size:
            ref_pos[i] = sol.y_events[0][0][:3]
    t_ref = time.perf_counter() - t0
    both = np.isfinite(ref_pos[:, 0]) & np.array([s == "plane" for s in batch.stopped_by[:m]])
    diff_rk45 = float(np.max(np.linalg.norm(batch.obs.position[:m][both] - ref_pos[both], axis=1)))
    numpy_pos = np.array([_fly_chunk(initial_state(s.launch, params)[:, None], params, stop, 1e-5)[1][:3, 0]
                          for s in shots[:m]])
    diff = float(np.max(np.linalg.norm(batch.obs.position[:m] - numpy_pos, axis=1)))

    lat = []
    for s in shots[:100]:
        t1 = time.perf_counter()
        simulate(s.launch, params, stop, engine=engine)
        lat.append(time.perf_counter() - t1)
    batch_rate = n / t_batch
    ref_rate = m / t_ref
    return {"compiled_core": core.available, "compiled_core_status": core.line(),
            "batch_threads": compiled.threads() or os.cpu_count(),
            "batch_shots_per_s": batch_rate, "numpy_batch_shots_per_s": n / t_numpy,
            "reference_shots_per_s": ref_rate, "speedup": batch_rate / ref_rate,
            "speedup_vs_numpy_batch": t_numpy / t_batch, "max_impact_diff_m": diff,
            "max_impact_diff_rk45_m": diff_rk45,
            "single_shot_ms": statistics.median(lat) * 1e3, "shots": n, "reference_shots": m,
            "compared_shots": m, "compared_shots_rk45": int(both.sum()), "distance_m": distance}


def run(args: argparse.Namespace) -> int:
    results: dict = {}
    if args.only in (None, "flight"):
        results.update(bench_flight(args.shots, args.distance, args.reference_shots))
    if args.only in (None, "flight", "cold"):
        results.update(bench_cold_start())
    for name, fn in SECTIONS.items():
        if args.only in (None, name):
            results.update(fn(args))
    if args.only == "million":
        from puckapp.cli.bench_study import bench_million

        results.update(bench_million(args))
    if args.json:
        print(jsontext.dumps(results))
        return 0
    if "batch_shots_per_s" in results:
        r = results
        print(r["compiled_core_status"])
        print(f"Flight model, {r['shots']} shots from thesis Table 2 to a {r['distance_m']:g} m plane")
        print(f"  batch ({'compiled' if r['compiled_core'] else 'numpy'}, {r['batch_threads']} threads) "
              f"{r['batch_shots_per_s']:10.0f} shots/s")
        print(f"  numpy batch (reference) {r['numpy_batch_shots_per_s']:10.0f} shots/s  "
              f"(speedup {r['speedup_vs_numpy_batch']:.1f} x)")
        print(f"  per-shot solve_ivp RK45 {r['reference_shots_per_s']:10.1f} shots/s "
              f"(rtol 1e-6, atol 1e-9; {r['reference_shots']} shots)")
        print(f"  speedup                 {r['speedup']:10.0f} x")
        print(f"  largest impact diff     {r['max_impact_diff_m']:10.2e} m vs the numpy reference "
              f"({r['compared_shots']} shots); {r['max_impact_diff_rk45_m']:.2e} m vs RK45")
        print(f"  single shot (median)    {r['single_shot_ms']:10.3f} ms")
    if "cold_version_s" in results:
        r = results
        print(f"Cold start: puckapp --version {r['cold_version_s']:.3f} s, puckapp analyze (one capture) "
              f"{r['cold_analyze_s']:.3f} s, python -c pass {r['cold_python_s']:.3f} s")
    for key, value in results.items():
        if key.split("_")[0] in ("capture", "study", "fmu", "million", "report", "watch", "store"):
            print(f"  {key:30s} {value:.4g}" if isinstance(value, float) else f"  {key:30s} {value}")
    return 0
