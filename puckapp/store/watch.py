"""Watch a folder for new capture files and import each once it has finished being written.

Polling with os.scandir (no extra dependency): a file is ready when its size and mtime are the same
on two consecutive polls (so a capture still being exported is not read half-written). Files that
are already in the folder when watching starts are left alone; only new ones are imported.
No textual import here: the TUI runs `watch_folder` in a worker thread.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from puckapp.errors import PuckappError

DEFAULT_POLL_S = 0.25


def _suffixes() -> tuple[str, ...]:
    from puckapp.store.importer import CAPTURE_SUFFIXES

    return CAPTURE_SUFFIXES


@dataclass
class FolderWatcher:
    """Reports each new capture file of `folder` once, after its size has been stable for one poll."""

    folder: Path
    suffixes: tuple[str, ...] = field(default_factory=_suffixes)
    include_existing: bool = False
    _pending: dict[str, tuple[int, int]] = field(default_factory=dict, init=False, repr=False)
    _done: set[str] = field(default_factory=set, init=False, repr=False)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        if not self.folder.is_dir():
            raise PuckappError(f"cannot watch {self.folder}: not a folder")
        if not self.include_existing:
            self._done = set(self._scan())

    def _scan(self) -> dict[str, tuple[int, int]]:
        """Capture files now in the folder: name -> (size, mtime_ns); hidden/temp files skipped."""
        out: dict[str, tuple[int, int]] = {}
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
        """New files that became ready since the last poll (sorted by name)."""
        now = self._scan()
        ready: list[Path] = []
        for name, sig in sorted(now.items()):
            if name in self._done:
                continue
            if self._pending.get(name) == sig and sig[0] > 0:
                ready.append(self.folder / name)
                self._done.add(name)
                self._pending.pop(name, None)
            else:
                self._pending[name] = sig
        for name in list(self._pending):
            if name not in now:
                del self._pending[name]
        return ready


def watch_folder(folder: str | os.PathLike[str], handle: Callable[[Path], None], stop: threading.Event, *,
                 poll_s: float = DEFAULT_POLL_S, include_existing: bool = False,
                 on_error: Callable[[Exception], None] | None = None) -> None:
    """Call `handle(path)` for each new ready capture in `folder` until `stop` is set.

    `handle` does the import (e.g. a closure over import_captures); an exception from it is passed
    to `on_error` (or re-raised if none) and watching goes on with the next file.
    """
    watcher = FolderWatcher(Path(folder), include_existing=include_existing)
    while not stop.is_set():
        for path in watcher.poll():
            if stop.is_set():
                return
            try:
                handle(path)
            except Exception as exc:  # one bad file must not end the watch
                if on_error is None:
                    raise
                on_error(exc)
        stop.wait(poll_s)
