"""The row of screen names at the top of every main screen (clickable, keys 1-6)."""

from __future__ import annotations

from textual.widgets import Static

SCREENS: tuple[tuple[str, str], ...] = (
    ("players", "Players"), ("sessions", "Sessions"), ("import", "Import"),
    ("watch", "Watch"), ("shots", "Shots"), ("reports", "Reports"),
)


class NavBar(Static):
    """Shows `1 Players  2 Sessions ...` with the current screen highlighted."""

    DEFAULT_CSS = """
    NavBar { height: 1; background: $panel; color: $text-muted; padding: 0 1; }
    """

    def __init__(self, current: str) -> None:
        parts = []
        for i, (mode, label) in enumerate(SCREENS, 1):
            text = f" {i} {label} "
            if mode == current:
                parts.append(f"[b reverse]{text}[/]")
            else:
                parts.append(f"[@click=app.switch_mode('{mode}')]{text}[/]")
        parts.append("  [dim]? help  ctrl+p commands  q quit[/]")
        super().__init__(" ".join(parts), markup=True)
