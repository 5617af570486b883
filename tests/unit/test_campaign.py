"""``hexsitl campaign``: spec validation, the run matrix and its ids, the scores, and the
acceptance of issue 12 item 4 (40 runs on 2 workers, a rerun skips all 40, local Ray gives
the same table; a crashing run is a failed row and the campaign goes on)."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from autopilot.lib.config_error import ConfigError
from autopilot.sitl.cli import main
from autopilot.sitl.vehicle import Vehicle
from autopilot.tools import campaign_run
from autopilot.tools.bench import standard_mission
from autopilot.tools.campaign import run_campaign
from autopilot.tools.campaign_exec import import_ray
from autopilot.tools.campaign_output import read_table
from autopilot.tools.campaign_run import (
    NONDETERMINISTIC,
    battery_used_mah,
    cross_track_m,
    landing_point_ne,
    planned_path_ne,
)
from autopilot.tools.campaign_spec import RunSpec, load_spec


def _hop(tmp: Path) -> Path:
    """Take-off to 10 m, 20 m north and back, RTL (the bench's lawnmower with one leg)."""
    return standard_mission(tmp / "hop.plan", legs=1, leg_m=20.0, spacing_m=0.0, alt_m=10.0)


def _spec(tmp: Path, body: str, head: str = "", max_sim_s: float = 6.0, worst: int = 0) -> Path:
    _hop(tmp)
    text = (
        f"[campaign]\nname = 't'\nseed = 3\nmax_sim_s = {max_sim_s}\nworst = {worst}\n"
        + head
        + "\n[[missions]]\nname = 'hop'\nplan = 'hop.plan'\n"
        + body
    )
    path = tmp / "spec.toml"
    path.write_text(text)
    return path


FORTY = """
[params]
MPC_XY_CRUISE = [5.0, 8.0]
[[winds]]
name = "calm"
[[winds]]
name = "breeze"
speed_m_s = 5.0
from_deg = 90.0
"""
"""2 cruise speeds x 2 winds x 10 seeds: 40 runs (of 3 sim seconds here: arming, take-off)."""


def _comparable(rows: list[dict[str, object]]) -> list[dict[str, object]]:
    """The deterministic columns (NaN made comparable)."""
    return [
        {
            k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
            for k, v in r.items()
            if k not in NONDETERMINISTIC
        }
        for r in rows
    ]


class _TickedVehicle:
    """The vehicle a campaign built, ticked through ``tick``: the compiled Vehicle's methods
    cannot be replaced, so a test wraps the vehicle instead (everything else is its own)."""

    def __init__(self, inner: Vehicle, tick: Callable[[Vehicle], None]) -> None:
        self._inner = inner
        self._tick = tick

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["_inner"], name)

    def tick(self) -> None:
        self._tick(self._inner)


def _built_with_tick(tick: Callable[[Vehicle], None]) -> Callable[[RunSpec], Vehicle]:
    """``campaign_run._build`` whose vehicles advance through ``tick``."""
    build = campaign_run._build

    def built(run: RunSpec) -> Vehicle:
        return _TickedVehicle(build(run), tick)  # type: ignore[return-value]

    return built


def test_forty_runs_on_two_workers_rerun_skips_them_and_local_ray_gives_the_same_table(
    tmp_path: Path,
) -> None:
    spec = _spec(tmp_path, FORTY, head="seeds = 10\n", max_sim_s=3.0)
    first = run_campaign(spec, tmp_path / "pool", workers=2, progress=False)
    assert (first.flown, first.skipped) == (40, 0)
    table = read_table(first.table)
    assert len(table) == 40
    assert len({r["run_id"] for r in table}) == 40
    assert [r["status"] for r in table] == ["ok"] * 40, [r["error"] for r in table]
    assert all(r["sim_s"] == pytest.approx(3.0, abs=0.01) for r in table)
    assert all(r["battery_used_mah"] > 0.0 for r in table)  # it armed and spun the rotors
    assert (tmp_path / "pool" / "summary.html").is_file()
    again = run_campaign(spec, tmp_path / "pool", workers=2, progress=False)
    assert (again.flown, again.skipped) == (0, 40)
    assert _comparable(read_table(again.table)) == _comparable(table)
    on_ray = run_campaign(spec, tmp_path / "ray", workers=2, ray_address="local", progress=False)
    assert (on_ray.flown, on_ray.skipped) == (40, 0)
    assert _comparable(read_table(on_ray.table)) == _comparable(table)


