"""Bounded, streaming reads of text captures (Vicon CSV, QTM TSV).

A TextSource reads a file in chunks of a few MiB and hands out header lines one at a time and data
lines in blocks of whole lines, so a reader never holds more than a couple of chunks of the file
beside the numbers it keeps. Every byte is checked as it passes: no line longer than
`max_line_bytes`, no NUL byte (a binary file, or UTF-16 without a byte-order mark). UTF-8 (with or
without a BOM) and Latin-1 text are read as they are; UTF-16 with a BOM (Excel's "Unicode text") is
transcoded to UTF-8 on the fly. A last line without a line ending is kept aside (`unterminated`)
rather than parsed: a file cut inside its last number would otherwise turn 247.36 into 24.

parse_numeric_block turns the data rows into a float array chunk by chunk with pandas' C parser.
"""

from __future__ import annotations

import codecs
import csv
import io as _io
from collections.abc import Callable
from typing import Final

import numpy as np
import pandas as pd

from puckapp.errors import PuckappError

MAX_LINE_BYTES: Final[int] = 1 << 20
"""No line of a text capture may be longer than this (1 MiB: ~30,000 cells of a wide export)."""

CHUNK_BYTES: Final[int] = 1 << 22
_BOM_UTF8 = b"\xef\xbb\xbf"
_BOMS_UTF16 = {b"\xff\xfe": "utf-16-le", b"\xfe\xff": "utf-16-be"}


def _mib(n: int) -> str:
    return f"{n / 2**20:g} MiB" if n >= 2**20 else f"{n / 2**10:g} KiB" if n >= 2**10 else f"{n} bytes"


class _Transcoder:
    """A binary reader of UTF-16 text that returns UTF-8 bytes."""

    def __init__(self, f, encoding: str, path: str) -> None:
        self.f = f
        self.path = path
        self.decoder = codecs.getincrementaldecoder(encoding)(errors="strict")

    def read(self, n: int) -> bytes:
        while True:
            raw = self.f.read(n)
            try:
                text = self.decoder.decode(raw, final=not raw)
            except UnicodeDecodeError as exc:
                raise PuckappError(f"{self.path}: not valid UTF-16 text ({exc.reason})") from None
            if text or not raw:
                return text.encode("utf-8")

    def close(self) -> None:
        self.f.close()


