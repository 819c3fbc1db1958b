"""One exception type for user-facing failures: the CLI and TUI show its message as one line."""


class PuckappError(Exception):
    """A problem with the user's input or environment, with a message fit to show as is."""
