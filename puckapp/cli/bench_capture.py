"""The capture section of `puckapp bench`: analyse a synthetic 1 s, 240 Hz Vicon CSV shot capture.

capture_analysis_ms: median over 20 runs of analyze_capture (read + identify + track + fit + model
to a 10 m target plane + measured position), aero on; capture_analysis_cpu_ms the same runs' CPU time
of this thread (on a loaded machine the wall time grows with the other processes, this does not).
capture_reference_ms: median over 20 runs of the honest baseline beside it: reading the same file's
numbers with Python's csv module into floats (no analysis at all), i.e. the cost of just looking at
the data the way a hand-written script would.
capture_read_ms: read_capture alone (puckapp's reader); capture_read_c3d_ms / capture_read_qtm_ms the
same capture as C3D and QTM TSV. capture_c3d_inprocess_ms is ezc3d reading that C3D in this process
(the reference for the isolated read: capture_c3d_isolation_ratio = read_c3d_ms / inprocess_ms).
capture_refuse_ms / capture_million_rows_s: a 10^6-row Vicon CSV refused at max_frames 1000 (the
refusal stops at the first block) against reading it whole (the ratio shows the refusal does not
read the file). capture_identify_*_ms: marker identification with 2,000 and 10,000 extra markers;
capture_identify_per_marker_ratio is the per-marker cost at 10,000 over that at 2,000 (about 1 when
the cost is linear in the number of markers).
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


def _median_cpu_ms(fn, runs: int) -> float:
    """Median CPU time of this thread running fn, ms: what a busy machine's other processes do not add."""
    times = []
    for _ in range(runs):
        t0 = time.thread_time()
        fn()
        times.append(time.thread_time() - t0)
    return statistics.median(times) * 1e3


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
        analysis_cpu = _median_cpu_ms(lambda: analyze_capture(path, options, params), runs)
        reference = _median_ms(lambda: _csv_floats(path), runs)
        read = _median_ms(lambda: read_capture(path), runs)
        for fmt, ext in (("c3d", "c3d"), ("qtm-tsv", "tsv")):
            write_capture(sc.capture, Path(tmp) / f"shot.{ext}", fmt)
        c3d_path = Path(tmp) / "shot.c3d"
        read_capture(c3d_path)  # starts the reader process once, as a batch does
        read_c3d = _median_ms(lambda: read_capture(c3d_path), runs)
        read_qtm = _median_ms(lambda: read_capture(Path(tmp) / "shot.tsv"), runs)
        import ezc3d

        inprocess = _median_ms(lambda: ezc3d.c3d(str(c3d_path))["data"]["points"], runs)
        refuse_ms, million_s = _refusal(Path(tmp))
    from puckapp.capture.uncertainty import impact_uncertainty

    state = result.launch.state
    spread = _median_ms(lambda: impact_uncertainty(state, result.launch_covariance, params,
                                                   result.impact.plane_y_m), runs)
    ident = _identification()
    return {"capture_analysis_ms": analysis, "capture_analysis_cpu_ms": analysis_cpu,
            "capture_reference_ms": reference, "capture_read_ms": read,
            "capture_uncertainty_ms": spread,
            "capture_read_c3d_ms": read_c3d, "capture_read_qtm_ms": read_qtm,
            "capture_c3d_inprocess_ms": inprocess, "capture_c3d_isolation_ratio": read_c3d / inprocess,
            "capture_refuse_ms": refuse_ms, "capture_million_rows_s": million_s,
            "capture_refuse_over_read": refuse_ms / (million_s * 1e3), **ident,
            "capture_frames": sc.capture.n_frames, "capture_status": result.status}


def _refusal(tmp: Path) -> tuple[float, float]:
    """(ms to refuse a 10^6-row Vicon CSV at max_frames 1000, s to read it whole)."""
    from puckapp.capture.io import read_capture
    from puckapp.errors import PuckappError

    path = tmp / "long.csv"
    with open(path, "w") as f:
        f.write("Trajectories\n1000\n,,a,,,b,,\nFrame,Sub Frame,X,Y,Z,X,Y,Z\n,,mm,mm,mm,mm,mm,mm\n")
        f.write("".join(f"{i},0,1.5,-2.5,{i % 997},4,5,6\n" for i in range(1, 1_000_001)))

    def refuse() -> None:
        try:
            read_capture(path, max_frames=1000)
        except PuckappError:
            return
        raise AssertionError("a 10^6-row capture was not refused at max_frames 1000")

    refuse_ms = _median_ms(refuse, 5)
    t0 = time.perf_counter()
    read_capture(path)
    return refuse_ms, time.perf_counter() - t0


def _identification() -> dict:
    """Identify the puck among 2,000 and 10,000 extra static markers (near-linear cost)."""
    import numpy as np

    from puckapp.capture.markerset import THESIS_TRIANGLE, identify_markers
    from puckapp.capture.synth import synthesize_shot

    cap = synthesize_shot(seed=0).capture
    rng = np.random.default_rng(0)
    out = {}
    for extra in (2000, 9990):
        n = cap.n_frames
        others = rng.uniform(-5, 5, (1, extra, 3)) + rng.normal(0, 1e-4, (n, extra, 3))
        xyz = np.concatenate([cap.xyz, others], axis=1)
        labels = cap.labels + tuple(f"x{i}" for i in range(extra))
        out[extra] = _median_ms(lambda: identify_markers(labels, xyz, THESIS_TRIANGLE), 3)
    m_small, m_big = 2000 + cap.n_markers, 9990 + cap.n_markers
    return {"capture_identify_2k_ms": out[2000], "capture_identify_10k_ms": out[9990],
            "capture_identify_per_marker_ratio": (out[9990] / m_big) / (out[2000] / m_small)}
