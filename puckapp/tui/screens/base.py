"""What every main screen shares: the nav bar on top, the footer, and a typed handle on the app."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from textual.screen import Screen

if TYPE_CHECKING:
    from puckapp.tui.app import PuckApp


class MainScreen(Screen):
    """A top-level screen (one per mode); `reload()` refreshes it from the store when shown."""

    MODE = ""

    @property
    def papp(self) -> "PuckApp":
        return cast("PuckApp", self.app)

    def on_screen_resume(self) -> None:
        self.reload()

    def reload(self) -> None:
        """Fetch what the screen shows (in a worker); subclasses override."""
