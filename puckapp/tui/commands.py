"""Command palette entries (ctrl+p): go to a screen or start one of the main actions."""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING, cast

from textual.command import DiscoveryHit, Hit, Hits, Provider

if TYPE_CHECKING:
    from puckapp.tui.app import PuckApp

ENTRIES: tuple[tuple[str, str, str | None, str], ...] = (
    ("Players: add a player", "players", "add", "name and shooting hand"),
    ("Players: list", "players", None, "edit or delete players"),
    ("Sessions: new session", "sessions", "new", "date, air conditions, reference marker, targets"),
    ("Sessions: list", "sessions", None, "sessions and their target setups"),
    ("Import captures", "import", None, "choose files, player, shot type and target"),
    ("Watch a folder", "watch", None, "analyse each new capture as it lands"),
    ("Shots: table of a session", "shots", None, "launch, impact and status of each shot"),
    ("Reports: metrics, PDFs and export", "reports", None, "Appendix B metrics; g player PDF, s staff PDF, e export"),
    ("Model: calibrate to validation shots", "sessions", "calibrate",
     "fit C_L and the Magnus k to shots with a measured position; store a model profile"),
    ("Model: re-run every shot with its session's model", "", "rerun_sessions",
     "each session's model profile, else the default model (no re-import)"),
    ("Model: re-run all shots with the Magnus force", "", "rerun(True)",
     "fly the stored launch states again, with the side force (no re-import)"),
    ("Model: re-run all shots without the Magnus force", "", "rerun(False)",
     "back to the thesis's forces: drag, lift, pitch moment, spin decay"),
    ("Help: keys", "", "help", "all key bindings"),
)


class PuckCommands(Provider):
    """The screens and main actions of puckapp."""

    def _command(self, mode: str, action: str | None):
        app = cast("PuckApp", self.app)
        if not mode:
            return partial(app.run_action, f"app.{action}")
        return partial(app.goto, mode, action)

    async def discover(self) -> Hits:
        for label, mode, action, help_text in ENTRIES:
            yield DiscoveryHit(label, self._command(mode, action), help=help_text)

    async def search(self, query: str) -> Hits:
        matcher = self.matcher(query)
        for label, mode, action, help_text in ENTRIES:
            score = matcher.match(label)
            if score > 0:
                yield Hit(score, matcher.highlight(label), self._command(mode, action), help=help_text)
