"""The per-file result lists of an import and of watch mode: file, status, shot, result (impact,
reasons or the error) — and, for watch mode, where each file went. Rows stay in arrival order."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.text import Text

from puckapp.tui.components.fit_table import Col, FitTable

STATUS_STYLE = {"ok": "bold green", "excluded": "bold yellow", "error": "bold red", "duplicate": "bold cyan",
                "waiting": "yellow", "retrying": "yellow", "undone": "dim"}


def status_text(status: str) -> Text:
    return Text(status, style=STATUS_STYLE.get(status, ""))


def result_text(outcome: Any) -> str:
    """The message without the file's path in front (the file column names it)."""
    msg = str(outcome.message)
    for prefix in (f"{outcome.file}: ", f"{Path(outcome.file).name}: "):
        if msg.startswith(prefix):
            return msg[len(prefix):]
    return msg


class OutcomeTable(FitTable):
    """One row per imported file."""

    DEFAULT_CSS = """
    OutcomeTable { height: 1fr; min-height: 4; }
    """
    COLUMNS = (Col("file", "file", 14, flex=1, cut="middle", want=48), Col("status", "status", 9, cut="none"),
               Col("shot", "shot", 4), Col("result", "result", 12, flex=2))

    def add_outcome(self, outcome: Any) -> None:
        self.append(None, (Path(outcome.file).name, status_text(str(outcome.status)),
                           "" if outcome.shot_id is None else str(outcome.shot_id), result_text(outcome)))
        self.move_cursor(row=self.row_count - 1)

    def mark_undone(self, shot_ids) -> int:
        """Rows whose shot an undo deleted say so (the table is never left showing them "ok")."""
        gone = {str(i) for i in shot_ids}
        rows = []
        n = 0
        for key, values in self.raw:
            vals = dict(self._values(values))
            if vals.get("shot") in gone:
                vals["status"] = status_text("undone")
                vals["result"] = "deleted by undo"
                n += 1
            rows.append((key, vals))
        if n:
            row = self.cursor_row
            self.set_rows(rows)
            self.move_cursor(row=row)
        return n


class WatchTable(FitTable):
    """One row per outcome of watch mode, with the assignment the file actually went to."""

    DEFAULT_CSS = """
    WatchTable { height: 1fr; min-height: 4; }
    """
    COLUMNS = (Col("file", "file", 14, flex=2, cut="middle", want=48), Col("status", "status", 9, cut="none"),
               Col("shot", "shot", 4), Col("to", "player · type · target", 14, flex=1, want=40),
               Col("result", "result", 12, flex=3))

    def add_outcome(self, outcome: Any) -> None:
        a = outcome.assignment
        to = f"{a.player} · {a.shot_type} · {a.target}" if a is not None else ""
        retry = outcome.status == "error" and not outcome.final
        msg = result_text(outcome) + (" — retried when the file changes" if retry else "")
        self.append(None, (Path(outcome.file).name, status_text(outcome.status),
                           "" if outcome.shot_id is None else str(outcome.shot_id), to, msg))
        self.move_cursor(row=self.row_count - 1)
