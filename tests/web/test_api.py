"""The display's HTTP side without a browser: the API contract, the guard (token, host, methods,
headers), no path out of the static files, read-only, and the change detection behind the events."""

from __future__ import annotations

import hashlib
import json
import math

import warnings

import pytest

with warnings.catch_warnings():     # Starlette 1.x prefers httpx2 for its test client; httpx still works
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient

from tests.web.conftest import HOSTILE, puckapp

CONTRACT = ("shot_id", "player", "x_cm", "z_cm", "radial_cm", "on_target", "speed_mps", "status", "stored_at")


def client(data, **kw) -> TestClient:
    from puckapp.web.app import create_app

    return TestClient(create_app(data, **kw), base_url="http://127.0.0.1")


def test_latest_equals_shot_show_json(data_dir):
    with client(data_dir) as c:
        got = c.get("/api/latest", params={"session": 1})
    assert got.status_code == 200
    body = got.json()
    assert set(CONTRACT) <= set(body)
    shown = json.loads(puckapp("shot", "show", str(body["shot_id"]), "--json", "--data", str(data_dir)).stdout)
    listed = json.loads(puckapp("shot", "list", "--session", "1", "--json", "--data", str(data_dir)).stdout)
    assert body["shot_id"] == max(s["id"] for s in listed)
    assert body["x_cm"] == shown["prediction"]["x_cm"]
    assert body["z_cm"] == shown["prediction"]["z_cm"]
    assert body["radial_cm"] == shown["prediction"]["radial_cm"]
    assert body["speed_mps"] == shown["launch"]["speed_mps"]
    assert body["player"] == shown["player"] and body["status"] == shown["status"]
    assert body["stored_at"] == shown["created_at"]
    assert body["on_target"] == (shown["prediction"]["radial_cm"] <= 32.7 / 2)


def test_unknown_session_shot_player_are_404_and_bad_ids_400(data_dir):
    with client(data_dir) as c:
        assert c.get("/api/latest", params={"session": 99}).status_code == 404
        assert "no session 99" in c.get("/api/latest", params={"session": 99}).json()["error"]
        assert c.get("/api/latest", params={"session": "abc"}).status_code == 400
        assert c.get("/api/latest", params={"session": "0"}).status_code == 400
        assert c.get("/api/shot/999").status_code == 404
        assert c.get("/api/player/999").status_code == 404
        assert c.get("/api/nothing").status_code == 404
        assert c.get("/shot/abc").status_code == 404


def test_only_get_and_every_response_has_the_csp(data_dir):
    with client(data_dir) as c:
        for path in ("/", "/session/1", "/api/latest?session=1", "/static/lane.js", "/nope"):
            r = c.get(path)
            csp = r.headers["content-security-policy"]
            assert "default-src 'self'" in csp and "script-src 'self'" in csp and "unsafe" not in csp, path
            assert r.headers["x-content-type-options"] == "nosniff"
        for method in ("post", "put", "delete", "patch"):
            r = getattr(c, method)("/api/latest")
            assert r.status_code == 405 and "read-only" in r.text


def test_pages_load_no_outside_resource(data_dir):
    """Works offline: no page or script names another origin (no CDN, no web font)."""
    from puckapp.web.app import STATIC_DIR

    for f in STATIC_DIR.iterdir():
        text = f.read_text(encoding="utf-8")
        assert "http://" not in text.replace("http://www.w3.org/2000/svg", ""), f
        assert "https://" not in text and "//cdn" not in text, f
        if f.suffix == ".js":
            assert "innerHTML" not in text and "insertAdjacentHTML" not in text and "eval(" not in text, f
        if f.suffix == ".html":
            assert "<script>" not in text and "style=" not in text and "onload" not in text, f


@pytest.mark.parametrize("path", [
    "/static/../app.py", "/static/%2e%2e/app.py", "/static/..%2fapp.py", "/static/%2e%2e%2fapp.py",
    "/static/../../pyproject.toml", "/static//etc/passwd", "/static/%2fetc%2fpasswd",
    "/static/..%5capp.py", "/static/....//app.py", "/static/lane.html/../../app.py",
    "/static/%252e%252e/app.py", "/static/%E2%80%A5/app.py", "/../../etc/passwd", "/session/1/../../app.py",
])
def test_no_path_reaches_outside_the_static_files(data_dir, path):
    import httpx

    from puckapp.web.app import create_app

    with TestClient(create_app(data_dir), base_url="http://127.0.0.1") as c:
        # send the path exactly as written (no client-side normalisation of the dots)
        req = c.build_request("GET", "http://127.0.0.1/")
        req.url = httpx.URL(scheme="http", host="127.0.0.1", raw_path=path.encode())
        r = c.send(req)
    assert "def create_app" not in r.text and "[project]" not in r.text and "root:" not in r.text
    assert r.status_code in (200, 400, 404), (path, r.status_code)
    if r.status_code == 200:        # a path that normalises to a page is that page, nothing else
        assert r.headers["content-type"].startswith("text/html")