class TextSource:
    """A text file read in bounded chunks; hands out decoded header lines and blocks of data lines.

    line_no is the number of lines handed out so far (the next line is line_no + 1);
    bytes_read is how much of the file has been read (tests use it to see that a refusal comes
    before the whole file is read).
    """

    def __init__(self, path: str, *, max_line_bytes: int = MAX_LINE_BYTES, chunk_bytes: int = CHUNK_BYTES) -> None:
        self.path = path
        self.max_line_bytes = max_line_bytes
        self.chunk_bytes = max(chunk_bytes, 1024)
        self.line_no = 0
        self.bytes_read = 0
        self.encoding = "utf-8"
        self.unterminated: tuple[int, bytes] | None = None  # (line number, bytes) of a last line with no ending
        try:
            f = open(path, "rb")
        except OSError as exc:
            raise PuckappError(f"{path}: cannot read ({exc.strerror or exc})") from None
        head = f.read(3)
        self.bytes_read = len(head)
        if head[:2] in _BOMS_UTF16:
            self.encoding = _BOMS_UTF16[head[:2]]
            f.seek(2)
            self._file = _Transcoder(f, self.encoding, path)
            self._buf = b""
        else:
            self._file = f
            self._buf = head[3:] if head.startswith(_BOM_UTF8) else head
        self._pos = 0
        self._eof = False
        try:
            self._check_nul(self._buf, b"")
        except PuckappError:
            f.close()
            raise

    # ------------------------------------------------------------------------------------ plumbing
    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> TextSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_nul(self, data: bytes, pending: bytes) -> None:
        """Refuse a NUL byte in new data (pending: the buffered bytes not yet handed out)."""
        at = data.find(b"\0")
        if at >= 0:
            line = self.line_no + 1 + pending.count(b"\n") + data.count(b"\n", 0, at)
            raise PuckappError(f"{self.path}: line {line}: NUL byte in a text capture (a binary file, "
                               f"or UTF-16 text without a byte-order mark)")

    def _fill(self) -> bool:
        """Append one more chunk of the file to the buffer; False at the end of the file."""
        if self._eof:
            return False
        try:
            data = self._file.read(self.chunk_bytes)
        except OSError as exc:
            raise PuckappError(f"{self.path}: cannot read ({exc.strerror or exc})") from None
        if not data:
            self._eof = True
            return False
        self.bytes_read += len(data)
        pending = self._buf[self._pos:]
        self._check_nul(data, pending)
        self._buf = pending + data
        self._pos = 0
        return True

    def _too_long(self, line: int) -> PuckappError:
        return PuckappError(f"{self.path}: line {line} is longer than {_mib(self.max_line_bytes)}; "
                            f"not a capture export this reader can use")

    # ---------------------------------------------------------------------------------- header lines
    def readline_raw(self) -> bytes | None:
        """The next line's bytes (with its ending), or None at the end of the file."""
        while True:
            nl = self._buf.find(b"\n", self._pos)
            if nl >= 0:
                if nl - self._pos > self.max_line_bytes:
                    raise self._too_long(self.line_no + 1)
                raw = self._buf[self._pos:nl + 1]
                self._pos = nl + 1
                self.line_no += 1
                return raw
            if len(self._buf) - self._pos > self.max_line_bytes:
                raise self._too_long(self.line_no + 1)
            if not self._fill():
                if self._pos >= len(self._buf):
                    return None
                raw = self._buf[self._pos:]
                self._pos = len(self._buf)
                self.line_no += 1
                return raw

    def readline(self) -> str | None:
        """The next line decoded (UTF-8, else Latin-1) without its ending; None at the end of the file."""
        raw = self.readline_raw()
        return None if raw is None else decode(raw)

    def push_back(self, raw: bytes) -> None:
        """Give back lines just taken (they are handed out again next)."""
        self._buf = raw + self._buf[self._pos:]
        self._pos = 0
        self.line_no -= raw.count(b"\n") + (0 if raw.endswith(b"\n") or not raw else 1)

    def peekline(self) -> str | None:
        raw = self.readline_raw()
        if raw is None:
            return None
        self.push_back(raw)
        return decode(raw)

    def skip_to_line(self, matches: Callable[[bytes], bool], candidates: bytes) -> bool:
        """Skip lines until one for which matches(line bytes) is true; it is handed out next.

        Only lines starting with one of the bytes in `candidates` (after blanks) are tested, so long
        sections of numbers pass at the speed of a byte search. False at the end of the file.
        """
        while True:
            raw = self.readline_raw()
            if raw is None:
                return False
            lead = raw.lstrip(b" \t")[:1]
            if lead and lead in candidates and matches(raw):
                self.push_back(raw)
                return True

    # ----------------------------------------------------------------------------------- data blocks
    def lines_block(self) -> tuple[bytes, int] | None:
        """About chunk_bytes of whole lines and the number of the first; None at the end of the file.

        A last line without a line ending is never part of a block: it is kept in `unterminated`.
        """
        while True:
            have = len(self._buf) - self._pos
            if have >= self.chunk_bytes or self._eof:
                break
            if not self._fill():
                break
        end = self._buf.rfind(b"\n", self._pos)
        if end < 0:
            rest = self._buf[self._pos:]
            if len(rest) > self.max_line_bytes:
                raise self._too_long(self.line_no + 1)
            self._pos = len(self._buf)
            if rest:
                self.line_no += 1
                self.unterminated = (self.line_no, rest)
            return None
        data = self._buf[self._pos:end + 1]
        self._pos = end + 1
        first = self.line_no + 1
        self.line_no += data.count(b"\n")
        return data, first

    def rest_is_blank(self) -> int | None:
        """Read to the end: None if only blank lines follow, else the number of the first other line."""
        while True:
            raw = self.readline_raw()
            if raw is None:
                return None
            if raw.strip(b" \t\r\n"):
                return self.line_no


def decode(raw: bytes) -> str:
    """Text of a header line: UTF-8 (BOM dropped), else Latin-1, without the line ending."""
    if raw.startswith(_BOM_UTF8):
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return text.rstrip("\r\n")


# --------------------------------------------------------------------------------- numeric blocks

