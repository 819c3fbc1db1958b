"""One exception type for user-facing failures: the CLI and TUI show its message as one line."""


class PuckappError(Exception):
    """A problem with the user's input or environment, with a message fit to show as is."""


class PuckappWarning(UserWarning):
    """Something the user should know that did not stop the command (e.g. a damaged stored shot left out).

    The CLI prints these as one line each ("puckapp: warning: ..."); other libraries' warnings are
    silenced there (PUCKAPP_DEBUG=1 shows them).
    """
