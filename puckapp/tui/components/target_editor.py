"""Target setup rows (Appendix C): name, offset c from the reference marker (m), diameter, height.

Type a target in the row and ctrl+t adds it; enter on a target in the table loads it into the row to
change it (ctrl+t then saves the change); delete removes the selected one (not one with shots).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from rich.markup import escape
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Button, DataTable, Input, Label, Static

from puckapp.errors import PuckappError
from puckapp.store import DEFAULT_TARGET_DIAMETER_M, DEFAULT_TARGET_HEIGHT_M, TargetSpec
from puckapp.store.models import check_target_spec
from puckapp.tui.components.fields import TextField

FIELDS: tuple[tuple[str, str, str], ...] = (
    ("t-name", "name", "e.g. near"), ("t-dx", "cx m", "e.g. 2.0"), ("t-dy", "cy m", "e.g. 6.0"),
    ("t-dz", "cz m", "e.g. 0.76"), ("t-dia", "diameter m", "e.g. 0.327"), ("t-height", "height m", "e.g. 0.76"),
)
DEFAULTS = {"t-dia": f"{DEFAULT_TARGET_DIAMETER_M}", "t-height": f"{DEFAULT_TARGET_HEIGHT_M}"}


@dataclass(frozen=True)
class TargetEntry:
    """A target in the editor: its spec, and for a stored target its id, stored name and shot count."""

    spec: TargetSpec
    target_id: int | None = None
    stored_name: str | None = None
    n_shots: int = 0


def _num(v: float) -> str:
    return f"{v:g}"


class TargetEditor(Vertical):
    """Posts Changed with the targets plus the one being typed (for the live sketch)."""

    DEFAULT_CSS = """
    TargetEditor { height: auto; }
    TargetEditor Horizontal { height: auto; }
    TargetEditor .field { width: 1fr; height: auto; }
    TargetEditor #t-name-box { width: 2fr; }
    TargetEditor DataTable { height: auto; max-height: 6; }
    TargetEditor #t-error { height: auto; color: $error; }
    """
    BINDINGS = [Binding("ctrl+t", "add_target", "Add / update the target row"),
                Binding("delete", "remove_target", "Remove the selected target", show=False)]

    class Changed(Message):
        def __init__(self, targets: list[TargetSpec], draft: TargetSpec | None) -> None:
            super().__init__()
            self.targets = targets
            self.draft = draft

    def __init__(self, *, id: str | None = None, entries: list[TargetEntry] | None = None) -> None:
        super().__init__(id=id)
        self.entries: list[TargetEntry] = list(entries or [])
        self.editing: int | None = None  # index of the entry loaded into the row

    @property
    def targets(self) -> list[TargetSpec]:
        return [e.spec for e in self.entries]

    def compose(self) -> ComposeResult:
        with Horizontal():
            for fid, label, placeholder in FIELDS:
                with Vertical(classes="field", id=f"{fid}-box"):
                    yield Label(label)
                    yield TextField(DEFAULTS.get(fid, ""), placeholder=placeholder, id=fid)
        with Horizontal():
            yield Button("Add target (ctrl+t)", id="add-target", compact=True)
            yield Button("Remove selected (del)", id="remove-target", compact=True)
            yield Static("", id="t-mode", classes="hint")
        yield Static("", id="t-error")
        table = DataTable(id="targets", cursor_type="row", zebra_stripes=True)
        table.add_columns("target", "c = (x, y, z) m", "diameter cm", "height cm", "shots")
        yield table

    def on_mount(self) -> None:
        self._fill()

    def _fill(self) -> None:
        table = self.query_one("#targets", DataTable)
        table.clear()
        for i, e in enumerate(self.entries):
            s = e.spec
            table.add_row(s.name, ", ".join(f"{v:+.3f}" for v in s.offset), f"{100 * s.diameter_m:.1f}",
                          f"{100 * s.height_m:.1f}", str(e.n_shots) if e.target_id is not None else "new",
                          key=str(i))

    def draft(self, *, strict: bool = False) -> TargetSpec | None:
        """The target typed in the row, or None if it is incomplete (strict: raise the problem)."""
        vals = {fid: self.query_one(f"#{fid}", Input).value.strip() for fid, _, _ in FIELDS}
        try:
            if not vals["t-name"]:
                raise PuckappError("give the target a name (e.g. near, far)")
            nums = []
            for fid, label in (("t-dx", "cx"), ("t-dy", "cy"), ("t-dz", "cz"), ("t-dia", "diameter"),
                               ("t-height", "height")):
                try:
                    nums.append(float(vals[fid].replace(",", ".")))
                except ValueError:
                    raise PuckappError(f"target {label} must be a number in metres, got {vals[fid]!r}") from None
            spec = check_target_spec(TargetSpec(vals["t-name"], tuple(nums[:3]), nums[3], nums[4]))  # type: ignore[arg-type]
            if any(i != self.editing and e.spec.name.casefold() == spec.name.casefold()
                   for i, e in enumerate(self.entries)):
                raise PuckappError(f"there is already a target called {spec.name}")
            return spec
        except PuckappError:
            if strict:
                raise
            return None

    def pending_draft(self) -> TargetSpec | None:
        """A complete row that differs from what is in the table (saving the form keeps it)."""
        spec = self.draft()
        if spec is None:
            return None
        if self.editing is not None and self.entries[self.editing].spec == spec:
            return None
        return spec

    def all_targets(self) -> list[TargetEntry]:
        """The entries with a complete row applied (added, or the change to the loaded one)."""
        entries = list(self.entries)
        spec = self.pending_draft()
        if spec is not None:
            if self.editing is not None:
                entries[self.editing] = replace(entries[self.editing], spec=spec)
            else:
                entries.append(TargetEntry(spec))
        return entries

    def _changed(self) -> None:
        self.post_message(self.Changed(self.targets, self.draft()))

    def on_input_changed(self, event: Input.Changed) -> None:
        event.stop()
        self.query_one("#t-error", Static).update("")
        self._changed()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.action_add_target()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        if event.button.id == "add-target":
            self.action_add_target()
        else:
            self.action_remove_target()

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        event.stop()
        i = event.cursor_row
        if not 0 <= i < len(self.entries):
            return
        self.editing = i
        s = self.entries[i].spec
        for fid, value in zip(("t-name", "t-dx", "t-dy", "t-dz", "t-dia", "t-height"),
                              (s.name, *map(_num, s.offset), _num(s.diameter_m), _num(s.height_m))):
            self.query_one(f"#{fid}", Input).value = value
        self.query_one("#add-target", Button).label = f"Update {s.name} (ctrl+t)"
        self.query_one("#t-mode", Static).update(f"changing {escape(s.name)} — ctrl+t saves the change")
        self.query_one("#t-name", Input).focus()

    def _clear_row(self) -> None:
        for fid, _, _ in FIELDS:
            self.query_one(f"#{fid}", Input).value = DEFAULTS.get(fid, "")
        self.editing = None
        self.query_one("#add-target", Button).label = "Add target (ctrl+t)"
        self.query_one("#t-mode", Static).update("")

    def action_add_target(self) -> None:
        try:
            spec = self.draft(strict=True)
        except PuckappError as exc:
            self.query_one("#t-error", Static).update(escape(str(exc)))
            return
        assert spec is not None
        if self.editing is not None:
            self.entries[self.editing] = replace(self.entries[self.editing], spec=spec)
        else:
            self.entries.append(TargetEntry(spec))
        self._fill()
        self._clear_row()
        self.query_one("#t-name", Input).focus()
        self._changed()

    def action_remove_target(self) -> None:
        table = self.query_one("#targets", DataTable)
        if not self.entries or table.row_count == 0:
            return
        i = min(table.cursor_row, len(self.entries) - 1)
        e = self.entries[i]
        if e.n_shots:
            self.query_one("#t-error", Static).update(
                f"{escape(e.spec.name)} has {e.n_shots} shot(s): move or delete them first (Shots, 5)")
            return
        del self.entries[i]
        if self.editing == i:
            self._clear_row()
        elif self.editing is not None and self.editing > i:
            self.editing -= 1
        self._fill()
        self._changed()
