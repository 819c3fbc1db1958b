"""One-key dialogs for the last shot (Watch screen): exclude with a quick pick of common reasons,
reassign to a player picked from a list filtered by typing (any script: "李", "max"), and set the
session's shooting order. Each returns its choice on Enter (or a digit) and nothing on escape."""

from __future__ import annotations

import unicodedata
from collections.abc import Sequence

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Input, Label, OptionList, SelectionList, Static
from textual.widgets.option_list import Option

from puckapp.tui.components.fields import TextField
from puckapp.tui.core import end_truncate

COMMON_REASONS: tuple[str, ...] = (
    "stick touched the puck markers",
    "puck markers lost or swapped",
    "wrong player or shot type",
    "not a real shot (test, fumble)",
    "puck deflected before the target",
)
NAME_CELLS = 44  # a long name is cut with an ellipsis in lists


def fold(text: str) -> str:
    """Text for matching: case-folded, accents dropped (Zoë ~ zoe), any script kept as it is."""
    decomposed = unicodedata.normalize("NFKD", text.casefold())
    return "".join(c for c in decomposed if not unicodedata.combining(c))


def filter_names(names: Sequence[str], typed: str) -> list[str]:
    """Names matching what was typed: those starting with it first, then those containing it (any
    word, any script), in their given order."""
    t = fold(typed.strip())
    if not t:
        return list(names)
    starts = [n for n in names if fold(n).startswith(t)]
    inside = [n for n in names if n not in starts and t in fold(n)]
    return starts + inside


class FilterField(TextField):
    """The filter of a ListPick: while it is empty, a digit 1-9 picks the numbered choice at once."""

    async def _on_key(self, event) -> None:
        ch = event.character
        if not self.value and ch and ch in "123456789" and isinstance(self.screen, ListPick):
            event.stop()
            event.prevent_default()
            self.screen.pick_number(int(ch))
            return
        await super()._on_key(event)


class ListPick(ModalScreen[str | None]):
    """A filter field over a list: typing narrows the list, ↑/↓ move, Enter picks the highlighted one."""

    BINDINGS = [Binding("escape", "dismiss_none", "Cancel"), Binding("up", "move(-1)", show=False),
                Binding("down", "move(1)", show=False)]

    def __init__(self, title: str, choices: Sequence[str], *, hint: str = "", placeholder: str = "",
                 free_text: bool = False, current: str | None = None) -> None:
        super().__init__()
        self.title_text = title
        self.choices = list(choices)
        self.hint = hint
        self.placeholder = placeholder
        self.free_text = free_text  # Enter with typed text and no match returns the text itself
        self.current = current

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog quick"):
            yield Label(self.title_text, classes="dialog-title", markup=False)
            yield FilterField("", placeholder=self.placeholder, id="pick-filter")
            yield OptionList(id="pick-list", compact=True)
            yield Static(self.hint, classes="hint", markup=False)

    def on_mount(self) -> None:
        self._fill("")
        self.query_one("#pick-filter", Input).focus()

    def shown(self) -> list[str]:
        return list(self._shown)

    def _fill(self, typed: str) -> None:
        self._shown = filter_names(self.choices, typed)
        ol = self.query_one("#pick-list", OptionList)
        ol.clear_options()
        ol.add_options([Option(end_truncate(f"{i}  {c}" if i <= 9 and not typed else c, NAME_CELLS), id=str(k))
                        for k, (i, c) in enumerate(((i, c) for i, c in enumerate(self._shown, 1)))])
        if self._shown:
            start = self._shown.index(self.current) if self.current in self._shown and not typed else 0
            ol.highlighted = start

    def on_input_changed(self, event: Input.Changed) -> None:
        self._fill(event.value)

    def action_move(self, step: int) -> None:
        ol = self.query_one("#pick-list", OptionList)
        if self._shown:
            ol.highlighted = max(0, min(len(self._shown) - 1, (ol.highlighted or 0) + step))

    def on_input_submitted(self, event: Input.Submitted) -> None:
        ol = self.query_one("#pick-list", OptionList)
        typed = event.value.strip()
        if self._shown and ol.highlighted is not None and not (self.free_text and typed and
                                                               fold(typed) not in fold(self._shown[ol.highlighted])):
            self.dismiss(self._shown[ol.highlighted])
        elif self.free_text and typed:
            self.dismiss(typed)

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(self._shown[int(event.option.id or 0)])

    def pick_number(self, n: int) -> None:
        """A digit picks the numbered choice while nothing is typed (one key plus a choice)."""
        if 0 < n <= len(self._shown):
            self.dismiss(self._shown[n - 1])

    def action_dismiss_none(self) -> None:
        self.dismiss(None)


def exclude_pick(shot_label: str, previous: str | None = None) -> ListPick:
    reasons = list(COMMON_REASONS)
    if previous and previous not in reasons:
        reasons.insert(0, previous)
    return ListPick(f"Exclude {shot_label}: why?", reasons, free_text=True,
                    placeholder="type a reason, or pick one (1-5, ↑/↓ Enter)",
                    hint="Enter picks the highlighted reason, or keeps what you typed if no reason matches; "
                         "esc cancels")


def player_pick(title: str, players: Sequence[str], current: str | None = None) -> ListPick:
    return ListPick(title, players, current=current, placeholder="type to filter, e.g. max, zoe, 李",
                    hint="typing filters (any part of the name, any script); ↑/↓ and Enter pick; esc cancels")


class OrderModal(ModalScreen[list[str] | None]):
    """The session's shooting order: tick the players in the order they shoot (n / b follow it)."""

    BINDINGS = [Binding("escape", "dismiss_none", "Cancel"), Binding("ctrl+s", "save", "Save")]

    def __init__(self, session_id: int, players: Sequence[str], order: Sequence[str]) -> None:
        super().__init__()
        self.session_id = session_id
        self.players = list(players)
        self.order = [p for p in order if p in self.players]

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog quick"):
            yield Label(f"Shooting order, session {self.session_id}", classes="dialog-title")
            yield Static("Tick the players in the order they shoot (space ticks); ctrl+s saves, esc cancels.",
                         classes="hint")
            ordered = self.order + [p for p in self.players if p not in self.order]
            yield SelectionList[str](*[(end_truncate(p, NAME_CELLS), p, p in self.order) for p in ordered],
                                     id="order-list", compact=True)
            yield Static("", id="order-now", classes="hint", markup=False)

    def on_mount(self) -> None:
        self.query_one(SelectionList).focus()
        self._show()

    def on_selection_list_selected_changed(self, event) -> None:
        self._show()

    def _show(self) -> None:
        picked = self.picked()
        self.query_one("#order-now", Static).update(
            "order: " + (" → ".join(picked) if picked else "(none: the player list's order)"))

    def picked(self) -> list[str]:
        return list(self.query_one(SelectionList).selected)

    def action_save(self) -> None:
        self.dismiss(self.picked())

    def action_dismiss_none(self) -> None:
        self.dismiss(None)


def step_player(order: Sequence[str], current: str | None, step: int) -> str | None:
    """The next (step=1) or previous (-1) player in the shooting order, wrapping round."""
    if not order:
        return None
    if current not in order:
        return order[0] if step > 0 else order[-1]
    return order[(list(order).index(current) + step) % len(order)]
