"""The harness API without a subprocess: ports, specs, events and the in-process vehicle."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.harness import (
    ConnectionUrls,
    EventError,
    FailureEvent,
    GnssOutageEvent,
    VehicleSpec,
    WindEvent,
    failure,
    gnss_outage,
    load_events,
    reserve_udp_port,
    start_in_process,
    wind,
    write_events,
)
from autopilot.harness import ports as ports_mod
from autopilot.msg.fault import FAILURE_TYPE_OFF, FAILURE_UNIT_SYSTEM_MOTOR
from autopilot.sitl.cli import main as cli_main


# ------------------------------------------------------------------ ports
def test_reserved_port_is_skipped_until_released() -> None:
    first, last = ports_mod.PORT_RANGE
    with reserve_udp_port() as a:
        assert first <= a.port < last
        eph_lo, eph_hi = ports_mod._ephemeral_range()
        assert not eph_lo <= a.port <= eph_hi  # never a port the kernel hands out for 0
        # held: the lock refuses it (as it would another process), a second reservation
        # gets another port
        assert ports_mod._try(a.port, "127.0.0.1", ports_mod._lock_dir()) is None
        with reserve_udp_port() as b:
            assert b.port != a.port
    again = ports_mod._try(a.port, "127.0.0.1", ports_mod._lock_dir())
    assert again is not None  # released: free for the next user
    again.release()


def test_workers_start_in_their_own_block(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PYTEST_XDIST_WORKER", "gw3")
    assert ports_mod._worker_index() == 3
    monkeypatch.setenv("PYTEST_XDIST_WORKER", "master")
    assert ports_mod._worker_index() == 0


# ------------------------------------------------------------------ specs and urls
def test_spec_run_args_and_params_file(tmp_path: Path) -> None:
    base = tmp_path / "base.txt"
    base.write_text("MPC_XY_P 0.7\n")
    spec = VehicleSpec(
        scenario="urban", seed=4, speedup="max", params={"NAV_ACC_RAD": 3.0}, params_file=base
    )
    args = spec.run_args(tmp_path)
    assert args[:4] == ["--speedup", "max", "--seed", "4"]
    assert args[args.index("--scenario") + 1] == "urban"
    merged = Path(args[args.index("--params") + 1]).read_text().split("\n")
    # the file's value first, the test's word last
    assert merged[:2] == ["MPC_XY_P 0.7", "NAV_ACC_RAD 3.0"]
    assert spec.speedup_factor is None
    assert VehicleSpec(speedup=12.5).speedup_factor == 12.5
    with pytest.raises(ValueError, match="speedup"):
        VehicleSpec(speedup=0)
    with pytest.raises(ValueError, match="speedup"):
        VehicleSpec(speedup="fast")


def test_connection_urls() -> None:
    u = ConnectionUrls("127.0.0.1", 20001, 45000)
    assert u.mavsdk == "udpin://0.0.0.0:20001"
    assert u.mavsdk_legacy == "udp://:20001"
    assert u.pymavlink == "udpin:127.0.0.1:20001"
    assert u.pymavlink_out == "udpout:127.0.0.1:45000"
    assert u.mavproxy_master == "--master=udpin:127.0.0.1:20001"


# ------------------------------------------------------------------ events
def test_events_file_round_trip(tmp_path: Path) -> None:
    events = (
        failure(12.5, "motor", "off", 3),
        wind(20, 8.0, 270, w20_m_s=1.5),
        gnss_outage(30, 7.25),
    )
    path = write_events(tmp_path / "ev.toml", events)
    assert load_events(path) == events
    assert events[0] == FailureEvent(12_500_000, FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 3)
    assert events[1] == WindEvent(20_000_000, 8.0, 270.0, 1.5)
    assert events[2] == GnssOutageEvent(30_000_000, 7_250_000)


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ('at_s = 1\nkind = "quake"', "kind"),
        ('kind = "wind"\nspeed_m_s = 3', "at_s"),
        ('at_s = -1\nkind = "wind"\nspeed_m_s = 3', "at_s"),
        ('at_s = 1\nkind = "failure"\nunit = "rotor"\ntype = "off"', "unit"),
        ('at_s = 1\nkind = "failure"\nunit = "gps"\ntype = "melted"', "type"),
        ('at_s = 1\nkind = "gnss_outage"\nduration_s = 0', "duration_s"),
        ('at_s = 1\nkind = "wind"\nspeed_m_s = 3\ncolour = "red"', "colour"),
    ],
)
def test_bad_events_name_the_field(tmp_path: Path, table: str, field: str) -> None:
    path = tmp_path / "ev.toml"
    path.write_text(f"[[event]]\n{table}\n")
    with pytest.raises(EventError, match=rf"event\[0\]\.?{field}|event\[0\]: missing {field}"):
        load_events(path)


def test_cli_rejects_a_bad_events_file_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "ev.toml"
    path.write_text('[[event]]\nat_s = 1\nkind = "quake"\n')
    assert cli_main(["run", "--events", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hexsitl: error: --events:") and "kind" in err[0]
    assert cli_main(["run", "--events", str(tmp_path / "none.toml")]) == 2


# ------------------------------------------------------------------ in-process
def test_in_process_vehicle_is_paused_between_steps_and_ready(tmp_path: Path) -> None:
    v = start_in_process(VehicleSpec(seed=3), tmp_path)
    assert v.healthy()
    t = v.now_us
    assert v.now_us == t  # nothing advances on its own
    assert v.step(10) == t + 10 * 4_000  # 10 fast ticks of 4 ms
    assert v.run_for(1.0) == t + 10 * 4_000 + 1_000_000
    v.stop()
    assert v.artifacts is not None
    assert set(v.artifacts.existing()) == {"tlog", "flight_log", "run_json"}


def test_gnss_outage_and_wind_change_happen_at_their_sim_times(tmp_path: Path) -> None:
    spec = VehicleSpec(events=(gnss_outage(2.0, 1.0), wind(2.5, 6.0, 90.0)))
    v = start_in_process(spec, tmp_path, log_dir=False)
    v.run_until(lambda veh: veh.now_us >= 2_000_000, 5.0)
    assert [(t, type(e).__name__, ok) for t, e, ok in v.applied_events] == [
        (2_000_000, "FailureEvent", True)  # GPS off on the tick it fell due
    ]
    v.run_for(0.6)  # to 2.6 s: the wind changed at 2.5 s; GNSS still out
    assert not v.healthy()  # GPS off: the receiver reports no 3D fix
    assert v.vehicle.gnss is None or v.vehicle.gnss.fix_type < 3
    # from the east (90 deg) at 6 m/s: the air moves west, (0, -6, 0) NED
    assert np.allclose(v.vehicle.wind_ned_m_s, (0.0, -6.0, 0.0), atol=1e-9)
    v.run_for(2.0)  # 4.6 s: back at 3.0 s, a fresh fix since
    assert [e.failure_type for _, e, _ in v.applied_events if isinstance(e, FailureEvent)] == [
        1,
        0,
    ]
    assert v.vehicle.gnss is not None and v.vehicle.gnss.fix_type >= 3
    v.stop()


def test_scheduled_motor_failure_reaches_the_plant(tmp_path: Path) -> None:
    v = start_in_process(VehicleSpec(), tmp_path, log_dir=False)
    v.schedule(failure(v.sim_time_s + 0.1, "motor", "off", 2))
    v.run_for(0.2)
    assert v.vehicle.failed_motor_mask == 0b10  # motor 2 = bit 1
    v.stop()


def test_sim_sleep_steps_sim_time_and_same_seed_same_flight(tmp_path: Path) -> None:
    def fly(d: Path) -> np.ndarray:
        v = start_in_process(VehicleSpec(seed=7), d)
        after = v.run(v.sim_sleep(3.0))
        assert after == pytest.approx(3.2, abs=0.004)  # ready at 0.2 s + 3 s
        v.stop()
        return np.load(d / "log" / "flight_log.npz")["data"]

    a, b = fly(tmp_path / "a"), fly(tmp_path / "b")
    assert a.shape[0] > 100 and np.array_equal(a, b, equal_nan=True)
    assert not math.isnan(float(a[-1, 0]))


def test_every_public_name_resolves_and_the_plugin_loads_light() -> None:
    import subprocess
    import sys

    import autopilot.harness as h

    assert sorted(h.__all__) == sorted(set(h.__all__))
    for name in h.__all__:
        assert getattr(h, name) is not None, name
    # loading the plugin (every pytest run of an install) must not import the vehicle
    code = (
        "import sys, autopilot.harness.pytest_plugin; "
        "print('autopilot.sitl.vehicle' in sys.modules, 'numpy' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