def test_token_needed_on_a_non_local_bind(data_dir):
    with client(data_dir, token="s3cret-token", local=False) as c:
        r = c.get("/api/latest", params={"session": 1})
        assert r.status_code == 401 and "shot_id" not in r.text and "Alex" not in r.text
        assert c.get("/session/1").status_code == 401
        assert c.get("/static/lane.js").status_code == 401
        assert c.get("/api/latest", params={"session": 1, "token": "wrong"}).status_code == 401
        assert c.get("/api/latest", headers={"authorization": "Bearer wrong"}).status_code == 401
        ok = c.get("/session/1", params={"token": "s3cret-token"})
        assert ok.status_code == 200 and "puckapp_display_token=s3cret-token" in ok.headers["set-cookie"]
        assert "HttpOnly" in ok.headers["set-cookie"] and "SameSite=Strict" in ok.headers["set-cookie"]
        # the cookie set on that first visit now opens the API (the TestClient keeps cookies)
        assert c.get("/api/latest", params={"session": 1}).json()["player"] == "Alex Tremblay"
        c.cookies.clear()
        assert c.get("/api/latest", params={"session": 1}).status_code == 401
        assert c.get("/api/latest", headers={"authorization": "Bearer s3cret-token"}).status_code == 200


def test_local_bind_answers_only_to_local_host_names(data_dir):
    from puckapp.web.app import create_app

    with TestClient(create_app(data_dir), base_url="http://evil.example") as c:
        assert c.get("/api/latest").status_code == 403
    with TestClient(create_app(data_dir), base_url="http://localhost:8765") as c:
        assert c.get("/api/latest").status_code == 200


def test_display_opens_read_only_and_never_writes(data_dir):
    db = data_dir / "puckapp.sqlite3"
    before = hashlib.sha256(db.read_bytes()).hexdigest()
    with client(data_dir) as c:
        reader = c.app.app.state.reader
        assert reader.store.read_only
        with pytest.raises(Exception):
            reader.store.conn.execute("DELETE FROM shots")
        for path in ("/api/latest", "/api/lane?session=1", "/api/shot/1", "/api/player/1", "/session/1"):
            assert c.get(path).status_code == 200, path
    assert hashlib.sha256(db.read_bytes()).hexdigest() == before
    assert puckapp("shot", "list", "--session", "1", "--json", "--data", str(data_dir)).stdout.count('"id"') >= 4


def test_hostile_name_is_data_not_markup(data_dir):
    from puckapp.store.importer import import_captures
    from puckapp.store import open_store
    from tests.web.conftest import CAPTURES

    with open_store(data_dir) as store:
        import_captures(store, [CAPTURES / "s1_sam_wrist_near_01.tsv"], session_id=1, player=HOSTILE,
                        shot_type="wrist", target="near")
    with client(data_dir) as c:
        r = c.get("/api/latest", params={"session": 1})
        page = c.get("/session/1")
    assert r.json()["player"] == HOSTILE               # JSON carries the text; the page sets it as text
    assert r.headers["content-type"].startswith("application/json")
    assert HOSTILE not in page.text                     # the HTML shell holds no store data at all


