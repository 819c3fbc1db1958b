"""Terminal-safe text: what a file name, label or stored name may contain must not drive the terminal.

A name holding an ANSI escape (ESC [ ... m), a carriage return or a bidirectional override would
recolour, overwrite or reorder what the CLI prints. printable() shows such characters as escapes
(\\x1b, \\r, \\u202e) so every line puckapp prints is exactly the text it means, and stays one line.
"""

from __future__ import annotations

import unicodedata

_BIDI = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069\u200e\u200f\u061c")


def is_unsafe(ch: str) -> bool:
    """A control character (C0, DEL, C1), a line/paragraph separator or a bidirectional control."""
    return unicodedata.category(ch) in ("Cc", "Zl", "Zp") or ch in _BIDI


def without_surrogates(text: str) -> str:
    """text with the bytes a non-UTF-8 file name or argument carried (surrogateescape) shown as \\xNN."""
    if not any("\ud800" <= ch <= "\udfff" for ch in text):
        return text
    return "".join(f"\\x{ord(ch) - 0xDC00:02x}" if "\udc80" <= ch <= "\udcff"
                   else (f"\\u{ord(ch):04x}" if "\ud800" <= ch <= "\udfff" else ch) for ch in text)


def printable(text: object) -> str:
    """str(text) with every unsafe character replaced by its Python escape (one line, no escapes run)."""
    s = without_surrogates(str(text))
    if not any(is_unsafe(ch) for ch in s):
        return s
    out = []
    for ch in s:
        if is_unsafe(ch):
            code = ord(ch)
            out.append({"\n": "\\n", "\r": "\\r", "\t": "\\t"}.get(ch) or
                       (f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"))
        else:
            out.append(ch)
    return "".join(out)


def first_unsafe(text: str) -> str | None:
    """The first unsafe character of text, or None."""
    return next((ch for ch in text if is_unsafe(ch)), None)
