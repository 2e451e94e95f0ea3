"""Suite-wide pytest hooks."""

import pytest


def pytest_collection_modifyitems(items):
    """The executed notebook (nbmake) builds a map and replays the guidance: it is a slow test."""
    for item in items:
        if str(item.fspath).endswith(".ipynb"):
            item.add_marker(pytest.mark.slow)
