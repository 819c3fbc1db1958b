"""The header's store indicator: shown only while a shared (PostgreSQL) store cannot be reached."""

from __future__ import annotations

from textual.widgets import Static

from puckapp.tui.text import markup_safe


class StoreBadge(Static):
    """"■ store unreachable: …" from the app's store_problem (empty: hidden)."""

    DEFAULT_CSS = """
    StoreBadge { width: auto; max-width: 60; height: 1; padding: 0 1; display: none; text-style: bold;
                 text-wrap: nowrap; text-overflow: ellipsis; }
    StoreBadge.-down { display: block; background: $error; color: $text; }
    """

    def on_mount(self) -> None:
        self.watch(self.app, "store_problem", self._changed, init=False)
        self._changed()

    def _changed(self, *_: object) -> None:
        problem = getattr(self.app, "store_problem", "")
        self.set_class(bool(problem), "-down")
        self.update(f"■ store unreachable, retrying: {markup_safe(problem)}" if problem else "")
