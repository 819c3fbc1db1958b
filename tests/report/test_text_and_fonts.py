"""Names in any script print and come back from the text layer; numbers, ticks, dates, plurals."""

import math
from decimal import Decimal

import pytest

from puckapp.analysis.accuracy import ShotPoint
from puckapp.report import ReportData, write_report
from puckapp.report.charts import fmt_tick, nice_step, tick_decimals, ticks
from puckapp.report.text import (
    CJK_FONT, CJK_FONTS, FONT, clean, date_span, ellipsize, fmt, markup, nice_date, plural, runs, speed_text,
    text_width,
)

from .conftest import fonts_of, page_texts, pdf_text

NAMES = {
    "latin-extended": "Łukasz Żółć-Ōtani",
    "greek": "Ελένη Παπαδοπούλου",
    "cyrillic": "Анна Иванова",
    "chinese": "王小明",
    "japanese": "山田さくら",
    "korean": "김민준",
}


def _points(n=6):
    return tuple(ShotPoint("wrist", "near", 0.05 * (i % 3) - 0.04, 0.03 * i - 0.05, 26.0 + i,
                           session_date="2027-01-10") for i in range(n))


@pytest.mark.parametrize("script", sorted(NAMES))
def test_names_in_every_script_come_back_from_the_text_layer(tmp_path, script):
    name = NAMES[script]
    out = write_report(ReportData(name, _points(), facility=f"Арена {name}"), tmp_path / "r.pdf")
    pages = page_texts(out)
    assert all(name in p for p in pages), script       # header on page 1, footer on every page
    fonts = fonts_of(out)
    embedded = {f for f, e in fonts.items() if e}
    assert any(f.endswith("+DejaVuSans") for f in embedded)
    # Every font is embedded (a subset): a CJK name uses the shipped TrueType fallback, and only
    # where a CJK name needs it.
    assert all(fonts.values()), fonts
    cjk = {f for f in embedded if "+" + CJK_FONT in f}
    assert bool(cjk) == (script in ("chinese", "japanese", "korean"))


def test_cjk_runs_use_the_embedded_fallback_font():
    assert [f for f, _ in runs("Li 王小明")] == [FONT, CJK_FONTS["zh"]]
    assert {f for f, _ in runs("山田さくら")} == {CJK_FONT}
    assert {f for f, _ in runs("김민준")} == {CJK_FONT}
    assert runs("Анна Ελένη Ł") == [(FONT, "Анна Ελένη Ł")]
    assert markup("<b>&") == "&lt;b&gt;&amp;"
    assert f'font name="{CJK_FONT}"' in markup("李 <x>")


def test_control_characters_never_reach_the_page():
    assert clean("Anna\x00\x1b[31m\u200b Ivanova\n\tJr") == "Anna[31m Ivanova Jr"
    assert clean("Jose\u0301") == "Jos\u00e9"                  # NFC


def test_ellipsis_fits_the_width():
    long = "Maximilian " * 40
    cut = ellipsize(long, 8, 200)
    assert cut.endswith("\u2026") and text_width(cut, 8) <= 200 < text_width(long, 8)
    assert ellipsize("Anna", 8, 200) == "Anna"


@pytest.mark.parametrize("value,nd,text", [
    (12.5, 0, "13"), (0.125, 2, "0.13"), (2.675, 2, "2.68"), (-12.5, 0, "\u221213"),
    (28.25, 1, "28.3"), (-0.04, 1, "0.0"), (7, 0, "7"), (float("nan"), 1, "\u2013"), (None, 1, "\u2013"),
])
def test_display_rounds_halves_up(value, nd, text):
    assert fmt(value, nd) == text


def test_units_dates_and_plurals():
    assert speed_text(28.9) == "28.9 m/s (104 km/h)"
    assert nice_date("2026-12-12") == "12 Dec 2026" and nice_date("not a date") == "not a date"
    assert date_span(["2026-12-12", "2026-11-14"]) == "14 Nov 2026 \u2013 12 Dec 2026 (2 sessions)"
    assert plural(1, "shot") == "1 shot" and plural(2, "shot") == "2 shots"
    assert plural(1, "miss", "misses") == "1 miss" and plural(0, "miss", "misses") == "0 misses"


