"""Bench section: the player and staff PDF reports of a player with 500 shots, from the store.

The budget is one second per report. The reference beside it, measured in the same run, is the
floor of any ReportLab document here: a one-page PDF with the same embedded font and one table.
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

REPORT_SHOTS = 500
BUDGET_S = 1.0


def _store_with_shots(folder: Path, n: int):
    """A store with one player whose n shots (two sessions, wrist and slap, near and far, half of
    them measured) carry made-up analysis results; the captures are small placeholder files."""
    from puckapp.store import TargetSpec, add_player, add_shot, create_session, open_store

    store = open_store(folder / "data")
    add_player(store, "Bench Player", "L")
    add_player(store, "Other Player", "R")
    targets = [TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))]
    sessions = [create_session(store, date=d, reference_marker="REF", targets=targets).id
                for d in ("2026-11-14", "2026-12-12")]
    rng = np.random.default_rng(10)
    caps = folder / "caps"
    caps.mkdir()
    options = {"aero": True, "magnus": False, "cl_scale": 1.0, "cd_scale": 1.0, "cm_scale": 1.0,
               "coefficients": "default"}
    for i in range(n + n // 10):
        x, z = float(rng.normal(-4, 25)), float(rng.normal(8, 18))
        cap = caps / f"{i}.csv"
        cap.write_text(f"bench shot {i}\n")
        measured = None
        if i % 2:
            mx, mz = x - 1.2 + float(rng.normal(0, 0.5)), z + 0.3 + float(rng.normal(0, 0.4))
            measured = {"x_cm": mx, "z_cm": mz, "y_m": 7.5, "error_x_cm": x - mx, "error_z_cm": z - mz}
        analysis = {"format": "csv", "status": "ok", "exclusions": [],
                    "launch": {"speed_mps": float(rng.normal(28, 2))},
                    "prediction": {"x_cm": x, "z_cm": z, "radial_cm": math.hypot(x, z),
                                   "time_s": 0.21, "hit_ice": False, "plane_y_m": 7.5},
                    "measured": measured}
        add_shot(store, player="Bench Player" if i < n else "Other Player",
                 session_id=sessions[1] if i % 5 else sessions[0],
                 shot_type="wrist" if i % 3 else "slap", target="near" if i % 4 else "far",
                 capture_path=cap, analysis=analysis, model_options=options)
    return store, sessions


def _floor_pdf(path: Path) -> None:
    """The reference: a one-page document with the report's embedded font and one small table."""
    from reportlab.lib.pagesizes import A4
    from reportlab.lib.styles import ParagraphStyle
    from reportlab.platypus import Paragraph, SimpleDocTemplate, Table

    from puckapp.report.text import FONT, register_fonts

    register_fonts()
    style = ParagraphStyle("p", fontName=FONT, fontSize=10)
    doc = SimpleDocTemplate(str(path), pagesize=A4, initialFontName=FONT)
    doc.build([Paragraph("Shooting Accuracy Report", style),
               Table([[f"{r}.{c}" for c in range(5)] for r in range(10)],
                     style=[("FONT", (0, 0), (-1, -1), FONT, 9)])])


def _median_time(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_report(args=None) -> dict:
    """Median time of a 500-shot player report and staff report (store to PDF), of the session
    summary of the session holding most of them, and the floor."""
    from puckapp.report.build import write_player_report, write_session_report

    with tempfile.TemporaryDirectory(prefix="puckapp-bench-report-") as tmp:
        tmp = Path(tmp)
        store, sessions = _store_with_shots(tmp, REPORT_SHOTS)
        with store:
            out = tmp / "reports"
            write_player_report(store, "Bench Player", sessions[1], directory=out)   # warm-up
            t_floor = _median_time(lambda: _floor_pdf(tmp / "floor.pdf"))
            t_player = _median_time(lambda: write_player_report(store, "Bench Player",
                                                                directory=out))
            t_staff = _median_time(lambda: write_player_report(store, "Bench Player",
                                                               directory=out, staff=True))
            t_summary = _median_time(lambda: write_session_report(store, sessions[1], directory=out))
            n = write_player_report(store, "Bench Player", directory=out, write_pdf=False).n_shots
            n_summary = write_session_report(store, sessions[1], write_pdf=False).n_shots
    return {"report_shots": n, "report_player_s": t_player, "report_staff_s": t_staff,
            "report_floor_s": t_floor, "report_player_over_floor": t_player / t_floor,
            "report_staff_over_floor": t_staff / t_floor,
            "report_summary_shots": n_summary, "report_summary_s": t_summary,
            "report_summary_over_floor": t_summary / t_floor,
            "report_under_1s": bool(max(t_player, t_staff) < BUDGET_S)}
