"""Issue 22's mutators, written without looking at what mutators.py does to the bytes.

C3D: the parameter section is parsed into records and written back with every link and block count
consistent, so a mutation reaches the checks behind the structural ones: integer parameters stored
as floats holding NaN, inf or huge values, parameters dropped or duplicated, dimension products,
extreme int16 values, a declared block count larger than the records (ezc3d ignores it), frame
counts beyond the data (a cut file), the DEC processor flag.
Text: numbers spelled the ways Python's float() and int() accept and a capture format does not
(400 digits, '1_000', full-width and Arabic-Indic digits, hex floats), and extreme frame rates.
Marker sets: size, nesting, 400-digit and non-finite numbers, wrong types.
Options: the numeric options of `analyze` with hostile values.
"""

from __future__ import annotations

import json
import random
import struct
from dataclasses import dataclass, field

BLOCK = 512
INT_PARAMS = [("POINT", "USED"), ("POINT", "DATA_START"), ("POINT", "FRAMES"), ("ANALOG", "USED"),
              ("ROTATION", "USED"), ("TRIAL", "ACTUAL_START_FIELD"), ("TRIAL", "ACTUAL_END_FIELD")]
FLOAT_VALUES = [float("nan"), float("inf"), -float("inf"), 3.0e38, -3.0e38, -1.0, 0.5, 65536.0, 1e10, 2.0**31, 0.0]


@dataclass
class Rec:
    locked: bool
    gid: int
    name: bytes
    ptype: int = 0  # parameters only
    dims: list[int] = field(default_factory=list)
    data: bytes = b""
    desc: bytes = b""


@dataclass
class C3D:
    head: bytearray
    processor: int
    records: list[Rec]
    data: bytes
    extra_blocks: int = 0


def parse(raw: bytes) -> C3D | None:
    """The records of a well-formed C3D (None if it is not one this parser understands)."""
    try:
        head = bytearray(raw[:BLOCK])
        pstart = (head[0] - 1) * BLOCK
        proc = raw[pstart + 3]
        pos = pstart + 4
        recs: list[Rec] = []
        for _ in range(2000):
            n = struct.unpack("<b", raw[pos:pos + 1])[0]
            if n == 0:
                break
            gid = struct.unpack("<b", raw[pos + 1:pos + 2])[0]
            name_end = pos + 2 + abs(n)
            name = raw[pos + 2:name_end]
            off = struct.unpack("<H", raw[name_end:name_end + 2])[0]
            at = name_end + 2
            if gid < 0:
                d = raw[at]
                recs.append(Rec(n < 0, gid, name, desc=raw[at + 1:at + 1 + d]))
            else:
                ptype = struct.unpack("<b", raw[at:at + 1])[0]
                nd = raw[at + 1]
                dims = list(raw[at + 2:at + 2 + nd])
                size = {-1: 1, 1: 1, 2: 2, 4: 4}[ptype]
                count = 1
                for x in dims:
                    count *= x
                if not dims:
                    count = 0 if ptype == -1 else 1
                ds = at + 2 + nd
                de = ds + count * size
                d = raw[de]
                recs.append(Rec(n < 0, gid, name, ptype, dims, raw[ds:de], raw[de + 1:de + 1 + d]))
            if off == 0:
                break
            pos = name_end + off
        data_block = struct.unpack("<H", raw[16:18])[0]
        return C3D(head, proc, recs, raw[(data_block - 1) * BLOCK:])
    except (IndexError, KeyError, struct.error):
        return None


