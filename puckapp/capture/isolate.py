"""Untrusted native parsing in a child process: a crash or a hang there costs one file, not puckapp.

ezc3d is C++: a malformed C3D can make it segfault, abort or loop. puckapp therefore never runs it in
its own process. One worker process (_native_worker.py) is started on first use and reused for every
later file of the batch (and for the life of a TUI session), so the ~0.2 s start is paid once.
Each request has a time limit; a worker that dies (signal) or passes the limit is replaced by a new
one before the next request, and the request becomes an IsolatedFailure the caller turns into a
one-line, per-file error. Calls are serialised by a lock (the TUI imports from worker threads).
"""

from __future__ import annotations

import atexit
import os
import pickle
import selectors
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

DEFAULT_TIME_LIMIT_S = 10.0
START_TIMEOUT_S = 60.0  # starting Python + numpy + ezc3d on a loaded machine; not part of a file's limit
_WORKER_SCRIPT = Path(__file__).with_name("_native_worker.py")


class IsolatedFailure(Exception):
    """The worker did not answer: kind is "crashed", "timeout", "memory" or "error" (detail says more)."""

    def __init__(self, kind: str, detail: str = "") -> None:
        super().__init__(f"{kind}: {detail}" if detail else kind)
        self.kind = kind
        self.detail = detail


def _signal_name(returncode: int | None) -> str:
    if returncode is None:
        return "no exit status"
    if returncode < 0:
        try:
            return signal.Signals(-returncode).name
        except ValueError:
            return f"signal {-returncode}"
    return f"exit status {returncode}"


class Worker:
    """One reusable child process running the functions of _native_worker.py."""

    def __init__(self) -> None:
        self._proc: subprocess.Popen | None = None
        self._stderr = None
        self._lock = threading.Lock()
        self.starts = 0  # how many worker processes this Worker has started (tests, bench)

    # ------------------------------------------------------------------------------- process life
    def _start(self) -> None:
        env = dict(os.environ)
        env.setdefault("OPENBLAS_NUM_THREADS", "1")
        env.setdefault("OMP_NUM_THREADS", "1")
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        self._stderr = tempfile.TemporaryFile(prefix="puckapp-reader-")
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-B", str(_WORKER_SCRIPT)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                stderr=self._stderr, env=env, close_fds=True, start_new_session=True)
        except OSError as exc:
            self._stop()
            raise IsolatedFailure("error", f"cannot start the reader process ({exc.strerror or exc})") from None
        self.starts += 1
        # The worker says "ready" once numpy and ezc3d are imported: a file's time limit starts after.
        reply = self._answer(time.monotonic() + START_TIMEOUT_S)
        if reply is None or reply[0] != "ready":
            tail = self._stderr_tail()
            self._stop()
            raise IsolatedFailure("error", "the reader process did not start" + (f" ({tail})" if tail else ""))

    def _stop(self) -> None:
        proc, self._proc = self._proc, None
        if proc is not None:
            if proc.poll() is None:
                proc.kill()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:  # pragma: no cover - SIGKILL not delivered
                pass
            for stream in (proc.stdin, proc.stdout):
                try:
                    stream.close()
                except OSError:
                    pass
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def close(self) -> None:
        """End the worker process (it is started again on the next call)."""
        with self._lock:
            self._stop()

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None and self._proc.poll() is None else None

    # ------------------------------------------------------------------------------------- calls
    def call(self, name: str, *args: Any, time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Any:
        """Run FUNCTIONS[name](*args) in the worker; IsolatedFailure when it crashes or times out."""
        with self._lock:
            if self._proc is None or self._proc.poll() is not None:
                self._stop()
                self._start()
            request = pickle.dumps((name, args, time_limit_s), protocol=pickle.HIGHEST_PROTOCOL)
            proc = self._proc
            assert proc is not None and proc.stdin is not None and proc.stdout is not None
            try:
                proc.stdin.write(struct.pack("<Q", len(request)) + request)
                proc.stdin.flush()
            except (BrokenPipeError, OSError):
                return self._died()
            deadline = time.monotonic() + time_limit_s
            reply = self._answer(deadline)
            if reply is None:
                return self._lost(deadline)
            status, payload = reply
            if status == "ok":
                return payload
            raise IsolatedFailure(status, str(payload))

    def _answer(self, deadline: float) -> tuple | None:
        head = self._read(8, deadline)
        if head is None:
            return None
        body = self._read(struct.unpack("<Q", head)[0], deadline)
        return None if body is None else pickle.loads(body)

    def _read(self, n: int, deadline: float) -> bytes | None:
        """n bytes of the worker's answer, or None when it died or the deadline passed."""
        proc = self._proc
        assert proc is not None and proc.stdout is not None
        fd = proc.stdout.fileno()
        chunks: list[bytes] = []
        got = 0
        with selectors.DefaultSelector() as sel:
            sel.register(fd, selectors.EVENT_READ)
            while got < n:
                left = deadline - time.monotonic()
                if left <= 0 or not sel.select(timeout=left):
                    return None
                chunk = os.read(fd, min(n - got, 1 << 20))
                if not chunk:
                    return None
                chunks.append(chunk)
                got += len(chunk)
        return b"".join(chunks)

    def _lost(self, deadline: float):
        proc = self._proc
        assert proc is not None
        if proc.poll() is None and time.monotonic() >= deadline:
            self._stop()
            raise IsolatedFailure("timeout")
        return self._died()

    def _died(self):
        proc = self._proc
        assert proc is not None
        try:
            code = proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            code = None
        detail = _signal_name(code)
        tail = self._stderr_tail()
        self._stop()
        raise IsolatedFailure("crashed", f"{detail}{': ' + tail if tail else ''}")

    def _stderr_tail(self) -> str:
        """The last meaningful line the worker wrote to stderr (e.g. a C++ exception's what())."""
        if self._stderr is None:
            return ""
        try:
            self._stderr.seek(0, os.SEEK_END)
            size = self._stderr.tell()
            self._stderr.seek(max(0, size - 2048))
            text = self._stderr.read().decode("utf-8", "replace")
        except OSError:
            return ""
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
        return "".join(ch if ch.isprintable() else "?" for ch in lines[-1][:160]) if lines else ""


_WORKER: Worker | None = None
_WORKER_LOCK = threading.Lock()


def worker() -> Worker:
    """The process-wide worker (created on first use, ended at exit)."""
    global _WORKER
    with _WORKER_LOCK:
        if _WORKER is None:
            _WORKER = Worker()
            atexit.register(_WORKER.close)
        return _WORKER


def call(name: str, *args: Any, time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Any:
    """Run a native-reader function of _native_worker.py in the shared worker process."""
    return worker().call(name, *args, time_limit_s=time_limit_s)
