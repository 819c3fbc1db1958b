"""The capture-format registry: one protocol (name, suffixes, sniff, read, write) per file format.

Everything that needs to know the formats asks here: content detection and reading/writing
(capture.io), the suffixes an import folder or a watched folder takes (store.importer, store.watch,
the TUI's file picker), the CLI's --format choices and the study's file kinds. A fourth format is
one module with a `CaptureFormat` (see `BuiltinFormat` for the shape), named in `_BUILTIN_MODULES`
or passed to `register`.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from puckapp.capture.types import Capture
from puckapp.errors import PuckappError

SNIFF_BYTES = 1 << 16

# How sure a sniff is: a format with its own signature (C3D's key byte) beats a known first line
# (a Vicon section title, a QTM header key), which beats a hint later in the file.
CERTAIN, FIRST_LINE, HINT, NO = 3, 2, 1, 0


@dataclass(frozen=True)
class Head:
    """The first bytes of a file and, for text formats, its first complete lines (decoded)."""

    data: bytes
    lines: tuple[str, ...]

    @property
    def first_line(self) -> str | None:
        """The first line that is not blank (nor only separators), or None."""
        return next((ln for ln in self.lines if ln.strip(" \t,;")), None)


@runtime_checkable
class CaptureFormat(Protocol):
    """What the registry needs of a capture format."""

    name: str  # as stored with a shot and passed to --format ("vicon-csv")
    suffixes: tuple[str, ...]  # lower-case, with the dot (".csv",); the first is the one written
    label: str  # for people ("Vicon Trajectories CSV")

    def sniff(self, head: Head) -> int:
        """How sure the content says this format: CERTAIN, FIRST_LINE, HINT or NO."""

    def read(self, path: str, *, max_frames: int, max_bytes: int) -> Capture:
        """The capture in the file (PuckappError naming the file when it is not readable)."""

    def write(self, capture: Capture, path: str, *, units: str = "mm") -> None:
        """Write the capture in this format."""


@dataclass(frozen=True)
class BuiltinFormat:
    """A CaptureFormat made of functions (what each of the shipped formats is)."""

    name: str
    suffixes: tuple[str, ...]
    label: str
    sniff_fn: Callable[[Head], int]
    read_fn: Callable[..., Capture]
    write_fn: Callable[..., None]

    def sniff(self, head: Head) -> int:
        return self.sniff_fn(head)

    def read(self, path: str, *, max_frames: int, max_bytes: int) -> Capture:
        return self.read_fn(path, max_frames=max_frames, max_bytes=max_bytes)

    def write(self, capture: Capture, path: str, *, units: str = "mm") -> None:
        self.write_fn(capture, path, units=units)


def _vicon() -> CaptureFormat:
    from puckapp.capture.vicon import FORMAT, SECTION_TITLES, read_vicon_csv, write_vicon_csv

    def sniff(head: Head) -> int:
        first = head.first_line
        if first is not None and first.split(",")[0].strip() in SECTION_TITLES:
            return FIRST_LINE
        return HINT if any(ln.split(",")[0].strip() == "Trajectories" for ln in head.lines) else NO

    return BuiltinFormat(FORMAT, (".csv",), "Vicon Trajectories CSV", sniff, read_vicon_csv, write_vicon_csv)


def _c3d() -> CaptureFormat:
    from puckapp.capture.c3d import FORMAT, read_c3d, write_c3d
    from puckapp.capture.c3d_layout import C3D_KEY

    def sniff(head: Head) -> int:
        return CERTAIN if len(head.data) >= 2 and head.data[1] == C3D_KEY else NO

    return BuiltinFormat(FORMAT, (".c3d",), "C3D", sniff, read_c3d, write_c3d)


def _qtm() -> CaptureFormat:
    from puckapp.capture.qtm import FORMAT, HEADER_KEYS, read_qtm_tsv, write_qtm_tsv

    def sniff(head: Head) -> int:
        first = head.first_line
        return FIRST_LINE if first is not None and first.split("\t")[0].strip() in HEADER_KEYS else NO

    def write(capture: Capture, path: str, *, units: str = "mm") -> None:
        if units != "mm":
            raise PuckappError(f"{path}: QTM TSV files are always in mm, not {units!r}")
        write_qtm_tsv(capture, path)

    return BuiltinFormat(FORMAT, (".tsv",), "QTM 3D TSV", sniff, read_qtm_tsv, write)


# In detection-tie order. A fourth format: a function (or module attribute) returning a CaptureFormat.
_BUILTIN: tuple[Callable[[], CaptureFormat], ...] = (_vicon, _c3d, _qtm)
_BUILTIN_MODULES: tuple[str, ...] = ()  # "module:attribute" of further formats, loaded on first use
_registry: dict[str, CaptureFormat] = {}
_ready = False


def _loaded() -> dict[str, CaptureFormat]:
    global _ready
    if not _ready:
        _ready = True
        for make in _BUILTIN:
            _add(make())
        for ref in _BUILTIN_MODULES:
            module, _, attr = ref.partition(":")
            _add(getattr(importlib.import_module(module), attr))
    return _registry


def _add(fmt: CaptureFormat) -> None:
    if not isinstance(fmt, CaptureFormat):
        raise TypeError(f"{fmt!r} is not a CaptureFormat (name, suffixes, label, sniff, read, write)")
    taken = {s for f in _registry.values() for s in f.suffixes}
    if fmt.name in _registry or taken & set(fmt.suffixes):
        raise ValueError(f"capture format {fmt.name!r} or one of its suffixes {fmt.suffixes} is already registered")
    _registry[fmt.name] = fmt


def register(fmt: CaptureFormat) -> CaptureFormat:
    """Add a format (its name and suffixes must be new); returns it."""
    _loaded()
    _add(fmt)
    return fmt


def unregister(name: str) -> None:
    """Remove a registered format (tests)."""
    _loaded().pop(name, None)


def formats() -> tuple[CaptureFormat, ...]:
    """Every registered format, in registration order."""
    return tuple(_loaded().values())


def names() -> tuple[str, ...]:
    """The formats' names ("vicon-csv", "c3d", "qtm-tsv", ...): --format's choices besides auto."""
    return tuple(_loaded())


def suffixes() -> tuple[str, ...]:
    """Every suffix a capture file may have (".csv", ".c3d", ".tsv", ...): what import and watch take."""
    return tuple(s for f in _loaded().values() for s in f.suffixes)


def short_names() -> dict[str, str]:
    """{"csv": "vicon-csv", "c3d": "c3d", "tsv": "qtm-tsv"}: a format by its first suffix without the dot."""
    return {f.suffixes[0].lstrip("."): f.name for f in _loaded().values()}


def get(name: str, path: str = "") -> CaptureFormat:
    """The format called name; PuckappError naming the file and the known formats otherwise."""
    found = _loaded().get(name)
    if found is None:
        where = f"{path}: " if path else ""
        raise PuckappError(f"{where}unknown capture format {str(name)[:40]!r} (choose auto, {', '.join(names())})")
    return found


def by_suffix(path: str | os.PathLike[str]) -> CaptureFormat | None:
    """The format whose suffix the file name has, or None."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    return next((f for f in _loaded().values() if ext in f.suffixes), None)


