"""docs/architecture.md's picture is drawn from the code: regenerate it when imports change
(``python -m autopilot.tools.architecture --write docs/architecture.md``)."""

from __future__ import annotations

from pathlib import Path

from autopilot.tools import architecture

DOC = Path(__file__).resolve().parents[2] / "docs" / "architecture.md"


def test_the_picture_is_current() -> None:
    page = DOC.read_text()
    assert architecture.render(page) == page


def test_the_picture_shows_the_boundary() -> None:
    graph = architecture.package_graph()
    stack = [f"autopilot.{p}" for p in architecture.FLIGHT_STACK]
    # what the import-linter contracts enforce, seen in the drawn graph
    for pkg in stack:
        assert "sim" not in graph.get(pkg, set()), pkg
        assert not graph.get(pkg, set()) & {"autopilot.sitl", "autopilot.tools"}, pkg
    assert graph["sim"] <= {"autopilot.msg", "autopilot.lib"}
    assert not graph.get("gcs_scripts", set())


def test_an_import_is_seen_inside_functions_too(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from sim.world import World\n    import autopilot.msg.sensors\n")
    assert {"sim.world", "sim.world.World", "autopilot.msg.sensors"} <= architecture._imports(f)
