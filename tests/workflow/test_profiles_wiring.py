"""Model profiles first-class (issue 11 §1): a session's profile drives its imports, watch mode and
re-runs; session new/edit/--like/show/list carry it; rerun --profile; reports, validate and export
name it; a profile in use cannot be deleted; bad input is one line, exit 2, nothing changed."""

from __future__ import annotations

import json
import shutil
import threading
from pathlib import Path

import pytest

from puckapp.cli.main import main
from puckapp.store import TargetSpec, add_player, create_session, get_session, list_shots, open_store
from puckapp.store.profiles import add_profile, get_profile, list_profiles

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"
PROFILE = {"cl_scale": 1.23, "cd_scale": 1.0, "cm_scale": 1.0, "magnus": True, "magnus_k": 0.2}


def run(capsys, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def _state(data) -> dict:
    """What a refused command must not change: sessions (with profile), profiles, every shot's result."""
    with open_store(data, create=False) as store:
        from puckapp.store import list_sessions

        return {"sessions": [s.to_dict() for s in list_sessions(store)],
                "profiles": [p.to_dict() for p in list_profiles(store)],
                "shots": [(s.id, s.prediction, s.model_options, s.updated_at) for s in list_shots(store)]}


def _demo_store(tmp_path, profile: bool = True):
    """A store with the demo's player and two sessions (same setup), the second using profile 'rink'."""
    data = tmp_path / "demo"
    with open_store(data) as store:
        add_player(store, "Alex Tremblay", "L")
        targets = [TargetSpec("near", (2.0, 6.0, 0.76))]
        add_profile(store, "rink", PROFILE, session_ids=[1], n_shots=12)
        plain = create_session(store, date="2026-11-14", air_density=1.2883, reference_marker="REF", targets=targets)
        prof = create_session(store, date="2026-11-15", air_density=1.2883, reference_marker="REF", targets=targets,
                              profile="rink" if profile else None)
    return data, plain.id, prof.id


def _opts(shot) -> dict:
    return shot.model_options or {}


# ------------------------------------------------------------------------------ session new / edit

def test_session_edit_profile_reanalyses_its_shots_and_is_shown_copied_and_cleared(profile_store, capsys):
    data, ids, _ = profile_store
    b = ids["B"]
    with open_store(data) as store:
        before = {s.id: s.prediction for s in list_shots(store, b)}
    rc, out, _ = run(capsys, "session", "edit", b, "--profile", "RINK", "--data", data, "--json")
    res = json.loads(out)
    assert rc == 0 and res["profile_changed"] and res["reanalysed"] == 12
    assert res["session"]["profile"] == "rink" and "model profile default → rink" in res["changed"]
    with open_store(data) as store:
        shots = list_shots(store, b)
    for s in shots:  # each stored shot says which profile and parameters computed it
        o = _opts(s)
        assert o["profile"] == "rink" and o["magnus"] is True and o["magnus_k"] == pytest.approx(0.2)
        assert o["cl_scale"] == pytest.approx(1.23) and o["profile_sessions"] == [ids["A"]]
        assert o["profile_fitted_at"]
    moved = [abs(s.prediction["x_cm"] - before[s.id]["x_cm"]) + abs(s.prediction["z_cm"] - before[s.id]["z_cm"])
             for s in shots]
    assert min(moved) > 0.05  # a 23 % lift and a Magnus force move every impact

    rc, out, _ = run(capsys, "session", "show", b, "--data", data)
    assert rc == 0 and "model: profile 'rink'" in out and "Magnus k 0.200" in out
    rc, out, _ = run(capsys, "session", "list", "--data", data)
    assert rc == 0 and "MODEL" in out and any(line.split()[0] == str(b) and "rink" in line for line in out.splitlines()[1:])
    rc, out, _ = run(capsys, "session", "new", "--like", b, "--date", "2027-01-09", "--data", data, "--json")
    assert rc == 0 and json.loads(out)["profile"] == "rink"
    rc, out, _ = run(capsys, "session", "new", "--like", b, "--date", "2027-01-10", "--profile", "default",
                     "--data", data, "--json")
    assert rc == 0 and json.loads(out)["profile"] is None

    # Back to the default model: the same predictions as before, from the same captures.
    rc, out, _ = run(capsys, "session", "edit", b, "--no-profile", "--data", data)
    assert rc == 0 and "re-analysed 12 shot(s) with the default model" in out
    with open_store(data) as store:
        for s in list_shots(store, b):
            assert _opts(s).get("profile") is None
            assert s.prediction["x_cm"] == pytest.approx(before[s.id]["x_cm"], abs=1e-6)


def test_session_new_with_a_profile_and_the_refusals(profile_store, capsys):
    data, ids, _ = profile_store
    rc, out, _ = run(capsys, "session", "new", "--date", "2027-02-01", "--target", "near:2,4.5,0.76",
                     "--profile", "rink", "--data", data)
    assert rc == 0 and "model: model profile 'rink'" in out
    state = _state(data)
    for args, why in ((("session", "edit", ids["B"], "--profile", "nosuch"), "no model profile named 'nosuch'; known: rink"),
                      (("session", "edit", ids["B"], "--profile", "rink", "--no-profile"), "not both"),
                      (("session", "new", "--date", "2027-02-02", "--target", "n:1,2,3", "--profile", "x"),
                       "no model profile named 'x'"),
                      (("profile", "delete", "rink"), None),
                      (("import", DEMO / "s1_alex_wrist_near_03.csv", "--session", ids["B"], "--player",
                        "Ana Lindqvist", "--shot-type", "wrist", "--target", "near", "--profile", "rink",
                        "--magnus"), "not both"),
                      (("rerun", "--profile", "nosuch"), "no model profile named 'nosuch'"),
                      (("calibrate", "--session", ids["A"], "--name", "Default"), "names the shipped model")):
        if args[:2] == ("profile", "delete"):
            run(capsys, "session", "edit", ids["B"], "--profile", "rink", "--data", data)
            state = _state(data)
        rc, out, err = run(capsys, *args, "--data", data)
        assert rc == 2 and out == "" and err.startswith("puckapp: error: ") and len(err.splitlines()) == 1, (args, err)
        if why:
            assert why in err, (args, err)
        else:  # a profile in use is not deleted: the message names the session and the way out
            assert "is the model of sessions 2, 3: not deleted" in err and "--profile NAME|default" in err
        assert _state(data) == state, args


def test_a_refit_keeps_the_profile_id_and_reruns_the_sessions_that_use_it(profile_store, capsys):
    data, ids, profile = profile_store
    run(capsys, "session", "edit", ids["B"], "--profile", "rink", "--data", data)
    rc, out, _ = run(capsys, "calibrate", "--session", ids["A"], "--name", "rink", "--replace", "--data", data,
                     "--json")
    fit = json.loads(out)
    assert rc == 0 and fit["profile_id"] == profile.id and fit["reanalysed"] == {str(ids["B"]): 12}
    with open_store(data) as store:
        assert get_session(store, ids["B"]).profile == "rink"
        k = get_profile(store, "rink").parameters["magnus_k"]
        assert k == pytest.approx(fit["parameters"]["magnus_k"]) and k != pytest.approx(0.2)
        assert [_opts(s)["magnus_k"] for s in list_shots(store, ids["B"])] == [pytest.approx(k)] * 12


# ------------------------------------------------------------------------------ import, rerun, watch

def test_import_and_rerun_use_the_sessions_profile(tmp_path, capsys):
    data, plain, prof = _demo_store(tmp_path)
    f = DEMO / "s1_alex_wrist_near_03.csv"
    other = tmp_path / "copy.csv"
    other.write_bytes(f.read_bytes() + b"\n")  # the same shot as another file (the store refuses a duplicate)
    common = ("--player", "Alex Tremblay", "--shot-type", "wrist", "--target", "near", "--data", data)
    rc, out, _ = run(capsys, "import", f, "--session", plain, *common)
    assert rc == 0 and "default model (the session's)" in out
    rc, out, _ = run(capsys, "import", other, "--session", prof, *common)
    assert rc == 0 and "model profile 'rink' (the session's)" in out
    with open_store(data) as store:
        a, b = list_shots(store, plain)[0], list_shots(store, prof)[0]
    assert _opts(a).get("profile") is None and _opts(a)["magnus"] is False
    assert _opts(b)["profile"] == "rink" and _opts(b)["magnus_k"] == pytest.approx(0.2)
    shift = b.prediction["x_cm"] - a.prediction["x_cm"]
    assert abs(shift) > 0.2  # the Magnus force of a spinning wrist shot at 6 m

    rc, out, _ = run(capsys, "rerun", "--session", plain, "--profile", "rink", "--data", data, "--json")
    assert rc == 0 and json.loads(out) == {"updated": 1, "model": "model profile 'rink'", "profile": "rink"}
    with open_store(data) as store:
        a2 = list_shots(store, plain)[0]
    assert _opts(a2)["profile"] == "rink"
    # re-flown from the launch state fitted under the default model: within a millimetre of the import
    assert a2.prediction["x_cm"] == pytest.approx(b.prediction["x_cm"], abs=0.1)
    assert a2.prediction["sigma_x_cm"] > 0  # the 1 sigma ellipse follows the model
    rc, out, _ = run(capsys, "rerun", "--data", data)  # each shot back to its session's own model
    assert rc == 0 and "re-ran the model on 2 shot(s) with each session's model" in out
    with open_store(data) as store:
        a3, b3 = list_shots(store, plain)[0], list_shots(store, prof)[0]
    assert _opts(a3).get("profile") is None and a3.prediction["x_cm"] == pytest.approx(a.prediction["x_cm"])
    assert _opts(b3)["profile"] == "rink"


def test_watch_imports_with_the_profile_of_the_session_when_each_file_lands(tmp_path):
    """watch_loop (what `puckapp watch` and the TUI run) reads the session's model per file: a profile
    set on the session while watching applies from the next file."""
    from puckapp.store import SessionEdit, edit_session
    from puckapp.store.watch import Assignment, watch_loop

    data, plain, _ = _demo_store(tmp_path)
    folder = tmp_path / "incoming"
    folder.mkdir()
    files = sorted(DEMO.glob("s1_alex_wrist_near_0[36].csv"))
    stop = threading.Event()
    landed = []
    done = threading.Event()

    def on_outcome(o) -> None:
        landed.append(o)
        done.set()

    with open_store(data) as store:
        t = threading.Thread(target=watch_loop, args=(store, folder, Assignment(plain, "Alex Tremblay", "wrist", "near"),
                                                     stop, on_outcome), kwargs={"settle_s": 0.1, "poll_s": 0.02})
        t.start()
        try:
            for i, f in enumerate(files):
                done.clear()
                if i == 1:
                    with open_store(data) as other:  # staff set the profile meanwhile (another connection)
                        assert _opts(list_shots(other, plain)[0]).get("profile") is None
                        res = edit_session(other, plain, SessionEdit(profile="rink"))
                        assert res.profile_changed and res.reanalysed == 1  # the first shot follows
                shutil.copy(f, folder / f.name)
                assert done.wait(60), "the file was not imported"
        finally:
            stop.set()
            t.join(30)
        shots = {s.id: s for s in list_shots(store, plain)}
    first, second = (shots[o.shot_id] for o in landed)
    assert [o.status for o in landed] == ["ok", "ok"]
    assert _opts(first)["profile"] == "rink" and _opts(second)["profile"] == "rink"
    assert second.batch_id != first.batch_id  # imported by the watch, not re-analysed by the edit


# ------------------------------------------------------------------------------ validate, export, report

def test_validate_export_and_reports_name_the_profile(profile_store, tmp_path, capsys):
    from pypdf import PdfReader

    from puckapp.report.export import read_export

    data, ids, _ = profile_store
    b = ids["B"]
    rc, out, _ = run(capsys, "validate", "--session", b, "--data", data, "--json")
    before = json.loads(out)
    assert before["profile"] is None and before["models"] == ["default"] and before["model"].startswith("default model")
    run(capsys, "session", "edit", b, "--profile", "rink", "--data", data)
    rc, out, _ = run(capsys, "validate", "--session", b, "--data", data, "--json")
    after = json.loads(out)
    assert rc == 0 and after["profile"] == "rink" and after["models"] == ["rink"]
    assert after["model"].startswith("calibrated model profile 'rink'")
    assert after["mae_total_cm"] < 0.5 * before["mae_total_cm"]  # close to the truth's lift and Magnus force

    out_csv = tmp_path / "shots.csv"
    assert run(capsys, "export", "--all", "--format", "csv", "--out", out_csv, "--data", data)[0] == 0
    df = read_export(out_csv)
    mine = df[df.session_id == b]
    assert set(mine.model_profile) == {"rink"} and (mine.model_magnus_k == 0.2).all()
    assert df[df.session_id == ids["A"]].model_profile.isna().all()
    assert (mine.predicted_sigma_x_cm > 0).all() and mine.predicted_corr.between(-1, 1).all()

    pdf = tmp_path / "staff.pdf"
    rc, _, _ = run(capsys, "report", "--player", "Ana Lindqvist", "--session", b, "--staff", "--out", pdf,
                   "--data", data)
    text = " ".join(page.extract_text() for page in PdfReader(str(pdf)).pages)
    flat = " ".join(text.split())
    assert rc == 0 and "calibrated model profile 'rink'" in flat and f"on session {ids['A']}" in flat
    assert "Magnus k 0.200" in flat and "fitted" in flat
    # the position's accuracy (validated model error), and the per-shot σ said for what it is (issue 21)
    assert "known to about ±" in flat and "counts only the cameras' marker noise" in flat, flat[:3000]
    assert "Per-shot uncertainty beside the group's dispersion" in flat
    assert "Model error against per-shot uncertainty" in flat
    pdf_a = tmp_path / "player_a.pdf"
    run(capsys, "report", "--player", "Ana Lindqvist", "--session", ids["A"], "--out", pdf_a, "--data", data)
    flat_a = " ".join(" ".join(p.extract_text() for p in PdfReader(str(pdf_a)).pages).split())
    assert "Model default model" in flat_a and "profile" not in flat_a
