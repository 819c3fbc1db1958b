"""Players: list, add, edit, delete (with confirmation)."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable, Footer, Static

from puckapp.store import Player, add_player, delete_player, edit_player, list_players
from puckapp.tui.components.modals import ConfirmModal, PlayerInput, PlayerModal
from puckapp.tui.components.nav import NavBar
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.text import markup_safe

HAND = {"L": "left", "R": "right"}


class PlayersScreen(MainScreen):
    MODE = "players"
    BINDINGS = [
        Binding("a", "add", "Add"), Binding("e", "edit", "Edit"), Binding("d", "delete", "Delete"),
        Binding("r", "reload", "Reload"),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.players: list[Player] = []

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        yield Static("Players", classes="screen-title")
        table = DataTable(id="players", cursor_type="row", zebra_stripes=True)
        table.add_columns("id", "name", "shoots", "shots", "notes")
        yield table
        yield Static("", id="players-empty", classes="hint")
        yield Footer()

    def reload(self) -> None:
        self.papp.background(lambda: self.papp.core.run(list_players), self._fill, what="players")

    def action_reload(self) -> None:
        self.reload()

    def _fill(self, players: list[Player]) -> None:
        self.players = players
        table = self.query_one("#players", DataTable)
        row = table.cursor_row
        table.clear()
        for p in players:
            table.add_row(str(p.id), markup_safe(p.name), HAND.get(p.hand, p.hand), str(p.n_shots), markup_safe(p.notes),
                          key=str(p.id))
        if players:
            table.move_cursor(row=min(row, len(players) - 1))
        self.query_one("#players-empty", Static).update(
            "" if players else "No players yet: press [b]a[/] to add one.")

    def selected(self) -> Player | None:
        table = self.query_one("#players", DataTable)
        if not self.players or table.row_count == 0:
            return None
        return self.players[min(table.cursor_row, len(self.players) - 1)]

    def action_add(self) -> None:
        def done(result: PlayerInput | None) -> None:
            if result is None:
                return
            self.papp.background(lambda: self.papp.core.run(add_player, result.name, result.hand, result.notes),
                                 lambda p: self._saved(f"Added {p.name} ({p.hand})"), what="add player")
        self.app.push_screen(PlayerModal("Add a player"), done)

    def action_edit(self) -> None:
        p = self.selected()
        if p is None:
            self.app.notify("No player selected", severity="warning")
            return

        def done(result: PlayerInput | None) -> None:
            if result is None:
                return
            self.papp.background(
                lambda: self.papp.core.run(edit_player, p.id, name=result.name, hand=result.hand, notes=result.notes),
                lambda q: self._saved(f"Saved {q.name} ({q.hand})"), what="edit player")
        self.app.push_screen(PlayerModal(f"Edit {markup_safe(p.name)}", p.name, p.hand, p.notes), done)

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
        self.app.push_screen(ConfirmModal(f"Delete player {markup_safe(p.name)}{extra}? This cannot be undone."), done)

    def _saved(self, message: str) -> None:
        self.app.notify(message, markup=False)
        self.reload()