def test_player_view_numbers_are_the_report_numbers(data_dir):
    from puckapp.report.build import write_player_report
    from puckapp.store import open_store

    with client(data_dir) as c:
        view = c.get("/api/player/1", params={"session": 1}).json()
    with open_store(data_dir, create=False) as store:
        res = write_player_report(store, "Alex Tremblay", 1, write_pdf=False)
    assert view["cells"] == json.loads(json.dumps([cell.to_json() for cell in res.cells]))
    assert view["cells"][0]["n"] == 4
    face = view["faces"][0]
    assert face["target"] == "near" and len(face["points"]) == 4
    (ell,) = face["ellipses"]
    assert ell["shot_type"] == "wrist" and ell["n"] == 4 and ell["sd_major_cm"] >= ell["sd_minor_cm"] > 0
    xs = [p["x_cm"] for p in face["points"]]
    zs = [p["z_cm"] for p in face["points"]]
    assert ell["centre_x_cm"] == pytest.approx(sum(xs) / len(xs))
    import numpy as np
    cov = np.cov(np.stack([xs, zs]), ddof=1)                    # the ellipse's SDs are the covariance's
    assert ell["sd_major_cm"] ** 2 + ell["sd_minor_cm"] ** 2 == pytest.approx(np.trace(cov))
    assert ell["sd_major_cm"] * ell["sd_minor_cm"] == pytest.approx(math.sqrt(np.linalg.det(cov)))
    assert view["trend"][0]["n"] == 4 and view["trend"][0]["date"] == "2026-11-14"


def test_shot_path_is_the_stored_flight_to_the_target_plane(data_dir):
    with client(data_dir) as c:
        v = c.get("/api/shot/1").json()
    shown = json.loads(puckapp("shot", "show", "1", "--json", "--data", str(data_dir)).stdout)
    end = shown["prediction"]["position_m"]
    path = v["path"]
    assert len(path["y_m"]) > 20 and path["y_m"][0] < path["y_m"][-1]
    assert v["end_m"] == pytest.approx(end, abs=1e-3)               # re-flown = what was stored
    assert path["y_m"][-1] == pytest.approx(end[1], abs=0.05)
    assert v["net"]["width_m"] == pytest.approx(1.83) and v["net"]["height_m"] == pytest.approx(1.22)
    assert v["net"]["ice_z_m"] == pytest.approx(shown["prediction"]["target_centre_m"][2] - 0.76)
    assert v["target"]["diameter_m"] == pytest.approx(0.327)


def test_diff_names_new_changed_moved_and_deleted_shots():
    from puckapp.store.live import ShotRevision
    from puckapp.web.live import diff

    def rev(i, session=1, status="ok", at="t0", manual=None):
        return ShotRevision(i, session, 1, status, at, manual)

    old = {1: rev(1), 2: rev(2), 3: rev(3), 4: rev(4)}
    new = {1: rev(1), 2: rev(2, status="excluded", manual="stick broke"), 4: rev(4, session=2), 5: rev(5)}
    got = [(c.shot_id, c.session_id, c.change) for c in diff(old, new, 7)]
    assert got == [(2, 1, "changed"), (3, 1, "deleted"), (4, 2, "changed"), (4, 1, "deleted"), (5, 1, "new")]
    assert diff(new, new, 8) == []


def test_shot_revisions_see_an_exclusion_made_by_another_process(data_dir):
    from puckapp.store.live import open_read_only, shot_revisions

    with open_read_only(data_dir) as store:
        before = shot_revisions(store, 1)
        puckapp("shot", "exclude", "2", "--reason", "stick broke", "--data", str(data_dir))
        after = shot_revisions(store, 1)
    assert set(before) == set(after)
    assert after[2].status == "excluded" and after[2].manual_exclusion == "stick broke"
    assert before[2].key != after[2].key and before[1].key == after[1].key


def test_dispersion_ellipse_axes_and_coverage():
    import numpy as np

    from puckapp.analysis.accuracy import ShotPoint
    from puckapp.analysis.spread import dispersion_ellipse, shot_type_ellipses

    rng = np.random.default_rng(3)
    cov = np.array([[400.0, 180.0], [180.0, 225.0]])           # cm^2: SD 20 cm and 15 cm, correlated
    xz = rng.multivariate_normal([5.0, -2.0], cov, size=4000)
    e = dispersion_ellipse(xz[:, 0], xz[:, 1])
    vals, vecs = np.linalg.eigh(np.cov(xz, rowvar=False))
    assert e.sd_major_cm == pytest.approx(math.sqrt(vals[1]), rel=1e-9)
    assert e.sd_minor_cm == pytest.approx(math.sqrt(vals[0]), rel=1e-9)
    assert e.centre_x_cm == pytest.approx(5.0, abs=1.0) and e.centre_z_cm == pytest.approx(-2.0, abs=1.0)
    assert math.tan(math.radians(e.angle_deg)) == pytest.approx(vecs[1, 1] / vecs[0, 1], rel=1e-6)
    assert -90 < e.angle_deg <= 90
    a = math.radians(e.angle_deg)
    u = (xz[:, 0] - e.centre_x_cm) * math.cos(a) + (xz[:, 1] - e.centre_z_cm) * math.sin(a)
    v = -(xz[:, 0] - e.centre_x_cm) * math.sin(a) + (xz[:, 1] - e.centre_z_cm) * math.cos(a)
    d2 = (u / e.sd_major_cm) ** 2 + (v / e.sd_minor_cm) ** 2
    assert np.mean(d2 <= 1) == pytest.approx(1 - math.exp(-0.5), abs=0.02)     # 39 % inside 1 SD
    assert np.mean(d2 <= 4) == pytest.approx(1 - math.exp(-2.0), abs=0.015)    # 86 % inside 2 SD
    outline = e.outline(2.0, 8)
    assert outline[0] == pytest.approx(outline[-1])
    assert dispersion_ellipse(xz[:2, 0], xz[:2, 1]) is None
    pts = [ShotPoint("slap" if i % 2 else "wrist", "near", x / 100, z / 100, 30.0) for i, (x, z) in enumerate(xz[:9])]
    got = shot_type_ellipses(pts, "near")
    assert list(got) == ["wrist", "slap"] and got["wrist"].n == 5 and got["slap"].n == 4
    assert shot_type_ellipses(pts[:4], "near") == {}        # two of each: no ellipse


