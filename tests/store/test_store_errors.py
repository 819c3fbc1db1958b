"""The store translates its driver's errors into puckapp's own (StoreError, StoreDamaged)."""

from __future__ import annotations

import sqlite3

import pytest

from puckapp.errors import PuckappError, StoreDamaged, StoreError
from puckapp.store.errors import guarded, translated


def test_an_operational_error_becomes_a_store_error_naming_the_store():
    with pytest.raises(StoreError) as info:
        with translated("/data/rink"):
            raise sqlite3.OperationalError("database is locked")
    assert not isinstance(info.value, StoreDamaged) and isinstance(info.value, PuckappError)
    assert str(info.value) == "database in /data/rink failed: database is locked"
    assert info.value.__cause__ is None and info.value.__suppress_context__


def test_a_malformed_database_becomes_store_damaged_with_the_doctor_hint():
    @guarded(lambda where: where)
    def read(where):
        raise sqlite3.DatabaseError("database disk image is malformed")

    with pytest.raises(StoreDamaged, match=r"run `puckapp doctor --data /d`"):
        read("/d")


def test_other_errors_pass_through_unchanged():
    with pytest.raises(ValueError):
        with translated("/d"):
            raise ValueError("not a driver error")
    with pytest.raises(PuckappError, match="^no shot 3$"):
        with translated("/d"):
            raise PuckappError("no shot 3")