def test_a_crashing_run_is_a_failed_row_and_the_campaign_goes_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from autopilot.tools.campaign_spec import vehicle_seed

    doomed = vehicle_seed(3, 1)

    def failing_tick(v: Vehicle) -> None:
        if v.config.seed == doomed and v.now_us >= 2_000_000:
            raise FloatingPointError("plant diverged")
        v.tick()

    monkeypatch.setattr(campaign_run, "_build", _built_with_tick(failing_tick))
    spec = _spec(tmp_path, "", head="seeds = 3\n", max_sim_s=3.0)
    res = run_campaign(spec, tmp_path / "out", workers=0, progress=False)
    status = [r["status"] for r in res.rows]
    assert status == ["ok", "failed", "ok"]
    err = str(res.rows[1]["error"])
    assert err.startswith("FloatingPointError: plant diverged at test_campaign.py:")
    assert math.isnan(float(res.rows[1]["sim_s"]))
    assert read_table(res.table)[1]["error"] == err


def test_a_dead_worker_fails_its_runs_without_writing_them_so_a_rerun_flies_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import multiprocessing
    import os

    from autopilot.tools.campaign_spec import vehicle_seed

    if multiprocessing.get_start_method() != "fork":
        pytest.skip("the patched build reaches the workers only through fork")
    doomed = vehicle_seed(3, 0)
    build = campaign_run._build

    def dying_tick(v: Vehicle) -> None:
        if v.config.seed == doomed and v.now_us >= 1_000_000:
            os._exit(3)  # the worker process dies (as killed by the OOM killer)
        v.tick()

    monkeypatch.setattr(campaign_run, "_build", _built_with_tick(dying_tick))
    spec = _spec(tmp_path, "", head="seeds = 3\n", max_sim_s=2.0)
    first = run_campaign(spec, tmp_path / "out", workers=2, progress=False)
    lost = [r for r in first.rows if r["status"] != "ok"]
    assert first.rows[0] in lost
    assert str(first.rows[0]["error"]).startswith("worker: BrokenProcessPool")
    assert not (tmp_path / "out" / "runs" / str(first.rows[0]["run_id"]) / "row.json").exists()
    monkeypatch.setattr(campaign_run, "_build", build)
    again = run_campaign(spec, tmp_path / "out", workers=2, progress=False)
    assert (again.flown, again.skipped) == (len(lost), 3 - len(lost))
    assert [r["status"] for r in again.rows] == ["ok"] * 3


