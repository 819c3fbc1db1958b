"""Shots: all-or-nothing import of a capture plus its analysis, lookups, and re-stored model results.

Import protocol (add_shot), safe against a kill at any point:
1. copy the capture to `captures/.incoming-<uuid><ext>` while hashing it, fsync;
2. BEGIN IMMEDIATE; refuse a sha256 already stored; INSERT the row;
3. os.replace the temp file to `captures/<sha256><ext>`, fsync the directory; COMMIT.
A kill before COMMIT leaves no row (SQLite rolls the transaction back on the next open) and at most
a temp file or an unreferenced `<sha256><ext>` file; neither blocks a later import of the same capture
(the rename overwrites an identical file) and `cleanup_captures` removes them.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import time
import uuid
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store import audit
from puckapp.store.db import CAPTURES_DIRNAME, SIDECAR_SUFFIX, Store, from_json, next_id, to_json, utc_now
from puckapp.store.models import Player, Shot, check_shot_type, check_status
from puckapp.store.players import get_player
from puckapp.store.sessions import get_session

TEMP_PREFIX = ".incoming-"
STALE_TEMP_AFTER_S = 3600.0
_CHUNK = 1 << 20
RESULT_KEYS = ("format", "launch", "prediction", "measured", "status", "exclusions")

# Tests set this to observe or interrupt an import at a stage: "copied", "inserted", "renamed".
_test_hook: Callable[[str], None] | None = None


def _hook(stage: str) -> None:
    if _test_hook is not None:
        _test_hook(stage)


_SELECT = """SELECT s.id, s.player_id, p.name, s.session_id, s.target_id, t.name, s.shot_type,
                    s.capture_sha256, s.capture_file, s.original_name, s.format, s.launch_json,
                    s.prediction_json, s.measured_json, s.status, s.exclusions_json,
                    s.model_options_json, s.extra_json, s.created_at, s.updated_at,
                    s.manual_exclusion, s.manual_excluded_at, s.batch_id
             FROM shots s JOIN players p ON p.id = s.player_id JOIN targets t ON t.id = s.target_id"""


# JSON columns of a shot row: (index in _SELECT, column, what it must decode to, value when NULL).
_JSON_COLUMNS = ((11, "launch_json", dict, {}), (12, "prediction_json", (dict, type(None)), None),
                 (13, "measured_json", (dict, type(None)), None), (15, "exclusions_json", list, []),
                 (16, "model_options_json", dict, {}), (17, "extra_json", dict, {}))


class DamagedShot(PuckappError):
    """A stored shot row whose JSON cannot be read: it is left out of lists (a warning names it)."""

    def __init__(self, shot_id: int, what: str, column: str, detail: str) -> None:
        self.shot_id, self.column, self.detail = shot_id, column, detail
        super().__init__(f"shot {shot_id} ({what}) is damaged: its stored {column} {detail}; it is left out "
                         f"(`puckapp doctor --repair` re-analyses it from its stored capture)")


def decode_columns(r: tuple) -> dict[str, Any]:
    """The JSON columns of a _SELECT row decoded; DamagedShot naming the first one that is not readable."""
    out: dict[str, Any] = {}
    for i, column, kind, default in _JSON_COLUMNS:
        text = r[i]
        if text is None:
            out[column] = default
            continue
        try:
            value = json.loads(text, parse_int=_bounded_int)
        except (TypeError, ValueError, RecursionError) as exc:
            detail = f"is not valid JSON ({str(exc).splitlines()[0][:80]})"
            raise DamagedShot(r[0], f"{r[9]}, player {r[2]}", column, detail) from None
        if not isinstance(value, kind):
            raise DamagedShot(r[0], f"{r[9]}, player {r[2]}", column, f"holds a {type(value).__name__}, not the "
                              f"{'list' if kind is list else 'object'} puckapp stores")
        out[column] = value
    return out


def _bounded_int(text: str) -> int:
    """A stored JSON integer; one of more than 30 digits is damage (no stored value is that large)."""
    if len(text) > 31:
        raise ValueError(f"holds a {len(text)}-digit integer")
    return int(text)


def _row(r: tuple) -> Shot:
    j = decode_columns(r)
    return Shot(id=r[0], player_id=r[1], player=r[2], session_id=r[3], target_id=r[4], target=r[5],
                shot_type=r[6], capture_sha256=r[7], capture_file=r[8], original_name=r[9],
                format=r[10], launch=j["launch_json"], prediction=j["prediction_json"],
                measured=j["measured_json"], status=r[14], exclusions=tuple(map(str, j["exclusions_json"])),
                model_options=j["model_options_json"], extra=j["extra_json"],
                created_at=r[18], updated_at=r[19] or r[18],
                manual_exclusion=r[20], manual_excluded_at=r[21], batch_id=r[22])


def _rows(rows) -> list[Shot]:
    """Shots of rows; a damaged row is left out with a warning naming the shot (the others are unaffected)."""
    import warnings

    from puckapp.errors import PuckappWarning

    out = []
    for r in rows:
        try:
            out.append(_row(r))
        except DamagedShot as exc:
            warnings.warn(PuckappWarning(str(exc)), stacklevel=3)
    return out


def _dict_json(value: Any, what: str, *, nullable: bool) -> str | None:
    if value is None:
        if nullable:
            return None
        value = {}
    text = to_json(value, what)
    if not isinstance(from_json(text), dict):
        raise PuckappError(f"{what} must be a mapping, got {type(value).__name__}")
    return text


def _result_columns(analysis: Mapping[str, Any]) -> dict[str, Any]:
    """Column values for the keys present in `analysis` (see add_shot for the keys)."""
    if not isinstance(analysis, Mapping):
        raise PuckappError(f"analysis must be a mapping, got {type(analysis).__name__}")
    cols: dict[str, Any] = {}
    if "format" in analysis:
        cols["format"] = str(analysis["format"] or "").strip().lower() or "unknown"
    if "launch" in analysis:
        cols["launch_json"] = _dict_json(analysis["launch"], "launch state", nullable=False)
    if "prediction" in analysis:
        cols["prediction_json"] = _dict_json(analysis["prediction"], "prediction", nullable=True)
    if "measured" in analysis:
        cols["measured_json"] = _dict_json(analysis["measured"], "measured position", nullable=True)
    if "status" in analysis or "exclusions" in analysis:
        reasons = analysis.get("exclusions") or []
        if isinstance(reasons, str):
            reasons = [reasons]
        reasons = [str(r) for r in reasons]
        status = analysis.get("status") or ("excluded" if reasons else "ok")
        cols["status"] = check_status(status)
        cols["exclusions_json"] = to_json(reasons, "exclusion reasons")
    extra = {k: v for k, v in analysis.items() if k not in RESULT_KEYS}
    if extra:
        cols["extra"] = from_json(to_json(extra, "analysis"))
    return cols


def _copy_and_hash(src: Path, dst: Path) -> str:
    """Copy src to a new file dst, fsync it, and return the sha256 hex digest of the bytes."""
    digest = hashlib.sha256()
    fd = os.open(dst, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    os.fchmod(fd, 0o600)  # a player's capture: the owner's only, whatever the umask
    with open(src, "rb") as fin, open(fd, "wb") as fout:
        while chunk := fin.read(_CHUNK):
            digest.update(chunk)
            fout.write(chunk)
        fout.flush()
        os.fsync(fout.fileno())
    return digest.hexdigest()


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _shot_id_by_sha(conn: sqlite3.Connection, sha: str) -> int | None:
    row = conn.execute("SELECT id FROM shots WHERE capture_sha256 = ?", (sha,)).fetchone()
    return None if row is None else int(row[0])


def _remove_stale_temps(store: Store, older_than_s: float = STALE_TEMP_AFTER_S) -> list[Path]:
    removed = []
    cutoff = time.time() - older_than_s
    try:
        entries = list(os.scandir(store.captures_dir))
    except OSError:
        return removed
    for entry in entries:
        if entry.name.startswith(TEMP_PREFIX):
            try:
                if entry.stat().st_mtime < cutoff:
                    os.unlink(entry.path)
                    removed.append(Path(entry.path))
            except OSError:
                pass
    return removed


def add_shot(store: Store, *, player: str | int | Player, session_id: int, shot_type: str,
             target: str, capture_path: str | os.PathLike[str], analysis: Mapping[str, Any],
             model_options: Mapping[str, Any], original_name: str | None = None,
             batch_id: int | None = None, replaces: int | None = None) -> int:
    """Copy a capture into the data dir and store it with its analysis, all or nothing; returns the shot id.

    `batch_id` ties the shot to an import batch (see store.corrections.new_batch: undo of the last
    import). `replaces` deletes that shot in the same transaction (watch mode: the file it came
    from was still being written, and this is the complete capture). The import is audited.

    `analysis` keys: format (e.g. 'c3d'; default the file extension), launch (dict), prediction
    (dict: x_m, z_m, radial, time, hit_ice ... or None), measured (dict or None), status
    ('ok'|'excluded'|'error'; default 'excluded' if exclusions else 'ok'), exclusions (list of
    reasons); any other key is kept in Shot.extra. `model_options` is stored as given (e.g.
    {"magnus": False, "aero": True, "scales": {...}, "coefficients": "..."}).
    Raises PuckappError for an unknown player/session/target, a missing file, or a capture whose
    sha256 is already stored ("capture already imported as shot N").
    """
    if store.conn.in_transaction:
        raise RuntimeError("add_shot runs its own transaction; do not call it inside store.transaction()")
    src = Path(capture_path)
    if not src.is_file():
        raise PuckappError(f"{src}: no such capture file")
    kind = check_shot_type(shot_type)
    who = get_player(store, player)
    tgt = get_session(store, session_id).target(target)
    ext = src.suffix.lower()
    cols = {"format": ext.lstrip(".") or "unknown", "launch_json": "{}", "prediction_json": None,
            "measured_json": None, "status": "ok", "exclusions_json": "[]"}
    cols.update(_result_columns(analysis))
    extra_json = to_json(cols.pop("extra", {}), "analysis")
    options_json = _dict_json(model_options, "model options", nullable=False)

    captures = store.captures_dir
    try:
        if not captures.is_dir():
            captures.mkdir(mode=0o700)
            os.chmod(captures, 0o700)
    except FileExistsError:
        pass
    except OSError as exc:
        raise PuckappError(f"cannot create {captures}: {exc.strerror or exc}") from None
    _remove_stale_temps(store)
    tmp = captures / f"{TEMP_PREFIX}{uuid.uuid4().hex}{ext}"
    try:
        sha = _copy_and_hash(src, tmp)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise PuckappError(f"{src}: cannot copy the capture into {captures}: {exc.strerror or exc}") from None
    rel = f"{CAPTURES_DIRNAME}/{sha}{ext}"
    final = store.data_dir / rel
    conn = store.conn
    try:
        _hook("copied")
        dup = _shot_id_by_sha(conn, sha)
        if dup is not None:
            raise PuckappError(f"{src}: capture already imported as shot {dup}")
        conn.execute("BEGIN IMMEDIATE")
        created_final = False
        try:
            dup = _shot_id_by_sha(conn, sha)  # again, under the write lock
            if dup is not None:
                raise PuckappError(f"{src}: capture already imported as shot {dup}")
            now = utc_now()
            old_files: list[str] = []
            if replaces is not None:
                old = get_shot(store, replaces)
                old_files = _delete_shot_rows(conn, "id = ?", (old.id,))
            shot_id = next_id(conn, "shots")
            conn.execute(
                "INSERT INTO shots (id, player_id, session_id, target_id, shot_type, capture_sha256,"
                " capture_file, original_name, format, launch_json, prediction_json, measured_json,"
                " status, exclusions_json, model_options_json, extra_json, created_at, updated_at,"
                " batch_id)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (shot_id, who.id, tgt.session_id, tgt.id, kind, sha, rel, original_name or src.name,
                 cols["format"], cols["launch_json"], cols["prediction_json"], cols["measured_json"],
                 cols["status"], cols["exclusions_json"], options_json, extra_json, now, now, batch_id))
            name = original_name or src.name
            where = f"{who.name}, {kind}, target {tgt.name}, session {tgt.session_id}"
            details = {"file": name, "player": who.name, "shot_type": kind, "target": tgt.name,
                       "session_id": tgt.session_id, "status": cols["status"], "batch_id": batch_id}
            if replaces is not None:
                audit.record(conn, "shot.replace", "shot", [replaces, shot_id],
                             f"shot {replaces} replaced by shot {shot_id} ({name} was still being "
                             f"written when it was first imported): {where}", {**details, "replaced": replaces})
            else:
                audit.record(conn, "shot.import", "shot", [shot_id],
                             f"imported {name} as shot {shot_id}: {where}", details)
            _hook("inserted")
            created_final = not final.exists()
            os.replace(tmp, final)
            _fsync_dir(captures)
            _hook("renamed")
            conn.commit()
            _unlink_captures(store, [f for f in old_files if f != rel])
        except BaseException as exc:
            # Still holding the write lock: nobody else can have committed a row for this file.
            if created_final:
                final.unlink(missing_ok=True)
            if conn.in_transaction:
                conn.rollback()
            if isinstance(exc, sqlite3.IntegrityError):
                dup = _shot_id_by_sha(conn, sha)
                if dup is not None:
                    raise PuckappError(f"{src}: capture already imported as shot {dup}") from None
                raise PuckappError(f"{src}: cannot store the shot: player, session or target "
                                   f"was changed meanwhile ({exc})") from None
            if isinstance(exc, OSError):
                raise PuckappError(f"{src}: cannot move the capture into {captures}: "
                                   f"{exc.strerror or exc}") from None
            raise
    finally:
        tmp.unlink(missing_ok=True)
    return shot_id


def get_shot(store: Store, shot_id: int) -> Shot:
    """A shot by id; PuckappError 'no shot N' if there is none."""
    row = store.conn.execute(_SELECT + " WHERE s.id = ?", (int(shot_id),)).fetchone()
    if row is None:
        raise PuckappError(f"no shot {shot_id}")
    return _row(row)


def list_shots(store: Store, session_id: int | None = None, player: str | int | Player | None = None,
               status: str | None = None) -> list[Shot]:
    """Shots in import order, optionally only one session's, one player's and/or one status."""
    where, params = [], []
    if session_id is not None:
        where.append("s.session_id = ?")
        params.append(get_session(store, session_id).id)
    if player is not None:
        where.append("s.player_id = ?")
        params.append(get_player(store, player).id)
    if status is not None:
        where.append("s.status = ?")
        params.append(check_status(status))
    cond = (" WHERE " + " AND ".join(where) if where else "")
    try:
        return _rows(store.conn.execute(_SELECT + cond + " ORDER BY s.id", params))
    except sqlite3.DatabaseError:  # a damaged page (text that is not UTF-8, ...): read the rows one by one
        return _rows_one_by_one(store, cond, params)


def _rows_one_by_one(store: Store, cond: str, params: list) -> list[Shot]:
    """The shots of list_shots read row by row; a row SQLite cannot read is left out with a warning."""
    import warnings

    from puckapp.errors import PuckappWarning

    ids = [int(r[0]) for r in store.conn.execute(
        "SELECT s.id FROM shots s JOIN players p ON p.id = s.player_id JOIN targets t ON t.id = s.target_id"
        + cond + " ORDER BY s.id", params)]
    out: list[Shot] = []
    for shot_id in ids:
        try:
            row = store.conn.execute(_SELECT + " WHERE s.id = ?", (shot_id,)).fetchone()
        except sqlite3.DatabaseError as exc:
            warnings.warn(PuckappWarning(f"shot {shot_id} is damaged: its stored row cannot be read "
                                         f"({str(exc).splitlines()[0][:100]}); it is left out (`puckapp doctor "
                                         f"--repair` rebuilds it from its capture)"), stacklevel=3)
            continue
        if row is not None:
            out += _rows([row])
    return out


def update_shot_results(store: Store, shot_id: int, analysis: Mapping[str, Any],
                        model_options: Mapping[str, Any] | None = None) -> Shot:
    """Store re-computed results for a stored shot (no re-import); returns the updated Shot.

    Each analysis key present (same keys as add_shot) replaces the stored field; absent keys are
    kept (so a model re-run need not repeat `measured`); `status` and `exclusions` are set together
    (a missing one becomes the default); other keys are merged into Shot.extra.
    model_options=None keeps the stored options.
    """
    cols = _result_columns(analysis)
    with store.transaction() as conn:
        shot = get_shot(store, shot_id)
        if shot.excluded_by_staff and "status" in cols:
            cols["status"] = "excluded"  # the staff's exclusion outlives a re-run of the model
        extra = cols.pop("extra", None)
        if extra is not None:
            cols["extra_json"] = to_json({**shot.extra, **extra}, "analysis")
        if model_options is not None:
            cols["model_options_json"] = _dict_json(model_options, "model options", nullable=False)
        cols["updated_at"] = utc_now()
        assignments = ", ".join(f"{name} = ?" for name in cols)
        conn.execute(f"UPDATE shots SET {assignments} WHERE id = ?", (*cols.values(), shot.id))
    return get_shot(store, shot.id)


def set_shot_status(store: Store, shot_id: int, status: str, reasons: Iterable[str] = ()) -> Shot:
    """Set the automatic status and reasons (analysis results); a staff exclusion is
    store.corrections.exclude_shots, kept apart from these."""
    return update_shot_results(store, shot_id, {"status": status, "exclusions": list(reasons)})


def capture_path_for(store: Store, shot: Shot | int) -> Path:
    """Absolute path of the stored copy of a shot's capture file."""
    if not isinstance(shot, Shot):
        shot = get_shot(store, shot)
    return store.data_dir / shot.capture_file


