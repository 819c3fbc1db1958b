"""Players, sessions and target setups: CRUD, validation and the wording of lookup errors."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from puckapp.errors import PuckappError
from puckapp.store import (
    capture_path_for,
    Store,
    TargetSpec,
    add_player,
    add_shot,
    add_target,
    create_session,
    delete_player,
    delete_session,
    edit_player,
    get_player,
    get_session,
    get_target,
    list_players,
    list_sessions,
    list_shots,
    open_store,
    parse_target,
)


@pytest.fixture
def store(tmp_path: Path, open_engine_store) -> Iterator[Store]:
    with open_engine_store(tmp_path / "data") as s:
        yield s


def _session(store: Store, **kw) -> int:
    kw.setdefault("date", "2024-01-31")
    kw.setdefault("targets", [TargetSpec("near", (2.0, 7.5, 0.76))])
    return create_session(store, **kw).id


def _shot(store: Store, tmp_path: Path, player: str, session_id: int, content: bytes) -> int:
    cap = tmp_path / f"cap-{content.hex()[:8]}.c3d"
    cap.write_bytes(content)
    return add_shot(store, player=player, session_id=session_id, shot_type="wrist", target="near",
                    capture_path=cap, analysis={"launch": {}}, model_options={})


def test_player_add_get_list(store: Store) -> None:
    a = add_player(store, "  Zoe ", "r", notes="left wing")
    b = add_player(store, "adam", "L")
    assert (a.name, a.hand, a.notes, a.n_shots) == ("Zoe", "R", "left wing", 0)
    assert [p.name for p in list_players(store)] == ["adam", "Zoe"]  # case-insensitive order
    assert get_player(store, "ZOE") == a
    assert get_player(store, b.id) == b
    assert a.created_at.endswith("+00:00")


def test_player_names_unique_ignoring_case(store: Store) -> None:
    add_player(store, "Alice", "L")
    with pytest.raises(PuckappError, match="a player named 'Alice' already exists"):
        add_player(store, "ALICE", "R")
    assert len(list_players(store)) == 1


@pytest.mark.parametrize("name,hand,msg", [("", "L", "must not be empty"), ("X", "Q", "hand must be L or R"),
                                           ("a\nb", "L", "one line")])
def test_player_validation(store: Store, name: str, hand: str, msg: str) -> None:
    with pytest.raises(PuckappError, match=msg):
        add_player(store, name, hand)
    assert list_players(store) == []


def test_unknown_player_message_lists_known(store: Store) -> None:
    with pytest.raises(PuckappError) as info:
        get_player(store, "X")
    assert str(info.value) == "no player named 'X'; no players yet"
    add_player(store, "B", "L")
    add_player(store, "A", "R")
    with pytest.raises(PuckappError) as info:
        get_player(store, "X")
    assert str(info.value) == "no player named 'X'; known: A, B"


def test_player_edit(store: Store) -> None:
    add_player(store, "Alice", "L", "n1")
    add_player(store, "Bob", "R")
    edited = edit_player(store, "alice", name="Alicia", hand="R")
    assert (edited.name, edited.hand, edited.notes) == ("Alicia", "R", "n1")
    assert edit_player(store, "Alicia", notes="").notes == ""
    assert edit_player(store, "Alicia", name="ALICIA").name == "ALICIA"  # case change of itself is fine
    with pytest.raises(PuckappError, match="a player named 'Bob' already exists"):
        edit_player(store, "ALICIA", name="bob")
    with pytest.raises(PuckappError, match="no player named 'Carl'"):
        edit_player(store, "Carl", hand="L")


def test_player_delete_refused_with_shots_unless_forced(store: Store, tmp_path: Path) -> None:
    add_player(store, "Alice", "L")
    add_player(store, "Empty", "R")
    sid = _session(store)
    shot_id = _shot(store, tmp_path, "Alice", sid, b"one")
    copy = capture_path_for(store, list_shots(store)[0])  # PostgreSQL: the local cached copy
    assert copy.is_file()
    assert delete_player(store, "Empty") == 0
    with pytest.raises(PuckappError, match=r"player 'Alice' has 1 shot\(s\)"):
        delete_player(store, "Alice")
    assert get_player(store, "Alice").n_shots == 1
    assert delete_player(store, "alice", force=True) == 1
    assert list_players(store) == [] and list_shots(store) == []
    assert not copy.exists()
    if store.is_pg:
        assert store.conn.execute("SELECT count(*) AS n FROM captures").scalar() == 0
    assert shot_id == 1


def test_session_with_conditions_density_and_targets(store: Store) -> None:
    calls = []

    def rho(t: float, rh: float, p: float) -> float:
        calls.append((t, rh, p))
        return 1.25

    s = create_session(store, date="2024-01-31", facility="McConnell Arena", temperature_c=5,
                       humidity_pct=60, pressure_pa=101000, density_fn=rho, reference_marker="REF",
                       notes="n", targets=[TargetSpec("near", (2, 7.5, 0.76)),
                                           TargetSpec("far", (2, 15, 0.76), 0.3, 0.8)])
    assert calls == [(5.0, 60.0, 101000.0)]
    assert s.air_density == 1.25 and s.reference_marker == "REF" and s.facility == "McConnell Arena"
    near, far = s.targets
    assert (near.name, near.offset, near.diameter_m, near.height_m) == ("near", (2.0, 7.5, 0.76), 0.327, 0.76)
    assert (far.diameter_m, far.height_m) == (0.3, 0.8)
    assert get_session(store, s.id) == s
    assert get_target(store, s.id, "FAR") == far


def test_given_density_wins_and_no_function_means_null(store: Store) -> None:
    s1 = create_session(store, date="2024-01-01", temperature_c=5, humidity_pct=50, pressure_pa=1e5,
                        air_density=1.3, density_fn=lambda *a: 9.0)
    s2 = create_session(store, date="2024-01-02", temperature_c=5, humidity_pct=50, pressure_pa=1e5)
    s3 = create_session(store, date="2024-01-03", density_fn=lambda *a: 9.0)
    assert (s1.air_density, s2.air_density, s3.air_density) == (1.3, None, None)
    assert [s.id for s in list_sessions(store)] == [s3.id, s2.id, s1.id]  # newest first


@pytest.mark.parametrize("kw,msg", [
    ({"date": "31/01/2024"}, "ISO date"),
    ({"date": "2024-02-30"}, "ISO date"),
    ({"date": "20240131"}, "ISO date"),
    ({"temperature_c": 5}, "missing: humidity, pressure"),
    ({"temperature_c": 5, "humidity_pct": 101, "pressure_pa": 1e5}, "humidity must be between 0 and 100"),
    ({"temperature_c": 5, "humidity_pct": 50, "pressure_pa": 0}, "pressure must be > 0"),
    ({"temperature_c": 5, "humidity_pct": 50, "pressure_pa": 1013}, "give pascals"),
    ({"temperature_c": 278, "humidity_pct": 50, "pressure_pa": 1e5}, "temperature must be between"),
    ({"air_density": 12.0}, "air density"),
    ({"targets": [TargetSpec("near", (0, 1, 0)), TargetSpec("NEAR", (0, 2, 0))]}, "repeated: NEAR, near"),
    ({"targets": [TargetSpec("near", (0, 1, 0), diameter_m=0)]}, "must be > 0"),
    ({"targets": [TargetSpec("near", (0, float("nan"), 0))]}, "finite"),
])
def test_session_validation(store: Store, kw: dict, msg: str) -> None:
    kw.setdefault("date", "2024-01-31")
    with pytest.raises(PuckappError, match=msg):
        create_session(store, **kw)
    assert list_sessions(store) == []


def test_unknown_session_and_target_messages(store: Store) -> None:
    sid = _session(store)
    with pytest.raises(PuckappError) as info:
        get_session(store, 7)
    assert str(info.value) == "no session 7"
    with pytest.raises(PuckappError) as info:
        get_target(store, sid, "far")
    assert str(info.value) == f"session {sid} has no target 'far'; its targets: near"


def test_add_target_unique_per_session(store: Store) -> None:
    s1, s2 = _session(store), _session(store)
    far = add_target(store, s1, TargetSpec("far", (2, 15, 0.76)))
    assert far.session_id == s1 and [t.name for t in get_session(store, s1).targets] == ["near", "far"]
    add_target(store, s2, TargetSpec("far", (0, 15, 0)))  # same name in another session is fine
    with pytest.raises(PuckappError, match=f"session {s1} already has a target 'far'"):
        add_target(store, s1, TargetSpec("Far", (0, 0, 0)))
    with pytest.raises(PuckappError, match="no session 99"):
        add_target(store, 99, TargetSpec("x", (0, 0, 0)))


def test_delete_session(store: Store, tmp_path: Path) -> None:
    add_player(store, "A", "L")
    empty, used = _session(store), _session(store)
    _shot(store, tmp_path, "A", used, b"x")
    assert delete_session(store, empty) == 0
    with pytest.raises(PuckappError, match=f"session {used} has 1 shot"):
        delete_session(store, used)
    assert delete_session(store, used, force=True) == 1
    assert list_sessions(store) == [] and store.conn.execute("SELECT count(*) FROM targets").scalar() == 0


def test_parse_target() -> None:
    t = parse_target("near:2,7.5,-0.76", 0.3, 0.7)
    assert t == TargetSpec("near", (2.0, 7.5, -0.76), 0.3, 0.7)
    for bad in ("near", "near:1,2", "near:1,2,x", ":1,2,3", "near:1,2,3,4"):
        with pytest.raises(PuckappError, match="NAME:DX,DY,DZ"):
            parse_target(bad)
