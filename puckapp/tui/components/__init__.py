"""Widgets of the puckapp TUI: each draws one thing and reports what the user did with a typed Message."""
