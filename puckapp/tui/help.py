"""The help text, built from the key bindings themselves so that it lists every one of them."""

from __future__ import annotations

from textual.binding import Binding

KEY_NAMES = {"question_mark": "?", "escape": "esc", "delete": "del", "pageup": "PgUp", "pagedown": "PgDn",
             "up": "↑", "down": "↓", "home": "Home", "end": "End", "enter": "enter", "space": "space",
             "backspace": "backspace"}

UNITS = """
Other keys: `tab` / `shift+tab` move between fields; `enter` opens a select or presses a button;
`ctrl+p` opens the command palette (type to search every action); `ctrl+q` quits too. Typing in a
field is always text: the one-key shortcuts above wait until the field is left (`tab`, `esc`). A
closed drop-down leaves them working; an open one (`enter`) searches as you type, and its choice
takes effect on `enter` (the header confirms it).

Units: speeds m/s, spin rev/s, angles degrees, impact x (right +) and z (up +) in cm from the target
centre. Offsets c of the target setup are in metres along the global axes (+X right, +Y toward the
target, +Z up), from the reference marker to the target centre.
"""


def key_label(keys: str) -> str:
    return " / ".join(f"`{KEY_NAMES.get(k.strip(), k.strip())}`" for k in keys.split(","))


def _bindings(cls) -> list[Binding]:
    out = []
    for b in getattr(cls, "BINDINGS", []):
        out.append(b if isinstance(b, Binding) else Binding(*b))
    return out


def sections():
    """(where, class) for every place with bindings, in the order staff meet them."""
    from puckapp.tui.app import PuckApp
    from puckapp.tui.components.files import FilePicker
    from puckapp.tui.components.modals import ChoiceModal, ConfirmModal, HelpModal, PlayerModal
    from puckapp.tui.components.quick import ListPick, OrderModal
    from puckapp.tui.components.target_editor import TargetEditor
    from puckapp.tui.screens.calibrate import CalibrateScreen
    from puckapp.tui.screens.importing import ImportScreen
    from puckapp.tui.screens.players import PlayersScreen
    from puckapp.tui.screens.reports import ReportsScreen
    from puckapp.tui.screens.session_form import SessionForm
    from puckapp.tui.screens.sessions import SessionsScreen
    from puckapp.tui.screens.shot_actions import MoveModal
    from puckapp.tui.screens.shots import ShotScreen, ShotsScreen, ShotsTable
    from puckapp.tui.screens.watching import WatchScreen

    return [("everywhere", PuckApp), ("Players", PlayersScreen), ("Sessions", SessionsScreen),
            ("Session form", SessionForm), ("Session form, target row", TargetEditor),
            ("Calibrate", CalibrateScreen),
            ("Import", ImportScreen), ("Import, files", FilePicker), ("Watch", WatchScreen),
            ("Quick pick", ListPick), ("Shooting order", OrderModal),
            ("Shots", ShotsScreen), ("Shots, table", ShotsTable), ("Shot view", ShotScreen), ("Reports", ReportsScreen),
            ("Player dialog", PlayerModal), ("Reassign dialog", MoveModal), ("Dialogs", ChoiceModal), ("Questions", ConfirmModal),
            ("Help", HelpModal)]


def help_rows() -> list[tuple[str, str, str]]:
    rows = []
    for where, cls in sections():
        seen = set()
        for b in _bindings(cls):
            if b.key in ("ctrl+c",) or (b.key, b.action) in seen:
                continue
            seen.add((b.key, b.action))
            rows.append((key_label(b.key), where, b.description or b.action))
    return rows


def help_text() -> str:
    lines = ["# puckapp — keys", "", "| Key | Where | What |", "|---|---|---|"]
    lines += [f"| {k} | {w} | {d} |" for k, w, d in help_rows()]
    return "\n".join(lines) + "\n" + UNITS
