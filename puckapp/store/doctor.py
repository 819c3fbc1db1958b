"""Check a store for damage and repair what can be repaired (`puckapp doctor`).

Checks: the database file (present, not empty beside stored captures, SQLite at all), PRAGMA
integrity_check, PRAGMA foreign_key_check, the schema version and layout, the JSON of every shot,
audit-log, settings and profile row, every shot's capture copy (present, sha256 as stored), capture copies no shot refers to, temp
files of interrupted imports, and player names that only Unicode case folding tells apart.

Repairs (repair_store):
- a structurally damaged database (integrity_check fails) is salvaged: every row that can still be
  read is copied into a new database file, which replaces the damaged one; the damaged file is kept
  beside it as puckapp.sqlite3.damaged-<time> (nothing is deleted);
- a shot row whose JSON cannot be read is re-analysed from its stored capture with its session's
  target and its stored (or, if those are damaged too, the default) model options;
- a damaged audit entry or profile statistics column is emptied (the rest of the row is kept), a
  damaged remembered setting is forgotten; a profile whose parameters are lost is reported;
- temp files of interrupted imports are removed.
What cannot be repaired (a missing or changed capture, a lost database, rows pointing at deleted
players) is reported, and left for a person to decide.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from puckapp.errors import PuckappError
from puckapp.store.db import (CAPTURES_DIRNAME, DB_FILENAME, SIDECAR_SUFFIX, SQLITE_MAX_DB_PATH, expected_schema,
                              migrate, quick_check, schema_problems, stored_capture_count, to_json, utc_now)
from puckapp.store.schema import LATEST_VERSION, name_key

_JSON = (("launch_json", dict), ("prediction_json", (dict, type(None))), ("measured_json", (dict, type(None))),
         ("exclusions_json", list), ("model_options_json", dict), ("extra_json", dict))
# The JSON columns of the other tables, and how a damaged one is repaired: "reset" to the column's
# empty value (an audit entry keeps its summary line, a profile its parameters), "forget" the row (a
# remembered setting), or None: a person must decide (a profile's lost parameters).
_OTHER_JSON = (("audit_log", "id", "summary", (("entity_ids_json", list, "reset"), ("details_json", dict, "reset"))),
               ("settings", "key", "key", (("value_json", object, "forget"),)),
               ("profiles", "id", "name", (("parameters_json", dict, None), ("fit_json", dict, "reset"),
                                           ("sessions_json", list, "reset"))))
_FIRST_TABLES = ("players", "sessions", "targets", "shots")  # reported first; every table is copied
TEMP_PREFIX = ".incoming-"


@dataclass(frozen=True)
class Finding:
    """One problem: kind (integrity, foreign_key, schema, json, capture_missing, capture_changed,
    orphan_capture, temp_file, name_clash, database), a one-line message, and whether repair fixes it."""

    kind: str
    message: str
    shot_id: int | None = None
    repairable: bool = False
    table: str | None = None  # for a damaged row of another table than shots: which, and its id
    row_id: int | str | None = None  # a settings row's id is its key

    def to_json(self) -> dict:
        return {"kind": self.kind, "message": self.message, "shot_id": self.shot_id, "repairable": self.repairable,
                "table": self.table or ("shots" if self.shot_id is not None else None),
                "row_id": self.row_id if self.row_id is not None else self.shot_id}


@dataclass(frozen=True)
class DoctorReport:
    data_dir: Path
    counts: dict[str, int]
    findings: tuple[Finding, ...]
    repaired: tuple[str, ...] = ()
    checks: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=())

    @property
    def healthy(self) -> bool:
        """No finding but privacy warnings: a capture no shot refers to is a problem too (a lost shot)."""
        return not any(f.kind != "privacy" for f in self.findings)

    def to_json(self) -> dict:
        return {"data_dir": str(self.data_dir), "healthy": self.healthy, "counts": self.counts,
                "checks": list(self.checks), "findings": [f.to_json() for f in self.findings],
                "repaired": list(self.repaired), "notes": list(self.notes)}


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()


def _connect_ro(db_path: Path) -> sqlite3.Connection:
    uri = db_path.resolve().as_uri()
    try:
        conn = sqlite3.connect(f"{uri}?mode=ro", uri=True, isolation_level=None)
        conn.execute("SELECT count(*) FROM sqlite_master").fetchone()
        return conn
    except sqlite3.OperationalError:
        conn = sqlite3.connect(f"{uri}?immutable=1", uri=True, isolation_level=None)
        conn.execute("SELECT count(*) FROM sqlite_master").fetchone()
        return conn


def _decode_problem(text: str | None, kind) -> str | None:
    """Why a stored JSON column cannot be used, or None."""
    if text is None:
        return None
    from puckapp.store.shots import _bounded_int

    try:
        value = json.loads(text, parse_int=_bounded_int)
    except (TypeError, ValueError, RecursionError) as exc:
        return f"is not valid JSON ({str(exc).splitlines()[0][:80]})"
    if not isinstance(value, kind):
        return f"holds a {type(value).__name__}, not the {'list' if kind is list else 'object'} puckapp stores"
    return None


def check_store(data_dir: str | os.PathLike[str]) -> DoctorReport:
    """Every check, nothing changed."""
    path = Path(data_dir).expanduser()
    db_path = path / DB_FILENAME
    findings: list[Finding] = []
    checks: list[str] = []
    counts: dict[str, int] = {"captures": stored_capture_count(path)}
    if len(os.fsencode(os.path.abspath(db_path))) > SQLITE_MAX_DB_PATH:
        raise PuckappError(f"data directory {path} is too long: SQLite opens database paths of at most "
                           f"{SQLITE_MAX_DB_PATH} bytes")
    if not path.is_dir():
        raise PuckappError(f"data directory {path} does not exist")
    size = db_path.stat().st_size if db_path.exists() else None
    rebuildable = _assignment_count(path)
    how = (f"; doctor --repair rebuilds it from the {rebuildable} assignment file(s) beside the captures"
           if rebuildable else "; restore it from a backup")
    findings += _privacy(path)
    if not size:
        state = "is missing" if size is None else "is empty (0 bytes)"
        if counts["captures"]:
            findings.append(Finding("database", f"database {db_path} {state} but {path / CAPTURES_DIRNAME} holds "
                                                f"{counts['captures']} capture file(s){how}",
                                    repairable=bool(rebuildable)))
        else:
            findings.append(Finding("database", f"database {db_path} {state}: no store here yet"))
        return DoctorReport(path, counts, tuple(findings), checks=("database file",))
    conn = None
    try:
        conn = _connect_ro(db_path)
        try:
            problems = [str(r[0]) for r in conn.execute("PRAGMA integrity_check(100)").fetchall()]
        except sqlite3.DatabaseError as exc:
            if "not a database" in str(exc):
                raise
            problems = [str(exc)]
    except sqlite3.DatabaseError as exc:
        if conn is not None:
            conn.close()
        findings.append(Finding("database", f"database {db_path} cannot be opened ({exc}){how}",
                                repairable=bool(rebuildable)))
        return DoctorReport(path, counts, tuple(findings), checks=("database file",))
    try:
        checks.append("integrity_check")
        if problems != ["ok"]:
            for p in problems[:10]:
                findings.append(Finding("integrity", f"integrity_check: {p}", repairable=True))
            if len(problems) > 10:
                findings.append(Finding("integrity", f"integrity_check: {len(problems) - 10} more problem(s)",
                                        repairable=True))
        version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        counts["schema_version"] = version
        checks.append("schema")
        if version > LATEST_VERSION:
            findings.append(Finding("schema", f"schema version {version} is newer than this puckapp ({LATEST_VERSION})"))
        elif version == LATEST_VERSION:
            for p in schema_problems(conn):
                findings.append(Finding("schema", p))
        try:
            fk = conn.execute("PRAGMA foreign_key_check").fetchall()
        except sqlite3.DatabaseError as exc:
            fk = []
            findings.append(Finding("integrity", f"foreign_key_check could not run ({exc})", repairable=True))
        checks.append("foreign keys")
        for table, rowid, parent, _ in fk[:20]:
            findings.append(Finding("foreign_key", f"{table} row {rowid} refers to a {parent} row that does not exist",
                                    shot_id=rowid if table == "shots" else None))
        findings += _check_rows(conn, path, counts, checks)
    finally:
        conn.close()
    findings += _check_files(path, counts, checks)
    return DoctorReport(path, counts, tuple(findings), checks=tuple(checks))


def _assignment_count(path: Path) -> int:
    from puckapp.store.rebuild import stored_files

    captures, sidecars = stored_files(path)
    have = set(captures)
    return sum(1 for s in sidecars if s[:-len(SIDECAR_SUFFIX)] in have)


def _privacy(path: Path) -> list[Finding]:
    """A data directory (or its captures folder) that other accounts on this computer can read."""
    out = []
    for p in (path, path / CAPTURES_DIRNAME):
        try:
            mode = p.stat().st_mode
        except OSError:
            continue
        if mode & 0o077 and os.name == "posix":
            out.append(Finding("privacy", f"{p} can be read by other accounts on this computer (mode "
                                          f"{mode & 0o777:o}); players' data should be the owner's only: "
                                          f"chmod -R go-rwx {p} (doctor --repair does it)", repairable=True))
    return out


def _check_rows(conn: sqlite3.Connection, path: Path, counts: dict, checks: list[str]) -> list[Finding]:
    out: list[Finding] = []
    for table in ("players", "sessions"):
        try:
            counts[table] = int(conn.execute(f"SELECT count(*) FROM {table}").fetchone()[0])
        except sqlite3.DatabaseError as exc:
            out.append(Finding("integrity", f"cannot count {table} ({exc})", repairable=True))
    try:
        for pid, name, key in conn.execute("SELECT id, name, name_key FROM players"):
            if key is not None and "\x00" in key:
                out.append(Finding("name_clash", f"player {pid} {name!r} has the same name as another player "
                                                 f"under Unicode case folding; rename one of them"))
    except sqlite3.DatabaseError:
        pass
    cols = ", ".join(c for c, _ in _JSON)
    n = 0
    try:
        rows = conn.execute(f"SELECT id, original_name, capture_sha256, capture_file, {cols} FROM shots ORDER BY id")
        for row in rows:
            n += 1
            shot_id, original, sha, rel = row[:4]
            for (column, kind), text in zip(_JSON, row[4:]):
                problem = _decode_problem(text, kind)
                if problem:
                    capture = path / rel
                    fixable = capture.is_file() and _sha256(capture) == sha
                    how = "" if fixable else " (its capture is missing or changed, so it cannot be re-analysed)"
                    out.append(Finding("json", f"shot {shot_id} ({original}): stored {column} {problem}{how}",
                                       shot_id=shot_id, repairable=fixable))
                    break
    except sqlite3.DatabaseError as exc:
        out.append(Finding("integrity", f"reading the shots stopped after {n} row(s) ({exc})", repairable=True))
    counts["shots"] = n
    checks.append("shot JSON")
    return out + _check_other_json(conn, checks)


def _check_other_json(conn: sqlite3.Connection, checks: list[str]) -> list[Finding]:
    """Damaged JSON in the audit log, the remembered settings and the model profiles."""
    out: list[Finding] = []
    for table, key, label, columns in _OTHER_JSON:
        try:
            names = {r[1] for r in conn.execute(f"PRAGMA table_info({table})")}
            if not names:
                continue  # an older schema without this table
            cols = ", ".join(c for c, _, _ in columns)
            for row in conn.execute(f"SELECT {key}, {label}, {cols} FROM {table}"):
                for (column, kind, how), text in zip(columns, row[2:]):
                    problem = _decode_problem(text, kind)
                    if problem:
                        what = {"audit_log": f"audit entry {row[0]}", "settings": f"remembered setting {row[0]!r}",
                                "profiles": f"model profile {row[0]} '{row[1]}'"}[table]
                        fix = {"reset": " (repair empties it; the rest of the row is kept)",
                               "forget": " (repair forgets it)",
                               None: "; re-calibrate it (puckapp calibrate ... --replace) or set its sessions to "
                                     "another profile and delete it"}[how]
                        out.append(Finding("json", f"{what}: stored {column} {problem}{fix}", repairable=how is not None,
                                           table=table, row_id=row[0]))
                        break
        except sqlite3.DatabaseError as exc:
            out.append(Finding("integrity", f"reading {table} failed ({exc})", repairable=True))
    checks.append("audit log, settings and profile JSON")
    return out


def _repair_other(path: Path, finding: Finding) -> str:
    """Empty a damaged audit entry's or profile's JSON column, or forget a damaged setting.

    A damaged audit entry keeps its summary line, and its details keep the raw text under "damaged"."""
    table = str(finding.table)
    _, key, _, columns = next(t for t in _OTHER_JSON if t[0] == table)
    conn = sqlite3.connect(str(path / DB_FILENAME), isolation_level=None, timeout=30)
    try:
        conn.execute("BEGIN IMMEDIATE")
        if table == "settings":
            conn.execute("DELETE FROM settings WHERE key = ?", (str(finding.row_id),))
            done = f"forgot the remembered setting '{finding.row_id}' (its stored value could not be read)"
            entity = "setting"
        else:
            row = conn.execute(f"SELECT {', '.join(c for c, _, _ in columns)} FROM {table} WHERE {key} = ?",
                               (finding.row_id,)).fetchone() or ()
            reset = []
            for (column, kind, how), text in zip(columns, row):
                if how != "reset" or not _decode_problem(text, kind):
                    continue
                empty = "[]" if kind is list else "{}"
                if table == "audit_log" and column == "details_json":
                    empty = json.dumps({"damaged": str(text)[:2000]})
                conn.execute(f"UPDATE {table} SET {column} = ? WHERE {key} = ?", (empty, finding.row_id))
                reset.append(column)
            entity = "audit" if table == "audit_log" else "profile"
            what = "audit entry" if table == "audit_log" else "model profile"
            done = f"{what} {finding.row_id}: emptied its damaged {', '.join(reset) or 'columns'}"
        _audit(conn, "doctor.repair", entity, [finding.row_id] if isinstance(finding.row_id, int) else [],
               f"doctor {done}")
        conn.execute("COMMIT")
    except BaseException:
        if conn.in_transaction:
            conn.execute("ROLLBACK")
        raise
    finally:
        conn.close()
    return done


def _check_files(path: Path, counts: dict, checks: list[str]) -> list[Finding]:
    out: list[Finding] = []
    db_path = path / DB_FILENAME
    try:
        conn = _connect_ro(db_path)
        referenced = conn.execute("SELECT id, capture_file, capture_sha256, original_name FROM shots").fetchall()
        conn.close()
    except sqlite3.DatabaseError as exc:
        out.append(Finding("integrity", f"cannot list the shots' capture files ({exc})", repairable=True))
        return out
    names = set()
    for shot_id, rel, sha, original in referenced:
        names.add(rel)
        p = path / rel
        if not p.is_file():
            out.append(Finding("capture_missing", f"shot {shot_id} ({original}): capture copy {rel} is missing",
                               shot_id=shot_id))
        elif _sha256(p) != sha:
            out.append(Finding("capture_changed", f"shot {shot_id} ({original}): capture copy {rel} no longer "
                                                  f"matches its sha256", shot_id=shot_id))
    checks.append("capture files and sha256")
    captures = path / CAPTURES_DIRNAME
    if captures.is_dir():
        for entry in sorted(os.scandir(captures), key=lambda e: e.name):
            rel = f"{CAPTURES_DIRNAME}/{entry.name}"
            if entry.name.startswith(TEMP_PREFIX) or entry.name.startswith(".assign-"):
                out.append(Finding("temp_file", f"{rel}: left by an interrupted import", repairable=True))
            elif entry.name.endswith(SIDECAR_SUFFIX):
                capture = rel[:-len(SIDECAR_SUFFIX)]
                if capture not in names and not (path / capture).is_file():
                    out.append(Finding("orphan_assignment", f"{rel}: the assignment of a capture that is gone "
                                                            f"(its shot cannot be rebuilt)"))
            elif entry.is_file() and rel not in names:
                side = path / (rel + SIDECAR_SUFFIX)
                if side.is_file():
                    out.append(Finding("orphan_capture", f"{rel}: a capture no shot refers to; its assignment "
                                                         f"file says which shot it was", repairable=True))
                else:
                    out.append(Finding("orphan_capture", f"{rel}: a capture no shot refers to, without an "
                                                         f"assignment file (left by an interrupted import, or a "
                                                         f"lost shot): import it again, or remove it"))
    out += _check_assignments(path, checks)
    out += _check_prefixes(path, referenced, checks)
    return out


def _check_assignments(path: Path, checks: list[str]) -> list[Finding]:
    """Every shot has an assignment file beside its capture that agrees with the database."""
    from puckapp.store.sidecar import read_sidecar

    out: list[Finding] = []
    try:
        conn = _connect_ro(path / DB_FILENAME)
        rows = conn.execute(
            "SELECT s.id, s.capture_file, s.original_name, p.name, s.session_id, t.name, s.shot_type,"
            " s.manual_exclusion FROM shots s LEFT JOIN players p ON p.id = s.player_id"
            " LEFT JOIN targets t ON t.id = s.target_id").fetchall()
        conn.close()
    except sqlite3.DatabaseError:
        return out
    for shot_id, rel, original, player, session_id, target, kind, staff in rows:
        if not (path / rel).is_file():
            continue
        side = path / (rel + SIDECAR_SUFFIX)
        if not side.is_file():
            out.append(Finding("assignment", f"shot {shot_id} ({original}): no assignment file beside its capture "
                                             f"(the captures folder could not rebuild it)", shot_id, True))
            continue
        try:
            doc = read_sidecar(side)
            said = (doc["shot_id"], doc["player"]["name"], doc["session"]["id"], doc["target"]["name"],
                    doc["shot_type"], (doc.get("staff_exclusion") or {}).get("reason"))
        except (PuckappError, KeyError, TypeError):
            said = None
        if said != (shot_id, player, session_id, target, kind, staff):
            out.append(Finding("assignment", f"shot {shot_id} ({original}): its assignment file does not agree "
                                             f"with the database", shot_id, True))
    checks.append("assignment files")
    return out


_HEAD = 1024


def _check_prefixes(path: Path, referenced: list, checks: list[str]) -> list[Finding]:
    """A shot whose capture is the first part of another shot's capture (a file stored while being written)."""
    out: list[Finding] = []
    files = []
    for shot_id, rel, sha, original in referenced:
        p = path / rel
        try:
            size = p.stat().st_size
            with open(p, "rb") as f:
                head = f.read(_HEAD)
        except OSError:
            continue
        files.append((size, head, shot_id, rel, sha, original))
    by_head: dict[bytes, list] = {}
    for item in files:
        if item[0] >= _HEAD:
            by_head.setdefault(item[1], []).append(item)
    for size, head, shot_id, rel, sha, original in files:
        if size == 0:
            continue
        candidates = by_head.get(head, []) if size >= _HEAD else [f for f in files if f[1].startswith(head)]
        for other in candidates:
            if other[0] <= size or other[2] == shot_id:
                continue
            digest = hashlib.sha256()
            with open(path / other[3], "rb") as f:
                left = size
                while left > 0 and (chunk := f.read(min(left, 1 << 20))):
                    digest.update(chunk)
                    left -= len(chunk)
            if digest.hexdigest() == sha:
                out.append(Finding("partial_capture", f"shot {shot_id} ({original}): its capture is the first "
                                                      f"{size} bytes of shot {other[2]}'s ({other[5]}): a file "
                                                      f"stored while it was still being written; delete shot "
                                                      f"{shot_id} (puckapp shot delete {shot_id})", shot_id))
                break
    checks.append("partial captures")
    return out


