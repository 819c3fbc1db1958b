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
import time
import uuid
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store import audit
from puckapp.errors import StoreError
from puckapp.store.engine import StoreReadOnly, StoreUnavailable
from puckapp.store.engine import Connection, StoreIntegrityError
from puckapp.store.db import CAPTURES_DIRNAME, SIDECAR_SUFFIX, Store, from_json, next_id, to_json, utc_now
from puckapp.store.models import Player, Shot, check_shot_type, check_status
from puckapp.store.players import get_player
from puckapp.store.records import stored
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


_SELECT = """SELECT s.id, s.player_id, p.name AS player, s.session_id, s.target_id, t.name AS target, s.shot_type,
                    s.capture_sha256, s.capture_file, s.original_name, s.format, s.launch_json,
                    s.prediction_json, s.measured_json, s.status, s.exclusions_json,
                    s.model_options_json, s.extra_json, s.created_at, s.updated_at,
                    s.manual_exclusion, s.manual_excluded_at, s.batch_id
             FROM shots s JOIN players p ON p.id = s.player_id JOIN targets t ON t.id = s.target_id"""


# JSON columns of a shot row: (column, what it must decode to, value when NULL).
_JSON_COLUMNS = (("launch_json", dict, {}), ("prediction_json", (dict, type(None)), None),
                 ("measured_json", (dict, type(None)), None), ("exclusions_json", list, []),
                 ("model_options_json", dict, {}), ("extra_json", dict, {}))


class DamagedShot(PuckappError):
    """A stored shot row whose JSON cannot be read: it is left out of lists (a warning names it)."""

    def __init__(self, shot_id: int, what: str, column: str, detail: str) -> None:
        self.shot_id, self.column, self.detail = shot_id, column, detail
        super().__init__(f"shot {shot_id} ({what}) is damaged: its stored {column} {detail}; it is left out "
                         f"(`puckapp doctor --repair` re-analyses it from its stored capture)")


