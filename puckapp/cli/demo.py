"""`puckapp demo`: build a fresh store from the shipped demo session, import it, write the reports."""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from puckapp import jsontext
from puckapp.cli.report_cmd import number_text
from puckapp.errors import PuckappError


def default_demo_dir() -> Path:
    """sessions/demo of a checkout (or editable install); else the installed copy a wheel puts in
    <prefix>/share/puckapp/sessions/demo; else ./sessions/demo."""
    import sys
    import sysconfig

    candidates = [Path(__file__).resolve().parents[2] / "sessions" / "demo"]
    for prefix in (sysconfig.get_path("data"), sys.prefix, sys.base_prefix):
        candidates.append(Path(prefix) / "share" / "puckapp" / "sessions" / "demo")
    for here in candidates:
        if (here / "manifest.json").is_file():
            return here
    return Path("sessions") / "demo"


def register(sub) -> None:
    p = sub.add_parser("demo", help="import the shipped demo session and write its reports",
                       description="Build a fresh database in a temporary data directory from "
                                   "sessions/demo/ (synthetic captures of two players, wrist and slap, "
                                   "near and far, two sessions), import every capture and write each "
                                   "player's PDF accuracy report and staff report, and each session's "
                                   "summary of every player on it.")
    p.add_argument("--out", metavar="FILE.pdf|DIR/",
                   help="the first player's report (the others beside it, under their default "
                        "names), or a folder (ending in / or existing) for every report under its "
                        "default name; default reports/<name>_p<id>_<sessions>[_staff].pdf")
    p.add_argument("--sessions", metavar="DIR", default=None, help="demo session folder (manifest.json)")
    p.add_argument("--data", metavar="DIR", default=None,
                   help="use this (new, empty) data directory instead of a temporary one, and keep it")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def load_manifest(folder: Path) -> dict:
    path = folder / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise PuckappError(f"{path}: no demo manifest (pass --sessions DIR)") from None
    except (OSError, ValueError) as exc:
        raise PuckappError(f"{path}: cannot read the demo manifest ({exc})") from None
    for key in ("players", "sessions", "targets"):
        if key not in manifest:
            raise PuckappError(f"{path}: manifest has no '{key}'")
    return manifest


def split_out(out: str | Path | None) -> tuple[Path | None, Path | None]:
    """(first report's file, folder for the others) from --out: a folder when it ends in a separator,
    exists as one, or has no .pdf suffix; else a file, the others beside it."""
    if out is None:
        return None, None
    text = str(out)
    path = Path(out)
    if text.endswith(("/", "\\")) or path.is_dir() or path.suffix.lower() != ".pdf":
        return None, path
    return path, path.parent


def run_demo(folder: Path, data_dir: Path, out: Path | str | None = None) -> dict:
    """Create players and sessions, import all captures, write each player's report and staff report,
    and each session's summary (into --out's folder when given, see split_out)."""
    from puckapp.physics import air_density
    from puckapp.report.build import write_player_report, write_session_report
    from puckapp.store import TargetSpec, add_player, create_session, open_store
    from puckapp.store.importer import import_captures

    manifest = load_manifest(folder)
    first_out, folder_out = split_out(out)
    t0 = time.perf_counter()
    summary = {"data_dir": str(data_dir), "sessions": [], "reports": {}, "outcomes": {"ok": 0, "excluded": 0, "error": 0}}
    with open_store(data_dir) as store:
        for p in manifest["players"]:
            add_player(store, p["name"], p["hand"])
        targets = [TargetSpec(t["name"], tuple(t["offset"]), t.get("diameter", 0.327), t.get("height", 0.76))
                   for t in manifest["targets"]]
        for sess in manifest["sessions"]:
            s = create_session(store, date=sess["date"], facility=manifest.get("facility", ""),
                               temperature_c=sess.get("temperature"), humidity_pct=sess.get("humidity"),
                               pressure_pa=sess.get("pressure"), density_fn=air_density,
                               reference_marker=manifest.get("reference_marker"), targets=targets)
            groups: dict[tuple, list[Path]] = {}
            for shot in sess["shots"]:
                groups.setdefault((shot["player"], shot["shot_type"], shot["target"]), []).append(folder / shot["file"])
            errors = []
            for (player, kind, target), files in groups.items():
                for o in import_captures(store, files, session_id=s.id, player=player, shot_type=kind, target=target):
                    summary["outcomes"][o.status] += 1
                    if o.status == "error":
                        errors.append(o.message)
            summary["sessions"].append({"id": s.id, "date": s.date, "errors": errors})
        t_import = time.perf_counter() - t0
        for i, p in enumerate(manifest["players"]):
            res = write_player_report(store, p["name"], None, first_out if i == 0 else None,
                                      directory=folder_out)
            staff = write_player_report(store, p["name"], None, None, directory=folder_out, staff=True)
            summary["reports"][p["name"]] = {"pdf": str(res.path), "staff_pdf": str(staff.path),
                                             "n_shots": res.n_shots,
                                             "cells": [c.to_json() for c in res.cells]}
        summary["session_summaries"] = {
            str(sess["id"]): str(write_session_report(store, sess["id"],
                                                      directory=folder_out).path)
            for sess in summary["sessions"]}
    summary["import_s"] = t_import
    summary["total_s"] = time.perf_counter() - t0
    return summary


def run(args: argparse.Namespace) -> int:
    folder = Path(args.sessions) if args.sessions else default_demo_dir()
    if args.data:
        data_dir = Path(args.data)
        if data_dir.exists() and any(data_dir.iterdir()):
            raise PuckappError(f"data directory {data_dir} is not empty: the demo builds a fresh database")
        summary = run_demo(folder, data_dir, args.out)
    else:
        with tempfile.TemporaryDirectory(prefix="puckapp-demo-") as tmp:
            summary = run_demo(folder, Path(tmp), args.out)
            summary["data_dir"] = None
    if args.json:
        print(jsontext.dumps(summary))
        return 0
    n = summary["outcomes"]
    print(f"Demo: {sum(n.values())} captures from {folder}: {n['ok']} analysed, {n['excluded']} excluded "
          f"(thesis exclusion criteria), {n['error']} unreadable; {summary['total_s']:.1f} s")
    for name, rep in summary["reports"].items():
        print(f"\n{name}: {rep['n_shots']} shots -> {rep['pdf']}\n  staff report -> {rep['staff_pdf']}")
        for c in rep["cells"]:
            print(f"  {c['shot_type']:5s} {c['target']:4s}  n={c['n']:2d}  left-right {number_text(c['mean_lr_cm'], 1, 6, True)} cm"
                  f"  vertical {number_text(c['mean_vertical_cm'], 1, 6, True)} cm  radial {number_text(c['mean_radial_cm'], 1, 5)} cm"
                  f"  grouping {number_text(c['grouping_cm'], 1, 5)} cm  on target {number_text(c['on_target_pct'], 0, 3)} %")
    for sid, path in summary.get("session_summaries", {}).items():
        print(f"\nsession {sid} summary (every player, for staff) -> {path}")
    if summary["data_dir"]:
        print(f"\nDatabase kept in {summary['data_dir']} (open it with: puckapp tui --data {summary['data_dir']})")
    return 0
