"""A seeded mutator for capture files: good captures damaged the ways files from the wild are.

Each case is (name, bytes): a base capture (a synthetic shot written by puckapp's writers, the real
pyomeca trial, a C3D with analog channels) with one to three mutations from the classes the
hostile-input report found: byte flips, truncation, deleted or duplicated lines, NaN / Inf / 1e308
cells, huge column counts, CRLF, UTF-16 with a BOM, 0- and 1-frame captures, rates of 0, negative or
1e12, many markers, NUL bytes, very long lines, cut last rows, control characters in labels; for C3D
also header words, parameter dimensions and float fields set to hostile values. The same seed gives
the same cases.
"""

from __future__ import annotations

import random
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
HOSTILE_CELLS = ["nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e309", "1e6", "", "abc", "0", "-0",
                 "1e-320", "0x10", "1,5", "++1", "9" * 400, "\x1b[31m", "  ", "nan nan"]
HOSTILE_RATES = ["0", "-240", "1e12", "nan", "inf", "1e-9", "abc", "", "240.0.0", "1e308", "0.5", "-0"]
TARGET_OFFSET = "2.0,6.0,0.76"  # target centre minus reference marker in the base captures


@dataclass(frozen=True)
class Base:
    name: str
    fmt: str  # "vicon-csv" | "qtm-tsv" | "c3d"
    data: bytes


def build_bases(tmp: Path) -> dict[str, list[Base]]:
    """Good captures per format (synthesised shots, the pyomeca trial, a C3D with analogs)."""
    from puckapp.capture.io import write_capture
    from puckapp.capture.synth import shot_launch, synthesize_shot

    tmp.mkdir(parents=True, exist_ok=True)
    bases: dict[str, list[Base]] = {"vicon-csv": [], "qtm-tsv": [], "c3d": []}
    ext = {"vicon-csv": "csv", "qtm-tsv": "tsv", "c3d": "c3d"}
    for seed, launch in ((1, shot_launch(30.0, 7.0, 1.0, 20.0, 25.0)), (2, shot_launch(22.0, 12.0, -4.0, 8.0, -30.0))):
        sc = synthesize_shot(launch, seed=seed, reference_position=(-2.0, 1.5, 0.0), reference_label="REF",
                             flight_s=0.12)
        for fmt in bases:
            path = tmp / f"base{seed}.{ext[fmt]}"
            write_capture(sc.capture, path, fmt)
            bases[fmt].append(Base(f"synth{seed}", fmt, path.read_bytes()))
    pyo = FIXTURES / "pyomeca"
    if (pyo / "markers.csv").exists():
        bases["vicon-csv"].append(Base("pyomeca", "vicon-csv", (pyo / "markers.csv").read_bytes()))
    if (pyo / "markers_analogs.c3d").exists():
        bases["c3d"].append(Base("pyomeca", "c3d", (pyo / "markers_analogs.c3d").read_bytes()))
    bases["c3d"].append(Base("analogs", "c3d", _c3d_with_analogs(tmp / "analogs.c3d")))
    return bases


