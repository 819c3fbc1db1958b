"""The store's driver errors translated into puckapp's own (puckapp.errors.StoreError and subclasses).

Only puckapp.store imports a database driver; shells (CLI, TUI) catch `StoreError`, never `sqlite3.*`.
"""

from __future__ import annotations

import functools
import sqlite3
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

from puckapp.errors import StoreDamaged, StoreError

T = TypeVar("T")


def translate(exc: BaseException, where: str | Path) -> StoreError | None:
    """The StoreError a driver exception stands for (None if it is not a driver error)."""
    if isinstance(exc, StoreError):
        return exc
    if isinstance(exc, sqlite3.DatabaseError):
        if isinstance(exc, sqlite3.OperationalError):  # locked, busy, disk I/O, read-only file ...
            return StoreError(f"database in {where} failed: {exc}")
        return StoreDamaged(f"database in {where} failed: {exc} "
                            f"(the database is damaged: run `puckapp doctor --data {where}`)")
    return None


@contextmanager
def translated(where: str | Path) -> Iterator[None]:
    """Run a block; a driver error raised in it becomes a one-line StoreError naming `where`."""
    try:
        yield
    except Exception as exc:
        err = translate(exc, where)
        if err is None or err is exc:
            raise
        raise err from None


def guarded(where: Callable[..., str | Path]) -> Callable[[Callable[..., T]], Callable[..., T]]:
    """Decorator form of `translated`: where(*args, **kwargs) names the store for the message."""
    def deco(func: Callable[..., T]) -> Callable[..., T]:
        @functools.wraps(func)
        def wrapper(*args, **kwargs) -> T:
            with translated(where(*args, **kwargs)):
                return func(*args, **kwargs)
        return wrapper
    return deco
