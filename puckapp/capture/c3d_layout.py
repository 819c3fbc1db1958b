"""A C3D file's header and parameter section, read and checked in Python before ezc3d sees the file.

ezc3d trusts the file: a parameter record pointing past the end of the file, a dimension product of
gigabytes, a backwards frame range or analog counts that disagree can make it loop, allocate without
bound or crash. This module walks the same structures with every offset and size checked against the
file (C3D.org's format: a 512-byte header, a parameter section of 512-byte blocks, the data section),
so most damaged files fail here, fast, with a precise message; what ezc3d then reads is bounded.

Layout reminders (16-bit words, 1-based as in the C3D manual):
header word 1 = parameter block (byte 1) and key 0x50 (byte 2); 2 = points; 3 = analog samples per
frame, all channels; 4-5 = first and last frame; 7-8 = scale (float, < 0 for float data); 9 = data
block; 10 = analog samples per frame and channel; 11-12 = frame rate; 151 = number of events.
Parameter section: 4 bytes (-, key, number of blocks, processor 84 Intel / 85 DEC / 86 MIPS), then
records: int8 name length (< 0 locked, 0 ends), int8 group id (< 0 a group, > 0 a parameter of that
group), name, uint16 offset to the next record (0: the last), then for a parameter: int8 type
(-1 char, 1 byte, 2 int16, 4 float), uint8 number of dimensions (0-7), the dimensions, the data,
and for both: uint8 description length and the description.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

from puckapp.errors import PuckappError

BLOCK = 512
C3D_KEY = 0x50
MAX_RECORDS = 10_000
MAX_EVENTS = 18
_TYPES = {-1: 1, 1: 1, 2: 2, 4: 4}


@dataclass(frozen=True)
class Param:
    """One parameter: its type (-1, 1, 2, 4), dimensions and raw data bytes."""

    type: int
    dims: tuple[int, ...]
    data: bytes
    processor: int

    def ints(self) -> list[int]:
        if self.type == 1:
            return list(struct.unpack(f"<{len(self.data)}b", self.data))
        if self.type == 2:
            return list(struct.unpack(f"<{len(self.data) // 2}h", self.data))
        if self.type == 4:
            return [int(v) for v in self.floats() if math.isfinite(v)]
        return []

    def floats(self) -> list[float]:
        if self.type == 4:
            return [_float(self.data[i:i + 4], self.processor) for i in range(0, len(self.data), 4)]
        return [float(v) for v in self.ints()]

    def strings(self) -> list[str]:
        """A char parameter as strings: dims[0] is the string length, the rest the array shape."""
        if self.type != -1:
            return []
        if len(self.dims) <= 1:
            return [self.data.decode("latin-1").strip()] if self.data.strip(b" \0") else []
        width = self.dims[0]
        return [self.data[i:i + width].decode("latin-1").rstrip(" \0").strip()
                for i in range(0, len(self.data), width)] if width else []


@dataclass(frozen=True)
class C3DLayout:
    """What puckapp needs from a C3D file's header and parameters, all checked against the file size."""

    processor: int
    points: int
    analog_channels: int
    analog_per_frame: int
    first_frame: int  # as ezc3d numbers it (0-based)
    frames: int
    float_data: bool
    data_start: int  # byte offset
    rate_hz: float
    params: dict[str, dict[str, Param]] = field(default_factory=dict, repr=False)
    declared_frames: int = 0  # what the header/POINT:FRAMES declare; more than frames when the file is cut

    def param(self, group: str, name: str) -> Param | None:
        return self.params.get(group, {}).get(name)


def _float(b: bytes, processor: int) -> float:
    if processor == 85:  # DEC: words swapped, exponent bias 2 higher
        return struct.unpack("<f", b[2:4] + b[0:2])[0] / 4.0
    return struct.unpack("<f", b)[0]


