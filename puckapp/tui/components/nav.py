"""The header of every screen: the row of screen names (clickable, keys 1-6; always shown in full)
or a sub-screen's title, and below it, while a folder is watched, the watch indicator ("● watching ·
next file → player · shot type · target · session N"), cut with an ellipsis when long."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widgets import Static
from puckapp.tui.components.store_badge import StoreBadge
from puckapp.tui.text import markup_safe

SCREENS: tuple[tuple[str, str], ...] = (
    ("players", "Players"), ("sessions", "Sessions"), ("import", "Import"),
    ("watch", "Watch"), ("shots", "Shots"), ("reports", "Reports"),
)


class WatchBadge(Static):
    """Shows what watch mode is doing, from the app's watch_state / watch_label; hidden when off."""

    DEFAULT_CSS = """
    WatchBadge { width: 1fr; height: 1; padding: 0 1; display: none; text-style: bold;
                 text-wrap: nowrap; text-overflow: ellipsis; }
    WatchBadge.-on { display: block; background: $success; color: $text; }
    WatchBadge.-paused { display: block; background: $warning; color: $text; }
    WatchBadge.-waiting { display: block; background: $warning; color: $text; }
    """

    def __init__(self) -> None:
        super().__init__(markup=True)

    def on_mount(self) -> None:
        self.watch(self.app, "watch_state", self._changed, init=False)
        self.watch(self.app, "watch_label", self._changed, init=False)
        self._changed()

    def _changed(self, *_: object) -> None:
        state = getattr(self.app, "watch_state", "off")
        label = markup_safe(getattr(self.app, "watch_label", ""))
        self.set_class(state == "on", "-on")
        self.set_class(state == "paused", "-paused")
        self.set_class(state in ("waiting", "stopped"), "-waiting")
        text = {"on": f"● watching · next file → {label}", "paused": f"❚❚ watch paused · next file → {label}",
                "waiting": f"● watching, files wait · next file → {label}",
                "stopped": f"■ watch stopped: {label}"}.get(state, "")
        self.update(text)


class NavBar(Vertical):
    """`1 Players  2 Sessions ...` with the current screen highlighted, and the watch indicator below."""

    DEFAULT_CSS = """
    NavBar { height: auto; background: $panel; }
    NavBar #nav-links { width: 1fr; height: 1; color: $text-muted; padding: 0 1;
                        text-wrap: nowrap; text-overflow: clip; }
    """

    def __init__(self, current: str) -> None:
        super().__init__(classes="nav")
        self.current = current

    def compose(self) -> ComposeResult:
        parts = []
        for i, (mode, label) in enumerate(SCREENS, 1):
            text = f" {i} {label} "
            if mode == self.current:
                parts.append(f"[b reverse]{text}[/]")
            else:
                parts.append(f"[@click=app.switch_mode('{mode}')]{text}[/]")
        parts.append("  [dim]? help  ctrl+p commands  q quit[/]")  # clipped first when narrow
        yield Static(" ".join(parts), id="nav-links", markup=True)
        yield StoreBadge()
        yield WatchBadge()


class TitleBar(Vertical):
    """A sub-screen's title (a form, the shot view) with the watch indicator below it."""

    DEFAULT_CSS = """
    TitleBar { height: auto; background: $boost; }
    TitleBar .screen-title { width: 1fr; height: auto; background: $boost; }
    """

    def __init__(self, title: str, *, id: str | None = None) -> None:
        super().__init__(classes="nav")
        self.title_text = title
        self.title_id = id

    def compose(self) -> ComposeResult:
        yield Static(self.title_text, classes="screen-title", id=self.title_id)
        yield StoreBadge()
        yield WatchBadge()