def _delete_shot_rows(conn: sqlite3.Connection, where: str, params: tuple) -> list[str]:
    """Delete shots matching `where` (inside the caller's transaction); returns their capture files."""
    files = [r[0] for r in conn.execute(f"SELECT capture_file FROM shots WHERE {where}", params)]
    conn.execute(f"DELETE FROM shots WHERE {where}", params)
    return files


def _unlink_captures(store: Store, files: Iterable[str]) -> None:
    for rel in files:
        for name in (rel, rel + SIDECAR_SUFFIX):  # the capture and its assignment (store.sidecar)
            try:
                (store.data_dir / name).unlink(missing_ok=True)
            except OSError:
                pass  # an undeletable copy is an orphan; cleanup_captures retries


def delete_shot(store: Store, shot_id: int) -> None:
    """Delete one shot and its stored capture copy."""
    with store.transaction() as conn:
        shot = get_shot(store, shot_id)
        files = _delete_shot_rows(conn, "id = ?", (shot.id,))
        audit.record(conn, "shot.delete", "shot", [shot.id], f"deleted shot {shot.id} ({shot.original_name})",
                     {"player": shot.player, "session_id": shot.session_id, "file": shot.original_name})
    _unlink_captures(store, files)


def cleanup_captures(store: Store, *, stale_after_s: float = STALE_TEMP_AFTER_S) -> list[Path]:
    """Remove leftovers of interrupted imports: temp files older than `stale_after_s` and capture
    copies no shot refers to. Runs under the write lock, so no import is half-way. Returns removed paths.
    """
    removed = _remove_stale_temps(store, stale_after_s)
    if not store.captures_dir.is_dir():
        return removed
    with store.transaction() as conn:
        referenced = {r[0] for r in conn.execute("SELECT capture_file FROM shots")}
        for entry in os.scandir(store.captures_dir):
            rel = f"{CAPTURES_DIRNAME}/{entry.name}"
            if entry.name.endswith(SIDECAR_SUFFIX):  # an assignment: removed with its capture (below)
                rel = rel[:-len(SIDECAR_SUFFIX)]
            if entry.is_file() and not entry.name.startswith(TEMP_PREFIX) and rel not in referenced:
                try:
                    os.unlink(entry.path)
                    removed.append(Path(entry.path))
                except OSError:
                    pass
    return removed
