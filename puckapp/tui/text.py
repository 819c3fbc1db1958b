"""User strings in the TUI: never parsed as Rich/Textual markup, never sending control characters.

Names, notes, facilities, marker labels, file names and error messages come from users and files:
"[bold]", "[/]" or "[$accent]" in them would restyle the screen or raise a MarkupError that takes
the app down, and an ANSI escape would reach the terminal. Every display point uses one of these:

- plain(value, style): a rich Text of the value (for DataTable cells, Select and OptionList prompts,
  Static.update, Label) - shown exactly, never parsed;
- markup_safe(value): the value escaped for embedding in a markup string
  (f"[b]Session {id}[/] at {markup_safe(facility)}"). Rich's and Textual's markup parsers treat
  backslashes before "[" differently, so such a backslash (and a trailing one, which would escape
  the markup after it) is shown as the look-alike U+29F5; other backslashes stay.
Both show control characters as escapes (\\x1b) via puckapp.display.printable.
"""

from __future__ import annotations

import re

from rich.text import Text

from puckapp.display import printable


def plain(value: object, style: str = "") -> Text:
    """The value as display text that is never parsed as markup."""
    return Text(printable(value), style=style, end="")


def markup_safe(value: object) -> str:
    """The value escaped for use inside a markup string."""
    text = re.sub(r"\\+(?=\[)|\\+$", lambda m: "\u29f5" * len(m.group(0)), printable(value))
    return text.replace("[", "\\[")