def test_display_url_form():
    from puckapp.web.urls import DEFAULT_PORT, display_url, is_local

    assert DEFAULT_PORT == 8765
    assert display_url("127.0.0.1", 8765, 3) == "http://127.0.0.1:8765/session/3"
    assert display_url("127.0.0.1", 8765, None) == "http://127.0.0.1:8765/"
    assert display_url("::1", 9000, 1, "abc") == "http://[::1]:9000/session/1?token=abc"
    assert display_url("0.0.0.0", 8765, 1, "t").startswith("http://") and "0.0.0.0" not in display_url("0.0.0.0", 8765, 1)
    assert is_local("127.0.0.1") and is_local("localhost") and is_local("::1") and is_local("127.0.0.2")
    assert not is_local("0.0.0.0") and not is_local("192.168.1.20") and not is_local("::")


def test_root_follows_the_session_of_the_newest_shot(data_dir):
    from puckapp.store import TargetSpec, create_session, open_store
    from puckapp.store.importer import import_captures
    from tests.web.conftest import CAPTURES

    with client(data_dir) as c:
        assert c.get("/api/lane").json()["session"]["id"] == 1
        with open_store(data_dir) as store:
            s2 = create_session(store, date="2026-12-12", air_density=1.2883, reference_marker="REF",
                                targets=[TargetSpec("near", (2.0, 6.0, 0.76))])
            import_captures(store, [CAPTURES / "s1_sam_wrist_near_04.tsv"], session_id=s2.id,
                            player="Sam Okafor", shot_type="wrist", target="near")
        lane = c.get("/api/lane").json()
        assert lane["session"]["id"] == s2.id and lane["latest"]["player"] == "Sam Okafor"
        assert lane["earlier"] == [] and lane["today"]["n"] == 1
        assert c.get("/api/latest", params={"session": 1}).json()["player"] == "Alex Tremblay"
    with client(data_dir, session_id=1) as c:            # `puckapp display --session 1` stays on 1
        assert c.get("/api/lane").json()["latest"]["player"] == "Alex Tremblay"


def test_reader_opens_a_database_that_appears_later_and_a_replaced_one(data_dir, tmp_path):
    import shutil

    from puckapp.store.live import shot_revisions
    from puckapp.web.live import Reader

    empty = tmp_path / "later"
    empty.mkdir()
    reader = Reader(empty)
    assert reader.store.ephemeral and reader.run(shot_revisions) == {}
    shutil.copy(data_dir / "puckapp.sqlite3", empty / "puckapp.sqlite3")   # a store appears (copied, closed)
    assert sorted(reader.run(shot_revisions)) == [1, 2, 3, 4]
    assert not reader.store.ephemeral and (empty / "puckapp.sqlite3").stat().st_size > 0
    # the file is replaced by another database (as a restore from backup would): the reader follows
    other = tmp_path / "other"
    shutil.copytree(data_dir, other)
    puckapp("shot", "delete", "4", "--yes", "--data", str(other))
    shutil.copy(other / "puckapp.sqlite3", empty / "new.sqlite3")
    (empty / "new.sqlite3").replace(empty / "puckapp.sqlite3")
    assert sorted(reader.run(shot_revisions)) == [1, 2, 3]
    reader.close()
