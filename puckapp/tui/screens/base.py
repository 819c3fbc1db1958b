"""What every main screen shares: the nav bar on top, the footer, a typed handle on the app, and
screen shortcuts that stay quiet while a text input, a select or a list has focus."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from textual.screen import Screen

from puckapp.tui.components.fields import is_editing, printable_actions

if TYPE_CHECKING:
    from puckapp.tui.app import PuckApp


class MainScreen(Screen):
    """A top-level screen (one per mode); `reload()` refreshes it from the store when shown.

    FORM = True marks a form screen: the app's single-key shortcuts (1-6, q, ?) are off there, and
    its own one-letter bindings are off while a field has focus, so what is typed stays text.
    """

    MODE = ""
    FORM = False

    @property
    def papp(self) -> "PuckApp":
        return cast("PuckApp", self.app)

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action in printable_actions(type(self).BINDINGS) and is_editing(self.app.focused):
            return False
        return True

    def on_screen_resume(self) -> None:
        self.reload()

    def reload(self) -> None:
        """Fetch what the screen shows (in a worker); subclasses override."""
