"""The child process in which puckapp runs native capture readers (ezc3d).

Started by puckapp.capture.isolate as a plain script (it imports numpy and ezc3d, never puckapp, so
it starts in ~0.2 s). It reads length-prefixed pickled requests (name, args) on stdin and answers
each with a length-prefixed pickled (status, payload) on stdout. A reader that crashes takes only
this process down; a reader that runs too long is killed by the parent. Its own address space is
capped so a damaged file cannot make it take all the machine's memory.
"""

from __future__ import annotations

import os
import pickle
import signal
import struct
import sys

MEMORY_BUDGET_BYTES = 3 << 30  # address space allowed beyond what the worker holds after its imports


def read_c3d_points(path: str) -> dict:
    """ezc3d's point data, residuals and first frame of a C3D file (the parent checked the file first)."""
    import ezc3d
    import numpy as np

    c3d = ezc3d.c3d(path)
    points = np.asarray(c3d["data"]["points"], dtype=np.float64)
    residuals = c3d["data"]["meta_points"].get("residuals")
    residuals = None if residuals is None or not np.size(residuals) else np.asarray(residuals, dtype=np.float64)
    return {"points": points, "residuals": residuals, "first_frame": int(c3d["header"]["points"]["first_frame"])}


FUNCTIONS = {"read_c3d_points": read_c3d_points}


def _limit_memory() -> None:
    try:
        import resource

        with open("/proc/self/statm") as fh:
            vsz = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        limit = vsz + MEMORY_BUDGET_BYTES
        if hard != resource.RLIM_INFINITY:
            limit = min(limit, hard)
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    except (OSError, ValueError, ImportError):
        pass  # not Linux: no cap, the parent's time limit still holds


def _read_exact(stream, n: int) -> bytes | None:
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def main() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    # Native code may print: keep it off the protocol pipe and off the user's terminal.
    out_fd = os.dup(1)
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    stdout = os.fdopen(out_fd, "wb")
    import ezc3d  # noqa: F401 - import before the memory cap and before the first request
    import numpy  # noqa: F401

    _limit_memory()
    _send(stdout, ("ready", os.getpid()))
    while True:
        head = _read_exact(stdin, 8)
        if head is None:
            return 0
        body = _read_exact(stdin, struct.unpack("<Q", head)[0])
        if body is None:
            return 0
        name, args, limit_s = pickle.loads(body)
        # A reader still running well past its limit ends this process even if the parent is gone
        # (SIGALRM's default action; native code holding the interpreter cannot block it).
        signal.alarm(max(1, int(limit_s) + 5))
        try:
            reply = ("ok", FUNCTIONS[name](*args))
        except MemoryError:
            reply = ("memory", "")
        except Exception as exc:  # noqa: BLE001 - every reader failure goes back to the parent as text
            text = str(exc).strip().splitlines()
            reply = ("error", f"{type(exc).__name__}: {text[0] if text else 'no details'}")
        signal.alarm(0)
        _send(stdout, reply)


def _send(stdout, reply: tuple) -> None:
    try:
        data = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
    except MemoryError:
        data = pickle.dumps(("memory", ""))
    stdout.write(struct.pack("<Q", len(data)) + data)
    stdout.flush()


if __name__ == "__main__":
    sys.exit(main())
