"""The ``hexsitl`` pytest plugin: vehicles as fixtures, configured by options and marks.

Installed with the package (entry point group ``pytest11``, name ``hexsitl``), so the
fixtures exist in any test directory. Fixtures are synchronous (no pytest-asyncio needed:
async test bodies go through ``vehicle.run(coro)``). Precedence, lowest first: the
defaults of :class:`VehicleSpec`, the ``--hexsitl-*`` options, the test's
``@pytest.mark.hexsitl(...)``. When a test using a vehicle fails, its vehicles are stopped
at once (so every log is written), the flight report is drawn (unless
``--hexsitl-no-report``) and the report gets a "hexsitl artifacts" section with the paths
of the tlog, the flight log, the report and the console, also as ``user_properties``
(JUnit XML).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Generator, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

from autopilot.harness.spec import VehicleSpec

if TYPE_CHECKING:  # loaded in every pytest run of an install: the vehicle only on use
    from autopilot.harness.inprocess import InProcessVehicle
    from autopilot.harness.process import ProcessVehicle

__all__ = ["hexsitl_fleet", "hexsitl_sim", "hexsitl_spec", "hexsitl_vehicle"]

_STARTED = pytest.StashKey[list[Any]]()
_SPEC_FIELDS = frozenset(f.name for f in dataclasses.fields(VehicleSpec))
_MARK_ONLY = frozenset({"vehicles", "serve"})
DEFAULT_FLEET_SIZE = 2


def pytest_addoption(parser: pytest.Parser) -> None:
    g = parser.getgroup("hexsitl", "hexsitl SITL vehicles")
    g.addoption("--hexsitl-scenario", default=None, help="scenario name or TOML for every vehicle")
    g.addoption("--hexsitl-seed", type=int, default=None, help="run seed of every vehicle")
    g.addoption("--hexsitl-speedup", default=None, help="speed-up of every vehicle: N or max")
    g.addoption(
        "--hexsitl-no-report",
        action="store_true",
        help="on failure, list the logs but do not draw the flight report",
    )


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "hexsitl(scenario=None, seed=1, speedup=10, params={}, vehicle_file=None, mission=None, "
        "events=(), extra_args=(), vehicles=2, serve=False): configure this test's vehicles",
    )


def _mark_kwargs(node: pytest.Item) -> dict[str, Any]:
    kw: dict[str, Any] = {}
    for mark in reversed(list(node.iter_markers("hexsitl"))):  # closest mark last: it wins
        if mark.args:
            raise pytest.UsageError("@pytest.mark.hexsitl takes keyword arguments only")
        kw.update(mark.kwargs)
    unknown = set(kw) - _SPEC_FIELDS - _MARK_ONLY
    if unknown:
        raise pytest.UsageError(f"@pytest.mark.hexsitl: unknown argument {sorted(unknown)[0]!r}")
    return kw


def spec_for(node: pytest.Item, config: pytest.Config) -> VehicleSpec:
    """The VehicleSpec of ``node``: options over defaults, the mark over both."""
    kw: dict[str, Any] = {}
    for opt, name in (("scenario", "scenario"), ("seed", "seed"), ("speedup", "speedup")):
        v = config.getoption(f"--hexsitl-{opt}")
        if v is not None:
            kw[name] = v
    kw.update({k: v for k, v in _mark_kwargs(node).items() if k in _SPEC_FIELDS})
    if "params" in kw:
        kw["params"] = dict(kw["params"])
    for k in ("events", "extra_args"):
        if k in kw:
            kw[k] = tuple(kw[k])
    return VehicleSpec(**kw)


def _register(node: pytest.Item, v: ProcessVehicle | InProcessVehicle) -> None:
    node.stash.setdefault(_STARTED, []).append(v)


def _stop_checked(vehicles: list[ProcessVehicle]) -> None:
    problems = []
    for v in vehicles:
        was_running = v.proc.poll() is None
        rc = v.stop()
        if rc != 0:
            how = "after SIGTERM" if was_running else "on its own"
            problems.append(f"vehicle pid {v.pid} exited {how} with {rc}:\n{v.console()}")
    if problems:
        pytest.fail("\n".join(problems))


@pytest.fixture
def hexsitl_spec(request: pytest.FixtureRequest) -> VehicleSpec:
    """This test's VehicleSpec (options and ``@pytest.mark.hexsitl``)."""
    return spec_for(request.node, request.config)