def build(c: C3D) -> bytes:
    """The file of parsed records: links, block count, header data block and POINT:DATA_START agree."""
    body = bytearray()
    for i, r in enumerate(c.records):
        n = len(r.name) * (-1 if r.locked else 1)
        rest = bytearray()
        if r.gid > 0:
            rest += struct.pack("<bB", r.ptype, len(r.dims)) + bytes(r.dims) + r.data
        rest += bytes([len(r.desc)]) + r.desc
        last = i == len(c.records) - 1
        off = 0 if last else len(rest) + 2
        body += struct.pack("<bb", n, r.gid) + r.name + struct.pack("<H", off) + rest
    section = bytearray(b"\x01\x50\x00" + bytes([c.processor])) + body
    n_blocks = -(-len(section) // BLOCK)
    section += bytes(n_blocks * BLOCK - len(section))
    data_block = c.head[0] + n_blocks
    section[2] = min(255, n_blocks + c.extra_blocks)
    head = bytearray(c.head)
    head[16:18] = struct.pack("<H", data_block)
    out = bytearray(head) + bytes((head[0] - 2) * BLOCK) + section
    return bytes(out) + c.data


def _group_id(c: C3D, name: bytes) -> int | None:
    for r in c.records:
        if r.gid < 0 and r.name.upper() == name:
            return -r.gid
    return None


def _param(c: C3D, group: str, name: str) -> Rec | None:
    gid = _group_id(c, group.encode())
    for r in c.records:
        if r.gid == gid and r.name.upper() == name.encode():
            return r
    return None


def _ensure_group(c: C3D, name: str) -> int:
    gid = _group_id(c, name.encode())
    if gid is None:
        gid = max([-r.gid for r in c.records if r.gid < 0] + [0]) + 1
        c.records.append(Rec(False, -gid, name.encode()))
    return gid


def m_int_as_float(r: random.Random, c: C3D) -> str:
    group, name = r.choice(INT_PARAMS)
    gid = _ensure_group(c, group)
    p = _param(c, group, name)
    if p is None:
        p = Rec(False, gid, name.encode())
        c.records.append(p)
    value = r.choice(FLOAT_VALUES)
    p.ptype, p.dims, p.data = 4, [], struct.pack("<f", value)
    return f"{group}:{name}=float {value!r}"


def m_int16_extreme(r: random.Random, c: C3D) -> str:
    ints = [p for p in c.records if p.gid > 0 and p.ptype == 2 and p.data]
    if not ints:
        return "none"
    p = r.choice(ints)
    v = r.choice([-32768, 32767, 0, -1, 1, 65535 - 65536])
    p.data = struct.pack("<h", v) + p.data[2:]
    return f"{p.name.decode(errors='replace')}=int16 {v}"


def m_float_extreme(r: random.Random, c: C3D) -> str:
    floats = [p for p in c.records if p.gid > 0 and p.ptype == 4 and p.data]
    if not floats:
        return "none"
    p = r.choice(floats)
    v = r.choice(FLOAT_VALUES)
    k = r.randrange(len(p.data) // 4)
    p.data = p.data[:4 * k] + struct.pack("<f", v) + p.data[4 * k + 4:]
    return f"{p.name.decode(errors='replace')}[{k}]={v!r}"


def m_drop(r: random.Random, c: C3D) -> str:
    if len(c.records) < 2:
        return "none"
    p = c.records.pop(r.randrange(len(c.records)))
    return f"drop {p.name.decode(errors='replace')}"


def m_duplicate(r: random.Random, c: C3D) -> str:
    p = r.choice(c.records)
    c.records.insert(r.randrange(len(c.records) + 1), Rec(p.locked, p.gid, p.name, p.ptype, list(p.dims), p.data, p.desc))
    return f"dup {p.name.decode(errors='replace')}"


def m_dims(r: random.Random, c: C3D) -> str:
    params = [p for p in c.records if p.gid > 0]
    if not params:
        return "none"
    p = r.choice(params)
    size = {-1: 1, 1: 1, 2: 2, 4: 4}[p.ptype]
    dims = r.choice([[], [0], [1], [255], [255, 255], [2, 0, 3], [1] * 7])
    count = 1
    for x in dims:
        count *= x
    if not dims:
        count = 0 if p.ptype == -1 else 1
    if count * size <= 70_000:  # consistent data of the new shape, or the record's own bytes
        p.data = (p.data * (count * size // max(1, len(p.data)) + 1))[:count * size]
    p.dims = dims
    return f"{p.name.decode(errors='replace')} dims {dims}"


def m_extra_blocks(r: random.Random, c: C3D) -> str:
    c.extra_blocks = r.choice([1, 3, 50, 200])  # the declared count runs into the data (read_NOTworking2)
    return f"+{c.extra_blocks} declared blocks"


def m_frames_beyond_data(r: random.Random, c: C3D) -> str:
    last = struct.unpack("<H", bytes(c.head[8:10]))[0]
    new = r.choice([last + 1, last * 2, 1149, 0xFFFF, max(0, last - 5)])
    c.head[8:10] = struct.pack("<H", new & 0xFFFF)
    p = _param(c, "POINT", "FRAMES")
    if p is not None and p.ptype == 2 and r.random() < 0.5:
        p.data = struct.pack("<H", new & 0xFFFF)
    return f"last frame {new}"


def m_processor(r: random.Random, c: C3D) -> str:
    c.processor = r.choice([85, 86, 84, 0, 255])
    return f"processor {c.processor}"


def m_rotation(r: random.Random, c: C3D) -> str:
    gid = _ensure_group(c, "ROTATION")
    for name, value in (("USED", r.choice([0, 1, 2])), ("RATIO", r.choice([1.0, float("nan"), 1e9]))):
        p = _param(c, "ROTATION", name) or Rec(False, gid, name.encode())
        if p not in c.records:
            c.records.append(p)
        p.ptype, p.dims = (2, []) if name == "USED" else (4, [])
        p.data = struct.pack("<h", value) if name == "USED" else struct.pack("<f", value)
    return "rotation group"


C3D_STRUCTURE = [m_int_as_float, m_int_as_float, m_int16_extreme, m_float_extreme, m_drop, m_duplicate, m_dims,
                 m_extra_blocks, m_frames_beyond_data, m_processor, m_rotation]


def c3d_structure(r: random.Random, data: bytes) -> bytes:
    """A C3D with 1-3 structure-aware mutations, rebuilt consistently (falls back to the bytes as given)."""
    c = parse(data)
    if c is None or not c.records:
        return data
    for _ in range(r.randint(1, 3)):
        r.choice(C3D_STRUCTURE)(r, c)
    try:
        return build(c)
    except (struct.error, ValueError, KeyError):
        return data


# ------------------------------------------------------------------------------------------ text

ODD_NUMBERS = ["1" + "0" * 400, "-" + "9" * 400, "1_000", "1__0", "１２３", "١٢٣", "0x1p10", "1e-400", "4.9e-324",
               "1.7976931348623157e308", "+inf", "infinity", "nAn", "1e", ".", "-", "1.2.3", "0" * 5000, "²"]


def text_numbers(r: random.Random, data: bytes, fmt: str) -> bytes:
    """Replace a few numbers of the text with spellings Python accepts and a capture format does not."""
    lines = data.split(b"\n")
    sep = b"\t" if fmt == "qtm-tsv" else b","
    for _ in range(r.randint(1, 6)):
        i = r.randrange(len(lines))
        cells = lines[i].split(sep)
        if not cells:
            continue
        j = r.randrange(len(cells))
        cells[j] = r.choice(ODD_NUMBERS).encode("utf-8")
        lines[i] = sep.join(cells)
    return b"\n".join(lines)


# ------------------------------------------------------------------------------------- marker sets

def marker_set(r: random.Random) -> tuple[str, bytes]:
    """A hostile marker-set file: (description, bytes)."""
    good = {"units": "mm", "markers": [{"name": "a", "position": [0, 0, 0]}, {"name": "b", "position": [30, 0, 0]},
                                       {"name": "c", "position": [30, 40, 0]}]}
    kind = r.choice(["deep", "big_int", "nan", "huge_float", "types", "size", "many", "tolerance", "names",
                     "not_json", "empty", "utf16", "good"])
    doc: object = json.loads(json.dumps(good))
    if kind == "deep":
        depth = r.choice([17, 1000, 100_000])
        return kind, ('{"markers": ' + "[" * depth + "]" * depth + "}").encode()
    if kind == "big_int":
        doc["markers"][r.randrange(3)]["position"][r.randrange(3)] = 10 ** r.choice([31, 400, 4000])
        text = json.dumps(doc) if r.random() < 0.5 else json.dumps(doc).replace("1000", "1" + "0" * 500)
        return kind, text.encode()
    if kind == "nan":
        return kind, json.dumps(good).replace("40", r.choice(["NaN", "Infinity", "-Infinity"])).encode()
    if kind == "huge_float":
        return kind, json.dumps(good).replace("40", r.choice(["1e308", "1e999", "-1e400", "1e5"])).encode()
    if kind == "types":
        doc["markers"][r.randrange(3)][r.choice(["position", "name"])] = r.choice([None, True, "x", {}, [[1]], 3])
    elif kind == "size":
        return kind, b'{"markers": [' + b" " * r.choice([2 << 20, 8 << 20]) + b"]}"
    elif kind == "many":
        doc["markers"] = [{"position": [i, i * 2, 0]} for i in range(r.choice([0, 1, 9, 10_000]))]
    elif kind == "tolerance":
        doc["tolerance_mm"] = r.choice([0, -1, 1e308, 10 ** 400, "3", None, float("nan")])
    elif kind == "names":
        doc["markers"][0]["name"] = r.choice(["\x1b[31m", "a" * 100_000, "\u202e", ""])
    elif kind == "not_json":
        return kind, bytes(r.randrange(256) for _ in range(r.randint(0, 200)))
    elif kind == "empty":
        return kind, b""
    elif kind == "utf16":
        return kind, json.dumps(good).encode("utf-16")
    return kind, json.dumps(doc, allow_nan=True).encode()


# ---------------------------------------------------------------------------------------- options

OPTION_VALUES = ["1e308", "-1e308", "1" + "0" * 400, "nan", "inf", "-inf", "0", "-0", "-1", "1e-320", "abc", "",
                 "0x10", "1_0", "１", "4.5", "10", "999999999999999999999"]
NUMERIC_OPTIONS = ["--max-speed-change", "--max-wobble", "--max-gap-frames", "--capture-volume", "--max-file-mb",
                   "--marker-tolerance", "--evaluate-at", "--temperature", "--rho"]


def options(r: random.Random) -> tuple[str, list[str]]:
    """Hostile values for 1-3 numeric options of analyze, or for --target-offset."""
    argv: list[str] = []
    names = []
    if r.random() < 0.3:
        parts = [r.choice(OPTION_VALUES + ["2", "6", "0.76"]) for _ in range(r.choice([2, 3, 3, 4]))]
        return "--target-offset " + ",".join(parts)[:40], ["--target-offset", ",".join(parts)]
    for _ in range(r.randint(1, 3)):
        opt = r.choice(NUMERIC_OPTIONS)
        val = r.choice(OPTION_VALUES)
        argv += [opt, val]
        names.append(f"{opt} {val[:20]}")
        if opt == "--temperature":
            argv += ["--humidity", "50", "--pressure", "101325"]
    return " ".join(names), argv
