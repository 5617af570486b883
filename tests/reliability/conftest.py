"""The reliability suite of issue 11: real vehicle processes under hostile conditions.

Every test here is marked ``reliability`` (and ``integration``: it runs the real process),
so ``pytest -m reliability`` runs the suite alone.
"""

from __future__ import annotations

from pathlib import Path

import pytest

_HERE = Path(__file__).parent


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "reliability: the issue-11 reliability suite")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if _HERE in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.reliability)
            item.add_marker(pytest.mark.integration)
