"""The compiled flight core (physics/native/*.c) through ctypes: built once per machine, cached per user.

The C files are compiled with the machine's C compiler ($CC, else cc, gcc or clang) at first use into
the per-user cache (platformdirs), named by a hash of the sources, the compiler and the flags; the
library is written to a temporary name and renamed into place, so two processes building at once both
end with the same complete file. Where no library can be built, `status()` says why and the callers
(integrate, flight) use the numpy reference instead; `puckapp doctor` and `puckapp bench` say which.
PUCKAPP_ENGINE=numpy forces the reference; PUCKAPP_THREADS=N caps the batch's threads (default: all).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from puckapp.errors import PuckappError

NATIVE_DIR = Path(__file__).with_name("native")
SOURCES = ("puck_core.c", "puck_batch.c")
HEADERS = ("puck_core.h",)
API_VERSION = 1
N_STATE = 14
MAX_ROWS = 256
MAX_KNOTS = 2 * (MAX_ROWS + 3) - 1
RECORD_SIZE = 29
CFLAGS = ("-std=c99", "-O3", "-ffp-contract=off", "-fPIC", "-shared", "-pthread")
SMALL_BATCH = 64  # batches below this run on the calling thread
ERR_MAX_STEPS = 5
ERR_STEP_TOO_SMALL = 6

_c_double_p = ctypes.POINTER(ctypes.c_double)
_c_int_p = ctypes.POINTER(ctypes.c_int)


class CParams(ctypes.Structure):
    """puck_params of puck_core.h, field for field."""

    _fields_ = [("mass", ctypes.c_double), ("radius", ctypes.c_double), ("thickness", ctypes.c_double),
                ("rho", ctypes.c_double), ("gravity", ctypes.c_double), ("aero", ctypes.c_int),
                ("magnus", ctypes.c_int), ("magnus_k", ctypes.c_double), ("cd_scale", ctypes.c_double),
                ("cl_scale", ctypes.c_double), ("cm_scale", ctypes.c_double),
                ("wind", ctypes.c_double * 3), ("spin_decay", ctypes.c_double), ("n_rows", ctypes.c_int),
                ("rows", (ctypes.c_double * MAX_ROWS) * 4), ("n_knots", ctypes.c_int),
                ("knot", ctypes.c_double * MAX_KNOTS), ("coef", (ctypes.c_double * 12) * MAX_KNOTS),
                ("ix", ctypes.c_double), ("iz", ctypes.c_double), ("qa", ctypes.c_double),
                ("chord", ctypes.c_double), ("inv_ix", ctypes.c_double), ("inv_iz", ctypes.c_double),
                ("inv_mass", ctypes.c_double), ("prepared", ctypes.c_int)]


class CStop(ctypes.Structure):
    """puck_stop of puck_core.h."""

    _fields_ = [("use_plane", ctypes.c_int), ("plane_y", ctypes.c_double), ("t_end", ctypes.c_double),
                ("rtol", ctypes.c_double), ("max_steps", ctypes.c_long), ("first_step", ctypes.c_double),
                ("record", _c_double_p), ("record_capacity", ctypes.c_long)]


class CResult(ctypes.Structure):
    """puck_result of puck_core.h."""

    _fields_ = [("t", ctypes.c_double), ("y", ctypes.c_double * N_STATE), ("stopped_by", ctypes.c_int),
                ("steps", ctypes.c_long), ("evaluations", ctypes.c_long), ("n_records", ctypes.c_long),
                ("records_truncated", ctypes.c_int), ("last_step", ctypes.c_double)]


@dataclass(frozen=True)
class CoreStatus:
    """Whether the compiled core is in use, and why (or why not)."""

    available: bool
    reason: str
    library: Path | None = None

    def line(self) -> str:
        """The one line doctor and bench print."""
        if self.available:
            return f"compiled core: yes ({self.reason})"
        return f"compiled core: no ({self.reason}); flights use the numpy reference"


def _lib_suffix() -> str:
    return ".dll" if sys.platform == "win32" else ".dylib" if sys.platform == "darwin" else ".so"


def _compiler() -> list[str] | None:
    cc = os.environ.get("CC")
    if cc:
        return cc.split()
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    return None


def cache_dir() -> Path:
    """Where built libraries live: $PUCKAPP_NATIVE_CACHE, else the per-user cache of puckapp."""
    env = os.environ.get("PUCKAPP_NATIVE_CACHE")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("puckapp")) / "native"


def source_hash(cc: list[str]) -> str:
    """Hash of the C sources, the compiler command and the flags: the library's name in the cache."""
    h = hashlib.sha256()
    for name in (*SOURCES, *HEADERS):
        h.update(name.encode())
        h.update((NATIVE_DIR / name).read_bytes())
    h.update(" ".join([*cc, *CFLAGS, sys.platform]).encode())
    return h.hexdigest()[:20]