def _c3d_with_analogs(path: Path) -> bytes:
    import ezc3d

    rng = np.random.default_rng(5)
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [240.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = ("puck:m1", "puck:m2", "puck:m3", "REF")
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c3d["parameters"]["ANALOG"]["RATE"]["value"] = [960.0]
    c3d["parameters"]["ANALOG"]["LABELS"]["value"] = ("fx", "fy", "fz", "mz")
    frames = 120
    pts = np.ones((4, 4, frames))
    pts[:3] = rng.normal(0, 100, (3, 4, frames))
    c3d["data"]["points"] = pts
    c3d["data"]["analogs"] = rng.normal(0, 1, (1, 4, frames * 4))
    c3d.write(str(path))
    return path.read_bytes()


# ------------------------------------------------------------------------------------ text mutations

def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def _data_start(lines: list[bytes], fmt: str) -> int:
    """Index of the first data row (after the header rows)."""
    if fmt == "vicon-csv":
        for i, ln in enumerate(lines):
            if ln.startswith(b",,") and (b"mm" in ln or b",m," in ln or ln.endswith(b",m")):
                return i + 1
        return min(5, len(lines))
    for i, ln in enumerate(lines):
        if ln[:1].isdigit():
            return i
    return len(lines)


def t_byteflip(r: random.Random, data: bytes, fmt: str) -> bytes:
    b = bytearray(data)
    for _ in range(r.randint(1, 8)):
        b[r.randrange(len(b))] = r.randrange(256)
    return bytes(b)


def t_truncate(r: random.Random, data: bytes, fmt: str) -> bytes:
    return data[:r.randrange(1, len(data))]


def t_cut_last_number(r: random.Random, data: bytes, fmt: str) -> bytes:
    body = data.rstrip(b"\r\n")
    return body[:len(body) - r.randint(1, 4)]


def t_delete_lines(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    for _ in range(r.randint(1, 3)):
        if len(lines) > 1:
            del lines[r.randrange(len(lines))]
    return b"\n".join(lines)


def t_duplicate_line(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    i = r.randrange(len(lines))
    lines.insert(i, lines[i])
    return b"\n".join(lines)


def t_swap_lines(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    i, j = r.randrange(len(lines)), r.randrange(len(lines))
    lines[i], lines[j] = lines[j], lines[i]
    return b"\n".join(lines)


def t_hostile_cell(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    sep = b"," if fmt == "vicon-csv" else b"\t"
    start = _data_start(lines, fmt)
    for _ in range(r.randint(1, 3)):
        i = r.randrange(start, max(start + 1, len(lines) - 1)) if r.random() < 0.85 else r.randrange(len(lines))
        if i >= len(lines):
            continue
        cells = lines[i].split(sep)
        j = r.randrange(len(cells))
        cells[j] = r.choice(HOSTILE_CELLS).encode("utf-8")
        lines[i] = sep.join(cells)
    return b"\n".join(lines)


def t_huge_columns(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    sep = b"," if fmt == "vicon-csv" else b"\t"
    i = r.randrange(len(lines))
    n = r.choice([50, 5000, 100_000, 400_000])
    lines[i] = lines[i] + (sep + r.choice([b"0", b"", b"1.5", b"X"])) * n
    return b"\n".join(lines)


def t_long_line(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    i = r.randrange(len(lines))
    lines[i] = lines[i] + r.choice([b"7", b" ", b"a"]) * r.choice([70_000, 2_000_000, 5_000_000])
    return b"\n".join(lines)


def t_crlf(r: random.Random, data: bytes, fmt: str) -> bytes:
    return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n") if r.random() < 0.8 else data.replace(b"\n", b"\r")


def t_utf16(r: random.Random, data: bytes, fmt: str) -> bytes:
    text = data.decode("latin-1")
    kind = r.choice(["le-bom", "be-bom", "le-no-bom"])
    if kind == "le-bom":
        return b"\xff\xfe" + text.encode("utf-16-le")
    if kind == "be-bom":
        return b"\xfe\xff" + text.encode("utf-16-be")
    return text.encode("utf-16-le")


def t_bom_and_garbage(r: random.Random, data: bytes, fmt: str) -> bytes:
    return b"\xef\xbb\xbf" + data if r.random() < 0.5 else bytes(r.randrange(256) for _ in range(r.randint(1, 64))) + data


def t_frames(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    start = _data_start(lines, fmt)
    keep = r.choice([0, 1, 2, 3])
    return b"\n".join(lines[:start + keep]) + b"\n"


def t_rate(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    value = r.choice(HOSTILE_RATES).encode()
    for i, ln in enumerate(lines):
        if fmt == "vicon-csv" and ln.strip(b"\r").strip(b",") == b"Trajectories" and i + 1 < len(lines):
            cells = lines[i + 1].split(b",")
            cells[0] = value
            lines[i + 1] = b",".join(cells)
            break
        if fmt == "qtm-tsv" and ln.startswith(b"FREQUENCY"):
            lines[i] = b"FREQUENCY\t" + value
            break
    return b"\n".join(lines)


def t_header_count(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    key = r.choice([b"NO_OF_FRAMES", b"NO_OF_MARKERS", b"NO_OF_CAMERAS", b"DATA_INCLUDED", b"MARKER_NAMES"])
    value = r.choice([b"0", b"-1", b"99999999999", b"1e9", b"abc", b"", b"6D", b"\t\t\t"])
    for i, ln in enumerate(lines):
        if ln.startswith(key):
            lines[i] = key + b"\t" + value
            break
    else:
        lines.insert(0, key + b"\t" + value)
    return b"\n".join(lines)


def t_many_markers(r: random.Random, data: bytes, fmt: str) -> bytes:
    """Append extra markers (random static positions) to every row and header."""
    from puckapp.capture.io import read_capture, write_capture
    import tempfile

    ext = {"vicon-csv": ".csv", "qtm-tsv": ".tsv"}[fmt]
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / f"in{ext}"
        src.write_bytes(data)
        cap = read_capture(src, fmt)
        extra = r.choice([20, 500, 2000, 10_001])
        frames = min(cap.n_frames, max(4, 200_000 // extra))
        rng = np.random.default_rng(r.randrange(2**31))
        pos = rng.uniform(-3, 3, (1, extra, 3)) + rng.normal(0, 1e-4, (frames, extra, 3))
        xyz = np.concatenate([cap.xyz[:frames], pos], axis=1)
        from puckapp.capture.types import Capture

        big = Capture("", cap.format, cap.rate_hz, cap.first_frame, cap.labels + tuple(f"x{i}" for i in range(extra)), xyz)
        out = Path(tmp) / f"out{ext}"
        write_capture(big, out, fmt)
        return out.read_bytes()


def t_nul(r: random.Random, data: bytes, fmt: str) -> bytes:
    if r.random() < 0.5:
        at = r.randrange(len(data))
        return data[:at] + b"\0" * r.randint(1, 8) + data[at:]
    return data + b"\0" * r.choice([1000, 10_000_000])


def t_label_control(r: random.Random, data: bytes, fmt: str) -> bytes:
    evil = r.choice([b"\x1b[31mred", b"a\rb", b"[bold]x[/]", b"\x07bell", "\u202eevil".encode(), b"\x00z"])
    for name in (b"puck:m1", b"REF", b"puck:m2"):
        if name in data:
            return data.replace(name, evil, 1)
    return data


def t_separator_swap(r: random.Random, data: bytes, fmt: str) -> bytes:
    return data.replace(b",", b"\t") if fmt == "vicon-csv" else data.replace(b"\t", b",")


def t_blank_in_data(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    start = _data_start(lines, fmt)
    i = r.randrange(start, max(start + 1, len(lines)))
    lines.insert(i, r.choice([b"", b",,,", b"\t\t", b" "]))
    return b"\n".join(lines)


def t_frame_numbers(r: random.Random, data: bytes, fmt: str) -> bytes:
    lines = _lines(data)
    sep = b"," if fmt == "vicon-csv" else b"\t"
    start = _data_start(lines, fmt)
    if start >= len(lines) - 1:
        return data
    i = r.randrange(start, len(lines) - 1)
    cells = lines[i].split(sep)
    cells[0] = r.choice([b"1e300", b"-5", b"2.5", b"99999999999", b"", b"0"])
    lines[i] = sep.join(cells)
    return b"\n".join(lines)


TEXT_MUTATIONS: list[Callable] = [
    t_byteflip, t_truncate, t_cut_last_number, t_delete_lines, t_duplicate_line, t_swap_lines, t_hostile_cell,
    t_huge_columns, t_long_line, t_crlf, t_utf16, t_bom_and_garbage, t_frames, t_rate, t_many_markers, t_nul,
    t_label_control, t_separator_swap, t_blank_in_data, t_frame_numbers,
]
QTM_ONLY = [t_header_count]


# -------------------------------------------------------------------------------------- C3D mutations

def _param_start(b: bytes | bytearray) -> int:
    return max(1, b[0] - 1) * 512 if len(b) else 512


def c_byteflip(r: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    region = r.choice(["any", "header", "params", "params"])
    lo, hi = {"any": (0, len(b)), "header": (0, 512),
              "params": (_param_start(b), min(len(b), _param_start(b) + 512 * max(1, b[_param_start(b) + 2] if len(b) > _param_start(b) + 2 else 1)))}[region]
    for _ in range(r.randint(1, 6)):
        if hi > lo:
            b[r.randrange(lo, hi)] = r.randrange(256)
    return bytes(b)


def c_truncate(r: random.Random, data: bytes) -> bytes:
    cut = r.choice([r.randrange(1, len(data)), r.randrange(1, 6) * 512, r.randrange(1, 6) * 512 + 289, 801])
    return data[:max(1, min(cut, len(data) - 1))]


def c_header_word(r: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    word = r.choice([1, 2, 3, 4, 5, 6, 9, 10, 151])
    value = r.choice([0, 1, 2, 0xFFFF, 0x7FFF, 0x8000, r.randrange(65536)])
    off = 2 * (word - 1)
    if word == 1:
        b[0] = value & 0xFF
    else:
        b[off:off + 2] = struct.pack("<H", value)
    return bytes(b)


def c_header_float(r: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    off = r.choice([12, 20])  # scale, rate
    value = r.choice([float("nan"), float("inf"), -float("inf"), 0.0, -1.0, 1e30, 1e-30, 1e12, -240.0])
    b[off:off + 4] = struct.pack("<f", value)
    return bytes(b)


def _records(b: bytes | bytearray) -> list[tuple[int, int, int]]:
    """(record start, name end, n dims byte offset or -1) of each parameter record."""
    out = []
    pos = _param_start(b) + 4
    for _ in range(500):
        if pos + 4 > len(b):
            break
        n = struct.unpack("<b", bytes(b[pos:pos + 1]))[0]
        if n == 0:
            break
        gid = struct.unpack("<b", bytes(b[pos + 1:pos + 2]))[0]
        name_end = pos + 2 + abs(n)
        if name_end + 2 > len(b):
            break
        off = struct.unpack("<H", bytes(b[name_end:name_end + 2]))[0]
        out.append((pos, name_end, name_end + 3 if gid > 0 else -1))
        if off == 0:
            break
        pos = name_end + off
    return out


def c_param_field(r: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    recs = _records(b)
    if not recs:
        return c_byteflip(r, data)
    start, name_end, dims_at = r.choice(recs)
    what = r.choice(["dims", "type", "offset", "ndims", "value"])
    if what == "offset":
        b[name_end:name_end + 2] = struct.pack("<H", r.choice([0, 1, 2, 0xFFFF, r.randrange(65536)]))
    elif dims_at < 0 or dims_at + 1 >= len(b):
        b[start] = r.randrange(256)
    elif what == "type":
        b[dims_at - 1] = r.choice([0, 3, 5, 0x80, 0xFF, 1, 2, 4])
    elif what == "ndims":
        b[dims_at] = r.choice([0, 1, 7, 8, 200])
    elif what == "dims":
        nd = b[dims_at]
        for k in range(max(1, min(nd, 7))):
            if dims_at + 1 + k < len(b):
                b[dims_at + 1 + k] = r.choice([0, 1, 16, 255, r.randrange(256)])
    else:
        nd = b[dims_at]
        at = dims_at + 1 + nd
        for k in range(r.randint(1, 4)):
            if at + k < len(b):
                b[at + k] = r.randrange(256)
    return bytes(b)


def c_data_values(r: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    start = (struct.unpack("<H", bytes(b[16:18]))[0] - 1) * 512
    if start <= 0 or start >= len(b) - 4:
        return c_byteflip(r, data)
    for _ in range(r.randint(1, 20)):
        at = start + 4 * r.randrange((len(b) - start) // 4)
        b[at:at + 4] = struct.pack("<f", r.choice([float("nan"), float("inf"), -float("inf"), 3e38, -3e38, 1e6, 0.0]))
    return bytes(b)


def c_append_insert(r: random.Random, data: bytes) -> bytes:
    junk = bytes(r.randrange(256) for _ in range(r.randint(1, 700)))
    if r.random() < 0.5:
        return data + junk
    at = r.randrange(len(data))
    return data[:at] + junk + data[at:]


def c_many_or_few(r: random.Random, data: bytes) -> bytes:
    import tempfile

    import ezc3d

    rng = np.random.default_rng(r.randrange(2**31))
    n_points = r.choice([1, 3, 300, 3000, 10_001])
    frames = r.choice([1, 2, max(2, 30_000 // n_points)])
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [r.choice([240.0, 100.0, 1e5])]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(f"m{i}" for i in range(n_points))
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    pts = np.ones((4, n_points, frames))
    pts[:3] = rng.normal(0, 500, (3, n_points, frames))
    c3d["data"]["points"] = pts
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.c3d"
        c3d.write(str(path))
        return path.read_bytes()


C3D_MUTATIONS: list[Callable] = [c_byteflip, c_byteflip, c_truncate, c_header_word, c_header_float, c_param_field,
                                 c_param_field, c_data_values, c_append_insert, c_many_or_few]


def make_case(r: random.Random, bases: dict[str, list[Base]], fmt: str) -> tuple[str, bytes]:
    """One damaged capture of the format: (description, bytes)."""
    base = r.choice(bases[fmt])
    data = base.data
    names = []
    for _ in range(1 if r.random() < 0.6 else r.randint(2, 3)):
        if fmt == "c3d":
            fn = r.choice(C3D_MUTATIONS)
            data = fn(r, data) if len(data) > 1 else data
        else:
            fn = r.choice(TEXT_MUTATIONS + (QTM_ONLY if fmt == "qtm-tsv" else []))
            try:
                data = fn(r, data, fmt) if data else data
            except Exception:  # a mutation needing a readable base (many markers) on damaged data: skip it
                continue
        names.append(fn.__name__)
        if not data:
            data = b"\n"
    return f"{base.name}:{'+'.join(names)}", data
