"""Watch a folder and import each capture once it has finished being written, to the assignment
(session, player, shot type, target) in force when it arrives. Shared by the TUI and `puckapp watch`.

- Readiness: a file is ready when its size and mtime have not changed for `settle_s` (default 1 s).
  Polling with os.scandir: no extra dependency, works on network shares.
- The file is copied to a private snapshot before anything else, so the bytes analysed are the
  bytes stored even if the exporter touches the file again meanwhile.
- A file that fails (e.g. read half-written) is reported once and is not final: it is retried
  every time it changes, for as long as the watch runs. A file that changes after it was imported is
  imported again; when the new content merely continues the stored one (the exporter paused
  mid-write longer than the settle time) the new shot replaces the partial one, in one transaction.
- Backlog: capture files already in the folder whose content (sha256) is not in the store. The
  caller lists them and imports them or passes them as `skip`.
- The assignment is taken from an AssignmentBox when a file is FIRST SEEN (even while it is still
  being written) and recorded with the file (`FirstSeen`, kept in the store's settings per folder, so
  a restarted watcher keeps it too): a later switch never changes where that file goes. A file first
  seen while the assignment was incomplete takes the one in force when it is ready. A file that
  shrinks (rewritten from the start) is seen anew. The outcome carries the assignment used and
  `first_seen`.
- Watch never changes session by itself: when the session (or target) it is watching for is
  deleted or edited away, `watch_loop` stops and returns why; files wait.

No textual import here: the TUI runs `watch_loop` in a worker thread.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store.db import Store
from puckapp.store.engine import StoreUnavailable

DEFAULT_SETTLE_S = 1.0
DEFAULT_POLL_S = 0.25
REPLACE_WINDOW_S = 600.0  # a continued file within this time of its import replaces the partial shot
STATUSES = ("ok", "excluded", "error", "duplicate", "waiting")  # waiting: the store is unreachable
STORE_RETRY_S = 2.0  # while the store is unreachable, how often it is tried again


def _suffixes() -> tuple[str, ...]:
    from puckapp.capture.formats import suffixes

    return suffixes()


def check_settle(value: Any) -> float:
    """A settle time in seconds: a finite number from 0.05 to 3600."""
    try:
        s = float(value)
    except (TypeError, ValueError):
        raise PuckappError(f"settle time must be a number of seconds, got {value!r}") from None
    if not (0.05 <= s <= 3600.0):
        raise PuckappError(f"settle time must be between 0.05 and 3600 s, got {value!r}")
    return s


@dataclass(frozen=True)
class Assignment:
    """Where a watched file goes."""

    session_id: int
    player: str
    shot_type: str
    target: str

    def label(self) -> str:
        return f"{self.player}, {self.shot_type}, {self.target}"

    def to_dict(self) -> dict[str, Any]:
        return {"session": self.session_id, "player": self.player, "shot_type": self.shot_type,
                "target": self.target}


@dataclass(frozen=True)
class FirstSeen:
    """When a watched file was first seen, how big it was then, and the assignment in force then."""

    at: str  # ISO 8601 UTC
    size: int
    assignment: Assignment | None

    def to_json(self) -> dict[str, Any]:
        return {"at": self.at, "size": self.size,
                **(self.assignment.to_dict() if self.assignment else {})}

    @classmethod
    def from_json(cls, d: Any) -> "FirstSeen | None":
        try:
            a = None
            if d.get("session") is not None:
                a = Assignment(int(d["session"]), str(d["player"]), str(d["shot_type"]), str(d["target"]))
            return cls(str(d["at"]), int(d["size"]), a)
        except (AttributeError, KeyError, TypeError, ValueError):
            return None


def utc_stamp() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds").replace("+00:00", "Z")


class AssignmentBox:
    """The assignment in force, shared between the UI thread (set) and the watch thread (get).

    None means incomplete: ready files wait instead of going anywhere.
    """

    def __init__(self, value: Assignment | None = None) -> None:
        self._lock = threading.Lock()
        self._value = value

    def get(self) -> Assignment | None:
        with self._lock:
            return self._value

    def set(self, value: Assignment | None) -> None:
        with self._lock:
            self._value = value


@dataclass(frozen=True)
class WatchOutcome:
    """What happened to one watched file (one line of `puckapp watch`)."""

    file: str
    status: str  # ok / excluded / error / duplicate
    shot_id: int | None
    reasons: tuple[str, ...] = ()
    message: str = ""
    assignment: Assignment | None = None
    final: bool = True  # False: an error while the file may still be written; retried on change
    replaced: int | None = None  # the partial shot this one replaced
    result: dict | None = field(default=None, compare=False)
    first_seen: FirstSeen | None = None

    def to_json(self) -> dict[str, Any]:
        a = self.assignment.to_dict() if self.assignment else {}
        return {"file": self.file, "status": self.status, "shot_id": self.shot_id,
                "reasons": list(self.reasons), "message": self.message, **a, "final": self.final,
                "replaced": self.replaced,
                "first_seen": self.first_seen.to_json() if self.first_seen else None}


Signature = tuple[int, int]  # (size, mtime_ns)


@dataclass
class _Entry:
    sig: Signature
    since: float  # when `sig` was first seen (the watcher's clock)
    state: str = "pending"  # pending / done / failed / skipped
    handled_sig: Signature | None = None
    shot_id: int | None = None
    handled_at: float = 0.0
    last_error: str | None = None
    quiet_duplicate: bool = False  # present when watching started: an imported file is not news
    first: FirstSeen | None = None  # when it was first seen and the assignment it keeps


class FolderWatcher:
    """Which capture files of a folder are ready to import (no store access; clock injectable)."""

    def __init__(self, folder: str | os.PathLike[str], *, settle_s: float = DEFAULT_SETTLE_S,
                 skip: Iterable[str | os.PathLike[str]] = (), clock: Callable[[], float] = time.monotonic,
                 suffixes: tuple[str, ...] | None = None,
                 assign: Callable[[], Assignment | None] | None = None,
                 known: dict[str, FirstSeen] | None = None) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise PuckappError(f"cannot watch {self.folder}: not a folder")
        self.settle_s = check_settle(settle_s)
        self.clock = clock
        self.suffixes = tuple(s.lower() for s in (suffixes or _suffixes()))
        self.entries: dict[str, _Entry] = {}
        self.assign = assign or (lambda: None)
        self.known = dict(known or {})  # first sightings recorded earlier (by another run)
        self.new_first: list[str] = []  # names first seen since the last `take_new_first()`
        now = clock()
        current = self.scan()
        skipped = {Path(p).name for p in skip}
        for name, sig in current.items():
            e = _Entry(sig, now, quiet_duplicate=True, first=self._first(name, sig))
            if name in skipped:
                e.state, e.handled_sig = "skipped", sig
            self.entries[name] = e

    def scan(self) -> dict[str, Signature]:
        """Capture files now in the folder: name -> (size, mtime_ns); hidden/temp files skipped."""
        out: dict[str, Signature] = {}
        try:
            with os.scandir(self.folder) as it:
                for entry in it:
                    name = entry.name
                    if name.startswith(".") or not name.lower().endswith(self.suffixes):
                        continue
                    try:
                        if not entry.is_file():
                            continue
                        st = entry.stat()
                    except OSError:
                        continue  # vanished between listing and stat
                    out[name] = (st.st_size, st.st_mtime_ns)
        except OSError as exc:
            raise PuckappError(f"cannot read folder {self.folder}: {exc.strerror or exc}") from None
        return out

    def _first(self, name: str, sig: Signature) -> FirstSeen:
        """The file's first sighting: the one recorded before if the file only grew since, else now."""
        old = self.known.get(name)
        if old is not None and sig[0] >= old.size:
            return old
        first = FirstSeen(utc_stamp(), sig[0], self.assign())
        self.known[name] = first
        self.new_first.append(name)
        return first

    def take_new_first(self) -> list[str]:
        """Names first seen (or whose sighting changed) since the last call."""
        out, self.new_first = self.new_first, []
        return out

    def adopt(self, path: Path, assignment: Assignment) -> FirstSeen | None:
        """A file first seen with no assignment takes `assignment` (the one in force when it is ready)."""
        e = self.entries.get(Path(path).name)
        if e is None or e.first is None:
            return None
        if e.first.assignment is None:
            e.first = replace(e.first, assignment=assignment)
            self.known[Path(path).name] = e.first
            self.new_first.append(Path(path).name)
        return e.first

    def poll(self) -> list[Path]:
        """Files ready now (size and mtime unchanged for the settle time), oldest first."""
        now = self.clock()
        current = self.scan()
        for name in list(self.entries):
            if name not in current:
                del self.entries[name]  # removed (or renamed away): forget it
                if self.known.pop(name, None) is not None:
                    self.new_first.append(name)
        for name, sig in current.items():
            e = self.entries.get(name)
            if e is None:
                self.entries[name] = _Entry(sig, now, first=self._first(name, sig))
            elif e.sig != sig:
                if e.first is None or sig[0] < e.first.size:  # rewritten from the start: a new file
                    self.known.pop(name, None)
                    e.first = self._first(name, sig)
                e.sig, e.since = sig, now
                if e.state != "pending":
                    e.state = "pending"  # changed since it was handled: look again
        ready = [(e.since, e.sig[1], name) for name, e in self.entries.items()
                 if e.state == "pending" and e.sig[0] > 0 and now - e.since >= self.settle_s]
        return [self.folder / name for _, _, name in sorted(ready)]

    def entry(self, path: Path) -> _Entry | None:
        return self.entries.get(Path(path).name)

    def handled(self, path: Path, sig: Signature, outcome: WatchOutcome) -> bool:
        """Record an outcome for the content with signature `sig`; True if it should be reported."""
        e = self.entries.get(Path(path).name)
        if e is None:
            return True
        report = True
        if outcome.status == "error":
            report = outcome.message != e.last_error  # a failure is reported once
            e.state, e.last_error = "failed", outcome.message
        else:
            e.state, e.last_error = "done", None
            e.shot_id = outcome.shot_id
            e.handled_at = self.clock()
        e.handled_sig = sig
        if e.sig != sig:
            e.state = "pending"  # it changed while it was being imported
        return report

    def pending(self) -> list[str]:
        return sorted(n for n, e in self.entries.items() if e.state == "pending")


