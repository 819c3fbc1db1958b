"""The watch section of `puckapp bench`: from a capture landing in a watched folder to its stored shot.

watch_latency_ms: median over 5 files of the time from copying a demo capture into a folder that
watch_loop watches (polling every 0.25 s, as the TUI does) to its outcome; watch_import_ms: the same
import called directly (the reference measured beside it); watch_latency_over_import is their ratio.
The difference is mostly the settle time (watch_settle_s: a file must stay unchanged that long
before it is read, so a capture still being exported is not read half-written). Thesis §6 asks for
feedback in about a second.
"""

from __future__ import annotations

import shutil
import statistics
import tempfile
import threading
import time
from pathlib import Path


def bench_watch(args=None, runs: int = 5) -> dict:
    from puckapp.store import TargetSpec, add_player, create_session, list_shots, open_store
    from puckapp.store.importer import import_captures
    from puckapp.store.watch import DEFAULT_POLL_S, DEFAULT_SETTLE_S, Assignment, watch_loop

    demo = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"
    files = sorted(demo.glob("*.csv"))[: 2 * runs]
    if len(files) < 2 * runs:
        return {"watch_skipped": "demo captures not found"}
    with tempfile.TemporaryDirectory(prefix="puckapp-bench-watch-") as tmp:
        tmp = Path(tmp)
        with open_store(tmp / "data") as store:
            add_player(store, "Alex", "L")
            session = create_session(store, date="2026-12-13", reference_marker="REF",
                                     targets=[TargetSpec("near", (2.0, 6.0, 0.76))])
            direct = []
            for f in files[:runs]:
                t0 = time.perf_counter()
                import_captures(store, [f], session_id=session.id, player="Alex", shot_type="wrist",
                                target="near")
                direct.append(time.perf_counter() - t0)
            folder = tmp / "incoming"
            folder.mkdir()
            stop = threading.Event()
            landed: dict[str, float] = {}

            def outcome(o) -> None:
                landed[Path(o.file).name] = time.perf_counter()

            th = threading.Thread(target=watch_loop, daemon=True,
                                  args=(store, folder, Assignment(session.id, "Alex", "wrist", "near"), stop,
                                        outcome), kwargs={"poll_s": DEFAULT_POLL_S})
            th.start()
            time.sleep(2 * DEFAULT_POLL_S)
            latency = []
            try:
                for f in files[runs:]:
                    t0 = time.perf_counter()
                    shutil.copy(f, folder / f.name)
                    while f.name not in landed and time.perf_counter() - t0 < 30:
                        time.sleep(0.005)
                    if f.name in landed:
                        latency.append(landed[f.name] - t0)
            finally:
                stop.set()
                th.join(10)
            stored = len(list_shots(store))
    lat = statistics.median(latency) * 1e3 if latency else float("nan")
    imp = statistics.median(direct) * 1e3
    return {"watch_latency_ms": lat, "watch_import_ms": imp, "watch_latency_over_import": lat / imp,
            "watch_settle_s": DEFAULT_SETTLE_S, "watch_files": len(latency), "watch_stored": stored}
