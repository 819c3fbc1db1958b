"""A DataTable whose columns share the width it has: fixed columns keep theirs, the flexible ones
(file names, reasons, results) take what is left, so extra width goes where text was cut, and file
names are cut in the middle (keeping take number and extension) rather than at the end."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rich.text import Text
from textual.events import Resize
from textual.widgets import DataTable

from puckapp.tui.core import end_truncate, middle_truncate


@dataclass(frozen=True)
class Col:
    """A column: its key and label, its width (fixed) or minimum width (flex > 0), how to cut."""

    key: str
    label: str
    width: int
    flex: int = 0  # 0 = fixed; 1, 2, ...: takes the room left in this order (see share)
    cut: str = "end"  # "end", "middle" (file names) or "none"
    want: int = 0  # flex columns stop growing here (0: no limit)


def _cell(value: Any, width: int, cut: str) -> Any:
    if isinstance(value, Text):
        if cut != "none" and value.cell_len > width:
            t = value.copy()
            t.truncate(width, overflow="ellipsis")
            return t
        return value
    text = "" if value is None else str(value)
    if cut == "middle":
        return middle_truncate(text, width)
    if cut == "end":
        return end_truncate(text, width)
    return text


def _len(value: Any) -> int:
    if isinstance(value, Text):
        return value.cell_len
    return len("" if value is None else str(value))


def share(cols: Sequence[Col], total: int, gap: int = 2, longest: dict[str, int] | None = None) -> dict[str, int]:
    """Column widths for a table `total` cells wide (DataTable pads each cell by 1 on each side).

    Flexible columns get the room left in order of their `flex` rank (1 first: e.g. the player's
    name before the file name before the reason), each up to `want` and its longest content
    (`longest`); what is left after that goes to the last flexible column.
    """
    longest = longest or {}
    widths = {c.key: c.width for c in cols}
    spare = total - sum(widths.values()) - gap * len(cols) - 1
    flex = sorted((c for c in cols if c.flex > 0), key=lambda c: c.flex)
    for c in flex:
        if spare <= 0:
            break
        cap = min(c.want or 10**6, longest.get(c.key, 10**6))
        add = max(0, min(spare, cap - widths[c.key]))
        widths[c.key] += add
        spare -= add
    return widths


class FitTable(DataTable):
    """Rows of raw values laid out in `COLUMNS` fitted to the table's width (re-fitted on resize)."""

    COLUMNS: tuple[Col, ...] = ()

    def __init__(self, *, columns: Sequence[Col] | None = None, **kwargs: Any) -> None:
        kwargs.setdefault("cursor_type", "row")
        kwargs.setdefault("zebra_stripes", True)
        super().__init__(**kwargs)
        self.cols: tuple[Col, ...] = tuple(columns or self.COLUMNS)
        self.raw: list[tuple[str | None, Any]] = []
        self._width = 0
        self.shown: tuple[Col, ...] = self.cols

    def on_mount(self) -> None:
        self._layout(self.size.width or 80)

    def on_resize(self, event: Resize) -> None:
        if event.size.width != self._width:
            self._layout(event.size.width)

    def columns_for(self, width: int) -> tuple[Col, ...]:
        """The columns shown at this width (subclasses drop some when narrow)."""
        return self.cols

    def _layout(self, width: int) -> None:
        self._width = width
        row = self.cursor_row
        self.shown = self.columns_for(width)
        widths = self._widths()
        self.clear(columns=True)
        for c in self.shown:
            self.add_column(self.label_for(c), width=widths[c.key], key=c.key)
        for key, values in self.raw:
            self._add(key, values, widths)
        if self.raw:
            self.move_cursor(row=min(max(row, 0), len(self.raw) - 1))

    def label_for(self, col: Col) -> str:
        return col.label

    def _values(self, values: Any) -> dict[str, Any]:
        if isinstance(values, dict):
            return values
        return {c.key: v for c, v in zip(self.cols, values)}

    def _add(self, key: str | None, values: Any, widths: dict[str, int]) -> None:
        vals = self._values(values)
        cells = [_cell(vals.get(c.key), widths[c.key], c.cut) for c in self.shown]
        super().add_row(*cells, key=key)

    def set_rows(self, rows: Sequence[tuple[str | None, Sequence[Any]]]) -> None:
        """Replace every row: (key, values in column order)."""
        self.raw = [(k, v if isinstance(v, dict) else tuple(v)) for k, v in rows]
        self._layout(self._width or self.size.width or 80)

    def append(self, key: str | None, values: Any) -> None:
        values = values if isinstance(values, dict) else tuple(values)
        self.raw.append((key, values))
        widths = self._widths()
        if any(widths[c.key] != self.columns[c.key].width for c in self.shown if c.key in self.columns):
            self._layout(self._width or self.size.width or 80)  # the new row needs room: share again
            return
        self._add(key, values, widths)

    def _widths(self) -> dict[str, int]:
        longest: dict[str, int] = {}
        for c in self.shown:
            if c.flex:
                longest[c.key] = max([len(c.label)] + [_len(self._values(v).get(c.key)) for _, v in self.raw])
        # room for the focus bar and the vertical scrollbar
        return share(self.shown, (self._width or self.size.width or 80) - 3, longest=longest)

    def value(self, row: int, key: str) -> Any:
        """The raw (uncut) value of a cell."""
        return self._values(self.raw[row][1]).get(key)
