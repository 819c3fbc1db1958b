"""The display in a real browser (Debian's Chromium through Playwright) against a `puckapp display`
process, while other processes store and change shots: the lane view follows within 2 s, an
exclusion shows with its reason, a hostile name is text, a non-local bind needs the token.
Screenshots at 1920x1080 (lane, flight) and 768x1024 (coach) are saved (see conftest)."""

from __future__ import annotations

import json
import time

import httpx
import pytest

from tests.web.conftest import CAPTURES, HOSTILE, puckapp, start_display, stop_display, wait_until

WITHIN_S = 2.0      # the issue: a stored shot or an exclusion shows in the page within 2 s


def _signed(v: float) -> str:
    """The page's number format: one decimal, a real minus sign."""
    s = f"{abs(v):.1f}"
    return s if float(s) == 0 else ("+" if v > 0 else "\u2212") + s


def _import(data, name: str, player: str) -> dict:
    puckapp("import", str(CAPTURES / name), "--session", "1", "--player", player, "--shot-type", "wrist",
            "--target", "near", "--data", str(data))
    shots = json.loads(puckapp("shot", "list", "--session", "1", "--json", "--data", str(data)).stdout)
    newest = max(shots, key=lambda s: s["id"])
    return json.loads(puckapp("shot", "show", str(newest["id"]), "--json", "--data", str(data)).stdout)


@pytest.fixture
def page(browser):
    ctx = browser.new_context(viewport={"width": 1920, "height": 1080})
    pg = ctx.new_page()
    pg.errors = []
    pg.dialogs = []
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    pg.on("dialog", lambda d: (pg.dialogs.append(d.message), d.dismiss()))
    yield pg
    ctx.close()


def _open_lane(page, display) -> None:
    page.goto(display.url)
    page.wait_for_function("() => document.body.dataset.shotId !== undefined", timeout=30_000)
    page.wait_for_function("() => document.getElementById('conn').textContent.includes('live')", timeout=30_000)


def test_import_in_another_process_shows_within_2s_and_the_view_follows_the_player(page, display, data_dir,
                                                                                   screenshot_dir):
    _open_lane(page, display)
    assert page.inner_text("#player") == "Alex Tremblay"
    shot = _import(data_dir, "s1_sam_wrist_near_01.tsv", "Sam Okafor")
    stored = time.monotonic()
    page.wait_for_function(f"() => document.body.dataset.shotId === '{shot['id']}'", timeout=WITHIN_S * 1000)
    assert time.monotonic() - stored <= WITHIN_S + 0.5
    p = shot["prediction"]
    assert page.inner_text("#player") == "Sam Okafor"
    assert page.inner_text("#x") == _signed(p["x_cm"])
    assert page.inner_text("#z") == _signed(p["z_cm"])
    assert page.inner_text("#r") == f"{p['radial_cm']:.1f}"
    assert page.inner_text("#speed") == f"{shot['launch']['speed_mps']:.1f}"
    badge = page.inner_text("#badge")
    assert badge == ("ON TARGET" if p["radial_cm"] <= 32.7 / 2 else "MISSED")
    # the digits are at least 10 % of the screen height (10 cm on a metre-high screen)
    digit_px = page.evaluate("""() => {
        const e = document.getElementById('x'), cs = getComputedStyle(e);
        const c = document.createElement('canvas').getContext('2d');
        c.font = cs.fontWeight + ' ' + cs.fontSize + ' ' + cs.fontFamily;
        return c.measureText('0123456789').actualBoundingBoxAscent; }""")
    assert digit_px >= 0.10 * 1080, digit_px
    # nothing overflows the TV screen
    assert page.evaluate("() => document.documentElement.scrollHeight <= innerHeight + 1")
    assert page.evaluate("() => document.documentElement.scrollWidth <= innerWidth + 1")
    page.screenshot(path=str(screenshot_dir / "lane_1920x1080.png"))
    print(f"screenshots in {screenshot_dir}")
    assert page.errors == []


def test_exclusion_from_the_cli_shows_within_2s_with_its_reason(page, display, data_dir, screenshot_dir):
    _open_lane(page, display)
    newest = page.evaluate("() => document.body.dataset.shotId")
    assert page.inner_text("#badge") != "EXCLUDED"
    puckapp("shot", "exclude", newest, "--reason", "stick broke on release", "--data", str(data_dir))
    page.wait_for_function("() => document.getElementById('badge').textContent === 'EXCLUDED'", timeout=WITHIN_S * 1000)
    assert "stick broke on release" in page.inner_text("#reason")
    assert page.is_visible("#reason")
    page.screenshot(path=str(screenshot_dir / "lane_excluded_1920x1080.png"))
    puckapp("shot", "include", newest, "--data", str(data_dir))
    page.wait_for_function("() => document.getElementById('badge').textContent !== 'EXCLUDED'", timeout=WITHIN_S * 1000)
    assert not page.is_visible("#reason")