# ------------------------------------------------------------------------------- with the store

def sha256_file(path: str | os.PathLike[str]) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()


def stored_shot_id(store: Store, sha: str) -> int | None:
    row = store.conn.execute("SELECT id FROM shots WHERE capture_sha256 = ?", (sha,)).fetchone()
    return None if row is None else int(row["id"])


def find_backlog(store: Store, folder: str | os.PathLike[str]) -> list[Path]:
    """Capture files in `folder` whose content is not in the store, oldest first."""
    watcher = FolderWatcher(folder)
    out = []
    for name, sig in sorted(watcher.scan().items(), key=lambda kv: (kv[1][1], kv[0])):
        path = watcher.folder / name
        try:
            sha = sha256_file(path)
        except OSError:
            continue
        if stored_shot_id(store, sha) is None:
            out.append(path)
    return out


def _continues(stored: Path, new: Path) -> bool:
    """True if `new` starts with every byte of `stored` and is longer (the writer went on)."""
    try:
        n = stored.stat().st_size
        if new.stat().st_size <= n:
            return False
        with open(stored, "rb") as a, open(new, "rb") as b:
            while True:
                x = a.read(1 << 16)
                if not x:
                    return True
                if b.read(len(x)) != x:
                    return False
    except OSError:
        return False


def assignment_problem(store: Store, a: Assignment) -> str | None:
    """Why files cannot go to this assignment now (session, target or player gone), or None."""
    from puckapp.store.players import get_player
    from puckapp.store.sessions import get_session

    try:
        get_session(store, a.session_id).target(a.target)
        get_player(store, a.player)
    except StoreUnavailable:
        raise
    except PuckappError as exc:
        return str(exc)
    return None