# ------------------------------------------------------------------------------------------- repair

def repair_store(data_dir: str | os.PathLike[str], *, progress=None) -> DoctorReport:
    """Repair what check_store finds repairable, then check again; returns the final report."""
    path = Path(data_dir).expanduser()
    before = check_store(path)
    repaired: list[str] = []
    lost: list[str] = []
    database = [f for f in before.findings if f.kind == "database"]
    if database and not all(f.repairable for f in database):
        return before
    if not os.access(path, os.W_OK):
        raise PuckappError(f"data directory {path} is not writable: doctor can check it but not repair it")
    if any(f.kind == "privacy" for f in before.findings):
        repaired.append(_make_private(path))
    if database:  # lost or unreadable: a new database, rebuilt from the captures folder below
        repaired.append(_new_database(path))
        before = check_store(path)
    if any(f.kind == "integrity" for f in before.findings):
        try:
            repaired.append(_salvage(path))
        except (sqlite3.DatabaseError, PuckappError) as exc:  # nothing readable: start again from the captures
            repaired.append(f"the damaged database could not be salvaged ({exc}); " + _new_database(path))
        before = check_store(path)
    for f in before.findings:
        if f.kind == "json" and f.repairable and f.shot_id is not None:
            repaired.append(_reanalyse(path, f.shot_id))
            if progress is not None:
                progress(repaired[-1])
        elif f.kind == "json" and f.repairable and f.table is not None:
            repaired.append(_repair_other(path, f))
        elif f.kind == "temp_file":
            try:
                (path / f.message.split(":", 1)[0]).unlink()
                repaired.append(f"removed {f.message.split(':', 1)[0]}")
            except OSError:
                pass
    rebuilt = _rebuild(path, progress)
    repaired += rebuilt.done
    lost += rebuilt.unrecovered
    after = check_store(path)
    stale = [f.shot_id for f in after.findings if f.kind == "assignment" and f.shot_id is not None]
    if stale:
        from puckapp.store.db import open_store
        from puckapp.store.sidecar import refresh_sidecars

        with open_store(path, check=False) as store:
            failed = refresh_sidecars(store, stale)
        repaired.append(f"rewrote {len(stale) - len(failed)} assignment file(s) from the database")
        after = check_store(path)
    notes = tuple(f"not recovered: {line}" for line in lost)
    return DoctorReport(path, after.counts, after.findings, tuple(repaired), after.checks, notes)