def build(dest_dir: Path | None = None) -> Path:
    """Compile the core into dest_dir (default: the cache) unless already there; returns the library."""
    cc = _compiler()
    if cc is None:
        raise PuckappError("no C compiler found (set CC, or install cc/gcc/clang)")
    dest_dir = Path(dest_dir) if dest_dir is not None else cache_dir()
    target = dest_dir / f"libpuck_core-{source_hash(cc)}{_lib_suffix()}"
    if target.exists():
        return target
    dest_dir.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=_lib_suffix(), dir=dest_dir)
    os.close(fd)
    try:
        cmd = [*cc, *CFLAGS, *(str(NATIVE_DIR / s) for s in SOURCES), "-o", tmp, "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if proc.returncode != 0:
            first = (proc.stderr.strip().splitlines() or ["no message"])[0]
            raise PuckappError(f"C compiler {cc[0]} failed: {first}")
        os.replace(tmp, target)  # atomic: a concurrent build renames an identical file
    except (OSError, subprocess.SubprocessError) as exc:
        raise PuckappError(f"cannot build the compiled core: {exc}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    lib.puck_api_version.restype = ctypes.c_int
    lib.puck_struct_size.restype = ctypes.c_long
    lib.puck_struct_size.argtypes = [ctypes.c_int]
    lib.puck_strerror.restype = ctypes.c_char_p
    lib.puck_strerror.argtypes = [ctypes.c_int]
    lib.puck_params_default.argtypes = [ctypes.POINTER(CParams)]
    lib.puck_params_default.restype = None
    lib.puck_params_set_table.argtypes = [ctypes.POINTER(CParams), ctypes.c_int, _c_double_p, _c_double_p,
                                          _c_double_p, _c_double_p, ctypes.c_double]
    lib.puck_params_prepare.argtypes = [ctypes.POINTER(CParams)]
    lib.puck_coefficients.argtypes = [ctypes.POINTER(CParams), ctypes.c_double, _c_double_p]
    lib.puck_coefficients.restype = None
    lib.puck_derivative.argtypes = [ctypes.POINTER(CParams), ctypes.c_double, _c_double_p, _c_double_p]
    lib.puck_derivative.restype = None
    lib.puck_fly.argtypes = [ctypes.POINTER(CParams), _c_double_p, ctypes.c_double, ctypes.POINTER(CStop),
                             ctypes.POINTER(CResult)]
    lib.puck_fly_batch.argtypes = [ctypes.POINTER(CParams), ctypes.c_long, _c_double_p, ctypes.POINTER(CStop),
                                   ctypes.c_int, _c_double_p, _c_double_p, _c_int_p, _c_int_p]
    return lib


_lock = threading.Lock()
_state: dict = {}


def _load() -> tuple[ctypes.CDLL | None, CoreStatus]:
    with _lock:
        if "lib" in _state:
            return _state["lib"], _state["status"]
        lib, status = None, None
        if os.environ.get("PUCKAPP_ENGINE", "").lower() == "numpy":
            status = CoreStatus(False, "PUCKAPP_ENGINE=numpy")
        else:
            try:
                path = build()
                lib = _declare(ctypes.CDLL(str(path)))
                if lib.puck_api_version() != API_VERSION:
                    raise PuckappError(f"{path}: API version {lib.puck_api_version()}, expected {API_VERSION}")
                sizes = [lib.puck_struct_size(i) for i in range(3)]
                if sizes != [ctypes.sizeof(c) for c in (CParams, CStop, CResult)]:
                    raise PuckappError(f"{path}: struct sizes {sizes} differ from puckapp's ctypes mirror")
                status = CoreStatus(True, f"C, {path}", path)
            except (PuckappError, OSError, AttributeError) as exc:
                lib, status = None, CoreStatus(False, str(exc))
        _state["lib"], _state["status"] = lib, status
        return lib, status


def status() -> CoreStatus:
    """Whether flights run on the compiled core (building it now if needed), and why not."""
    return _load()[1]


def library() -> ctypes.CDLL | None:
    """The loaded library, or None where the numpy reference is used."""
    return _load()[0]


def fits(params) -> bool:
    """True if the compiled core is available and can hold this model's coefficient table."""
    return library() is not None and len(params.coefficients.alpha_deg) <= MAX_ROWS


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_c_double_p)


@functools.lru_cache(maxsize=64)
def c_params(params) -> CParams:
    """The C parameter block of a ModelParams (cached: ModelParams is a frozen, hashable value)."""
    lib = library()
    p = CParams()
    lib.puck_params_default(ctypes.byref(p))
    puck = params.puck
    p.mass, p.radius, p.thickness = puck.mass, puck.radius, puck.thickness
    p.rho, p.gravity = params.rho, params.gravity
    p.aero, p.magnus, p.magnus_k = int(bool(params.aero)), int(bool(params.magnus)), params.magnus_k
    p.cd_scale, p.cl_scale, p.cm_scale = params.cd_scale, params.cl_scale, params.cm_scale
    p.wind[:] = [float(w) for w in params.wind]
    t = params.coefficients
    cols = [np.ascontiguousarray(c, dtype=float) for c in (t.alpha_deg, t.cd, t.cl, t.cm)]
    rc = lib.puck_params_set_table(ctypes.byref(p), len(cols[0]), *(_ptr(c) for c in cols), float(t.cn))
    if rc == 0:
        rc = lib.puck_params_prepare(ctypes.byref(p))
    if rc != 0:
        raise PuckappError(f"compiled core refused the model parameters: {lib.puck_strerror(rc).decode()}")
    return p


def _c_stop(stop, rtol: float, first_step: float = 0.0) -> CStop:
    s = CStop()
    s.use_plane = int(stop.plane_y is not None)
    s.plane_y = float(stop.plane_y) if stop.plane_y is not None else 0.0
    s.t_end = float(stop.t_bound)
    s.rtol = float(rtol)
    s.max_steps = int(stop.max_steps)
    s.first_step = float(first_step)
    return s


def _raise(rc: int, t: float, steps: int, stop) -> None:
    lib = library()
    if rc == ERR_MAX_STEPS:
        raise PuckappError(f"flight integration stopped: more than {stop.max_steps} integrator steps "
                           f"(t = {t:.4g} s of flight); the launch is outside what the model can fly")
    raise PuckappError(f"integration failed: {lib.puck_strerror(rc).decode()} (t = {t:.4g} s)")


def fly(y0: np.ndarray, params, stop, rtol: float, t0: float = 0.0, *, record: bool = False,
        first_step: float = 0.0):
    """One shot from t0: (t, state (14,), stop code, records or None); records are (t, y(14,1), f(14,1))."""
    lib = library()
    p = c_params(params)
    y = np.ascontiguousarray(np.asarray(y0, dtype=float).reshape(N_STATE))
    s = _c_stop(stop, rtol, first_step)
    res = CResult()
    cap = 4096
    while True:
        buf = None
        if record:
            buf = np.empty((cap, RECORD_SIZE))
            s.record, s.record_capacity = _ptr(buf), cap
        rc = lib.puck_fly(ctypes.byref(p), _ptr(y), float(t0), ctypes.byref(s), ctypes.byref(res))
        if rc != 0:
            _raise(rc, res.t, res.steps, stop)
        if not (record and res.records_truncated):
            break
        cap = int(stop.max_steps) + 1
    records = None
    if record:
        rows = buf[:res.n_records]
        records = [(float(r[0]), r[1:1 + N_STATE, None].copy(), r[1 + N_STATE:, None].copy()) for r in rows]
    return res.t, np.array(res.y[:]), int(res.stopped_by), records


def threads() -> int:
    """Batch threads: PUCKAPP_THREADS if set (>= 1), else 0 (every processor)."""
    try:
        n = int(os.environ.get("PUCKAPP_THREADS", "0"))
    except ValueError:
        return 0
    return max(0, n)


def fly_batch(y0: np.ndarray, params, stop, rtol: float, *, chunk: int = 65536, n_threads: int | None = None):
    """Stacked states (14, N) -> (t (N,), states (14, N), codes int8 (N,)), chunk by chunk on every core.

    Each shot is flown on its own, so neither the chunk size nor the thread count changes a result.
    """
    lib = library()
    p = c_params(params)
    y0 = np.asarray(y0, dtype=float).reshape(N_STATE, -1)
    n = y0.shape[1]
    s = _c_stop(stop, rtol)
    t_out = np.empty(n)
    y_out = np.empty((N_STATE, n))
    code = np.empty(n, dtype=np.int8)
    nt = threads() if n_threads is None else n_threads
    if n_threads is None and n < SMALL_BATCH:
        nt = 1  # a few shots: starting threads costs more than it gains, most of all on a busy machine
    for start in range(0, n, chunk):
        m = min(n, start + chunk) - start
        rows = np.ascontiguousarray(y0[:, start:start + m].T)
        t_c = np.empty(m)
        y_c = np.empty((m, N_STATE))
        c_c = np.empty(m, dtype=np.intc)
        st = np.empty(m, dtype=np.intc)
        rc = lib.puck_fly_batch(ctypes.byref(p), m, _ptr(rows), ctypes.byref(s), nt, _ptr(t_c), _ptr(y_c),
                                c_c.ctypes.data_as(_c_int_p), st.ctypes.data_as(_c_int_p))
        if rc != 0:
            i = int(np.flatnonzero(st)[0])
            try:
                _raise(int(st[i]), float(t_c[i]), 0, stop)
            except PuckappError as exc:
                raise PuckappError(f"{exc} (shot {start + i + 1})") from None
        t_out[start:start + m] = t_c
        y_out[:, start:start + m] = y_c.T
        code[start:start + m] = c_c
    return t_out, y_out, code


def derivative(params, y: np.ndarray) -> np.ndarray:
    """dy/dt of one state (14,) from the C equations (for tests against dynamics.Derivative)."""
    lib = library()
    p = c_params(params)
    y = np.ascontiguousarray(np.asarray(y, dtype=float).reshape(N_STATE))
    out = np.empty(N_STATE)
    lib.puck_derivative(ctypes.byref(p), 0.0, _ptr(y), _ptr(out))
    return out


def coefficients(params, alpha_deg: float) -> tuple[float, float, float]:
    """C_D, C_L, C_M at one angle from the C table (for tests against CoefficientTable)."""
    out = np.empty(3)
    library().puck_coefficients(ctypes.byref(c_params(params)), float(alpha_deg), _ptr(out))
    return float(out[0]), float(out[1]), float(out[2])
