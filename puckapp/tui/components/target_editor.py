"""Target setup rows (Appendix C): name, offset c from the reference marker (m), diameter, height."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Button, DataTable, Input, Label, Static

from puckapp.errors import PuckappError
from puckapp.store import DEFAULT_TARGET_DIAMETER_M, DEFAULT_TARGET_HEIGHT_M, TargetSpec
from puckapp.store.models import check_target_spec
from puckapp.tui.text import markup_safe

FIELDS: tuple[tuple[str, str, str], ...] = (
    ("t-name", "name", "near"), ("t-dx", "cx m", "2.0"), ("t-dy", "cy m", "6.0"), ("t-dz", "cz m", "0.76"),
    ("t-dia", "diameter m", f"{DEFAULT_TARGET_DIAMETER_M}"), ("t-height", "height m", f"{DEFAULT_TARGET_HEIGHT_M}"),
)


class TargetEditor(Vertical):
    """Type a target in the row, ctrl+t (or the button) adds it; `delete` removes the selected one.
    Posts Changed with the targets added plus the one being typed (for the live sketch)."""

    DEFAULT_CSS = """
    TargetEditor { height: auto; }
    TargetEditor Horizontal { height: auto; }
    TargetEditor .field { width: 1fr; height: auto; }
    TargetEditor #t-name-box { width: 2fr; }
    TargetEditor DataTable { height: auto; max-height: 6; }
    TargetEditor #t-error { height: auto; color: $error; }
    """
    BINDINGS = [Binding("ctrl+t", "add_target", "Add target"),
                Binding("delete", "remove_target", "Remove target", show=False)]

    class Changed(Message):
        def __init__(self, targets: list[TargetSpec], draft: TargetSpec | None) -> None:
            super().__init__()
            self.targets = targets
            self.draft = draft

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.targets: list[TargetSpec] = []

    def compose(self) -> ComposeResult:
        with Horizontal():
            for fid, label, placeholder in FIELDS:
                with Vertical(classes="field", id=f"{fid}-box"):
                    yield Label(label)
                    value = placeholder if fid in ("t-dia", "t-height") else ""
                    yield Input(value, placeholder=placeholder, id=fid, compact=True)
        with Horizontal():
            yield Button("Add target (ctrl+t)", id="add-target", compact=True)
            yield Button("Remove selected (del)", id="remove-target", compact=True)
        yield Static("", id="t-error")
        table = DataTable(id="targets", cursor_type="row", zebra_stripes=True)
        table.add_columns("target", "c = (x, y, z) m", "diameter cm", "height cm")
        yield table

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
            if any(t.name.casefold() == spec.name.casefold() for t in self.targets):
                raise PuckappError(f"there is already a target called {spec.name}")
            return spec
        except PuckappError:
            if strict:
                raise
            return None

    def _changed(self) -> None:
        self.post_message(self.Changed(list(self.targets), self.draft()))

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

    def action_add_target(self) -> None:
        try:
            spec = self.draft(strict=True)
        except PuckappError as exc:
            self.query_one("#t-error", Static).update(markup_safe(exc))
            return
        assert spec is not None
        self.targets.append(spec)
        self.query_one("#targets", DataTable).add_row(
            spec.name, ", ".join(f"{v:+.3f}" for v in spec.offset), f"{100 * spec.diameter_m:.1f}",
            f"{100 * spec.height_m:.1f}", key=spec.name)
        for fid in ("t-name", "t-dx", "t-dy", "t-dz"):
            self.query_one(f"#{fid}", Input).value = ""
        self.query_one("#t-name", Input).focus()
        self._changed()

    def action_remove_target(self) -> None:
        table = self.query_one("#targets", DataTable)
        if not self.targets or table.row_count == 0:
            return
        row_key, _ = table.coordinate_to_cell_key(table.cursor_coordinate)
        self.targets = [t for t in self.targets if t.name != row_key.value]
        table.remove_row(row_key)
        self._changed()
