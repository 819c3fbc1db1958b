"""Form fields that behave the same everywhere: tabbing into a field keeps its text (no select-all,
so the next key does not replace it), placeholders are examples ("e.g. ...") drawn dim and italic,
and the helpers that tell whether a key belongs to a field rather than to a screen shortcut."""

from __future__ import annotations

from textual.widget import Widget
from textual.widgets import Input, OptionList, Select, TextArea


class TextField(Input):
    """A compact Input that does not select its text on focus."""

    def __init__(self, value: str | None = None, placeholder: str = "", **kwargs) -> None:
        kwargs.setdefault("compact", True)
        kwargs.setdefault("select_on_focus", False)
        super().__init__(value, placeholder=placeholder, **kwargs)


EDITING: tuple[type[Widget], ...] = (Input, TextArea)


def is_editing(widget: Widget | None) -> bool:
    """True if `widget` (the focused one) takes typed keys: a text field, or a drop-down that is
    open (its list searches as you type). A closed drop-down, a table or a button leaves the
    screen's keys working."""
    if widget is None:
        return False
    if isinstance(widget, EDITING):
        return True
    if isinstance(widget, Select):
        return bool(widget.expanded)
    return isinstance(widget, OptionList) and any(isinstance(a, Select) for a in widget.ancestors)


_PRINTABLE_NAMES = {"question_mark", "full_stop", "comma", "minus", "plus", "slash", "space"}


def is_printable_key(key: str) -> bool:
    """A key that types a character (digits, letters, '?'...) rather than a control key."""
    key = key.strip()
    return len(key) == 1 or key in _PRINTABLE_NAMES


def printable_actions(bindings) -> set[str]:
    """Actions bound only to printable keys in a BINDINGS list (these must not fire in a field)."""
    keys: dict[str, list[str]] = {}
    for b in bindings:
        if isinstance(b, tuple):
            key, action = b[0], b[1]
        else:
            key, action = b.key, b.action
        keys.setdefault(action, []).extend(k for k in key.split(","))
    return {a for a, ks in keys.items() if ks and all(is_printable_key(k) for k in ks)}
