"""Correcting stored data through the store API: move, exclude/include, delete, undo an import, edit
a session (re-analysing what moves), copy a session; the audit log; remembered settings."""

from __future__ import annotations

from pathlib import Path

import pytest

from puckapp.errors import PuckappError
from puckapp.store import (
    SessionEdit,
    TargetChange,
    TargetSpec,
    add_player,
    capture_path_for,
    create_session,
    delete_shots,
    edit_session,
    effective_density,
    exclude_shots,
    get_session,
    get_setting,
    get_shot,
    include_shots,
    last_batch,
    list_audit,
    list_players,
    list_shots,
    move_shots,
    new_session_like,
    open_store,
    set_settings,
    undo_import,
)
from puckapp.store.importer import ModelOptions, import_captures, rerun_model

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"


def demo(pattern: str) -> list[Path]:
    return sorted(DEMO.glob(pattern))


@pytest.fixture
def store(tmp_path, open_engine_store):
    with open_engine_store(tmp_path / "data") as s:
        add_player(s, "Alex Tremblay", "L")
        add_player(s, "Sam Okafor", "R")
        create_session(s, date="2026-11-14", facility="Rink", temperature_c=0.4, humidity_pct=41.0,
                       pressure_pa=101200.0, air_density=1.2883, reference_marker="REF",
                       targets=[TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))])
        create_session(s, date="2026-11-21", reference_marker="REF", targets=[TargetSpec("far", (2.0, 13.5, 0.76))])
        import_captures(s, demo("s1_alex_wrist_near_0[1-5]*"), session_id=1, player="Alex Tremblay",
                        shot_type="wrist", target="near")
        yield s


def state(store):
    """Everything a failed correction must leave as it was."""
    return ([s.to_dict() for s in list_shots(store)], [x.to_dict() for x in (get_session(store, 1),
                                                                            get_session(store, 2))],
            len(list_audit(store)))


def test_move_to_another_player_keeps_the_results_and_is_audited(store):
    before = get_shot(store, 1)
    res = move_shots(store, [1, 2], player="sam okafor")
    assert res.reanalysed == 0
    assert [s.player for s in res.shots] == ["Sam Okafor", "Sam Okafor"]
    assert get_shot(store, 1).prediction == before.prediction
    entry = list_audit(store, entity="shot", entity_id=2)[0]
    assert entry.action == "shot.move" and "Alex Tremblay → Sam Okafor" in entry.summary
    assert entry.details["before"]["1"]["player"] == "Alex Tremblay"


def test_move_to_another_target_re_flies_the_shot(store):
    ok = next(s for s in list_shots(store) if s.status == "ok")
    res = move_shots(store, [ok.id], target="far")
    after = res.shots[0]
    assert res.reanalysed == 1 and after.target == "far"
    # the far target is 7.5 m further: the target centre moves and the impact with it
    assert after.prediction["target_centre_m"][1] == pytest.approx(ok.prediction["target_centre_m"][1] + 7.5)
    assert after.prediction["x_cm"] != pytest.approx(ok.prediction["x_cm"], abs=0.5)


def test_move_to_another_session_keeps_the_target_name_the_session_must_have(store):
    ok = next(s for s in list_shots(store) if s.status == "ok")
    before = state(store)
    with pytest.raises(PuckappError, match="session 2 has no target 'near'; its targets: far"):
        move_shots(store, [ok.id], session_id=2)
    assert state(store) == before
    res = move_shots(store, [ok.id], session_id=2, target="far")
    assert (res.shots[0].session_id, res.shots[0].target, res.reanalysed) == (2, "far", 1)


@pytest.mark.parametrize("kwargs, message", [
    ({"ids": [1, 98, 99], "player": "Sam Okafor"}, "no shots 98, 99"),
    ({"ids": [1], "player": "Nobody"}, "no player named 'Nobody'"),
    ({"ids": [1], "target": "mid"}, "session 1 has no target 'mid'"),
    ({"ids": [1], "session_id": 7}, "no session 7"),
    ({"ids": [1], "shot_type": "snap"}, "shot type must be one of"),
    ({"ids": [1]}, "nothing to change"),
])
def test_bad_moves_change_nothing(store, kwargs, message):
    before = state(store)
    kwargs = dict(kwargs)  # the parameters are shared by both engines' runs of this test
    ids = kwargs.pop("ids")
    with pytest.raises(PuckappError, match=message):
        move_shots(store, ids, **kwargs)
    assert state(store) == before


