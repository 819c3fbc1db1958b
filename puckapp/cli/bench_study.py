"""Bench sections: a 360-shot study (import + all reports) and a 10^6-shot batch in bounded memory."""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path


def _rss_mb() -> float:
    """Peak resident set size of this process so far, MB.

    /proc's VmHWM, where there is one: ru_maxrss of a process started with vfork (as subprocess
    does) starts at its parent's peak, so a child would report the bench's own memory."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux reports KiB


def _reader_rss_mb() -> float:
    """Peak resident set size of the isolated C3D reader process (0 if none is running), MB."""
    from puckapp.capture import isolate

    pid = isolate.worker().pid
    if pid is None:
        return 0.0
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def make_study(folder: Path, n_players: int = 9, per_player: int = 40, seed: int = 11) -> list[dict]:
    """Synthesise a thesis-sized study (9 players x 40 shots, Table 1 protocol) as capture files."""
    from puckapp.capture.io import write_capture
    from puckapp.capture.synth import EXTENSIONS, synthesize_shot
    from puckapp.physics import ModelParams
    from puckapp.physics.launchset import draw_shots

    protocol = [("wrist", "near")] * 20 + [("wrist", "far")] * 5 + [("slap", "near")] * 10 + [("slap", "far")] * 5
    shots = draw_shots(n_players * per_player, seed)
    formats = ("vicon-csv", "c3d", "qtm-tsv")
    rows = []
    for i, s in enumerate(shots):
        player = f"P{i // per_player + 1:02d}"
        hand = "L" if (i // per_player) % 3 else "R"  # six left-handed, three right-handed, as in the thesis
        kind, target = protocol[i % per_player % len(protocol)]
        fmt = formats[i % 3]
        launch = s.launch if (s.spin_rps > 0) == (hand == "L") else _mirror_spin(s.launch)
        syn = synthesize_shot(launch, params=ModelParams(), seed=i, reference_position=(-2.0, 1.5, 0.0),
                              reference_label="REF", fmt=fmt, flight_s=0.12)
        path = folder / f"{player}_{i:03d}.{EXTENSIONS[fmt]}"
        write_capture(syn.capture, path, fmt)
        rows.append({"path": path, "player": player, "hand": hand, "shot_type": kind, "target": target})
    return rows


def _mirror_spin(launch):
    """The same launch with the spin reversed (a shooter of the other hand)."""
    from puckapp.physics import LaunchState

    return LaunchState(launch.position, launch.velocity, launch.orientation, tuple(-w for w in launch.omega))


def bench_study(args=None, *, n_players: int = 9, per_player: int = 40) -> dict:
    """The 360-shot study, measured in a fresh Python process so that its peak memory is its own.

    In this process the earlier bench sections (2000-shot batches, the FMU) would set the peak.
    """
    import json
    import subprocess
    import sys

    code = ("import json; from puckapp.cli.bench_study import measure_study; "
            f"print(json.dumps(measure_study({int(n_players)}, {int(per_player)})))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"the study bench's process failed: {tail}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def measure_study(n_players: int = 9, per_player: int = 40) -> dict:
    """Import a 360-shot study into a fresh store and write all nine reports, timed end to end.

    The reference is the floor under it measured in the same run: reading the 360 files alone.
    """
    from puckapp.capture.io import read_capture
    from puckapp.report.build import write_player_report
    from puckapp.store import TargetSpec, add_player, create_session, open_store
    from puckapp.store.importer import import_captures

    with tempfile.TemporaryDirectory(prefix="puckapp-bench-") as tmp:
        tmp = Path(tmp)
        (tmp / "caps").mkdir()
        rows = make_study(tmp / "caps", n_players, per_player)
        t0 = time.perf_counter()
        for r in rows:
            read_capture(r["path"])
        t_read = time.perf_counter() - t0
        rss_before = _rss_mb()
        t0 = time.perf_counter()
        with open_store(tmp / "data") as store:
            for p in sorted({(r["player"], r["hand"]) for r in rows}):
                add_player(store, *p)
            s = create_session(store, date="2026-12-13", reference_marker="REF",
                               targets=[TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))])
            groups: dict = {}
            for r in rows:
                groups.setdefault((r["player"], r["shot_type"], r["target"]), []).append(r["path"])
            outcomes = []
            for (player, kind, target), files in groups.items():
                outcomes += import_captures(store, files, session_id=s.id, player=player, shot_type=kind,
                                            target=target)
            t_import = time.perf_counter() - t0
            for player in sorted({r["player"] for r in rows}):
                write_player_report(store, player, s.id, tmp / "reports" / f"{player}.pdf")
        total = time.perf_counter() - t0
    peak = max(_rss_mb(), rss_before)
    reader = _reader_rss_mb()
    return {"study_shots": len(rows), "study_ok": sum(o.status == "ok" for o in outcomes),
            "study_import_s": t_import, "study_reports_s": total - t_import, "study_total_s": total,
            "study_read_only_s": t_read, "study_total_over_read": total / t_read,
            "study_peak_rss_mb": peak, "study_reader_peak_rss_mb": reader,
            "study_peak_rss_with_reader_mb": peak + reader}


def bench_million(args=None) -> dict:
    """Fly 10^6 launch states to a 10 m plane in chunks; report time and the peak resident memory."""
    import numpy as np

    from puckapp.physics import Stop, launches_to_arrays, simulate_batch
    from puckapp.physics.launchset import draw_shots

    n = 1_000_000
    base = launches_to_arrays([s.launch for s in draw_shots(1000, seed=5)])
    reps = n // 1000
    arrays = tuple(np.tile(a, (reps, 1)) for a in base)
    t0 = time.perf_counter()
    res = simulate_batch(*arrays, stop=Stop(plane_y=10.0), chunk=8192)
    dt = time.perf_counter() - t0
    return {"million_shots": n, "million_s": dt, "million_shots_per_s": n / dt,
            "million_reached_plane": int(sum(s == "plane" for s in res.stopped_by)),
            "million_peak_rss_mb": _rss_mb()}
