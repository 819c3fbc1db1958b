"""Who shot what: session, player, shot type and target selects (Import and Watch screens).

The choices start from what was used last (remembered in the data directory), else the newest
session; every change is remembered again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Label, Select

from puckapp.store import Player, Session
from puckapp.tui.core import end_truncate
from puckapp.tui.text import markup_safe

OPTION_CELLS = 40  # a long name is cut with an ellipsis in a drop-down, never wrapped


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

    def label(self) -> str:
        return ", ".join(str(v) if v is not None else f"no {n}" for n, v in
                         (("player", self.player), ("shot type", self.shot_type), ("target", self.target)))

    def next_label(self) -> str:
        """"Alex Tremblay · wrist · near · session 1" (what goes in "next file → ...")."""
        parts = [str(v) if v is not None else f"no {n}" for n, v in
                 (("player", self.player), ("shot type", self.shot_type), ("target", self.target))]
        return " · ".join(parts) + (f" · session {self.session_id}" if self.session_id is not None else
                                    " · no session")

    def complete(self):
        """The store.watch.Assignment, or None while something is missing."""
        from puckapp.store.watch import Assignment as Complete

        if self.missing:
            return None
        return Complete(int(self.session_id), str(self.player), str(self.shot_type), str(self.target))  # type: ignore[arg-type]


def model_hint(assignment: "Assignment", sessions: dict) -> str:
    """Which model the chosen session's shots are computed with (markup): its profile or the default."""
    session = sessions.get(assignment.session_id) if assignment.session_id is not None else None
    if session is None:
        return ""
    if session.profile:
        return f"model: profile [b]{markup_safe(session.profile)}[/] [dim](the session's)[/]"
    return "model: default [dim](the session has no profile)[/]"


class ShotAssignment(Vertical):
    """Four selects; the target choices follow the session. Posts Changed on any change."""

    DEFAULT_CSS = """
    ShotAssignment { height: auto; }
    ShotAssignment Horizontal { height: auto; }
    ShotAssignment Vertical { height: auto; width: 1fr; }
    ShotAssignment.-inline Label { width: 8; }
    ShotAssignment.-inline Horizontal Horizontal { width: 1fr; }
    ShotAssignment Select { width: 1fr; }
    """

    class Changed(Message):
        def __init__(self, assignment: Assignment) -> None:
            super().__init__()
            self.assignment = assignment

    def __init__(self, *, id: str | None = None, remember: bool = True, inline: bool = False) -> None:
        super().__init__(id=id, classes="-inline" if inline else "")
        self.inline = inline  # labels beside the drop-downs (Watch screen, 80x24)
        self.sessions: dict[int, Session] = {}
        self.players: list[str] = []
        self.remember = remember  # False: a dialog (reassigning a shot) that must not change the defaults
        self._started = not remember

    def compose(self) -> ComposeResult:
        if self.inline:
            yield from self._compose_inline()
            return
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

    def _compose_inline(self) -> ComposeResult:
        with Horizontal():
            yield Label("Player")
            yield Select([], prompt="choose a player", id="a-player", compact=True)
        with Horizontal():
            yield Label("Session")
            yield Select([], prompt="choose a session", id="a-session", compact=True)
        with Horizontal():
            with Horizontal():
                yield Label("Type")
                yield Select([("wrist", "wrist"), ("slap", "slap")], prompt="wrist or slap", id="a-type",
                             compact=True)
            with Horizontal():
                yield Label("Target")
                yield Select([], prompt="choose a target", id="a-target", compact=True)

    def _remembered(self) -> dict:
        return getattr(self.app, "settings", {}) or {}

    def set_choices(self, sessions: Sequence[Session], players: Sequence[Player]) -> None:
        """Refill the session and player lists, keeping the current choice where it still exists;
        the first time, start from the remembered choices (else the newest session)."""
        self.sessions = {s.id: s for s in sessions}
        s_sel = self.query_one("#a-session", Select)
        p_sel = self.query_one("#a-player", Select)
        t_sel = self.query_one("#a-type", Select)
        keep_s, keep_p = s_sel.value, p_sel.value
        keep_t = self.query_one("#a-target", Select).value
        had_session = keep_s is not Select.NULL  # chosen here before: never replaced by another
        if not self._started:
            had_session = False
            mem = self._remembered()
            keep_s, keep_p = mem.get("last_session", keep_s), mem.get("last_player", keep_p)
            keep_t = mem.get("last_target", keep_t)
            if mem.get("last_shot_type") in ("wrist", "slap") and t_sel.value is Select.NULL:
                with self.prevent(Select.Changed):
                    t_sel.value = mem["last_shot_type"]
            self._started = True
        with self.prevent(Select.Changed):
            s_sel.set_options([(markup_safe(end_truncate(f"{s.id}: {s.date} {s.facility}".strip(), OPTION_CELLS)),
                                s.id) for s in sessions])
            p_sel.set_options([(markup_safe(end_truncate(p.name, OPTION_CELLS - 4) + f" ({p.hand})"), p.name)
                               for p in players])
            if keep_s in self.sessions:
                s_sel.value = keep_s
            elif sessions and not had_session:
                s_sel.value = sessions[0].id  # the newest session (list_sessions: newest first)
            elif s_sel.value is not Select.NULL and s_sel.value not in self.sessions:
                s_sel.clear()
            # a session chosen here and since deleted stays unchosen: nothing moves to another by itself
            if keep_p in {p.name for p in players}:
                p_sel.value = keep_p
        self._fill_targets(keep_t)
        self.players = [p.name for p in players]
        self.post_message(self.Changed(self.value()))

    def _fill_targets(self, keep=None) -> None:
        t_sel = self.query_one("#a-target", Select)
        keep = t_sel.value if keep is None else keep
        sid = self.query_one("#a-session", Select).value
        session = self.sessions.get(sid) if isinstance(sid, int) else None
        names = [t.name for t in session.targets] if session else []
        with self.prevent(Select.Changed):
            t_sel.set_options([(markup_safe(end_truncate(n, OPTION_CELLS)), n) for n in names])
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

    def set_disabled(self, disabled: bool) -> None:
        for sel in self.query(Select):
            sel.disabled = disabled

    def on_select_changed(self, event: Select.Changed) -> None:
        event.stop()
        if event.select.id == "a-session":
            self._fill_targets()
        a = self.value()
        remember = getattr(self.app, "remember", None) if self.remember else None
        if callable(remember):
            remember(last_session=a.session_id, last_player=a.player, last_shot_type=a.shot_type,
                     last_target=a.target)
        self.post_message(self.Changed(a))