def test_staff_exclusion_is_kept_apart_from_the_automatic_reasons(store):
    shots = list_shots(store)
    ok = next(s for s in shots if s.status == "ok")
    auto = next(s for s in shots if s.status == "excluded")
    (x,) = exclude_shots(store, [ok.id], "  puck clipped the stick  ")
    assert (x.status, x.manual_exclusion, x.excluded_by_staff, x.exclusions) == (
        "excluded", "puck clipped the stick", True, ())
    assert x.reasons == ("excluded by staff: puck clipped the stick",)
    assert x.to_dict()["manual_exclusion"] == "puck clipped the stick" and x.to_dict()["automatic_status"] == "ok"
    # a model re-run keeps the staff's exclusion
    rerun_model(store, ModelOptions(magnus=True), shot_ids=[ok.id])
    assert get_shot(store, ok.id).status == "excluded"
    # excluding an automatically excluded shot too, then including it: its automatic reasons stay
    exclude_shots(store, [auto.id], "double check")
    (back,) = include_shots(store, [auto.id])
    assert back.status == "excluded" and back.exclusions == auto.exclusions and not back.excluded_by_staff
    with pytest.raises(PuckappError, match=f"shot {auto.id} is not excluded by staff .*insufficient data"):
        include_shots(store, [auto.id])
    (inc,) = include_shots(store, [ok.id])
    assert inc.status == "ok" and inc.manual_exclusion is None
    with pytest.raises(PuckappError, match="exclusion reason must not be empty"):
        exclude_shots(store, [ok.id], "   ")
    actions = [e.action for e in list_audit(store, entity="shot", entity_id=ok.id)]
    assert actions == ["shot.include", "shot.exclude", "shot.import"]


def test_delete_removes_the_rows_and_the_stored_captures(store):
    paths = [capture_path_for(store, i) for i in (1, 2)]
    assert all(p.is_file() for p in paths)
    with pytest.raises(PuckappError, match="no shot 42"):
        delete_shots(store, [1, 42])
    assert len(list_shots(store)) == 5
    delete_shots(store, [1, 2])
    assert [s.id for s in list_shots(store)] == [3, 4, 5]
    assert not any(p.exists() for p in paths)
    assert list_audit(store)[0].action == "shot.delete"


def test_undo_import_removes_the_last_batch_only_and_ids_are_never_reused(store):
    import_captures(store, demo("s1_alex_wrist_near_0[6-7]*"), session_id=1, player="Sam Okafor",
                    shot_type="wrist", target="far")
    batch = last_batch(store)
    assert batch is not None and batch.shot_ids == (6, 7)
    undone = undo_import(store)
    assert undone.shot_ids == (6, 7) and undone.undone_at
    assert [s.id for s in list_shots(store)] == [1, 2, 3, 4, 5]
    assert last_batch(store).shot_ids == (1, 2, 3, 4, 5)
    # a re-import gets new ids: "shot 6" in the audit log always means the undone one
    out = import_captures(store, demo("s1_alex_wrist_near_0[6-7]*"), session_id=1, player="Sam Okafor",
                          shot_type="wrist", target="far")
    assert [o.shot_id for o in out] == [8, 9]
    with pytest.raises(PuckappError, match="no import batch 99"):
        undo_import(store, 99)
    with pytest.raises(PuckappError, match="no shots left"):
        undo_import(store, undone.id)


def test_edit_air_recomputes_density_and_re_analyses_every_shot(store):
    before = {s.id: s for s in list_shots(store)}
    res = edit_session(store, 1, SessionEdit(temperature_c=25.0))
    from puckapp.physics import air_density

    assert res.session.air_density == pytest.approx(air_density(25.0, 41.0, 101200.0))
    assert res.reanalysed == 5
    assert any("air density" in c for c in res.changed)
    for s in list_shots(store):
        assert s.model_options["rho"] == pytest.approx(res.session.air_density)
        if s.status == "ok":  # thinner air: less drag, the impact moves
            assert s.prediction["x_cm"] != before[s.id].prediction["x_cm"]
    # clearing the air: the model's default density is the one used, and said so
    res = edit_session(store, 1, SessionEdit(clear_air=True))
    assert res.session.air_density is None and effective_density(res.session) == (pytest.approx(1.29), True)
    assert res.reanalysed == 5


