"""`puckapp bench`: speed figures measured in this run, each against a reference run beside it."""

from __future__ import annotations

import argparse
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
    from puckapp.cli.bench_watch import bench_watch

    return {"capture": bench_capture, "study": bench_study, "fmu": bench_fmu, "report": bench_report,
            "watch": bench_watch}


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
    p.add_argument("--only", choices=["flight", *SECTIONS, "million"], default=None,
                   help="run one section only (million: 10^6 shots in chunks, peak memory; minutes)")
    p.add_argument("--json", action="store_true", help="print one JSON line")
    p.set_defaults(func=run)


def bench_flight(n: int, distance: float, n_ref: int) -> dict:
    """Batch vs per-shot solve_ivp throughput, their largest impact difference, single-shot latency."""
    from scipy.integrate import solve_ivp

    from puckapp.physics import (Derivative, ModelParams, Stop, initial_state, launches_to_arrays,
                                 simulate, simulate_batch)
    from puckapp.physics.launchset import draw_shots

    params = ModelParams()
    shots = draw_shots(n, seed=7)
    arrays = launches_to_arrays([s.launch for s in shots])
    stop = Stop(plane_y=distance)
    simulate_batch(*(a[:64] for a in arrays), params=params, stop=stop)  # warm-up
    t0 = time.perf_counter()
    batch = simulate_batch(*arrays, params=params, stop=stop)
    t_batch = time.perf_counter() - t0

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
    diff = float(np.max(np.linalg.norm(batch.obs.position[:m][both] - ref_pos[both], axis=1)))

    lat = []
    for s in shots[:100]:
        t1 = time.perf_counter()
        simulate(s.launch, params, stop)
        lat.append(time.perf_counter() - t1)
    batch_rate = n / t_batch
    ref_rate = m / t_ref
    return {"batch_shots_per_s": batch_rate, "reference_shots_per_s": ref_rate,
            "speedup": batch_rate / ref_rate, "max_impact_diff_m": diff,
            "single_shot_ms": statistics.median(lat) * 1e3, "shots": n, "reference_shots": m,
            "compared_shots": int(both.sum()), "distance_m": distance}


def run(args: argparse.Namespace) -> int:
    results: dict = {}
    if args.only in (None, "flight"):
        results.update(bench_flight(args.shots, args.distance, args.reference_shots))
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
        print(f"Flight model, {r['shots']} shots from thesis Table 2 to a {r['distance_m']:g} m plane")
        print(f"  batch integrator        {r['batch_shots_per_s']:10.0f} shots/s")
        print(f"  per-shot solve_ivp RK45 {r['reference_shots_per_s']:10.1f} shots/s "
              f"(rtol 1e-6, atol 1e-9; {r['reference_shots']} shots)")
        print(f"  speedup                 {r['speedup']:10.0f} x")
        print(f"  largest impact diff     {r['max_impact_diff_m'] * 1e3:10.4f} mm "
              f"({r['compared_shots']} shots compared)")
        print(f"  single shot (median)    {r['single_shot_ms']:10.2f} ms")
    for key, value in results.items():
        if key.split("_")[0] in ("capture", "study", "fmu", "million", "report", "watch"):
            print(f"  {key:30s} {value:.4g}" if isinstance(value, float) else f"  {key:30s} {value}")
    return 0