def _rebuild(path: Path, progress):
    """Shots whose capture and assignment survive but whose row does not, stored again (store.rebuild)."""
    from puckapp.store.db import open_store
    from puckapp.store.rebuild import rebuild_from_captures

    with open_store(path, check=False) as store:
        return rebuild_from_captures(store, progress=progress)


def _new_database(path: Path) -> str:
    """Put a lost or unreadable database aside and create an empty one (rebuilt from the captures after)."""
    from puckapp.store.db import open_store

    db_path = path / DB_FILENAME
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    kept = ""
    if db_path.exists():
        aside = path / f"{DB_FILENAME}.damaged-{stamp}"
        os.replace(db_path, aside)
        for suffix in ("-wal", "-shm"):
            side = path / f"{DB_FILENAME}{suffix}"
            if side.exists():
                os.replace(side, path / f"{aside.name}{suffix}")
        kept = f" (the unreadable file is kept as {aside.name})"
    with open_store(path, check=False) as store:
        with store.transaction() as conn:
            _audit(conn, "doctor.new_database", "store", [], "doctor started a new database: the old one was "
                                                              "lost or could not be opened" + kept)
    return f"started a new database{kept}"


def _make_private(path: Path) -> str:
    """chmod go-rwx the data directory, its captures folder and the files in them."""
    changed = 0
    for root in (path, path / CAPTURES_DIRNAME):
        if not root.is_dir():
            continue
        for p in [root, *(e for e in root.iterdir() if e.is_file())]:
            try:
                mode = p.stat().st_mode & 0o777
                if mode & 0o077:
                    os.chmod(p, mode & 0o700)
                    changed += 1
            except OSError:
                pass
    return f"made the data directory private to its owner ({changed} file(s) and folder(s) chmod go-rwx)"