_LETTERS: Final[np.ndarray] = np.zeros(256, dtype=bool)
_LETTERS[ord("A"):ord("Z") + 1] = True
_LETTERS[ord("a"):ord("z") + 1] = True


def parse_numeric_block(
    src: TextSource,
    sep: str,
    n_cols: int,
    *,
    max_rows: int,
    max_values: int,
    stop_at_title: bool,
) -> np.ndarray:
    """Parse separator-delimited numeric rows from the source up to a blank line or the end.

    Returns float64 values of shape (rows, n_cols). Empty cells (or "nan") become NaN. A row with
    fewer than n_cols cells, a non-numeric or infinite cell, or values beyond n_cols raise
    PuckappError naming the file line. With stop_at_title, a line that starts with a letter and
    holds nothing else (a Vicon section title such as "Devices") also ends the block; the line
    that ended it is left in the source. Refuses more than max_rows rows or max_values numbers as
    soon as they are counted, and a line with far more cells than n_cols before parsing it.
    """
    path = src.path
    sep_byte = ord(sep)
    blank = np.zeros(256, dtype=bool)
    blank[[sep_byte, ord(" "), ord("\t"), ord("\r"), ord("\n")]] = True
    max_cells = 2 * n_cols + 8  # room for padding commas, not for a row of a million cells
    parts: list[np.ndarray] = []
    n_rows = 0
    while True:
        block = src.lines_block()
        if block is None:
            break
        data, first = block
        arr = np.frombuffer(data, dtype=np.uint8)
        ends = np.flatnonzero(arr == 10)
        starts = np.concatenate(([0], ends[:-1] + 1))
        longest = int(np.argmax(ends - starts))
        if ends[longest] - starts[longest] > src.max_line_bytes:
            raise src._too_long(first + longest)
        nonblank = np.add.reduceat(~blank[arr], starts, dtype=np.int64)
        stop = nonblank == 0
        if stop_at_title:
            stop |= _LETTERS[arr[starts]]
        stops = np.flatnonzero(stop)
        k = int(stops[0]) if stops.size else len(starts)
        if stops.size and nonblank[k] > 0:
            # A line starting with a letter: a section title only if nothing follows its first cell.
            title = decode(data[starts[k]:ends[k] + 1])
            cells = [c.strip() for c in title.split(sep)]
            if any(cells[1:]):
                raise PuckappError(f"{path}: line {first + k}: non-numeric cell {cells[0][:40]!r} in the data rows")
        if n_rows + k > max_rows:
            raise PuckappError(f"{path}: more than {max_rows} frames; refusing to read a capture this long "
                               f"(raise max_frames if it is really wanted)")
        if (n_rows + k) * n_cols > max_values:
            raise PuckappError(f"{path}: more than {max_values:,} numbers; refusing to hold a capture this "
                               f"large (raise the file-size limit if it is really wanted)")
        if k:
            body_end = int(starts[k]) if k < len(starts) else len(arr)
            counts = np.add.reduceat((arr[:body_end] == sep_byte), starts[:k], dtype=np.int64) + 1
            short = np.flatnonzero(counts < n_cols)
            if short.size:
                i = int(short[0])
                raise PuckappError(f"{path}: line {first + i} has {int(counts[i])} columns, expected {n_cols}")
            wide = np.flatnonzero(counts > max_cells)
            if wide.size:
                i = int(wide[0])
                raise PuckappError(f"{path}: line {first + i} has {int(counts[i])} columns, expected {n_cols}")
            parts.append(_parse_rows(data[:body_end], sep, n_cols, int(counts.max()), path, lambda i, f=first: f + i))
            n_rows += k
        if stops.size:
            src.push_back(data[int(starts[k]):])
            break
    if not parts:
        return np.empty((0, n_cols), dtype=np.float64)
    return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=0)