@pytest.fixture
def hexsitl_vehicle(
    request: pytest.FixtureRequest, hexsitl_spec: VehicleSpec, tmp_path: Path
) -> Iterator[ProcessVehicle]:
    """One ready ``hexsitl run`` process (connect with ``hexsitl_vehicle.urls``); stopped
    at teardown, and it must have exited cleanly (code 0)."""
    from autopilot.harness.process import start_process

    v = start_process(hexsitl_spec, tmp_path / "hexsitl")
    _register(request.node, v)
    yield v
    _stop_checked([v])


@pytest.fixture
def hexsitl_fleet(
    request: pytest.FixtureRequest, hexsitl_spec: VehicleSpec, tmp_path: Path
) -> Iterator[list[ProcessVehicle]]:
    """``@pytest.mark.hexsitl(vehicles=N)`` ready vehicles (default 2), sysids 1..N."""
    from autopilot.harness.fleet import start_fleet

    n = int(_mark_kwargs(request.node).get("vehicles", DEFAULT_FLEET_SIZE))
    fleet = start_fleet(hexsitl_spec, n, tmp_path / "hexsitl")
    for v in fleet:
        _register(request.node, v)
    yield fleet
    _stop_checked(fleet)


@pytest.fixture
def hexsitl_sim(
    request: pytest.FixtureRequest, hexsitl_spec: VehicleSpec, tmp_path: Path
) -> Iterator[InProcessVehicle]:
    """A ready in-process vehicle: stepped by the test (``step``, ``run_for``,
    ``sim_sleep``), or served over UDP with ``@pytest.mark.hexsitl(serve=True)``."""
    from autopilot.harness.inprocess import start_in_process

    serve = bool(_mark_kwargs(request.node).get("serve", False))
    v = start_in_process(hexsitl_spec, tmp_path / "hexsitl", serve=serve)
    _register(request.node, v)
    yield v
    v.stop()


def _artifact_lines(
    vehicles: list[ProcessVehicle | InProcessVehicle], draw: bool
) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for i, v in enumerate(vehicles):
        v.stop()  # logs are complete only once the vehicle stopped
        a = v.artifacts
        if a is None:
            continue
        tag = f"vehicle{i}"
        if draw and a.flight_log.exists():
            try:
                a.write_report()
            except Exception as exc:  # the test's failure matters more than the report's
                out.append((f"{tag} report error", repr(exc)))
        for name, path in a.existing().items():
            out.append((f"{tag} {name}", str(path)))
    return out


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(
    item: pytest.Item, call: pytest.CallInfo[None]
) -> Generator[None, pytest.TestReport, pytest.TestReport]:
    report = yield
    vehicles = item.stash.get(_STARTED, [])
    if report.failed and vehicles and report.when in ("setup", "call"):
        draw = not item.config.getoption("--hexsitl-no-report")
        lines = _artifact_lines(vehicles, draw)
        if lines:
            width = max(len(k) for k, _ in lines)
            text = "\n".join(f"{k:<{width}}  {p}" for k, p in lines)
            report.sections.append(("hexsitl artifacts", text))
            props = [(f"hexsitl {k}", p) for k, p in lines]
            report.user_properties.extend(props)
            item.user_properties.extend(props)  # junitxml writes the teardown report's
        for v in vehicles:
            if hasattr(v, "console"):  # a process (in-process vehicles have no console)
                report.sections.append((f"hexsitl console pid {v.pid}", v.console()))
    return report
