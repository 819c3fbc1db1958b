"""Rebuild lost shots from the captures folder: each capture and its assignment file (store.sidecar).

Used by `doctor --repair` when pages, the shots table or the whole database were lost. For every
stored capture no shot refers to, its assignment gives the player, the session (with its setup and
targets), shot type, target, staff exclusion and model options; the capture is re-analysed with
that setup, exactly as the import did, and the shot is stored again under its old id. Players,
sessions and targets that are missing are recreated from the assignment (with their old ids when
free). What cannot be rebuilt (a capture without an assignment, an assignment whose capture is gone
or changed) is reported line by line, never passed over.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store import audit
from puckapp.store.db import CAPTURES_DIRNAME, SIDECAR_SUFFIX, Store, next_id, to_json, utc_now
from puckapp.store.schema import name_key
from puckapp.store.sidecar import read_sidecar, write_sidecar

TEMP_PREFIXES = (".incoming-", ".assign-")


@dataclass(frozen=True)
class RebuildResult:
    """Shots rebuilt (ids), one line per thing done, and one line per capture or assignment not recovered."""

    rebuilt: tuple[int, ...]
    done: tuple[str, ...]
    unrecovered: tuple[str, ...]


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()


def stored_files(data_dir: Path) -> tuple[list[str], list[str]]:
    """(capture files, assignment files) of the captures folder, as paths relative to data_dir."""
    captures, sidecars = [], []
    folder = data_dir / CAPTURES_DIRNAME
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return [], []
    for e in entries:
        if e.name.startswith(TEMP_PREFIXES) or not e.is_file():
            continue
        rel = f"{CAPTURES_DIRNAME}/{e.name}"
        (sidecars if e.name.endswith(SIDECAR_SUFFIX) else captures).append(rel)
    return captures, sidecars


def _ensure_player(store: Store, p: dict[str, Any]) -> tuple[int, str | None]:
    conn = store.conn
    key = name_key(str(p["name"]))
    row = conn.execute("SELECT id FROM players WHERE name_key = ?", (key,)).fetchone()
    if row is not None:
        return int(row["id"]), None
    pid = p.get("id")
    free = isinstance(pid, int) and conn.execute("SELECT 1 FROM players WHERE id = ?", (pid,)).fetchone() is None
    hand = p["hand"] if p.get("hand") in ("L", "R") else "L"
    new = int(conn.execute("INSERT INTO players (id, name, hand, notes, created_at, name_key) VALUES (?, ?, ?, ?, ?, ?) "
                           "RETURNING id",
                           (pid if free else None, str(p["name"]), hand, str(p.get("notes") or ""), utc_now(),
                            key)).fetchone()["id"])
    return new, f"player {p['name']} (id {new})"


def _profile_id(store: Store, name: str | None) -> int | None:
    if not name:
        return None
    row = store.conn.execute("SELECT id FROM profiles WHERE name = ?", (name,)).fetchone()
    return None if row is None else int(row["id"])


def _ensure_session(store: Store, s: dict[str, Any], target_name: str) -> tuple[int, list[str]]:
    """The session of an assignment: the stored one with its id (a missing target added), or recreated."""
    conn = store.conn
    made: list[str] = []
    sid = int(s["id"])
    exists = conn.execute("SELECT 1 FROM sessions WHERE id = ?", (sid,)).fetchone() is not None
    if not exists:
        conn.execute(
            "INSERT INTO sessions (id, date, facility, temperature_c, humidity_pct, pressure_pa, air_density,"
            " reference_marker, notes, created_at, profile_id) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (sid, str(s["date"]), str(s.get("facility") or ""), s.get("temperature_c"), s.get("humidity_pct"),
             s.get("pressure_pa"), s.get("air_density"), s.get("reference_marker"), str(s.get("notes") or ""),
             str(s.get("created_at") or utc_now()), _profile_id(store, s.get("profile"))))
        conn.execute("INSERT INTO id_high_water (name, value) VALUES ('sessions', ?) ON CONFLICT(name) DO UPDATE "
                     "SET value = max(value, excluded.value)", (sid,))
        made.append(f"session {sid} ({s['date']})"
                    + (f"; its model profile '{s['profile']}' is gone, so it uses the default model"
                       if s.get("profile") and _profile_id(store, s.get("profile")) is None else ""))
    have = {str(r["name"]).casefold() for r in conn.execute("SELECT name FROM targets WHERE session_id = ?", (sid,))}
    for t in s["targets"]:
        if str(t["name"]).casefold() in have:
            continue
        tid = t.get("id")
        free = isinstance(tid, int) and conn.execute("SELECT 1 FROM targets WHERE id = ?", (tid,)).fetchone() is None
        dx, dy, dz = (float(v) for v in t["offset_m"])
        conn.execute("INSERT INTO targets (id, session_id, name, dx, dy, dz, diameter_m, height_m) "
                     "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                     (tid if free else None, sid, str(t["name"]), dx, dy, dz, float(t["diameter_m"]),
                      float(t["height_m"])))
        have.add(str(t["name"]).casefold())
        made.append(f"target {t['name']} of session {sid}")
    if target_name.casefold() not in have:
        raise PuckappError(f"its session {sid} has no target '{target_name}'")
    return sid, made


def _analyse(store: Store, capture: Path, session_id: int, target: str, stored_options: dict[str, Any]) -> dict:
    from puckapp.capture.analyze import AnalysisOptions, analyze_capture
    from puckapp.store.importer import ModelOptions, analysis_record
    from puckapp.store.sessions import get_session

    session = get_session(store, session_id)
    tgt = session.target(target)
    model = ModelOptions.from_json(stored_options)
    params = model.params(session.air_density)
    options = AnalysisOptions(target_offset=tuple(tgt.offset), reference_marker=session.reference_marker,
                              target_diameter_m=tgt.diameter_m, target_height_m=tgt.height_m)
    try:
        record = analysis_record(analyze_capture(capture, options, params))
    except PuckappError as exc:
        record = {"status": "error", "exclusions": [f"re-analysis failed: {exc}"], "launch": {},
                  "prediction": None, "measured": None}
    return {"record": record, "options": model.to_json(params.rho), "target_id": tgt.id}


def _insert_shot(store: Store, doc: dict[str, Any], rel: str, player_id: int, session_id: int,
                 analysed: dict) -> int:
    from puckapp.store.shots import _result_columns

    conn = store.conn
    want = doc.get("shot_id")
    free = isinstance(want, int) and conn.execute("SELECT 1 FROM shots WHERE id = ?", (want,)).fetchone() is None
    shot_id = want if free else next_id(conn, "shots")
    conn.execute("INSERT INTO id_high_water (name, value) VALUES ('shots', ?) ON CONFLICT(name) DO UPDATE "
                 "SET value = max(value, excluded.value)", (shot_id,))
    cols = {"format": Path(rel).suffix.lstrip(".") or "unknown", "launch_json": "{}", "prediction_json": None,
            "measured_json": None, "status": "ok", "exclusions_json": "[]"}
    cols.update(_result_columns(analysed["record"]))
    extra_json = to_json(cols.pop("extra", {}), "analysis")
    staff = doc.get("staff_exclusion") or None
    reason = str(staff["reason"]) if isinstance(staff, dict) and staff.get("reason") else None
    status = "excluded" if reason is not None and cols["status"] != "error" else cols["status"]
    now = utc_now()
    first_seen = str(doc.get("first_seen") or now)
    conn.execute(
        "INSERT INTO shots (id, player_id, session_id, target_id, shot_type, capture_sha256, capture_file,"
        " original_name, format, launch_json, prediction_json, measured_json, status, exclusions_json,"
        " model_options_json, extra_json, created_at, updated_at, batch_id, manual_exclusion, manual_excluded_at)"
        " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, NULL, ?, ?)",
        (shot_id, player_id, session_id, analysed["target_id"], doc["shot_type"], doc["capture_sha256"], rel,
         str(doc.get("original_name") or Path(rel).name), cols["format"], cols["launch_json"],
         cols["prediction_json"], cols["measured_json"], status, cols["exclusions_json"],
         to_json(analysed["options"], "model options"), extra_json, first_seen, now,
         reason, (staff or {}).get("at") if reason else None))
    return int(shot_id)


def rebuild_from_captures(store: Store, *, progress=None) -> RebuildResult:
    """Store again every shot whose capture and assignment are in the captures folder but not in the database."""
    data_dir = store.data_dir
    captures, sidecars = stored_files(data_dir)
    referenced = {str(r["capture_file"]) for r in store.conn.execute("SELECT capture_file FROM shots")}
    rebuilt: list[int] = []
    done: list[str] = []
    lost: list[str] = []
    for rel in captures:
        if rel in referenced:
            continue
        side = data_dir / (rel + SIDECAR_SUFFIX)
        capture = data_dir / rel
        if not side.is_file():
            lost.append(f"{rel}: no shot refers to this capture and it has no assignment file "
                        f"({Path(rel).name}{SIDECAR_SUFFIX}), so it cannot be rebuilt; import it again")
            continue
        try:
            doc = read_sidecar(side)
            sha = _sha256(capture)
            if sha != doc["capture_sha256"]:
                raise PuckappError("the capture no longer matches the sha256 its assignment records")
            dup = store.conn.execute("SELECT id FROM shots WHERE capture_sha256 = ?", (sha,)).fetchone()
            if dup is not None:
                raise PuckappError(f"the same capture is stored as shot {dup['id']}")
            with store.transaction():
                player_id, new_player = _ensure_player(store, doc["player"])
                session_id, made = _ensure_session(store, doc["session"], str(doc["target"]["name"]))
                analysed = _analyse(store, capture, session_id, str(doc["target"]["name"]),
                                    doc.get("model_options") or {})
                shot_id = _insert_shot(store, doc, rel, player_id, session_id, analysed)
                audit.record(store.conn, "doctor.rebuild", "shot", [shot_id],
                             f"doctor rebuilt shot {shot_id} ({doc.get('original_name')}) from its capture and "
                             f"assignment file", {"capture_file": rel})
            done += [f"recreated {m}" for m in ([new_player] if new_player else []) + made]
            rebuilt.append(shot_id)
            try:
                from puckapp.store.shots import get_shot

                write_sidecar(store, get_shot(store, shot_id))
            except PuckappError:
                pass
            if progress is not None:
                progress(f"rebuilt shot {shot_id} ({doc.get('original_name')})")
        except (PuckappError, KeyError, TypeError, ValueError) as exc:
            lost.append(f"{rel}: cannot rebuild its shot ({exc})")
    for rel in sidecars:
        capture_rel = rel[:-len(SIDECAR_SUFFIX)]
        if not (data_dir / capture_rel).is_file() and capture_rel not in referenced:
            lost.append(f"{rel}: an assignment whose capture {capture_rel} is gone; the shot cannot be rebuilt")
    if rebuilt:
        done.insert(0, f"rebuilt {len(rebuilt)} shot(s) from the captures folder")
    return RebuildResult(tuple(rebuilt), tuple(done), tuple(lost))