def _read_table(src: sqlite3.Connection, table: str, columns: list[str]) -> tuple[list[tuple], int]:
    """Every row of table that can be read: a scan, then row-by-row probes past a damaged page."""
    sel = ", ".join(["rowid", *columns])
    rows: dict[int, tuple] = {}
    try:
        for r in src.execute(f"SELECT {sel} FROM {table} ORDER BY rowid"):
            rows[r[0]] = r
        return list(rows.values()), 0
    except sqlite3.DatabaseError:
        pass
    try:
        top = int(src.execute(f"SELECT max(rowid) FROM {table}").fetchone()[0] or 0)
    except sqlite3.DatabaseError:
        top = max(rows, default=0) + 100_000
    failed = 0
    misses = 0
    in_a_row = 0  # consecutive probes that failed: past a few thousand the table's tree is gone
    rowid = 0
    while rowid < top and misses < 100_000 and in_a_row < 2_000:
        rowid += 1
        if rowid in rows:
            continue
        try:
            r = src.execute(f"SELECT {sel} FROM {table} WHERE rowid = ?", (rowid,)).fetchone()
        except sqlite3.DatabaseError:
            failed += 1
            in_a_row += 1
            continue
        in_a_row = 0
        if r is None:
            misses += 1
        else:
            rows[rowid] = r
            misses = 0
    return [rows[k] for k in sorted(rows)], failed


