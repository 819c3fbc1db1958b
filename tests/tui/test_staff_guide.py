"""docs/staff-guide.md names keys as <kbd>key</kbd> under a line "Screen: NAME": each must be bound
on that screen (its own bindings, the widgets it is made of, or the app's), and each picture it
shows must be a snapshot the TUI tests write."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

from puckapp.tui.help import _bindings, sections

ROOT = Path(__file__).resolve().parents[2]
GUIDE = ROOT / "docs" / "staff-guide.md"
# keys the standard widgets of every screen handle themselves (fields, drop-downs, lists, tables)
WIDGET_KEYS = {"enter", "tab", "shift+tab", "up", "down", "space"}
PARTS = {"Session form": ["Session form, target row"], "Import": ["Import, files"], "Shots": ["Shots, table"]}


def bound_keys() -> dict[str, set[str]]:
    by_where: dict[str, set[str]] = {}
    for where, cls in sections():
        keys = by_where.setdefault(where, set())
        for b in _bindings(cls):
            keys.update(k.strip().lower() for k in b.key.split(","))
    keys_app = by_where["everywhere"] | {"ctrl+p", "ctrl+q"}  # textual's own app keys
    out = {}
    for where, keys in by_where.items():
        allk = set(keys) | keys_app | WIDGET_KEYS
        for part in PARTS.get(where, []):
            allk |= by_where[part]
        out[where] = allk
    return out


def guide_keys() -> list[tuple[str, str]]:
    """(screen, key) for every <kbd> in the guide, with the screen named above it."""
    out = []
    screen = None
    for line in GUIDE.read_text().splitlines():
        m = re.match(r"^Screen: (.+?)\s*$", line)
        if m:
            screen = m.group(1)
            continue
        for key in re.findall(r"<kbd>(.+?)</kbd>", line):
            out.append((screen, key))
    return out


def test_every_key_the_guide_names_is_bound_on_the_screen_it_names():
    bound = bound_keys()
    named = guide_keys()
    assert len(named) > 40 and {s for s, _ in named} >= {"Watch", "Shots", "Sessions", "Reports", "Calibrate"}
    aliases = {"?": "question_mark", "esc": "escape"}
    missing = []
    for screen, key in named:
        assert screen in bound, f"the guide names a screen the TUI does not have: {screen!r}"
        k = aliases.get(key, key.lower())
        if k not in bound[screen]:
            missing.append((screen, key))
    assert not missing, missing


def test_every_picture_of_the_guide_is_a_snapshot_the_tests_write():
    pictures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", GUIDE.read_text())
    assert len(pictures) >= 8
    for rel in pictures:
        path = (GUIDE.parent / unquote(rel)).resolve()
        assert path.is_file() and path.suffix == ".svg", rel
        assert "tests/tui/__snapshots__" in path.as_posix()
        assert "80x24" in path.name or path.parent.name == "test_snapshots"
