"""Negative coordinates are option values, as written in the README (``--start -150,150``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from autopilot.sitl import cli


@pytest.mark.parametrize(
    ("words", "joined"),
    [
        (["plan", "route", "--start", "-150,150"], ["plan", "route", "--start=-150,150"]),
        (["--goal", "-1.5,-2"], ["--goal=-1.5,-2"]),
        (["--polygon", "-1,2;3,4"], ["--polygon=-1,2;3,4"]),
        (["--start=-150,150"], ["--start=-150,150"]),  # already joined: kept
        (["--start", "150,150"], ["--start", "150,150"]),  # positive: untouched
        (["--speedup", "-h"], ["--speedup", "-h"]),  # an option, not a number: untouched
        (["--start"], ["--start"]),
    ],
)
def test_join_negative_values(words: list[str], joined: list[str]) -> None:
    assert cli.join_negative_values(words) == joined


def test_readme_route_command_parses_and_runs(tmp_path: Path) -> None:
    # the README's line, with the outputs moved into tmp_path
    out = tmp_path / "routed.plan"
    rc = cli.main(["plan", "route", "--start", "-150,150", "--goal", "250,150", "--out", str(out)])
    assert rc == 0
    assert out.is_file() and '"items"' in out.read_text()