def test_edit_targets_re_analyses_only_the_shots_at_a_moved_target(store):
    move_shots(store, [5], target="far")
    res = edit_session(store, 1, SessionEdit(edit_targets=(TargetChange("near", offset=(2.0, 6.5, 0.76)),),
                                             add_targets=(TargetSpec("mid", (2.0, 9.0, 0.76)),)))
    assert res.reanalysed == 4  # the four shots at near, not the one at far
    near = [s for s in list_shots(store) if s.target == "near" and s.status == "ok"]
    assert near and all(s.prediction["target_centre_m"][1] == pytest.approx(
        s.extra["analysis"]["reference_position_m"][1] + 6.5) for s in near)
    assert [t.name for t in get_session(store, 1).targets] == ["near", "far", "mid"]
    # a swap of names is one edit and moves nothing
    res = edit_session(store, 1, SessionEdit(edit_targets=(TargetChange("near", new_name="far"),
                                                           TargetChange("far", new_name="near"))))
    assert res.reanalysed == 0 and get_shot(store, 5).target == "near"
    # nothing given: nothing changed, nothing logged
    n = len(list_audit(store))
    assert edit_session(store, 1, SessionEdit(facility="Rink")).changed == ()
    assert len(list_audit(store)) == n


@pytest.mark.parametrize("edit, message", [
    (SessionEdit(remove_targets=("near",)), "target 'near' of session 1 has 5 shot"),
    (SessionEdit(remove_targets=("nope",)), "session 1 has no target 'nope'"),
    (SessionEdit(add_targets=(TargetSpec("NEAR", (0, 1, 0)),)), "repeated: NEAR, near|repeated: near, NEAR"),
    (SessionEdit(date="2026-02-30"), "date must be an ISO date"),
    (SessionEdit(humidity_pct=140.0), "humidity must be between 0 and 100"),
    (SessionEdit(clear_air=True, temperature_c=3.0), "ambiguous"),
])
def test_bad_session_edits_change_nothing(store, edit, message):
    before = state(store)
    with pytest.raises(PuckappError, match=message):
        edit_session(store, 1, edit)
    assert state(store) == before


def test_new_session_like_copies_the_setup(store):
    s = new_session_like(store, 1, date="2026-12-01")
    src = get_session(store, 1)
    assert (s.facility, s.air_density, s.reference_marker) == (src.facility, src.air_density, src.reference_marker)
    assert [(t.name, t.offset, t.diameter_m) for t in s.targets] == [(t.name, t.offset, t.diameter_m)
                                                                     for t in src.targets]
    assert s.n_shots == 0 and s.id == 3
    assert list_audit(store)[0].summary.startswith("created session 3 on 2026-12-01 like session 1")


def test_settings_are_remembered_in_the_data_directory(tmp_path):
    with open_store(tmp_path / "d") as s:
        set_settings(s, {"last_player": "Élodie", "watch_folder": "/captures/today", "watch_settle_s": 2.0})
    with open_store(tmp_path / "d") as s:
        assert get_setting(s, "last_player") == "Élodie" and get_setting(s, "watch_settle_s") == 2.0
        set_settings(s, {"last_player": None})
        assert get_setting(s, "last_player", "none") == "none"
        with pytest.raises(PuckappError, match="unknown setting 'colour'"):
            get_setting(s, "colour")


def test_players_sort_by_a_unicode_aware_key(tmp_path):
    with open_store(tmp_path / "d") as s:
        for name in ("zoe", "Élodie", "eric", "Émile", "Anna", "Ölaf", "bob"):
            add_player(s, name, "L")
        assert [p.name for p in list_players(s)] == ["Anna", "bob", "Élodie", "Émile", "eric", "Ölaf", "zoe"]


def test_exclusion_reasons_name_the_markers_as_the_capture_labels_them(store):
    from puckapp.capture.io import read_capture

    auto = next(s for s in list_shots(store) if s.exclusions and "missing in" in s.exclusions[0])
    labels = read_capture(capture_path_for(store, auto)).labels
    reason = auto.exclusions[0]
    named = reason.split("puck marker(s) ", 1)[1].split(" missing", 1)[0].split(", ")
    assert named and all(n in labels for n in named), (named, labels)
    assert "base_" not in reason and "apex" not in reason


def test_adding_editing_and_deleting_a_player_are_all_audited(tmp_path):
    """Every change to the players is in the log, a new player included (a misspelt name can be traced)."""
    with open_store(tmp_path / "data") as store:
        p = add_player(store, "Zoë Ng", "L", notes="new this week")
        entry = list_audit(store, entity="player", entity_id=p.id)[0]
        assert entry.action == "player.add" and "Zoë Ng" in entry.summary
        assert entry.details == {"name": "Zoë Ng", "hand": "L", "notes": "new this week"}
        with pytest.raises(PuckappError):
            add_player(store, "ZOË NG", "R")  # refused: nothing logged for it
        from puckapp.store.players import delete_player, edit_player

        edit_player(store, p.id, name="Zoe Ng")
        delete_player(store, p.id)
        actions = [e.action for e in list_audit(store, entity="player", entity_id=p.id)]
        assert actions == ["player.delete", "player.edit", "player.add"]
