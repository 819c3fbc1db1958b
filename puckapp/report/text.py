"""Text for the PDF: the embedded font, CJK fallback runs, and the way numbers and dates are shown.

The report embeds DejaVu Sans (shipped as package data with its licence, puckapp/report/fonts/), so
Latin-extended, Greek and Cyrillic names print and the PDF text layer carries the real characters.
DejaVu has no CJK glyphs: those runs switch to WenQuanYi Micro Hei (a TrueType-outline CJK font,
Apache-2.0, shipped beside DejaVu), embedded as a subset like DejaVu, so a reader without Asian
fonts draws Chinese, Japanese and Korean names too.
"""

from __future__ import annotations

import math
import unicodedata
from collections.abc import Iterable
from datetime import date
from decimal import ROUND_HALF_UP, Decimal, InvalidOperation
from functools import lru_cache
from importlib import resources
from xml.sax.saxutils import escape

from reportlab import rl_config
from reportlab.graphics.shapes import STATE_DEFAULTS
from reportlab.pdfbase import pdfmetrics
from reportlab.pdfbase.ttfonts import TTFont

FONT = "DejaVuSans"
FONT_BOLD = "DejaVuSans-Bold"
CJK_FONT = "WenQuanYiMicroHei"     # the embedded fallback for every CJK script (no bold face)
CJK_FONT_FILE = "wqy-microhei.ttc"
CJK_FONTS = {"zh": CJK_FONT, "ja": CJK_FONT, "ko": CJK_FONT}
DASH = "\u2013"
ELLIPSIS = "\u2026"
MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")


_FALLBACK: set[int] = set()     # the code points of the CJK fallback font


@lru_cache(maxsize=1)
def register_fonts() -> frozenset[int]:
    """Register the embedded TrueType fonts (DejaVu, and the CJK fallback) once; returns DejaVu's
    code points."""
    folder = resources.files("puckapp.report") / "fonts"
    with resources.as_file(folder / "DejaVuSans.ttf") as regular, \
            resources.as_file(folder / "DejaVuSans-Bold.ttf") as bold:
        face = TTFont(FONT, str(regular))
        pdfmetrics.registerFont(face)
        pdfmetrics.registerFont(TTFont(FONT_BOLD, str(bold)))
    pdfmetrics.registerFontFamily(FONT, normal=FONT, bold=FONT_BOLD, italic=FONT, boldItalic=FONT_BOLD)
    with resources.as_file(folder / CJK_FONT_FILE) as cjk:
        fallback = TTFont(CJK_FONT, str(cjk), subfontIndex=0)
        pdfmetrics.registerFont(fallback)
    _FALLBACK.update(fallback.face.charToGlyph)
    # Drawings start from ReportLab's default state (Helvetica): start them in the embedded font.
    STATE_DEFAULTS["fontName"] = FONT
    # Binary (Flate only) streams: ASCII85 on top makes files larger and costs a quarter of the
    # time of a 500-shot report in ReportLab's pure-Python encoder.
    rl_config.useA85 = 0
    return frozenset(face.face.charToGlyph)


def _is_cjk(ch: str) -> bool:
    cp = ord(ch)
    return (0x1100 <= cp <= 0x11FF or 0x2E80 <= cp <= 0x9FFF or 0xA960 <= cp <= 0xA97F
            or 0xAC00 <= cp <= 0xD7FF or 0xF900 <= cp <= 0xFAFF or 0xFE30 <= cp <= 0xFE4F
            or 0xFF00 <= cp <= 0xFFEF or 0x20000 <= cp <= 0x3FFFF)


def _cjk_font(text: str) -> str:
    """The font for the CJK runs of text: one embedded face covers Hanzi, kana and Hangul."""
    return CJK_FONT


def clean(text: object) -> str:
    """Text as printed: NFC, control and format characters dropped, whitespace runs as one space."""
    out = []
    for c in unicodedata.normalize("NFC", str(text)):
        cat = unicodedata.category(c)
        if c in "\t\n\r\x0b\x0c" or cat in ("Zl", "Zp"):
            out.append(" ")
        elif cat not in ("Cc", "Cf", "Cs", "Co", "Cn"):
            out.append(c)
    return " ".join("".join(out).split())


def runs(text: str, font: str = FONT) -> list[tuple[str, str]]:
    """Split text into (font name, run) pieces: CJK characters DejaVu lacks go to the CJK font."""
    have = register_fonts()
    cjk = _cjk_font(text)
    out: list[tuple[str, str]] = []
    for ch in text:
        cp = ord(ch)
        name = cjk if (cp not in have and (cp in _FALLBACK or _is_cjk(ch))) else font
        if out and out[-1][0] == name:
            out[-1] = (name, out[-1][1] + ch)
        else:
            out.append((name, ch))
    return out