def _salvage(path: Path) -> str:
    """Copy every readable row into a new database and put it in place of the damaged one."""
    db_path = path / DB_FILENAME
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    new_path = path / f"{DB_FILENAME}.salvage-{stamp}"
    src = sqlite3.connect(str(db_path), isolation_level=None, timeout=30)
    dst = sqlite3.connect(str(new_path), isolation_level=None)
    copied: dict[str, int] = {}
    unreadable = 0
    try:
        src.execute("BEGIN IMMEDIATE")  # no other puckapp writes while the rows are copied
        migrate(dst)
        dst.execute("PRAGMA foreign_keys = OFF")
        dst.execute("BEGIN")
        tables = [*_FIRST_TABLES, *sorted(set(expected_schema()) - set(_FIRST_TABLES))]
        for table in tables:
            want = [c for c in expected_schema()[table]]
            try:
                have = {r[1] for r in src.execute(f"PRAGMA table_info({table})")}
            except sqlite3.DatabaseError:
                have = set(want)
            columns = [c for c in want if c in have]
            rows, failed = _read_table(src, table, columns)
            unreadable += failed
            marks = ", ".join("?" * (len(columns) + 1))
            n = 0
            for r in rows:
                try:
                    dst.execute(f"INSERT OR REPLACE INTO {table} (rowid, {', '.join(columns)}) VALUES ({marks})", r)
                    n += 1
                except sqlite3.DatabaseError:
                    unreadable += 1
            copied[table] = n
        for pid, name in dst.execute("SELECT id, name FROM players").fetchall():
            key = name_key(name)
            if dst.execute("SELECT 1 FROM players WHERE name_key = ? AND id != ?", (key, pid)).fetchone():
                key = f"{key}\x00{pid}"
            dst.execute("UPDATE players SET name_key = ? WHERE id = ?", (key, pid))
        _audit(dst, "doctor.salvage", "store", [],
               f"doctor salvaged a damaged database: {', '.join(f'{n} {t}' for t, n in copied.items() if t in _FIRST_TABLES)}"
               + (f", {unreadable} row lookup(s) failed" if unreadable else ""))
        dst.execute("COMMIT")
        if quick_check(dst):
            raise PuckappError(f"salvage of {db_path} failed: the new database does not check out")
        dst.execute("PRAGMA journal_mode = WAL")
        dst.close()
        kept = path / f"{DB_FILENAME}.damaged-{stamp}"
        os.replace(db_path, kept)
        for suffix in ("-wal", "-shm"):
            side = path / f"{DB_FILENAME}{suffix}"
            if side.exists():
                os.replace(side, path / f"{kept.name}{suffix}")
        os.replace(new_path, db_path)
    finally:
        try:
            src.close()
        except sqlite3.Error:
            pass
        if new_path.exists():
            try:
                dst.close()
            except sqlite3.Error:
                pass
            new_path.unlink(missing_ok=True)
    summary = ", ".join(f"{n} {t}" for t, n in copied.items() if t in _FIRST_TABLES)
    lost = f"; {unreadable} row lookup(s) failed on damaged pages (rows lost there are rebuilt from the captures below)" if unreadable else ""
    return f"salvaged the damaged database into a new one ({summary}{lost}); the damaged file is kept as {kept.name}"


