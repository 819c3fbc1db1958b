"""One exception type for user-facing failures: the CLI and TUI show its message as one line."""


class PuckappError(Exception):
    """A problem with the user's input or environment, with a message fit to show as is."""


class PuckappWarning(UserWarning):
    """Something the user should know that did not stop the command (e.g. a damaged stored shot left out).

    The CLI prints these as one line each ("puckapp: warning: ..."); other libraries' warnings are
    silenced there (PUCKAPP_DEBUG=1 shows them).
    """


class StoreError(PuckappError):
    """The store's engine failed mid-command (I/O, a lock held too long, a server gone): one line
    naming the store; the engine's own exception never leaves puckapp.store."""


class StoreDamaged(StoreError):
    """The store's database is damaged (malformed, not a database): `puckapp doctor` says what to do."""


class StoreConflict(StoreError):
    """What a long computation was based on changed before its result could be written (another
    process edited the same session or shots meanwhile): nothing was written; run the command again."""