def test_a_name_with_markup_renders_as_text(page, display, data_dir):
    _open_lane(page, display)
    shot = _import(data_dir, "s1_sam_wrist_near_02.csv", HOSTILE)
    page.wait_for_function(f"() => document.body.dataset.shotId === '{shot['id']}'", timeout=WITHIN_S * 1000)
    assert page.inner_text("#player") == HOSTILE
    assert page.locator("img").count() == 0
    assert page.dialogs == [] and page.errors == []
    page.goto(f"{display.base}/player/{shot['player_id']}?session=1")
    page.wait_for_function("() => document.body.dataset.ready === '1'", timeout=30_000)
    assert page.inner_text("h1") == HOSTILE and page.locator("img").count() == 0
    page.goto(f"{display.base}/shot/{shot['id']}")
    page.wait_for_function("() => document.body.dataset.ready === '1'", timeout=30_000)
    assert page.inner_text("h1").startswith(HOSTILE) and page.locator("img").count() == 0
    assert page.dialogs == [] and page.errors == []


def test_coach_and_flight_views_screenshots(browser, display, screenshot_dir):
    ctx = browser.new_context(viewport={"width": 768, "height": 1024})
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(f"{display.base}/player/1?session=1")
    pg.wait_for_function("() => document.body.dataset.ready === '1'", timeout=30_000)
    assert pg.inner_text("h1") == "Alex Tremblay"
    assert pg.locator("#faces svg").count() == 1
    assert pg.locator("#faces path.ell-wrist.sd1").count() == 1 and pg.locator("#faces path.ell-wrist.sd2").count() == 1
    assert pg.locator("#faces circle.pt-wrist").count() == 4
    cells = httpx.get(f"{display.base}/api/player/1?session=1").json()["cells"]
    row = pg.locator("#cells tbody tr").first.inner_text()
    assert f"{cells[0]['mean_radial_cm']:.1f}" in row and f"{cells[0]['on_target_pct']:.0f} %" in row
    assert pg.evaluate("() => document.documentElement.scrollWidth <= innerWidth + 1")   # no sideways scroll
    pg.screenshot(path=str(screenshot_dir / "coach_768x1024.png"))
    pg.screenshot(path=str(screenshot_dir / "coach_768x1024_full.png"), full_page=True)
    ctx.close()
    ctx = browser.new_context(viewport={"width": 1920, "height": 1080})
    pg = ctx.new_page()
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(f"{display.base}/shot/1")
    pg.wait_for_function("() => document.body.dataset.ready === '1'", timeout=30_000)
    assert pg.locator("#side path.path").count() == 1 and pg.locator("#top path.path").count() == 1
    assert pg.locator("#side line.netline").count() == 1 and pg.locator("#side line.padline").count() == 1
    pg.screenshot(path=str(screenshot_dir / "shot_1920x1080.png"), full_page=True)
    ctx.close()
    assert errors == []


def test_non_local_bind_without_the_token_gets_401(data_dir):
    d = start_display(data_dir, "--session", "1", "--host", "0.0.0.0")
    try:
        assert d.token, d.url                                   # printed with the URL
        assert d.url.split("?")[0].endswith("/session/1")
        port = d.base.rsplit(":", 1)[1]
        local = f"http://127.0.0.1:{port}"
        r = httpx.get(f"{local}/api/latest", params={"session": 1}, timeout=30)
        assert r.status_code == 401 and "shot_id" not in r.text and "Alex" not in r.text
        assert httpx.get(f"{local}/session/1", timeout=30).status_code == 401
        ok = httpx.get(f"{local}/api/latest", params={"session": 1, "token": d.token}, timeout=30)
        assert ok.status_code == 200 and ok.json()["player"] == "Alex Tremblay"
    finally:
        stop_display(d)


def test_event_stream_announces_a_new_shot_and_the_server_stops_with_streams_open(data_dir):
    d = start_display(data_dir, "--session", "1")
    try:
        with httpx.Client(timeout=30) as c, c.stream("GET", f"{d.base}/api/events", params={"session": 1}) as r:
            assert r.headers["content-type"].startswith("text/event-stream")
            lines = r.iter_lines()
            assert next(lines).startswith("retry:")
            shot = _import(data_dir, "s1_sam_wrist_near_03.c3d", "Sam Okafor")
            got = None
            for line in lines:
                if line.startswith("data:") and '"change"' in line:
                    got = json.loads(line[5:])
                    break
            rc, err = stop_display(d)          # while this stream is still open
    finally:
        if d.proc.poll() is None:
            stop_display(d)
    assert got["change"] == "new" and got["shot_id"] == shot["id"] and got["session_id"] == 1
    assert got["shot"]["x_cm"] == shot["prediction"]["x_cm"] and got["shot"]["player"] == "Sam Okafor"
    assert rc == 0 and "Traceback" not in err and "ERROR" not in err, err


def test_display_refuses_a_bad_session_and_a_busy_port(data_dir):
    bad = puckapp("display", "--session", "42", "--data", str(data_dir), check=False)
    assert bad.returncode == 2 and "no session 42" in bad.stderr and "Traceback" not in bad.stderr
    d = start_display(data_dir)
    try:
        port = d.base.rsplit(":", 1)[1]
        busy = puckapp("display", "--port", port, "--data", str(data_dir), check=False)
        assert busy.returncode == 2 and f"--port {port}" in busy.stderr and "Traceback" not in busy.stderr
        assert wait_until(lambda: httpx.get(f"{d.base}/api/latest", timeout=30).status_code == 200, 10)
    finally:
        stop_display(d)
