"""The hexsitl pytest plugin, run by pytester in fresh test directories (subprocesses).

The vehicles here are in-process (``hexsitl_sim``) to keep this fast, but for one fleet of
two processes; the one-vehicle process fixture is exercised by the docs' example tests
(tests/integration/test_harness_examples.py).
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import pytest

from tests.harness_plugin_args import PLUGIN_MODULE, REPO, env_with_repo, plugin_args

pytest_plugins = ["pytester"]


@pytest.fixture
def tdir(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> pytest.Pytester:
    for k, v in env_with_repo().items():
        monkeypatch.setenv(k, v)
    return pytester


def run(t: pytest.Pytester, *args: str) -> pytest.RunResult:
    return t.runpytest_subprocess(*plugin_args(), "-p", "no:cacheprovider", *args, timeout=120)


def test_entry_point_is_declared() -> None:
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert meta["project"]["entry-points"]["pytest11"] == {"hexsitl": PLUGIN_MODULE}


def test_fixtures_visible_in_an_empty_directory(
    tdir: pytest.Pytester, monkeypatch: pytest.MonkeyPatch, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Through the entry point, no ``-p``: pyproject's pytest11 table is written as an
    installed distribution's entry_points.txt on PYTHONPATH (what ``pip install`` does),
    unless this checkout is installed already."""
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())
    site = tmp_path_factory.mktemp("site")
    dist = site / "hexsitl_entry_point_check-0.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: hexsitl-entry-point-check\n")
    (dist / "entry_points.txt").write_text(
        "[pytest11]\n"
        + "".join(f"{k} = {v}\n" for k, v in meta["project"]["entry-points"]["pytest11"].items())
    )
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(site), os.environ["PYTHONPATH"]]))
    result = tdir.runpytest_subprocess("-p", "no:cacheprovider", "--fixtures", timeout=120)
    out = result.stdout.str()
    for name in ("hexsitl_vehicle", "hexsitl_fleet", "hexsitl_sim", "hexsitl_spec"):
        assert name in out
    assert result.ret == pytest.ExitCode.OK


def test_options_and_marks_take_effect(tdir: pytest.Pytester) -> None:
    tdir.makepyfile(
        test_spec="""
        import pytest

        def test_options(hexsitl_spec):
            assert (hexsitl_spec.scenario, hexsitl_spec.seed, hexsitl_spec.speedup) == (
                "urban", 9, "max")

        @pytest.mark.hexsitl(seed=5, params={"NAV_ACC_RAD": 4.0})
        def test_mark_over_options(hexsitl_sim):
            cfg = hexsitl_sim.vehicle.config
            assert (cfg.seed, cfg.scenario_path.stem) == (5, "urban")
            assert hexsitl_sim.vehicle.params.get("NAV_ACC_RAD") == 4.0
            assert hexsitl_sim.healthy()
        """
    )
    result = run(
        tdir, "--hexsitl-scenario", "urban", "--hexsitl-seed", "9", "--hexsitl-speedup", "max"
    )
    result.assert_outcomes(passed=2)


def test_bad_mark_is_a_usage_error(tdir: pytest.Pytester) -> None:
    tdir.makepyfile(
        test_bad="""
        import pytest

        @pytest.mark.hexsitl(colour="red")
        def test_it(hexsitl_spec):
            pass
        """
    )
    result = run(tdir)
    assert "unknown argument 'colour'" in result.stdout.str() + result.stderr.str()
    assert result.ret != pytest.ExitCode.OK


def test_failing_test_report_carries_the_log_and_report_paths(tdir: pytest.Pytester) -> None:
    tdir.makepyfile(
        test_fail="""
        def test_fails(hexsitl_sim):
            hexsitl_sim.run_for(3.0)
            assert hexsitl_sim.sim_time_s < 1.0, "deliberate"
        """
    )
    result = run(tdir, "--junitxml=out.xml")
    result.assert_outcomes(failed=1)
    out = result.stdout.str()
    assert "hexsitl artifacts" in out
    tlog = next(line.split()[-1] for line in out.splitlines() if " tlog " in line)
    report = next(line.split()[-1] for line in out.splitlines() if " report " in line)
    assert tlog.endswith("flight.tlog") and Path(tlog).is_file()
    assert report.endswith("report.html") and Path(report).is_file()  # drawn on failure
    xml = (tdir.path / "out.xml").read_text()
    assert 'name="hexsitl vehicle0 tlog"' in xml


def test_passing_tests_get_no_section_xdist_and_the_fleet_fixture(tdir: pytest.Pytester) -> None:
    tdir.makepyfile(
        test_two="""
        import pytest

        @pytest.mark.parametrize("seed", [1, 2])
        def test_sim(hexsitl_sim, seed):
            hexsitl_sim.run_for(0.5)
            assert hexsitl_sim.sim_time_s >= 0.5

        @pytest.mark.hexsitl(vehicles=2, speedup="max")
        def test_fleet(hexsitl_fleet):  # N separate processes, instances 0..N-1
            assert [v.sysid for v in hexsitl_fleet] == [1, 2]
            assert all(v.health().ready for v in hexsitl_fleet)
        """
    )
    result = run(tdir, "-p", "xdist", "-n", "2")
    result.assert_outcomes(passed=3)
    assert "hexsitl artifacts" not in result.stdout.str()
    assert "2 workers" in result.stdout.str()