def read_layout(path: str, size: int, *, max_frames: int) -> C3DLayout:
    """Header and parameter section of a C3D file, checked; PuckappError naming the first problem."""
    try:
        with open(path, "rb") as f:
            head = f.read(BLOCK)
            if len(head) < BLOCK or head[1] != C3D_KEY:
                raise PuckappError(f"{path}: not a C3D file (no C3D header: byte 2 is not 0x50)")
            pblock = head[0]
            if pblock < 2:
                raise PuckappError(f"{path}: C3D header points to parameter block {pblock}; the parameters "
                                   f"must start after the header")
            pstart = (pblock - 1) * BLOCK
            if pstart + 4 > size:
                raise PuckappError(f"{path}: truncated C3D file: the parameter section starts at byte "
                                   f"{pstart}, past the end of the {size}-byte file")
            f.seek(pstart)
            phead = f.read(4)
            n_blocks, processor = phead[2], phead[3]
            if processor == 86:
                raise PuckappError(f"{path}: big-endian (MIPS/SGI) C3D files are not supported")
            if processor not in (84, 85):
                raise PuckappError(f"{path}: C3D parameter section has processor type {processor} "
                                   f"(expected 84 Intel or 85 DEC)")
            if n_blocks == 0:
                raise PuckappError(f"{path}: C3D parameter section declares 0 blocks")
            section_end = pstart + n_blocks * BLOCK
            if section_end > size:
                raise PuckappError(f"{path}: truncated C3D file: the {n_blocks}-block parameter section "
                                   f"ends at byte {section_end}, the file has {size} bytes")
            f.seek(pstart)
            section = f.read(n_blocks * BLOCK)
    except OSError as exc:
        raise PuckappError(f"{path}: cannot read ({exc.strerror or exc})") from None
    params, records_end = _records(section, pstart, processor, path)
    return _layout(head, params, processor, path, size, pstart + records_end, max_frames)


def _records(section: bytes, base: int, processor: int, path: str) -> tuple[dict[str, dict[str, Param]], int]:
    """Walk the parameter records as ezc3d does (each record must end where the previous one points).

    Returns the parameters by group and the offset in the section where the last record ends (ezc3d
    reads the data from the header's data block even when the declared block count overlaps it).
    """
    end = len(section)
    groups: dict[int, str] = {}
    raw: list[tuple[int, str, Param]] = []
    pos = 4
    records_end = pos
    for _ in range(MAX_RECORDS):
        if pos + 2 > end:
            raise PuckappError(f"{path}: C3D parameter record at byte {base + pos} runs past the parameter "
                               f"section")
        n_name = struct.unpack("<b", section[pos:pos + 1])[0]
        if n_name == 0:
            break
        gid = struct.unpack("<b", section[pos + 1:pos + 2])[0]
        if gid == 0:
            raise PuckappError(f"{path}: C3D parameter record at byte {base + pos} has group id 0")
        name_end = pos + 2 + abs(n_name)
        if name_end + 2 > end:
            raise PuckappError(f"{path}: C3D parameter record at byte {base + pos} runs past the parameter section")
        raw_name = section[pos + 2:name_end]
        name = raw_name.decode("latin-1").strip().upper()
        if not all(0x20 <= c < 0x7F for c in raw_name) or not name:
            raise PuckappError(f"{path}: C3D parameter record at byte {base + pos} has the name {name[:40]!r}, not "
                               f"printable ASCII")
        offset = struct.unpack("<H", section[name_end:name_end + 2])[0]
        at = name_end + 2
        if gid < 0:
            if at + 1 > end:
                raise PuckappError(f"{path}: C3D group {name!r} runs past the parameter section")
            record_end = at + 1 + section[at]
            groups.setdefault(-gid, name)
        else:
            if at + 2 > end:
                raise PuckappError(f"{path}: C3D parameter {name!r} runs past the parameter section")
            ptype = struct.unpack("<b", section[at:at + 1])[0]
            if ptype not in _TYPES:
                raise PuckappError(f"{path}: C3D parameter {name!r} has data type {ptype} (expected -1, 1, 2 or 4)")
            n_dims = section[at + 1]
            if n_dims > 7:
                raise PuckappError(f"{path}: C3D parameter {name!r} has {n_dims} dimensions (at most 7)")
            if at + 2 + n_dims > end:
                raise PuckappError(f"{path}: C3D parameter {name!r} runs past the parameter section")
            dims = tuple(section[at + 2:at + 2 + n_dims])
            count = math.prod(dims) if dims else (0 if ptype == -1 else 1)
            data_start = at + 2 + n_dims
            data_end = data_start + count * _TYPES[ptype]
            if data_end + 1 > end:
                raise PuckappError(f"{path}: C3D parameter {name!r} declares {count * _TYPES[ptype]} bytes of "
                                   f"data (dimensions {'x'.join(map(str, dims)) or 'scalar'}), more than the "
                                   f"parameter section holds")
            record_end = data_end + 1 + section[data_end]
            raw.append((gid, name, Param(ptype, dims, section[data_start:data_end], processor)))
        if record_end > end:
            raise PuckappError(f"{path}: C3D parameter record {name!r} runs past the parameter section")
        records_end = max(records_end, record_end)
        if offset == 0:
            break
        nxt = name_end + offset
        if nxt != record_end:
            raise PuckappError(f"{path}: C3D parameter record {name!r} at byte {base + pos}: its link to the next "
                               f"record (byte {base + nxt}) does not follow the record (byte {base + record_end})")
        pos = nxt
    else:
        raise PuckappError(f"{path}: more than {MAX_RECORDS} C3D parameter records")
    out: dict[str, dict[str, Param]] = {}
    for gid, name, param in raw:
        out.setdefault(groups.get(gid, f"#{gid}"), {}).setdefault(name, param)
    return out, records_end