def test_one_hop_lands_home_with_every_item_reached(tmp_path: Path) -> None:
    spec = _spec(tmp_path, "", max_sim_s=200.0, worst=1)
    res = run_campaign(spec, tmp_path / "out", workers=0, progress=False)
    (row,) = res.rows
    assert row["status"] == "ok" and row["mission_success"] is True
    # take-off, two waypoints, RTL: all four reached; lands within 2 m of home
    assert (row["items_reached"], row["items_total"]) == (4, 4)
    assert float(row["landing_error_m"]) < 2.0
    assert 0.0 < float(row["max_cross_track_m"]) < 3.0
    assert row["failsafes"] == 0
    assert (tmp_path / "out" / str(row["log_dir"]) / "flight_log.npz").is_file()
    # the worst run (the only one) has its flight report, linked from the summary
    assert row["report"] == f"{row['log_dir']}/report/report.html"
    assert (tmp_path / "out" / str(row["report"])).is_file()
    assert f"href='{row['report']}'" in res.summary.read_text()


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ("[params]\nNO_SUCH_PARAM = [1]\n", "params.NO_SUCH_PARAM: no such parameter"),
        ("[params]\nMPC_XY_CRUISE = ['fast']\n", "params.MPC_XY_CRUISE: expected a number"),
        ("[params]\nMPC_XY_CRUISE = [500.0]\n", "params.MPC_XY_CRUISE: value 500 outside"),
        ("[params]\nMPC_XY_CRUISE = []\n", "params.MPC_XY_CRUISE: expected a non-empty list"),
        ("[[missions]]\nname = 'gone'\nplan = 'gone.plan'\n", "missions[1].plan: no such file"),
        ("[[winds]]\nspeed_m_s = -1.0\n", "winds[0].speed_m_s:"),
        ("[[gnss]]\nconstellations = ['gps', 'compass']\n", "gnss[0].constellations:"),
        ("[[gnss]]\noutages_s = [[30.0, 20.0]]\n", "gnss[0].outages_s[0]:"),
        ("[[failures]]\nunit = 'motor'\ninstance = 9\nat_s = 5\n", "failures[0]: motor off"),
        ("[[failures]]\nunit = 'motor'\ninstance = 1\n", "failures[0].at_s: missing"),
        ("[surprise]\nx = 1\n", "surprise: unknown field"),
    ],
)
def test_a_bad_spec_ends_with_one_line_naming_the_field_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, field: str
) -> None:
    spec = _spec(tmp_path, body)
    code = main(["campaign", str(spec), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith(f"hexsitl: error: {field}"), err
    assert not (tmp_path / "out" / "runs").exists()  # validated before any run


def test_an_unknown_scenario_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = _spec(tmp_path, "", head="scenarios = ['moon_base']\n")
    assert main(["campaign", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hexsitl: error: campaign.scenarios[0]: no scenario file or shipped")


def test_matrix_order_ids_and_paired_seeds(tmp_path: Path) -> None:
    spec = _spec(tmp_path, FORTY, head="seeds = 2\n")
    runs = load_spec(spec, tmp_path / "out").runs
    assert len(runs) == 2 * 2 * 2
    assert [r.index for r in runs] == list(range(8))
    # the seed axis is innermost; the same seed index has the same vehicle seed everywhere
    assert {r.vehicle_seed for r in runs if r.seed_index == 0} == {runs[0].vehicle_seed}
    assert runs[0].vehicle_seed != runs[1].vehicle_seed
    assert dict(runs[0].labels)["params"] == "MPC_XY_CRUISE=5"
    assert load_spec(spec, tmp_path / "out").runs == runs  # same spec, same ids and seeds
    # one more cruise speed: the old runs keep their ids (a rerun skips them)
    spec.write_text(spec.read_text().replace("[5.0, 8.0]", "[5.0, 8.0, 11.0]"))
    grown = {r.run_id for r in load_spec(spec, tmp_path / "out").runs}
    assert {r.run_id for r in runs} < grown and len(grown) == 12


def test_a_generated_survey_is_written_once_per_scenario(
    tmp_path: Path,
) -> None:
    from autopilot.sitl.qgc_plan import load_plan

    body = (
        "[[missions]]\nname = 'sq'\nsurvey = { pattern = 'lawnmower', "
        "polygon = '20,-20;20,20;50,20;50,-20', alt = 15, camera = 'none', gimbal = 'none' }\n"
    )
    runs = load_spec(_spec(tmp_path, body, head="scenarios = ['open_field', 'urban']\n"),
                     tmp_path / "out").runs  # fmt: skip
    sq = [r for r in runs if dict(r.labels)["mission"] == "sq"]
    assert [Path(r.plan_path).name for r in sq] == ["sq__open_field.plan", "sq__urban.plan"]
    items = load_plan(Path(sq[0].plan_path))[0]
    assert items[0].command == 22 and len(items) >= 4  # take-off, the lines, the return


def test_bad_survey_options_are_named(tmp_path: Path) -> None:
    body = "[[missions]]\nname = 'sq'\nsurvey = { pattern = 'zigzag' }\n"
    with pytest.raises(ConfigError, match=r"^missions\[1\]\.survey: bad survey options"):
        load_spec(_spec(tmp_path, body), tmp_path / "out")


def test_gnss_outage_and_failure_become_timed_events(tmp_path: Path) -> None:
    body = (
        "[[gnss]]\nname = 'out'\noutages_s = [[4.0, 6.5]]\n"
        "[[failures]]\nname = 'm2'\nunit = 'motor'\ninstance = 2\nat_s = 5.0\n"
    )
    (run,) = load_spec(_spec(tmp_path, body), tmp_path / "out").runs
    # FAILURE_UNIT_SENSOR_GPS = 4 off (1) at 4 s and ok (0) at 6.5 s; MOTOR = 101 off at 5 s
    assert [(e.at_us, e.unit, e.failure_type, e.instance) for e in run.events] == [
        (4_000_000, 4, 1, 0),
        (5_000_000, 101, 1, 2),
        (6_500_000, 4, 0, 0),
    ]


def test_the_planned_path_returns_home_at_an_rtl_item(tmp_path: Path) -> None:
    from autopilot.lib.geodesy import PX4_SITL_HOME
    from autopilot.sitl.qgc_plan import load_plan

    # the bench's one-leg lawnmower: take-off at home, (20, 0), (40, 0), RTL
    items = load_plan(_hop(tmp_path))[0]
    path = planned_path_ne(items, PX4_SITL_HOME)
    # degE7 steps are ~1.1 cm of latitude: equal within 2 cm
    flat = [x for p in path for x in p]
    assert flat == pytest.approx([0.0, 0.0, 0.0, 0.0, 20.0, 0.0, 40.0, 0.0, 0.0, 0.0], abs=0.02)


def test_cross_track_landing_point_and_battery_by_hand() -> None:
    path = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)]
    # (5, 3): 3 m from the first leg; (12, 5): 2 m from the second; (0, 0): on the path
    n, e = np.array([5.0, 12.0, 0.0]), np.array([3.0, 5.0, 0.0])
    assert cross_track_m(path, n, e) == pytest.approx(3.0)
    assert math.isnan(cross_track_m(path, np.zeros(0), np.zeros(0)))
    # 10 A for 36 s = 360 A s = 100 mAh; a ramp 0 -> 10 A over 36 s is half of it
    t = np.array([0.0, 18.0, 36.0])
    assert battery_used_mah(t, np.full(3, 10.0)) == pytest.approx(100.0)
    assert battery_used_mah(t, np.array([0.0, 5.0, 10.0])) == pytest.approx(50.0)

    class Item:
        def __init__(self, command: int) -> None:
            self.command = command

    assert landing_point_ne([Item(22), Item(16), Item(20)], path) == (0.0, 0.0)  # RTL: home
    assert landing_point_ne([Item(22), Item(16), Item(21)], path) == (10.0, 10.0)
    assert landing_point_ne([Item(22), Item(16)], path) is None


def test_the_progress_line_counts_and_estimates_the_rest() -> None:
    import io

    from autopilot.tools.campaign_exec import Progress

    now = [0.0]
    out = io.StringIO()
    bar = Progress(10, 2, stream=out, clock=lambda: now[0])
    now[0] = 4.0
    bar.update({"status": "ok"})
    now[0] = 8.0
    bar.update({"status": "failed"})
    # 2 of the 8 runs to fly took 8 s: 6 more at 4 s each = 24 s
    assert bar.line() == "campaign: 4/10 runs (2 skipped, 1 failed), 8 s elapsed, ETA 24 s"
    assert out.getvalue().count("\r") == 2


def test_bench_campaign_refuses_a_bad_count(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "campaign", "--runs", "0"]) == 2
    assert capsys.readouterr().err == "hexsitl: error: --runs: 0 must be within 1..1000\n"


def test_without_ray_one_line_names_the_package(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ConfigError, match=r"^--ray: needs the 'ray' package"):
        import_ray()
