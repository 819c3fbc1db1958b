"""The watch section of `puckapp bench`: from a capture landing in a watched folder to its stored shot.

watch_latency_ms: median over 5 files of the time from copying a demo capture into a folder that
watch_folder polls (every 0.25 s, as the TUI does) to the shot being stored; watch_import_ms: the
same import called directly (the reference measured beside it); watch_latency_over_import is their
ratio, and the difference is the polling (a file must look the same on two polls before it is read).
Thesis §6 asks for feedback in about a second.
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
    from puckapp.store.watch import DEFAULT_POLL_S, watch_folder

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

            def store_one(path: Path) -> None:
                import_captures(store, [path], session_id=session.id, player="Alex", shot_type="wrist",
                                target="near")

            direct = []
            for f in files[:runs]:
                t0 = time.perf_counter()
                store_one(f)
                direct.append(time.perf_counter() - t0)
            folder = tmp / "incoming"
            folder.mkdir()
            stop = threading.Event()
            landed: dict[str, float] = {}
            lock = threading.Lock()

            def handle(path: Path) -> None:
                with lock:
                    store_one(path)
                landed[path.name] = time.perf_counter()

            th = threading.Thread(target=watch_folder, args=(folder, handle, stop),
                                  kwargs={"poll_s": DEFAULT_POLL_S}, daemon=True)
            th.start()
            time.sleep(2 * DEFAULT_POLL_S)  # files already there when watching starts are left alone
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
                th.join(5)
            stored = len(list_shots(store))
    lat = statistics.median(latency) * 1e3 if latency else float("nan")
    imp = statistics.median(direct) * 1e3
    return {"watch_latency_ms": lat, "watch_import_ms": imp, "watch_latency_over_import": lat / imp,
            "watch_files": len(latency), "watch_stored": stored}
