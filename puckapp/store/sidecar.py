"""Each stored capture carries its assignment beside it, so the captures folder alone can rebuild the store.

`captures/<sha256><ext>.assign.json` holds what the database knows about the shot that is not in the
capture itself: its id, player (name, id, hand), session with its whole setup (date, facility, air,
reference marker, targets, model profile name), shot type, target, the staff's exclusion and reason,
the model options, and when the capture was first seen. It is written atomically (a temp file, fsync,
rename) when the shot is stored and again after every correction of it (move, exclude, include, a
session edit); it goes with the capture when the shot is deleted. `doctor --repair` (store.rebuild)
reads these files when pages, the shots table or the whole database are lost.
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from puckapp import jsontext
from puckapp.errors import PuckappError
from puckapp.store.db import PRIVATE_FILE_MODE, SIDECAR_SUFFIX, Store, utc_now
from puckapp.store.models import Session, Shot

FORMAT_KEY = "puckapp_assignment"
FORMAT_VERSION = 1
MAX_SIDECAR_BYTES = 1 << 20


def sidecar_path(data_dir: Path, capture_file: str) -> Path:
    """Where the assignment of the capture stored at `capture_file` (relative to data_dir) lives."""
    return data_dir / (capture_file + SIDECAR_SUFFIX)


def _session_dict(session: Session) -> dict[str, Any]:
    return {"id": session.id, "date": session.date, "facility": session.facility,
            "temperature_c": session.temperature_c, "humidity_pct": session.humidity_pct,
            "pressure_pa": session.pressure_pa, "air_density": session.air_density,
            "reference_marker": session.reference_marker, "notes": session.notes,
            "created_at": session.created_at, "profile": session.profile,
            "targets": [{"id": t.id, "name": t.name, "offset_m": list(t.offset), "diameter_m": t.diameter_m,
                         "height_m": t.height_m} for t in session.targets]}


def assignment(store: Store, shot: Shot) -> dict[str, Any]:
    """The assignment record of a stored shot (what rebuild needs besides the capture bytes)."""
    from puckapp.store.players import get_player
    from puckapp.store.sessions import get_session

    player = get_player(store, shot.player_id)
    session = get_session(store, shot.session_id)
    options = {k: v for k, v in (shot.model_options or {}).items() if k != "coefficient_table"}
    return {FORMAT_KEY: FORMAT_VERSION, "shot_id": shot.id, "capture_file": shot.capture_file,
            "capture_sha256": shot.capture_sha256, "original_name": shot.original_name, "format": shot.format,
            "player": {"id": player.id, "name": player.name, "hand": player.hand, "notes": player.notes},
            "session": _session_dict(session), "shot_type": shot.shot_type,
            "target": {"id": shot.target_id, "name": shot.target},
            "staff_exclusion": ({"reason": shot.manual_exclusion, "at": shot.manual_excluded_at}
                                if shot.manual_exclusion is not None else None),
            "first_seen": shot.created_at, "batch_id": shot.batch_id, "model_options": options}


def write_sidecar(store: Store, shot: Shot) -> Path:
    """Write (atomically, mode 0600) the assignment file of one stored shot; returns its path."""
    path = sidecar_path(store.data_dir, shot.capture_file)
    record = {**assignment(store, shot), "written_at": utc_now()}
    text = jsontext.dumps(record, ensure_ascii=False, indent=1, sort_keys=True) + "\n"
    tmp = path.with_name(f".assign-{uuid.uuid4().hex}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, PRIVATE_FILE_MODE)
        with open(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise PuckappError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def refresh_sidecars(store: Store, shot_ids: Iterable[int]) -> list[str]:
    """Rewrite the assignment files of these shots from the database; returns one line per failure.

    Called after a correction committed: a failure here never undoes it (doctor reports a stale or
    missing assignment and --repair rewrites it)."""
    from puckapp.store.shots import get_shot

    problems: list[str] = []
    if store.engine != "sqlite":
        return problems  # PostgreSQL keeps captures and assignments in the database itself: no files
    for shot_id in shot_ids:
        try:
            write_sidecar(store, get_shot(store, shot_id))
        except PuckappError as exc:
            problems.append(str(exc))
    if problems:
        import warnings

        from puckapp.errors import PuckappWarning

        warnings.warn(PuckappWarning(f"{len(problems)} assignment file(s) not updated ({problems[0]}); "
                                     f"`puckapp doctor --repair` rewrites them"), stacklevel=2)
    return problems


def session_shot_ids(store: Store, session_id: int) -> list[int]:
    return [int(r["id"]) for r in store.conn.execute("SELECT id FROM shots WHERE session_id = ?", (session_id,))]


def player_shot_ids(store: Store, player_id: int) -> list[int]:
    return [int(r["id"]) for r in store.conn.execute("SELECT id FROM shots WHERE player_id = ?", (player_id,))]


def read_sidecar(path: Path) -> dict[str, Any]:
    """An assignment file's record, checked for the keys rebuild needs; PuckappError naming the problem."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_SIDECAR_BYTES + 1)
    except OSError as exc:
        raise PuckappError(f"{path.name}: cannot read ({exc.strerror or exc})") from None
    if len(raw) > MAX_SIDECAR_BYTES:
        raise PuckappError(f"{path.name}: larger than {MAX_SIDECAR_BYTES} bytes, not an assignment file")
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise PuckappError(f"{path.name}: not readable JSON ({str(exc).splitlines()[0][:80]})") from None
    if not isinstance(doc, dict) or doc.get(FORMAT_KEY) != FORMAT_VERSION:
        raise PuckappError(f"{path.name}: not a puckapp assignment file (version {FORMAT_VERSION})")
    try:
        _check(doc)
    except (KeyError, TypeError, ValueError) as exc:
        raise PuckappError(f"{path.name}: assignment is incomplete or damaged ({type(exc).__name__}: "
                           f"{str(exc)[:80]})") from None
    return doc


def _check(doc: dict[str, Any]) -> None:
    int(doc["shot_id"])
    str(doc["capture_sha256"])
    player, session = doc["player"], doc["session"]
    str(player["name"]), str(player["hand"])
    int(session["id"]), str(session["date"])
    for t in session["targets"]:
        str(t["name"]), [float(v) for v in t["offset_m"]], float(t["diameter_m"]), float(t["height_m"])
    if doc["shot_type"] not in ("wrist", "slap"):
        raise ValueError(f"shot type {doc['shot_type']!r}")
    str(doc["target"]["name"])
    if not isinstance(doc.get("model_options") or {}, dict):
        raise TypeError("model_options is not an object")
