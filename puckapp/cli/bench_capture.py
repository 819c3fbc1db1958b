"""The capture section of `puckapp bench`: analyse a synthetic 1 s, 240 Hz Vicon CSV shot capture.

capture_analysis_ms: median over 20 runs of analyze_capture (read + identify + track + fit + model
to a 10 m target plane + measured position), aero on.
capture_reference_ms: median over 20 runs of the honest baseline beside it: reading the same file's
numbers with Python's csv module into floats (no analysis at all), i.e. the cost of just looking at
the data the way a hand-written script would.
capture_read_ms: read_capture alone (puckapp's reader).
capture_uncertainty_ms: the part of capture_analysis_ms that propagates the marker noise to the impact
ellipse (one 17-launch batch flight).
"""

from __future__ import annotations

import csv
import statistics
import tempfile
import time
from pathlib import Path


def _csv_floats(path: Path) -> int:
    n = 0
    with path.open(newline="") as fh:
        for row in csv.reader(fh):
            for cell in row:
                try:
                    float(cell)
                    n += 1
                except ValueError:
                    pass
    return n


def _median_ms(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def bench_capture(args=None, runs: int = 20) -> dict:
    from puckapp.capture.analyze import AnalysisOptions, analyze_capture
    from puckapp.capture.io import read_capture, write_capture
    from puckapp.capture.synth import shot_launch, synthesize_shot
    from puckapp.physics import ModelParams

    sc = synthesize_shot(shot_launch(30.0, 7.0, 1.0, 20.0, 25.0), rate_hz=240.0, pre_release_s=0.3,
                         flight_s=0.7, seed=1)
    ref = sc.truth.reference_position
    options = AnalysisOptions(target_offset=(0.0 - ref[0], 10.0 - ref[1], 0.9 - ref[2]))
    params = ModelParams()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "shot.csv"
        write_capture(sc.capture, path, "vicon-csv")
        result = analyze_capture(path, options, params)  # warm-up (imports, caches)
        analysis = _median_ms(lambda: analyze_capture(path, options, params), runs)
        reference = _median_ms(lambda: _csv_floats(path), runs)
        read = _median_ms(lambda: read_capture(path), runs)
    from puckapp.capture.uncertainty import impact_uncertainty

    state = result.launch.state
    spread = _median_ms(lambda: impact_uncertainty(state, result.launch_covariance, params,
                                                   result.impact.plane_y_m), runs)
    return {"capture_analysis_ms": analysis, "capture_reference_ms": reference, "capture_read_ms": read,
            "capture_uncertainty_ms": spread, "capture_frames": sc.capture.n_frames,
            "capture_status": result.status}
