"""Suite-wide options: `--long` runs the long tests (thousands of fuzz cases); CI runs the short forms."""

from __future__ import annotations

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--long", action="store_true", default=False,
                     help="also run the long tests (marker 'long'), e.g. 2000 fuzz cases per capture format")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "long: a long test, run only with --long")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--long"):
        return
    skip = pytest.mark.skip(reason="long test: run with --long")
    for item in items:
        if "long" in item.keywords:
            item.add_marker(skip)