def _drop_partial(store: Store, entry: _Entry | None, snap: Path, dup: int) -> int | None:
    """Delete the shot this file gave while half written when the completed file is a duplicate of
    shot `dup` (the partial one's capture is the start of it); returns the deleted shot's id."""
    from puckapp.store.shots import capture_path_for, delete_shot, get_shot

    if entry is None or entry.shot_id is None or entry.shot_id == dup:
        return None
    try:
        old = get_shot(store, entry.shot_id)
    except PuckappError:
        return None
    if not _continues(capture_path_for(store, old), snap):
        return None
    delete_shot(store, old.id)
    entry.shot_id = None
    return old.id


def import_watched(store: Store, path: Path, assignment: Assignment, *, entry: _Entry | None = None,
                   model_options=None, clock: Callable[[], float] = time.monotonic) -> WatchOutcome:
    """Snapshot one ready file, and import the snapshot (never raises for a bad file).

    model_options=None: the model of the assignment's session (its profile, read per file, so a
    profile set on the session while watching applies from the next file)."""
    from puckapp.store.importer import import_captures
    from puckapp.store.shots import capture_path_for, get_shot

    tmpdir = Path(tempfile.mkdtemp(prefix="puckapp-watch-"))
    snap = tmpdir / path.name
    try:
        try:
            shutil.copyfile(path, snap)
        except OSError as exc:
            return WatchOutcome(str(path), "error", None, (f"{path}: cannot read ({exc.strerror or exc})",),
                                f"{path}: cannot read ({exc.strerror or exc})", assignment, final=False)
        sha = sha256_file(snap)
        dup = stored_shot_id(store, sha)
        if dup is not None:
            msg = f"capture already imported as shot {dup}"
            removed = _drop_partial(store, entry, snap, dup)
            if removed is not None:
                msg += f"; removed shot {removed}, stored from this file while it was still being written"
            return WatchOutcome(str(path), "duplicate", dup, (msg,), msg, assignment, replaced=removed)
        replaces = None
        note = ""
        if entry is not None and entry.shot_id is not None:
            try:
                old = get_shot(store, entry.shot_id)
            except PuckappError:
                old = None
            if old is not None:
                # the stored bytes are the start of the new ones: the writer went on (however late)
                if _continues(capture_path_for(store, old), snap):
                    replaces = old.id
                    note = f" (replaces shot {old.id}, stored while the file was still being written)"
                else:
                    note = f" (the file changed after it was imported as shot {old.id})"
        outs = import_captures(store, [snap], session_id=assignment.session_id, player=assignment.player,
                               shot_type=assignment.shot_type, target=assignment.target,
                               model_options=model_options, source="watch",
                               replaces=replaces)
        o = outs[0]
        message = o.message.replace(str(snap), str(path))
        if o.status == "error":
            return WatchOutcome(str(path), "error", None, (message,), message, assignment, final=False)
        reasons = tuple((o.result or {}).get("reasons") or ()) if o.status == "excluded" else ()
        return WatchOutcome(str(path), o.status, o.shot_id, reasons, message + note, assignment,
                            replaced=replaces, result=o.result)
    except StoreUnavailable:
        raise  # the caller keeps the file and stores it when the server is back
    except PuckappError as exc:  # the assignment became invalid (session, player or target deleted)
        msg = str(exc).replace(str(snap), str(path))
        return WatchOutcome(str(path), "error", None, (msg,), msg, assignment, final=False)
    except Exception as exc:  # noqa: BLE001 - one file must never end the watch
        msg = f"{path}: cannot import ({type(exc).__name__}: {exc})"
        return WatchOutcome(str(path), "error", None, (msg,), msg, assignment, final=False)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