def has_capture_suffix(path: str | os.PathLike[str]) -> bool:
    """True if the file name ends in a registered capture suffix (any case)."""
    return by_suffix(path) is not None


def read_head(path: str, data: bytes) -> Head:
    """The Head of a file's first bytes: text decoded as UTF-16 (with a byte-order mark), else latin-1."""
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):  # UTF-16 with a byte-order mark (Excel's "Unicode text")
        text = data[:len(data) // 2 * 2].decode("utf-16", errors="replace")
    else:
        text = data.removeprefix(b"\xef\xbb\xbf").decode("latin-1")
    lines = text.splitlines()
    if len(data) == SNIFF_BYTES and lines:
        lines = lines[:-1]  # the last line may be cut
    return Head(data, tuple(lines))


def sniff(head: Head) -> CaptureFormat | None:
    """The format the content says most surely (ties: registration order), or None."""
    best, score = None, NO
    for f in _loaded().values():
        s = f.sniff(head)
        if s > score:
            best, score = f, s
    return best


__all__ = ["CaptureFormat", "BuiltinFormat", "Head", "CERTAIN", "FIRST_LINE", "HINT", "NO", "SNIFF_BYTES",
           "register", "unregister", "formats", "names", "suffixes", "short_names", "get", "by_suffix",
           "has_capture_suffix", "read_head", "sniff"]
