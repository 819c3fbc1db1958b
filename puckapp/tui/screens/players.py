"""Players: list, add, edit, delete (with confirmation)."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import Footer, Static

from puckapp.store import Player, add_player, delete_player, edit_player, list_players
from puckapp.tui.components.fit_table import Col, FitTable
from puckapp.tui.components.modals import ConfirmModal, PlayerInput, PlayerModal
from puckapp.tui.components.nav import NavBar
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.text import markup_safe

HAND = {"L": "left", "R": "right"}


class PlayersTable(FitTable):
    """Players sorted by name (Unicode-aware); a name is never wrapped, at most cut with an ellipsis."""

    COLUMNS = (Col("id", "id", 4), Col("name", "name", 14, flex=1, want=40), Col("hand", "shoots", 6),
               Col("shots", "shots", 5), Col("notes", "notes", 8, flex=2))


class PlayersScreen(MainScreen):
    MODE = "players"
    BINDINGS = [
        Binding("a", "add", "Add"), Binding("e", "edit", "Edit"), Binding("d", "delete", "Delete"),
        Binding("r", "reload", "Reload", show=False),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.players: list[Player] = []

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        yield Static("Players", classes="screen-title")
        yield PlayersTable(id="players")
        yield Static("", id="players-empty", classes="hint")
        yield Footer()

    def reload(self) -> None:
        self.papp.background(lambda: self.papp.core.run(list_players), self._fill, what="players")

    def action_reload(self) -> None:
        self.reload()

    def _fill(self, players: list[Player]) -> None:
        self.players = players
        table = self.query_one("#players", PlayersTable)
        table.set_rows([(str(p.id), (str(p.id), p.name, HAND.get(p.hand, p.hand), str(p.n_shots), p.notes))
                        for p in players])
        self.query_one("#players-empty", Static).update(
            "" if players else "No players yet: press [b]a[/] to add one.")

    def selected(self) -> Player | None:
        table = self.query_one("#players", PlayersTable)
        if not self.players or table.row_count == 0:
            return None
        return self.players[min(table.cursor_row, len(self.players) - 1)]

    def action_add(self) -> None:
        core = self.papp.core

        def done(p: Player | None) -> None:
            if p is not None:
                self._saved(f"Added {p.name} ({p.hand})")
        self.app.push_screen(PlayerModal("Add a player", save=lambda v: core.run(add_player, v.name, v.hand,
                                                                                 v.notes)), done)

    def action_edit(self) -> None:
        p = self.selected()
        if p is None:
            self.app.notify("No player selected", severity="warning")
            return

        core = self.papp.core

        def save(v: PlayerInput) -> Player:
            return core.run(edit_player, p.id, name=v.name, hand=v.hand, notes=v.notes)

        def done(q: Player | None) -> None:
            if q is not None:
                self._saved(f"Saved {q.name} ({q.hand})")
        self.app.push_screen(PlayerModal(f"Edit {markup_safe(p.name)}", p.name, p.hand, p.notes, save=save), done)

    def action_delete(self) -> None:
        p = self.selected()
        if p is None:
            self.app.notify("No player selected", severity="warning")
            return
        extra = f" and their {p.n_shots} shot(s)" if p.n_shots else ""

        def done(yes: bool | None) -> None:
            if yes:
                self.papp.background(lambda: self.papp.core.run(delete_player, p.id, force=bool(p.n_shots)),
                                     lambda n: self._saved(f"Deleted {p.name}{extra}"), what="delete player")
        self.app.push_screen(ConfirmModal(f"Delete player {p.name}{extra}? This cannot be undone."), done)

    def _saved(self, message: str) -> None:
        self.app.notify(message, markup=False)
        self.reload()