FIRST_SEEN_KEY = "watch_first_seen"
FIRST_SEEN_FOLDERS = 20  # folders remembered (the most recently watched)


def _folder_key(folder: str | os.PathLike[str]) -> str:
    return str(Path(folder).expanduser().resolve())


def load_first_seen(store: Store, folder: str | os.PathLike[str]) -> dict[str, FirstSeen]:
    """The first sightings recorded for the files of `folder` (by any watcher on this store)."""
    from puckapp.store.settings import get_setting

    try:
        data = get_setting(store, FIRST_SEEN_KEY, {}) or {}
    except PuckappError:
        return {}
    rows = data.get(_folder_key(folder), {}) if isinstance(data, dict) else {}
    out = {}
    for name, d in (rows.items() if isinstance(rows, dict) else ()):
        fs = FirstSeen.from_json(d)
        if fs is not None:
            out[str(name)] = fs
    return out


def save_first_seen(store: Store, folder: str | os.PathLike[str], known: dict[str, FirstSeen]) -> None:
    """Record the first sightings of `folder`'s files (best effort: watching goes on if it fails)."""
    from puckapp.store.settings import get_setting, set_settings

    try:
        data = get_setting(store, FIRST_SEEN_KEY, {}) or {}
        if not isinstance(data, dict):
            data = {}
        key = _folder_key(folder)
        data.pop(key, None)
        data[key] = {n: fs.to_json() for n, fs in sorted(known.items())}
        while len(data) > FIRST_SEEN_FOLDERS:
            data.pop(next(iter(data)))
        set_settings(store, {FIRST_SEEN_KEY: data})
    except Exception:  # noqa: BLE001 - a read-only or busy store must not end the watch
        pass


