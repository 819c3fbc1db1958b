"""Who shot what: session, player, shot type and target selects (Import and Watch screens)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Label, Select

from puckapp.store import Player, Session
from puckapp.tui.text import markup_safe


@dataclass(frozen=True)
class Assignment:
    session_id: int | None
    player: str | None
    shot_type: str | None
    target: str | None

    @property
    def missing(self) -> list[str]:
        return [n for n, v in (("session", self.session_id), ("player", self.player),
                               ("shot type", self.shot_type), ("target", self.target)) if v is None]


class ShotAssignment(Vertical):
    """Four selects; the target choices follow the session. Posts Changed on any change."""

    DEFAULT_CSS = """
    ShotAssignment { height: auto; }
    ShotAssignment Horizontal { height: auto; }
    ShotAssignment Vertical { height: auto; width: 1fr; }
    """

    class Changed(Message):
        def __init__(self, assignment: Assignment) -> None:
            super().__init__()
            self.assignment = assignment

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.sessions: dict[int, Session] = {}

    def compose(self) -> ComposeResult:
        with Horizontal():
            with Vertical():
                yield Label("Session")
                yield Select([], prompt="choose a session", id="a-session", compact=True)
            with Vertical():
                yield Label("Player")
                yield Select([], prompt="choose a player", id="a-player", compact=True)
        with Horizontal():
            with Vertical():
                yield Label("Shot type")
                yield Select([("wrist", "wrist"), ("slap", "slap")], prompt="wrist or slap", id="a-type", compact=True)
            with Vertical():
                yield Label("Target")
                yield Select([], prompt="choose a target", id="a-target", compact=True)

    def set_choices(self, sessions: Sequence[Session], players: Sequence[Player]) -> None:
        """Refill the session and player lists, keeping the current choice where it still exists."""
        self.sessions = {s.id: s for s in sessions}
        s_sel = self.query_one("#a-session", Select)
        p_sel = self.query_one("#a-player", Select)
        keep_s, keep_p = s_sel.value, p_sel.value
        s_sel.set_options([(markup_safe(f"{s.id}: {s.date} {s.facility}".strip()), s.id) for s in sessions])
        p_sel.set_options([(markup_safe(f"{p.name} ({p.hand})"), p.name) for p in players])
        if keep_s in self.sessions:
            s_sel.value = keep_s
        elif len(sessions) == 1:
            s_sel.value = sessions[0].id
        if keep_p in {p.name for p in players}:
            p_sel.value = keep_p
        self._fill_targets()

    def _fill_targets(self) -> None:
        t_sel = self.query_one("#a-target", Select)
        keep = t_sel.value
        sid = self.query_one("#a-session", Select).value
        session = self.sessions.get(sid) if isinstance(sid, int) else None
        names = [t.name for t in session.targets] if session else []
        t_sel.set_options([(markup_safe(n), n) for n in names])
        if keep in names:
            t_sel.value = keep
        elif len(names) == 1:
            t_sel.value = names[0]

    def value(self) -> Assignment:
        def get(sel_id: str):
            v = self.query_one(sel_id, Select).value
            return None if v is Select.NULL else v
        return Assignment(get("#a-session"), get("#a-player"), get("#a-type"), get("#a-target"))

    def select(self, *, session_id=None, player=None, shot_type=None, target=None) -> None:
        """Set choices programmatically (command palette, tests)."""
        if session_id is not None:
            self.query_one("#a-session", Select).value = session_id
            self._fill_targets()
        if player is not None:
            self.query_one("#a-player", Select).value = player
        if shot_type is not None:
            self.query_one("#a-type", Select).value = shot_type
        if target is not None:
            self.query_one("#a-target", Select).value = target

    def on_select_changed(self, event: Select.Changed) -> None:
        event.stop()
        if event.select.id == "a-session":
            self._fill_targets()
        self.post_message(self.Changed(self.value()))