def decode_columns(r: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON columns of a _SELECT row decoded; DamagedShot naming the first one that is not readable."""
    out: dict[str, Any] = {}
    for column, kind, default in _JSON_COLUMNS:
        text = r[column]
        if text is None:
            out[column] = default
            continue
        try:
            value = json.loads(text, parse_int=_bounded_int)
        except (TypeError, ValueError, RecursionError) as exc:
            detail = f"is not valid JSON ({str(exc).splitlines()[0][:80]})"
            raise DamagedShot(r["id"], f"{r['original_name']}, player {r['player']}", column, detail) from None
        if not isinstance(value, kind):
            raise DamagedShot(r["id"], f"{r['original_name']}, player {r['player']}", column, f"holds a {type(value).__name__}, not the "
                              f"{'list' if kind is list else 'object'} puckapp stores")
        out[column] = value
    return out


def _bounded_int(text: str) -> int:
    """A stored JSON integer; one of more than 30 digits is damage (no stored value is that large)."""
    if len(text) > 31:
        raise ValueError(f"holds a {len(text)}-digit integer")
    return int(text)


def _row(r: Mapping[str, Any]) -> Shot:
    j = decode_columns(r)
    return Shot(id=r["id"], player_id=r["player_id"], player=r["player"], session_id=r["session_id"],
                target_id=r["target_id"], target=r["target"], shot_type=r["shot_type"],
                capture_sha256=r["capture_sha256"], capture_file=r["capture_file"],
                original_name=r["original_name"], format=r["format"], launch=j["launch_json"],
                prediction=j["prediction_json"], measured=j["measured_json"], status=r["status"],
                exclusions=tuple(map(str, j["exclusions_json"])), model_options=j["model_options_json"],
                extra=j["extra_json"], created_at=r["created_at"], updated_at=r["updated_at"] or r["created_at"],
                manual_exclusion=r["manual_exclusion"], manual_excluded_at=r["manual_excluded_at"],
                batch_id=r["batch_id"])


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
    value = stored(value)  # a record (store.records) is stored as its current version's JSON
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


def _shot_id_by_sha(conn: Connection, sha: str) -> int | None:
    row = conn.execute("SELECT id FROM shots WHERE capture_sha256 = ?", (sha,)).fetchone()
    return None if row is None else int(row["id"])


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


def _insert_row(store: Store, conn: Connection, *, who: Player, tgt: Any, kind: str, sha: str, rel: str,
                name: str, cols: Mapping[str, Any], options_json: str, extra_json: str,
                batch_id: int | None, replaces: int | None) -> tuple[int, list[str]]:
    """INSERT the shot row and its audit entry (inside the write transaction); returns its id and the
    capture files of the shot it replaces."""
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
        (shot_id, who.id, tgt.session_id, tgt.id, kind, sha, rel, name,
         cols["format"], cols["launch_json"], cols["prediction_json"], cols["measured_json"],
         cols["status"], cols["exclusions_json"], options_json, extra_json, now, now, batch_id))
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
    return shot_id, old_files


def _add_shot_pg(store: Store, src: Path, *, who: Player, tgt: Any, kind: str, cols: Mapping[str, Any],
                 options_json: str, extra_json: str, name: str, batch_id: int | None,
                 replaces: int | None) -> int:
    """add_shot on PostgreSQL: the capture's bytes and the shot row in one transaction (no shared folder)."""
    try:
        data = src.read_bytes()
    except OSError as exc:
        raise PuckappError(f"{src}: cannot read the capture: {exc.strerror or exc}") from None
    sha = hashlib.sha256(data).hexdigest()
    rel = f"{CAPTURES_DIRNAME}/{sha}{src.suffix.lower()}"
    conn = store.conn
    _hook("copied")
    dup = _shot_id_by_sha(conn, sha)
    if dup is not None:
        raise PuckappError(f"{src}: capture already imported as shot {dup}")
    try:
        with store.transaction():
            dup = _shot_id_by_sha(conn, sha)  # again, under the write lock
            if dup is not None:
                raise PuckappError(f"{src}: capture already imported as shot {dup}")
            conn.execute("INSERT INTO captures (sha256, data, size, created_at) VALUES (?, ?, ?, ?) "
                         "ON CONFLICT (sha256) DO NOTHING", (sha, data, len(data), utc_now()))
            shot_id, _ = _insert_row(store, conn, who=who, tgt=tgt, kind=kind, sha=sha, rel=rel, name=name,
                                     cols=cols, options_json=options_json, extra_json=extra_json,
                                     batch_id=batch_id, replaces=replaces)
            _hook("inserted")
            _hook("renamed")  # the capture is in place (its row), as after SQLite's rename
    except StoreIntegrityError as exc:
        dup = _shot_id_by_sha(conn, sha)
        if dup is not None:
            raise PuckappError(f"{src}: capture already imported as shot {dup}") from None
        raise PuckappError(f"{src}: cannot store the shot: player, session or target "
                           f"was changed meanwhile ({exc})") from None
    return shot_id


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
    if store.is_pg:
        return _add_shot_pg(store, src, who=who, tgt=tgt, kind=kind, cols=cols, options_json=options_json,
                            extra_json=extra_json, name=original_name or src.name, batch_id=batch_id,
                            replaces=replaces)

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
        conn.begin()
        created_final = False
        try:
            dup = _shot_id_by_sha(conn, sha)  # again, under the write lock
            if dup is not None:
                raise PuckappError(f"{src}: capture already imported as shot {dup}")
            shot_id, old_files = _insert_row(
                store, conn, who=who, tgt=tgt, kind=kind, sha=sha, rel=rel, name=original_name or src.name,
                cols=cols, options_json=options_json, extra_json=extra_json, batch_id=batch_id,
                replaces=replaces)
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
            if isinstance(exc, StoreIntegrityError):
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
    except StoreError as exc:  # a damaged page (text that is not UTF-8, ...): read the rows one by one
        if store.engine != "sqlite" or isinstance(exc, (StoreUnavailable, StoreReadOnly)):
            raise
        return _rows_one_by_one(store, cond, params)


def _rows_one_by_one(store: Store, cond: str, params: list) -> list[Shot]:
    """The shots of list_shots read row by row; a row SQLite cannot read is left out with a warning."""
    import warnings

    from puckapp.errors import PuckappWarning

    ids = [int(r["id"]) for r in store.conn.execute(
        "SELECT s.id AS id FROM shots s JOIN players p ON p.id = s.player_id JOIN targets t ON t.id = s.target_id"
        + cond + " ORDER BY s.id", params)]
    out: list[Shot] = []
    for shot_id in ids:
        try:
            row = store.conn.execute(_SELECT + " WHERE s.id = ?", (shot_id,)).fetchone()
        except StoreError as exc:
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
    path = store.data_dir / shot.capture_file
    if store.is_pg and not path.is_file():
        _cache_capture(store, shot.capture_sha256, path)
    return path


def capture_bytes(store: Store, sha: str) -> bytes | None:
    """A PostgreSQL store's capture file by sha256 (None if it holds none)."""
    row = store.conn.execute("SELECT data FROM captures WHERE sha256 = ?", (sha,)).fetchone()
    return None if row is None else bytes(row["data"])


def _cache_capture(store: Store, sha: str, path: Path) -> None:
    """Write a PostgreSQL store's capture into the local cache (atomically; verified by sha256)."""
    data = capture_bytes(store, sha)
    if data is None:
        raise PuckappError(f"{store.where} holds no capture {sha[:12]}…")
    if hashlib.sha256(data).hexdigest() != sha:
        raise PuckappError(f"{store.where}: the stored capture {sha[:12]}… does not match its sha256 "
                           f"(run `puckapp doctor`)")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{TEMP_PREFIX}{uuid.uuid4().hex}{path.suffix}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _delete_shot_rows(conn: Connection, where: str, params: tuple) -> list[str]:
    """Delete shots matching `where` (inside the caller's transaction); returns their capture files.

    PostgreSQL: their capture rows go too (a capture belongs to exactly one shot)."""
    rows = conn.execute(f"SELECT capture_file, capture_sha256 FROM shots WHERE {where}", params).fetchall()
    conn.execute(f"DELETE FROM shots WHERE {where}", params)
    if conn.dialect == "postgresql":
        for r in rows:
            conn.execute("DELETE FROM captures WHERE sha256 = ?", (r["capture_sha256"],))
    return [r["capture_file"] for r in rows]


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
    if store.is_pg:
        with store.transaction() as conn:
            conn.execute("DELETE FROM captures c WHERE NOT EXISTS "
                         "(SELECT 1 FROM shots s WHERE s.capture_sha256 = c.sha256)")
    if not store.captures_dir.is_dir():
        return removed
    with store.transaction() as conn:
        referenced = {r["capture_file"] for r in conn.execute("SELECT capture_file FROM shots")}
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