def session_problem(store: Store, a: Assignment) -> str | None:
    """Why watching for `a` must stop: its session, or its target in the session, is gone."""
    from puckapp.store.sessions import get_session

    try:
        session = get_session(store, a.session_id)
    except StoreUnavailable:
        raise  # the server is away, not the session: watch keeps the files and retries
    except PuckappError:
        return f"session {a.session_id} was deleted"
    try:
        session.target(a.target)
    except PuckappError:
        return f"session {a.session_id} has no target {a.target!r} any more"
    return None


def watch_loop(store: Store, folder: str | os.PathLike[str], assignment: AssignmentBox | Assignment,
               stop: threading.Event, on_outcome: Callable[[WatchOutcome], None], *,
               settle_s: float = DEFAULT_SETTLE_S, poll_s: float = DEFAULT_POLL_S,
               skip: Iterable[str | os.PathLike[str]] = (), model_options=None,
               on_analysing: Callable[[Path, Assignment], None] | None = None,
               on_waiting: Callable[[list[str], str], None] | None = None,
               on_store: Callable[[str | None, set[str]], None] | None = None,
               on_seen: Callable[[dict[str, FirstSeen]], None] | None = None,
               clock: Callable[[], float] = time.monotonic) -> str | None:
    """Import every capture of `folder` not yet in the store (but `skip`), and each new or changed
    one as it becomes ready, until `stop` is set. Files already imported are passed over quietly.

    Each file goes to the assignment in force when it was first seen (see the module docstring).
    Between two files the stop flag is checked, so stopping never interrupts an import (each
    import is all or nothing anyway). `on_outcome` gets each reportable outcome; `on_waiting` the
    names of ready files held back, and why, while their assignment is incomplete or invalid (they
    are imported as soon as it is complete again); `on_seen` the first sightings whenever new files
    are seen. If the store becomes unreachable (a PostgreSQL server stopped), `on_store(error, held)`
    is told, every ready file gets one `waiting` outcome and is kept; the store is tried every
    STORE_RETRY_S and `on_store(None, held)` says it is back, after which the kept files are imported
    (each once: the sha256 check runs under the write lock). Returns None when stopped by `stop`, else why it stopped by itself (the watched
    session or target is gone: watch never moves to another session on its own).
    """
    box = assignment if isinstance(assignment, AssignmentBox) else AssignmentBox(assignment)
    known = load_first_seen(store, folder)
    watcher = FolderWatcher(folder, settle_s=settle_s, skip=skip, clock=clock, assign=box.get, known=known)
    current_names = set(watcher.scan())
    for name in [n for n in watcher.known if n not in current_names]:
        del watcher.known[name]  # files gone from the folder
    poll = min(poll_s, watcher.settle_s / 2)
    last: Assignment | None = box.get()

    lock = threading.Lock()  # the watcher is shared with the sighting thread
    done = threading.Event()

    def sight() -> None:
        """Look at the folder every poll, even while a file is being imported, so a file's first
        sighting (and so its assignment) never waits for the import of another."""
        while not done.wait(poll) and not stop.is_set():
            try:
                with lock:
                    watcher.poll()
            except PuckappError:
                pass  # the folder went away for a moment: the main loop reports it

    def record() -> None:
        with lock:
            new = watcher.take_new_first()
            known_now = dict(watcher.known)
        if new:
            save_first_seen(store, folder, known_now)
            if on_seen is not None:
                on_seen(known_now)

    sighter = threading.Thread(target=sight, name="watch-sighting", daemon=True)
    sighter.start()
    try:
        return _watch_rounds(store, watcher, lock, box, stop, on_outcome, record, poll, model_options,
                             on_analysing, on_waiting, clock, last, on_store)
    finally:
        done.set()
        sighter.join(5)


