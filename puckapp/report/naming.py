"""Report file names: the player's name in Unicode letters, their id and the sessions, <= 120 bytes.

`Анна Иванова`, player 7, session 3 of 2027-01-10 -> `Анна_Иванова_p7_s3_2027-01-10.pdf`; the staff
report adds `_staff`. The id part makes two players whose names normalise alike (or differ only in
case, on a case-insensitive disk) two files, and the session part does the same for sessions.
The PDF also carries its identity (`report_identity`) so that an existing file is replaced only
by the same report, never by another player's or session's.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

MAX_NAME_BYTES = 120
_KEEP = set("-_.")
_IDENTITY_RE = re.compile(rb"puckapp-report player=(\d+) scope=([A-Za-z0-9_.-]+) kind=(\w+)")


def safe_component(text: str) -> str:
    """NFC text with letters, marks and digits kept, every other run of characters as one '_'."""
    out = []
    for ch in unicodedata.normalize("NFC", text):
        cat = unicodedata.category(ch)
        out.append(ch if cat[0] in "LNM" or ch in _KEEP else "_")
    s = re.sub(r"_+", "_", "".join(out))
    s = re.sub(r"\.{2,}", ".", s)
    return s.strip("._-")


def _cut_bytes(text: str, budget: int) -> str:
    """The longest prefix of text whose UTF-8 form fits budget bytes, not ending in a lone mark."""
    raw = text.encode("utf-8")
    if len(raw) <= budget:
        return text
    cut = raw[:max(budget, 0)].decode("utf-8", errors="ignore")
    while cut and unicodedata.category(cut[-1])[0] == "M":   # keep a letter with its accents
        cut = cut[:-1]
    return cut.rstrip("._-")


def scope_label(session_id: int | None, dates: list[str]) -> str:
    """s<ID>_<date> for one session, <first>_to_<last> for a range, all_sessions otherwise."""
    if session_id is not None:
        return f"s{session_id}_{dates[0]}" if dates else f"s{session_id}"
    if not dates:
        return "all_sessions"
    ordered = sorted(dates)
    return ordered[0] if len(ordered) == 1 else f"{ordered[0]}_to_{ordered[-1]}"


def report_filename(player_name: str, player_id: int, scope: str, *, staff: bool = False) -> str:
    """The file name of a report, at most MAX_NAME_BYTES bytes of UTF-8; the name part is cut first."""
    tail = f"_p{player_id}_{safe_component(scope) or 'report'}" + ("_staff" if staff else "") + ".pdf"
    name = safe_component(player_name) or "player"
    name = _cut_bytes(name, MAX_NAME_BYTES - len(tail.encode("utf-8"))) or "player"
    return name + tail


def identity_text(player_id: int, scope: str, kind: str) -> str:
    """The identity written into the PDF's keywords (ASCII, so it is stored as plain bytes)."""
    return f"puckapp-report player={player_id} scope={safe_component(scope) or 'report'} kind={kind}"


def report_identity(path: Path) -> str | None:
    """The identity of an existing puckapp report, or None (not a puckapp report, or unreadable)."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(8 << 20)
    except OSError:
        return None
    found = _IDENTITY_RE.findall(raw)
    if not found:
        return None
    pid, scope, kind = found[-1]
    return f"puckapp-report player={pid.decode()} scope={scope.decode()} kind={kind.decode()}"
