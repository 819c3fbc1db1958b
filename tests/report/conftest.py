"""Helpers of the report tests: synthetic shots, a store with made-up shots, reading PDFs back."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pypdf
import pytest

from puckapp.analysis.accuracy import ShotPoint
from puckapp.report import ReportData, TargetSpec

DATES = ("2024-01-10", "2024-01-24", "2024-02-07")


def synth(seed=0, players=9, per_cell=10, measured=True, dates=DATES):
    """players x (wrist, slap) x (near, far) x per_cell shots; 9 x 4 x 10 = 360 like the thesis."""
    rng = np.random.default_rng(seed)
    pts = []
    for k in range(players):
        hand = "L" if k % 2 else "R"
        bias = rng.normal(0, 0.15, 2)
        for st in ("wrist", "slap"):
            for tg in ("near", "far"):
                for i in range(per_cell):
                    e = bias + rng.normal(0, 0.3 if tg == "far" else 0.22, 2)
                    m = e + rng.normal(0, 0.03 if tg == "near" else 0.06, 2)
                    pts.append(ShotPoint(
                        st, tg, float(e[0]), float(e[1]),
                        float(rng.normal(29 if st == "slap" else 26, 2)),
                        player=f"P{k + 1:02d}", handedness=hand,
                        session_date=dates[i % len(dates)],
                        measured_x_m=float(m[0]) if measured else None,
                        measured_z_m=float(m[1]) if measured else None,
                        evaluation_y_m=(6.0 if tg == "near" else 10.0) if measured else None))
    return pts


def player_data(pts, player="P01", **kw):
    mine = tuple(p for p in pts if p.player == player)
    kw.setdefault("targets", (TargetSpec("near"), TargetSpec("far")))
    return ReportData(player=player, points=mine, handedness=mine[0].handedness,
                      facility="McConnell Arena", air_conditions="0.2 \u00b0C, 41 % RH", **kw)


def pdf_text(path: Path) -> str:
    """The PDF's text layer as pypdf extracts it, whitespace collapsed."""
    reader = pypdf.PdfReader(str(path))
    return " ".join(" ".join(page.extract_text() or "" for page in reader.pages).split())


def page_texts(path: Path) -> list[str]:
    reader = pypdf.PdfReader(str(path))
    return [" ".join((page.extract_text() or "").split()) for page in reader.pages]


def page_count(path: Path) -> int:
    return len(pypdf.PdfReader(str(path)).pages)


def fonts_of(path: Path) -> dict[str, bool]:
    """Base font name -> embedded (has a font file), over every page's resources."""
    out: dict[str, bool] = {}
    for page in pypdf.PdfReader(str(path)).pages:
        fonts = (page.get("/Resources") or {}).get("/Font") or {}
        for ref in fonts.values():
            f = ref.get_object()
            desc = f.get("/FontDescriptor")
            if desc is None and "/DescendantFonts" in f:
                desc = f["/DescendantFonts"][0].get_object().get("/FontDescriptor")
            desc = desc.get_object() if desc is not None else {}
            out[str(f["/BaseFont"])] = any(k in desc for k in ("/FontFile", "/FontFile2", "/FontFile3"))
    return out


def assert_valid_pdf(path: Path) -> None:
    raw = path.read_bytes()
    assert raw.startswith(b"%PDF-1.") and raw.rstrip().endswith(b"%%EOF")
    assert page_count(path) >= 1


# ----------------------------------------------------------------------------- a store of made-up shots

_counter = itertools.count()


def make_store(tmp_path: Path, players=(("Alex Tremblay", "L"),), dates=("2026-11-14", "2026-12-12")):
    """A fresh store with players and one session per date (targets near and far)."""
    from puckapp.store import TargetSpec as StoreTarget
    from puckapp.store import add_player, create_session, open_store

    store = open_store(tmp_path / "data")
    for name, hand in players:
        add_player(store, name, hand)
    ids = []
    for d in dates:
        s = create_session(store, date=d, facility="Rink 2", temperature_c=0.4, humidity_pct=41.0,
                           pressure_pa=101200.0, air_density=1.2883, reference_marker="REF",
                           targets=[StoreTarget("near", (2.0, 6.0, 0.76)),
                                    StoreTarget("far", (2.0, 13.5, 0.76))])
        ids.append(s.id)
    return store, ids


def add_fake_shot(store, tmp_path: Path, player, session_id: int, x_cm: float = 0.0, z_cm: float = 0.0, *,
                  shot_type="wrist", target="near", status="ok", reasons=(), measured=None,
                  speed=28.0, magnus=False) -> int:
    """Store one shot with a made-up analysis (the capture is a small unique file)."""
    from puckapp.store import add_shot

    cap = tmp_path / "caps" / f"shot{next(_counter)}.csv"
    cap.parent.mkdir(parents=True, exist_ok=True)
    cap.write_text(f"made-up capture {cap.name} {x_cm} {z_cm}\n")
    if status == "ok":
        analysis = {"format": "csv", "status": "ok", "exclusions": [],
                    "launch": {"speed_mps": speed, "spin_rps": 20.0, "aoa_deg": 12.0,
                               "elevation_deg": 7.0, "azimuth_deg": 1.5,
                               "position_m": [0.1, 1.4, 0.2]},
                    "prediction": {"x_cm": x_cm, "z_cm": z_cm, "radial_cm": math.hypot(x_cm, z_cm),
                                   "time_s": 0.21, "hit_ice": False, "plane_y_m": 7.5},
                    "measured": None}
        if measured is not None:
            mx, mz = measured
            analysis["measured"] = {"x_cm": mx, "z_cm": mz, "y_m": 7.5, "time_s": 0.21,
                                    "error_x_cm": x_cm - mx, "error_z_cm": z_cm - mz}
    else:
        analysis = {"format": "csv", "status": status, "exclusions": list(reasons),
                    "launch": {}, "prediction": None, "measured": None,
                    "reason_codes": ["insufficient_data"]}
    return add_shot(store, player=player, session_id=session_id, shot_type=shot_type, target=target,
                    capture_path=cap, analysis=analysis,
                    model_options={"aero": True, "magnus": magnus, "cl_scale": 1.0, "cd_scale": 1.0,
                                   "cm_scale": 1.0, "coefficients": "default", "rho": 1.2883})


@pytest.fixture()
def store_factory(tmp_path):
    opened = []

    def make(**kw):
        store, ids = make_store(tmp_path, **kw)
        opened.append(store)
        return store, ids
    yield make
    for s in opened:
        s.close()