def _watch_rounds(store, watcher, lock, box, stop, on_outcome, record, poll, model_options, on_analysing,
                  on_waiting, clock, last, on_store=None) -> str | None:
    """The rounds of watch_loop: check the session, import what is ready, say what waits; while the
    store is unreachable, keep the ready files (one `waiting` outcome each) and retry it."""
    told: list = [((), "")]
    flags = {"record_all": True, "last": last}
    down: StoreDown | None = None
    while not stop.is_set():
        if down is not None:
            if not down.retry_due(clock()):
                stop.wait(poll)
                continue
            try:
                store.conn.ping()
            except StoreUnavailable as exc:
                down.failed(clock(), str(exc))
                with lock:
                    _tell_waiting(down, watcher, box, on_outcome)
                stop.wait(poll)
                continue
            if on_store is not None:
                on_store(None, down.held)
            down = None
        try:
            why = _watch_round(store, watcher, lock, box, stop, on_outcome, record, model_options,
                               on_analysing, on_waiting, clock, told, flags)
        except StoreUnavailable as exc:
            down = StoreDown(str(exc), clock())
            if on_store is not None:
                on_store(str(exc), down.held)
            with lock:
                _tell_waiting(down, watcher, box, on_outcome)
            why = None
        if why is not None:
            return why or None
        stop.wait(poll)
    return None


def _watch_round(store, watcher, lock, box, stop, on_outcome, record, model_options, on_analysing,
                 on_waiting, clock, told: list, flags: dict) -> str | None:
    """One round: None to go on, "" when stopped by `stop`, else why watch stopped by itself."""
    last = box.get() or flags.get("last")
    flags["last"] = last
    if last is not None:
        gone = session_problem(store, last)
        if gone is not None:
            record()
            return f"{gone}: watching stopped (files wait; choose a session and start again)"
    with lock:
        ready = watcher.poll()
        if flags["record_all"]:
            watcher.new_first.append("")  # the first round records every sighting
            flags["record_all"] = False
    record()
    held: list[str] = []
    why = ""
    for path in ready:
        if stop.is_set():
            return ""
        with lock:
            entry = watcher.entry(path)
        if entry is None:
            continue
        first = entry.first
        current = first.assignment if first is not None and first.assignment is not None else box.get()
        problem = ("the assignment is incomplete" if current is None
                   else assignment_problem(store, current))
        if problem is not None or current is None:
            held.append(path.name)
            why = problem or ""
            continue
        with lock:
            first = watcher.adopt(path, current)
            sig = entry.sig
        record()
        quiet = entry.quiet_duplicate and entry.handled_sig is None
        if on_analysing is not None:
            on_analysing(path, current)
        outcome = import_watched(store, path, current, entry=entry, model_options=model_options,
                                 clock=clock)
        outcome = replace(outcome, first_seen=first)
        with lock:
            report = watcher.handled(path, sig, outcome)
        if outcome.status == "duplicate" and quiet:
            report = False  # already imported before watching started: nothing new
        if report:
            on_outcome(outcome)
    if on_waiting is not None and (tuple(held), why) != told[0]:
        told[0] = (tuple(held), why)
        if held:
            on_waiting(held, why)
    return None


class StoreDown:
    """An outage of the store as watch sees it: since when, the last error, which files were told."""

    def __init__(self, error: str, at: float) -> None:
        self.error, self.since, self.last_try = error, at, at
        self.held: set[str] = set()

    def retry_due(self, now: float) -> bool:
        return now - self.last_try >= STORE_RETRY_S

    def failed(self, now: float, error: str) -> None:
        self.last_try, self.error = now, error


def _tell_waiting(down: StoreDown, watcher: FolderWatcher, box: AssignmentBox,
                  on_outcome: Callable[[WatchOutcome], None]) -> None:
    """One `waiting` outcome per ready file kept while the store is unreachable (once per outage)."""
    for path in watcher.poll():
        if path.name in down.held:
            continue
        down.held.add(path.name)
        entry = watcher.entry(path)
        first = entry.first if entry is not None else None
        kept = first.assignment if first is not None and first.assignment is not None else box.get()
        msg = f"the store is unreachable ({down.error}); the file is kept and stored when it is back"
        on_outcome(WatchOutcome(str(path), "waiting", None, (msg,), msg, kept, final=False))