@pytest.mark.parametrize("lo,hi", [(0.9, 2.4), (-0.7, 0.3), (-130.0, 125.0), (1.70, 2.30), (0.0, 100.0),
                                   (-0.061, 0.013), (12.0, 13.0), (-5e-4, 1e-3)])
def test_ticks_are_1_2_5_steps_and_labels_read_back_exactly(lo, hi):
    step = nice_step(hi - lo, 6)
    mantissa = step / 10 ** math.floor(math.log10(step))
    assert round(mantissa, 9) in (1.0, 2.0, 5.0)
    ts = ticks(lo, hi, step=step)
    assert len(ts) >= 2 and all(lo - 1e-12 <= t <= hi + 1e-12 for t in ts)
    labels = [fmt_tick(t, step).replace("\u2212", "-") for t in ts]
    assert len(set(labels)) == len(labels)                    # enough decimals to tell them apart
    for t, lab in zip(ts, labels):
        assert Decimal(lab) == Decimal(repr(round(t, tick_decimals(step)))), (t, lab)
        assert abs(float(lab) - t) < 1e-9 * max(1.0, abs(t))
    steps = {round(b - a, 12) for a, b in zip(ts, ts[1:])}
    assert steps == {round(step, 12)}


def test_bland_altman_tick_labels_show_the_step(tmp_path):
    """The issue's case: a 0.25-like range must not print 2.25 as '2.2'."""
    step = nice_step(2.4 - 1.6, 5)
    assert step in (0.1, 0.2)
    assert [fmt_tick(t, step) for t in ticks(1.6, 2.4, step=step)][:3] in (["1.6", "1.8", "2.0"],
                                                                          ["1.6", "1.7", "1.8"])
    assert fmt_tick(2.25, 0.05) == "2.25" and fmt_tick(1.75, 0.05) == "1.75"


def test_header_wraps_a_long_name_and_the_footer_cuts_it(tmp_path):
    name = "Maximiliano Alejandro de la Santísima Trinidad " * 7
    out = write_report(ReportData(name.strip(), _points()), tmp_path / "long.pdf")
    pages = page_texts(out)
    first = pdf_text(out)
    assert "Santísima" in first
    for i, p in enumerate(pages, 1):
        assert f"Page {i} of {len(pages)}" in p
        assert "\u2026" in p                               # the footer's cut


def test_t_statistics_past_999_print_as_a_bound():
    """Errors with no scatter (identical E − M) make t enormous; the cell says so in its own width."""
    from puckapp.report.text import fmt_t

    assert fmt_t(1.2e14) == "> 999" and fmt_t(-5e5) == "< \u2212999"
    assert fmt_t(2.345) == "2.35" and fmt_t(-999.99) == "\u2212999.99" and fmt_t(float("nan")) == "\u2013"


def test_pdffonts_reports_every_font_embedded_for_a_cjk_name(tmp_path):
    """poppler's own reading (every font of every page, charts' forms included): 'emb yes'."""
    import shutil
    import subprocess

    tool = shutil.which("pdffonts")
    if tool is None:
        pytest.skip("pdffonts (poppler-utils) is not installed; .ci/run installs it")
    out = write_report(ReportData("李明", _points(), facility="冰场 스케이트"), tmp_path / "cjk.pdf")
    lines = subprocess.run([tool, str(out)], capture_output=True, text=True, check=True).stdout.splitlines()
    rows = [ln.split() for ln in lines[2:] if ln.strip()]
    assert rows and any(CJK_FONT in r[0] for r in rows)
    # columns: name type [encoding words] emb sub uni object ID: emb is the 5th from the end
    assert all(r[-5] == "yes" for r in rows), lines