def _first(param: Param | None) -> float | None:
    if param is None:
        return None
    values = param.floats()
    return values[0] if values else None


def _whole(param: Param | None, label: str, path: str, lo: int = -(2 ** 31), hi: int = 2 ** 31) -> int | None:
    """A parameter's first value as an integer, refused unless it is finite, whole and within [lo, hi]."""
    value = _first(param)
    if value is None:
        return None
    if not math.isfinite(value) or value != int(value) or not lo <= value <= hi:
        raise PuckappError(f"{path}: C3D {label} is {value!r}, not a whole number in {lo}..{hi}")
    return int(value)


def _layout(head: bytes, params: dict[str, dict[str, Param]], processor: int, path: str, size: int,
            records_end: int, max_frames: int) -> C3DLayout:
    def word(n: int) -> int:  # 1-based 16-bit word of the header
        return struct.unpack("<H", head[2 * (n - 1):2 * n])[0]

    def param(group: str, name: str) -> Param | None:
        return params.get(group, {}).get(name)

    n_points, analog_total, first, last = word(2), word(3), word(4), word(5)
    data_block, analog_per_frame = word(9), word(10)
    scale = _float(head[12:16], processor)
    header_rate = _float(head[20:24], processor)
    n_events = word(151)
    if not math.isfinite(scale):
        raise PuckappError(f"{path}: C3D header scale factor is {scale!r}, not a number")
    if not math.isfinite(header_rate):
        raise PuckappError(f"{path}: C3D header frame rate is {header_rate!r}, not a number")
    if n_events > MAX_EVENTS:
        raise PuckappError(f"{path}: C3D header declares {n_events} events (at most {MAX_EVENTS})")

    used = _whole(param("POINT", "USED"), "POINT:USED", path)
    if used is not None and used & 0xFFFF != n_points:
        raise PuckappError(f"{path}: C3D POINT:USED says {used} points, the header {n_points}")

    # Analogs: word 3 counts all samples of one frame, word 10 those of one channel.
    channels = 0
    if analog_total:
        if not analog_per_frame:
            raise PuckappError(f"{path}: C3D header declares {analog_total} analog samples a frame but 0 "
                               f"samples per channel")
        if analog_total % analog_per_frame:
            raise PuckappError(f"{path}: C3D header's {analog_total} analog samples a frame are not a multiple "
                               f"of its {analog_per_frame} samples per channel")
        channels = analog_total // analog_per_frame
    analog_used = _whole(param("ANALOG", "USED"), "ANALOG:USED", path)
    if analog_used is not None and analog_used & 0xFFFF != channels:
        raise PuckappError(f"{path}: C3D ANALOG:USED says {analog_used} channels, the header {channels}")
    if channels:
        # ezc3d scales every channel with ANALOG:SCALE[i] and OFFSET[i]: missing or short arrays crash it.
        for name in ("SCALE", "OFFSET"):
            p = param("ANALOG", name)
            n_values = len(p.floats()) if p is not None else 0
            if n_values < channels:
                raise PuckappError(f"{path}: C3D ANALOG:{name} has {n_values} values for {channels} analog channels")
    rotation_used = _whole(param("ROTATION", "USED"), "ROTATION:USED", path)
    if rotation_used:
        raise PuckappError(f"{path}: C3D rotation data (ROTATION:USED {rotation_used}) is not supported")

    # Frames: header words 4-5 (1-based; ezc3d also accepts 0), POINT:FRAMES or TRIAL past 65535.
    f0 = first - 1 if first else 0
    l0 = last - 1 if last else 0
    if l0 < f0:
        raise PuckappError(f"{path}: C3D header frame range runs backwards (first {first}, last {last})")
    frames = l0 - f0 + 1 if (n_points or channels) else 0
    frames_param = param("POINT", "FRAMES")
    point_frames = _whole(frames_param, "POINT:FRAMES", path)
    if point_frames:  # ezc3d: the parameter, when non-zero, overrides the header's frame range
        if frames_param is not None and frames_param.type in (1, 2):
            point_frames &= 0xFFFF
        if point_frames < 0:
            raise PuckappError(f"{path}: C3D POINT:FRAMES is {point_frames}, a negative frame count")
        frames = point_frames
    if last == 0xFFFF:
        long_count = _long_frames(params)
        if long_count is not None and long_count > frames:
            frames = long_count
    if frames > max_frames:
        raise PuckappError(f"{path}: {frames} frames, more than {max_frames}; refusing to read a capture this "
                           f"long (raise max_frames if it is really wanted)")

    rate_param = _first(param("POINT", "RATE"))
    rate = rate_param if rate_param is not None else header_rate
    if not (math.isfinite(rate) and rate > 0):
        raise PuckappError(f"{path}: capture rate must be positive, got {rate!r} (POINT:RATE)")
    ratio = _first(param("ROTATION", "RATIO"))  # ezc3d sizes its rotation frames by it even when USED is 0
    if ratio is not None and not (math.isfinite(ratio) and 0 <= ratio <= 1000):
        raise PuckappError(f"{path}: C3D ROTATION:RATIO is {ratio:g}, not a sample ratio (0-1000)")
    rotation_rate = _first(param("ROTATION", "RATE"))
    if rotation_rate is not None and not (math.isfinite(rotation_rate) and 0 <= rotation_rate <= 1000 * max(rate, 1.0)):
        raise PuckappError(f"{path}: C3D ROTATION:RATE is {rotation_rate:g} Hz, not a rate for a {rate:g} Hz capture")
    analog_rate = _first(param("ANALOG", "RATE"))
    if analog_rate is not None and not (math.isfinite(analog_rate) and 0 <= analog_rate <= 0xFFFF * rate):
        raise PuckappError(f"{path}: C3D ANALOG:RATE is {analog_rate:g} Hz, not a rate for a {rate:g} Hz capture")
    if channels:
        if analog_rate is not None and not (math.isfinite(analog_rate)
                                            and abs(analog_rate - rate * analog_per_frame) <= 1e-3 * analog_rate + 1e-6):
            raise PuckappError(f"{path}: C3D ANALOG:RATE {analog_rate:g} Hz is not {analog_per_frame} samples a "
                               f"frame at the {rate:g} Hz point rate")

    if data_block < 2:
        raise PuckappError(f"{path}: C3D header points to data block {data_block}, inside the header")
    data_start = (data_block - 1) * BLOCK
    if data_start < records_end:
        raise PuckappError(f"{path}: C3D data block {data_block} (byte {data_start}) lies inside the parameter "
                           f"records (which run to byte {records_end})")
    # ezc3d reads the data from the header's block; POINT:DATA_START is only checked to be a number.
    _whole(param("POINT", "DATA_START"), "POINT:DATA_START", path)
    value_bytes = 4 if scale < 0 else 2
    per_frame = (4 * n_points + analog_total) * value_bytes
    need = frames * per_frame
    have = max(0, size - data_start)
    declared = frames
    if need > have:
        # ezc3d stops at the end of the file and keeps the whole frames it read: so does puckapp.
        frames = have // per_frame if per_frame else 0
        if frames == 0:
            raise PuckappError(f"{path}: truncated C3D file: header declares {declared} frames ({need} bytes of "
                               f"data from byte {data_start}), the file holds none")
    return C3DLayout(processor, n_points, channels, analog_per_frame, f0, frames, scale < 0, data_start,
                     float(rate), params, declared_frames=declared)


def _long_frames(params: dict[str, dict[str, Param]]) -> int | None:
    """The frame count past 65535: TRIAL:ACTUAL_START/END_FIELD (two words each) or POINT:FRAMES."""
    trial = params.get("TRIAL", {})
    start, end = trial.get("ACTUAL_START_FIELD"), trial.get("ACTUAL_END_FIELD")
    if start is not None and end is not None:
        a, b = [v & 0xFFFF for v in start.ints()], [v & 0xFFFF for v in end.ints()]
        if len(a) >= 2 and len(b) >= 2:
            first, last = a[0] + (a[1] << 16), b[0] + (b[1] << 16)
            if last >= first:
                return last - first + 1
    frames = params.get("POINT", {}).get("FRAMES")
    if frames is not None and frames.type == 4:
        value = _first(frames)
        if value is not None and math.isfinite(value) and 0 < value < 2 ** 31:
            return int(value)
    return None