def _audit(conn: sqlite3.Connection, action: str, entity: str, ids: list[int], summary: str) -> None:
    """Log a repair in the store's audit log, where the store has one."""
    try:
        from puckapp.store import audit
    except ImportError:  # pragma: no cover - a store without an audit log
        return
    audit.record(conn, action, entity, ids, summary)


def _reanalyse(path: Path, shot_id: int) -> str:
    """Re-analyse one shot from its stored capture and rewrite its result columns."""
    from puckapp.capture.analyze import AnalysisOptions, analyze_capture
    from puckapp.store.importer import ModelOptions, analysis_record
    from puckapp.store.shots import _result_columns

    db_path = path / DB_FILENAME
    conn = sqlite3.connect(str(db_path), isolation_level=None, timeout=30)
    try:
        conn.execute("PRAGMA foreign_keys = ON")
        row = conn.execute(
            "SELECT s.capture_file, s.model_options_json, s.original_name, t.dx, t.dy, t.dz, t.diameter_m, "
            "t.height_m, x.reference_marker, x.air_density FROM shots s JOIN targets t ON t.id = s.target_id "
            "JOIN sessions x ON x.id = s.session_id WHERE s.id = ?", (shot_id,)).fetchone()
        if row is None:
            return f"shot {shot_id}: not repaired (its session or target is gone)"
        rel, options_text, original, dx, dy, dz, dia, height, ref, rho = row
        try:
            stored = json.loads(options_text)
            model = ModelOptions.from_json(stored if isinstance(stored, dict) else {})
            kept = isinstance(stored, dict)
        except (TypeError, ValueError):
            model, kept = ModelOptions(), False
        params = model.params(rho)
        options = AnalysisOptions(target_offset=(dx, dy, dz), reference_marker=ref, target_diameter_m=dia,
                                  target_height_m=height)
        try:
            res = analyze_capture(path / rel, options, params)
            record = analysis_record(res)
        except PuckappError as exc:
            record = {"status": "error", "exclusions": [f"re-analysis failed: {exc}"], "launch": {},
                      "prediction": None, "measured": None}
        cols = _result_columns(record)
        extra = cols.pop("extra", {})
        cols["extra_json"] = to_json(extra, "analysis")
        cols["model_options_json"] = to_json(model.to_json(params.rho), "model options")
        cols["updated_at"] = utc_now()
        assignments = ", ".join(f"{k} = ?" for k in cols)
        conn.execute("BEGIN IMMEDIATE")
        conn.execute(f"UPDATE shots SET {assignments} WHERE id = ?", (*cols.values(), shot_id))
        _audit(conn, "doctor.repair", "shot", [shot_id],
               f"doctor re-analysed shot {shot_id} ({original}) from its stored capture (its stored results "
               f"could not be read)")
        conn.execute("COMMIT")
    finally:
        conn.close()
    how = "its stored model options" if kept else "default model options (its stored ones were damaged)"
    return f"shot {shot_id} ({original}): re-analysed from its stored capture with {how}: {record['status']}"


def summary_lines(report: DoctorReport) -> list[str]:
    """The report as lines for people."""
    c = report.counts
    head = (f"store {report.data_dir}: schema v{c.get('schema_version', '?')}, {c.get('players', '?')} player(s), "
            f"{c.get('sessions', '?')} session(s), {c.get('shots', '?')} shot(s), {c.get('captures', 0)} capture file(s)")
    from puckapp.physics import compiled

    lines = [head, "checked: " + ", ".join(report.checks), compiled.status().line()]
    lines += [f"repaired: {r}" for r in report.repaired]
    lines += list(report.notes)
    for f in report.findings:
        tag = "warning" if f.kind == "privacy" else "problem"
        lines.append(f"{tag}  {f.message}" + ("  [repairable: puckapp doctor --repair]" if f.repairable else ""))
    n = sum(f.kind != "privacy" for f in report.findings)
    lines.append("healthy" if report.healthy else f"{n} problem(s)")
    return lines
