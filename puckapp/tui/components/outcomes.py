"""The per-file result list of an import or a watch: ok / excluded (reason) / error."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.text import Text
from textual.widgets import DataTable

from puckapp.tui.text import markup_safe, plain

STATUS_STYLE = {"ok": "bold green", "excluded": "bold yellow", "error": "bold red"}


class OutcomeTable(DataTable):
    """One row per file: name, status, shot id and the message (impact, reasons or the error)."""

    DEFAULT_CSS = """
    OutcomeTable { height: 1fr; min-height: 4; }
    """

    def on_mount(self) -> None:
        self.cursor_type = "row"
        self.zebra_stripes = True
        self.add_columns("file", "status", "shot", "result")

    def add_outcome(self, outcome: Any) -> None:
        status = str(outcome.status)
        self.add_row(markup_safe(Path(outcome.file).name), Text(status, style=STATUS_STYLE.get(status, "")),
                     "" if outcome.shot_id is None else str(outcome.shot_id), plain(outcome.message))
        self.move_cursor(row=self.row_count - 1)
