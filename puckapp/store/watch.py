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
- The assignment is read from an AssignmentBox when a file becomes ready, so a change made while
  watching applies from the next file; the outcome carries the assignment actually used.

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store.db import Store

DEFAULT_SETTLE_S = 1.0
DEFAULT_POLL_S = 0.25
REPLACE_WINDOW_S = 600.0  # a continued file within this time of its import replaces the partial shot
STATUSES = ("ok", "excluded", "error", "duplicate")


def _suffixes() -> tuple[str, ...]:
    from puckapp.store.importer import CAPTURE_SUFFIXES

    return CAPTURE_SUFFIXES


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

    def to_json(self) -> dict[str, Any]:
        a = self.assignment.to_dict() if self.assignment else {}
        return {"file": self.file, "status": self.status, "shot_id": self.shot_id,
                "reasons": list(self.reasons), "message": self.message, **a, "final": self.final,
                "replaced": self.replaced}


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


class FolderWatcher:
    """Which capture files of a folder are ready to import (no store access; clock injectable)."""

    def __init__(self, folder: str | os.PathLike[str], *, settle_s: float = DEFAULT_SETTLE_S,
                 skip: Iterable[str | os.PathLike[str]] = (), clock: Callable[[], float] = time.monotonic,
                 suffixes: tuple[str, ...] | None = None) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise PuckappError(f"cannot watch {self.folder}: not a folder")
        self.settle_s = check_settle(settle_s)
        self.clock = clock
        self.suffixes = tuple(s.lower() for s in (suffixes or _suffixes()))
        self.entries: dict[str, _Entry] = {}
        now = clock()
        current = self.scan()
        skipped = {Path(p).name for p in skip}
        for name, sig in current.items():
            e = _Entry(sig, now, quiet_duplicate=True)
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

    def poll(self) -> list[Path]:
        """Files ready now (size and mtime unchanged for the settle time), oldest first."""
        now = self.clock()
        current = self.scan()
        for name in list(self.entries):
            if name not in current:
                del self.entries[name]  # removed (or renamed away): forget it
        for name, sig in current.items():
            e = self.entries.get(name)
            if e is None:
                self.entries[name] = _Entry(sig, now)
            elif e.sig != sig:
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
    return None if row is None else int(row[0])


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
    except PuckappError as exc:  # the assignment became invalid (session, player or target deleted)
        msg = str(exc).replace(str(snap), str(path))
        return WatchOutcome(str(path), "error", None, (msg,), msg, assignment, final=False)
    except Exception as exc:  # noqa: BLE001 - one file must never end the watch
        msg = f"{path}: cannot import ({type(exc).__name__}: {exc})"
        return WatchOutcome(str(path), "error", None, (msg,), msg, assignment, final=False)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def watch_loop(store: Store, folder: str | os.PathLike[str], assignment: AssignmentBox | Assignment,
               stop: threading.Event, on_outcome: Callable[[WatchOutcome], None], *,
               settle_s: float = DEFAULT_SETTLE_S, poll_s: float = DEFAULT_POLL_S,
               skip: Iterable[str | os.PathLike[str]] = (), model_options=None,
               on_analysing: Callable[[Path, Assignment], None] | None = None,
               on_waiting: Callable[[list[str], str], None] | None = None,
               clock: Callable[[], float] = time.monotonic) -> None:
    """Import every capture of `folder` not yet in the store (but `skip`), and each new or changed
    one as it becomes ready, until `stop` is set. Files already imported are passed over quietly.

    Between two files the stop flag is checked, so stopping never interrupts an import (each
    import is all or nothing anyway). `on_outcome` gets each reportable outcome; `on_waiting` the
    names of ready files held back, and why, while the assignment is incomplete or invalid (they
    are imported as soon as it is complete again).
    """
    box = assignment if isinstance(assignment, AssignmentBox) else AssignmentBox(assignment)
    watcher = FolderWatcher(folder, settle_s=settle_s, skip=skip, clock=clock)
    waiting_told: tuple[tuple[str, ...], str] = ((), "")
    poll = min(poll_s, watcher.settle_s / 2)
    while not stop.is_set():
        ready = watcher.poll()
        held: list[str] = []
        why = ""
        for path in ready:
            if stop.is_set():
                return
            current = box.get()
            problem = ("the assignment is incomplete" if current is None
                       else assignment_problem(store, current))
            if problem is not None or current is None:
                held.append(path.name)
                why = problem or ""
                continue
            entry = watcher.entry(path)
            if entry is None:
                continue
            sig = entry.sig
            quiet = entry.quiet_duplicate and entry.handled_sig is None
            if on_analysing is not None:
                on_analysing(path, current)
            outcome = import_watched(store, path, current, entry=entry, model_options=model_options,
                                     clock=clock)
            report = watcher.handled(path, sig, outcome)
            if outcome.status == "duplicate" and quiet:
                report = False  # already imported before watching started: nothing new
            if report:
                on_outcome(outcome)
        if on_waiting is not None and (tuple(held), why) != waiting_told:
            waiting_told = (tuple(held), why)
            if held:
                on_waiting(held, why)
        stop.wait(poll)