def _parse_rows(data: bytes, sep: str, n_cols: int, max_cols: int, path: str,
                line_of: Callable[[int], int]) -> np.ndarray:
    """Rows of `data` (no blank lines, each with >= n_cols cells) as a (rows, n_cols) float array."""
    frame = pd.read_csv(
        _io.BytesIO(data),
        sep=sep,
        header=None,
        names=range(max_cols),
        quoting=csv.QUOTE_NONE,
        keep_default_na=False,
        na_values=[""],
        skip_blank_lines=False,
        engine="c",
        encoding="latin-1",
    )
    if all(pd.api.types.is_numeric_dtype(t) for t in frame.dtypes):  # the usual case: one conversion
        table = frame.to_numpy(dtype=np.float64, na_value=np.nan)
        if max_cols > n_cols and not np.isnan(table[:, n_cols:]).all():
            i, j = np.argwhere(~np.isnan(table[:, n_cols:]))[0]
            raise PuckappError(f"{path}: line {line_of(int(i))} has a value in column {n_cols + int(j) + 1}, "
                               f"beyond the {n_cols} columns the header declares")
        table = table[:, :n_cols]
        if np.isinf(table).any():
            i, j = np.argwhere(np.isinf(table))[0]
            raise PuckappError(f"{path}: line {line_of(int(i))}, column {int(j) + 1}: infinite value")
        return np.ascontiguousarray(table)
    out = np.empty((len(frame), n_cols), dtype=np.float64)
    for j in range(max_cols):
        col = frame[j]
        if pd.api.types.is_numeric_dtype(col.dtype):
            values = col.to_numpy(dtype=np.float64, na_value=np.nan)
        else:
            text = col.astype("string").str.strip()
            num = pd.to_numeric(text, errors="coerce")
            bad = num.isna() & text.notna() & (text != "") & (text.str.lower() != "nan")
            if bad.any():
                i = int(np.flatnonzero(bad.to_numpy(dtype=bool))[0])
                raise PuckappError(f"{path}: line {line_of(i)}, column {j + 1}: non-numeric cell "
                                   f"{str(text.iloc[i])[:40]!r}")
            values = num.to_numpy(dtype=np.float64, na_value=np.nan)
        if j >= n_cols:
            filled = np.flatnonzero(~np.isnan(values))
            if filled.size:
                i = int(filled[0])
                raise PuckappError(f"{path}: line {line_of(i)} has a value in column {j + 1}, beyond the "
                                   f"{n_cols} columns the header declares")
            continue
        inf = np.flatnonzero(np.isinf(values))
        if inf.size:
            i = int(inf[0])
            raise PuckappError(f"{path}: line {line_of(i)}, column {j + 1}: infinite value")
        out[:, j] = values
    return out


MAX_FRAME_NUMBER: Final[int] = 2**31 - 1


def read_text_capture(path, max_bytes: int, parse, max_frames: int):
    """Check the file, open it as a TextSource and parse(src, path, max_frames, max_values) it.

    max_values bounds the numbers a reader may keep (a quarter of the file-size limit, i.e. at most
    twice the limit in float64), so a file of empty cells cannot make the reader take gigabytes.
    """
    from puckapp.capture.types import check_input_file

    p, _ = check_input_file(path, max_bytes)
    with TextSource(p) as src:
        return parse(src, p, max_frames, max(max_bytes // 4, 1 << 16))


def cut_note(src: TextSource) -> tuple[str, ...]:
    """The note for a last line without a line ending (dropped from the data), or ()."""
    if src.unterminated is None or not src.unterminated[1].strip(b" \t\r\n"):
        return ()
    line = src.unterminated[0]
    return (f"line {line} has no line ending (the file looks cut short inside its last row); "
            f"that row was dropped",)


def check_frame_numbers(frames: np.ndarray, path: str, first_line: int) -> int:
    """Frame numbers must be whole, within +-2^31 and consecutive; returns the first."""
    bad = np.isnan(frames) | (frames != np.round(frames)) | (np.abs(frames) > MAX_FRAME_NUMBER)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        what = "missing" if np.isnan(frames[i]) else f"{frames[i]:g}, not a whole number within +-2^31"
        raise PuckappError(f"{path}: line {first_line + i}: frame number is {what}")
    jumps = np.flatnonzero(np.diff(frames) != 1)
    if jumps.size:
        i = int(jumps[0])
        raise PuckappError(f"{path}: line {first_line + i + 1}: frame numbers jump from {frames[i]:g} "
                           f"to {frames[i + 1]:g}")
    first = int(frames[0])
    if first + len(frames) > MAX_FRAME_NUMBER:
        raise PuckappError(f"{path}: frame numbers run past 2^31")
    return first