def markup(text: object, bold: bool = False) -> str:
    """Paragraph markup of plain text: escaped, with <font> switches for CJK runs."""
    parts = []
    for name, run in runs(clean(text), FONT_BOLD if bold else FONT):
        body = escape(run)
        parts.append(body if name in (FONT, FONT_BOLD) else f'<font name="{name}">{body}</font>')
    return "".join(parts)


def text_width(text: str, size: float, font: str = FONT) -> float:
    return sum(pdfmetrics.stringWidth(r, name, size) for name, r in runs(text, font))


def ellipsize(text: str, size: float, max_width: float, font: str = FONT) -> str:
    """text cut with an ellipsis so that it fits max_width points."""
    text = clean(text)
    if text_width(text, size, font) <= max_width:
        return text
    lo, hi = 0, len(text)
    while lo < hi:   # the longest prefix that fits with the ellipsis
        mid = (lo + hi + 1) // 2
        if text_width(text[:mid].rstrip() + ELLIPSIS, size, font) <= max_width:
            lo = mid
        else:
            hi = mid - 1
    return text[:lo].rstrip() + ELLIPSIS


def draw_text(canvas, x: float, y: float, text: str, size: float, font: str = FONT,
              anchor: str = "start") -> None:
    """Draw text on a canvas in its font runs (CJK through the embedded CJK font); anchor start/end."""
    pieces = runs(clean(text), font)
    if anchor == "end":
        x -= sum(pdfmetrics.stringWidth(r, name, size) for name, r in pieces)
    for name, run in pieces:
        canvas.setFont(name, size)
        canvas.drawString(x, y, run)
        x += pdfmetrics.stringWidth(run, name, size)


# ----------------------------------------------------------------------------- numbers and words

def round_half_up(v: float, nd: int = 0) -> Decimal:
    """v rounded for display with halves away from zero (12.5 -> 13), from its shortest repr."""
    try:
        q = Decimal(1).scaleb(-nd)
        return Decimal(repr(float(v))).quantize(q, rounding=ROUND_HALF_UP)
    except InvalidOperation:
        return Decimal(float(v))


def fmt(v: float | int | None, nd: int = 1, *, sign: bool = False) -> str:
    """A number for people: halves rounded up, no "-0", en dash when missing; sign=True adds '+'."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return DASH
    if isinstance(v, int) and not isinstance(v, bool) and nd == 0:
        d = Decimal(v)
    else:
        d = round_half_up(v, nd)
    if d == 0:
        d = abs(d)
    s = f"{d:.{nd}f}"
    if s.startswith("-"):
        s = "\u2212" + s[1:]
    elif sign and d != 0:
        s = "+" + s
    return s


def fmt_t(t: float) -> str:
    """A t statistic: two decimals, and a bound past ±999 (zero-variance errors make t enormous)."""
    if isinstance(t, (int, float)) and math.isfinite(t) and abs(t) >= 999.995:
        return "> 999" if t > 0 else "< \u2212999"
    return fmt(t, 2)


def fmt_p(p: float) -> str:
    if not math.isfinite(p):
        return DASH
    return "< 0.001" if p < 0.001 else fmt(p, 3)


def plural(n: int, word: str, many: str | None = None) -> str:
    """'1 shot', '2 shots' (many: an irregular plural)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


def kmh(mps: float) -> float:
    return 3.6 * mps


def speed_text(mps: float) -> str:
    """m/s with km/h beside it, e.g. '28.9 m/s (104 km/h)'."""
    if not math.isfinite(mps):
        return DASH
    return f"{fmt(mps, 1)} m/s ({fmt(kmh(mps), 0)} km/h)"


def nice_date(s: str) -> str:
    """The report's one date format: '14 Nov 2026' (ISO input; other text is returned as is)."""
    try:
        d = date.fromisoformat(str(s)[:10])
    except (ValueError, TypeError):
        return str(s)
    return f"{d.day} {MONTHS[d.month - 1]} {d.year}"


def date_span(dates: Iterable[str]) -> str:
    ordered = sorted(set(dates))
    if not ordered:
        return DASH
    if len(ordered) == 1:
        return nice_date(ordered[0])
    return f"{nice_date(ordered[0])} {DASH} {nice_date(ordered[-1])} ({plural(len(ordered), 'session')})"


def hand_text(h: str) -> str:
    return {"L": "Left", "R": "Right"}.get((h or "").upper(), h or DASH)


def wrap_path(text: str, size: float, max_width: float, font: str = FONT) -> str:
    """Paragraph markup of a file name or path that breaks only after a separator (/ \\ _ - . and
    space) when it must, never inside a word: the pieces are packed greedily into lines of max_width
    points, joined by <br/>."""
    import re

    pieces = [p for p in re.split(r"(?<=[/\\_\-. ])", clean(text)) if p]
    lines: list[str] = []
    for piece in pieces:
        if lines and text_width(lines[-1] + piece, size, font) <= max_width:
            lines[-1] += piece
        else:
            lines.append(piece)
    return "<br/>".join(markup(line.strip()) for line in lines)
