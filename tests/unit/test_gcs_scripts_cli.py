"""The ground scripts' command lines, plan reading and mission handshake, without a vehicle.

Real flights are the integration tests' job; here: the shipped plans say what they should,
bad plans and bad arguments fail with one clear line, a silent port gives exit code 1,
and the pymavlink upload/download handshake works against a scripted peer.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import socket
import struct
from collections import deque
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

from autopilot.tools.demo import free_udp_port, vehicle_command
from gcs_scripts import fly_plan, fly_plan_pymavlink, monitor
from gcs_scripts.plan_file import PlanFileError, PlanItem, item_differences, load_plan, parse_plan

MISSIONS = resources.files("gcs_scripts.missions")
SURVEY = Path(str(MISSIONS / "survey_demo.plan"))
TEN = Path(str(MISSIONS / "ten_waypoints.plan"))
HOME_LAT, HOME_LON = 47.397742, 8.545594
# Metres per degree at the home latitude (WGS-84): sin²(47.397742°) = 0.54169,
# e² sin² = 0.0036263; meridian radius a(1-e²)/(1-e² sin²)^1.5 = 6 370 053 m -> 111 178 m/deg;
# prime vertical a/sqrt(1-e² sin²) = 6 389 727 m, x cos(lat) 0.67697 -> 75 499 m/deg east.
M_PER_DEG_N = 111_178.0
M_PER_DEG_E = 75_499.0


def _ne_m(it: PlanItem) -> tuple[float, float]:
    return (
        (it.x * 1e-7 - HOME_LAT) * M_PER_DEG_N,
        (it.y * 1e-7 - HOME_LON) * M_PER_DEG_E,
    )


def _plan_text(items: list[dict[str, Any]]) -> str:
    return json.dumps({"fileType": "Plan", "version": 1, "mission": {"items": items}})


def _wp(params: list[Any], **extra: Any) -> dict[str, Any]:
    return {"type": "SimpleItem", "command": 16, "frame": 3, "params": params, **extra}


# --- the shipped plans -------------------------------------------------------------------


def test_survey_plan_header_and_item_sequence() -> None:
    raw = json.loads(SURVEY.read_text())
    assert (raw["fileType"], raw["version"], raw["mission"]["version"]) == ("Plan", 1, 2)
    plan = load_plan(SURVEY)
    assert plan.planned_home == (47.397742, 8.545594, 488.0)
    cmds = [it.command for it in plan.items]
    # takeoff, trigger every 10 m, 8 survey waypoints, trigger off, RTL
    assert cmds == [22, 206] + [16] * 8 + [206, 20]
    assert [it.seq for it in plan.items] == list(range(12))
    assert plan.items[0].current == 1 and all(it.current == 0 for it in plan.items[1:])
    assert plan.ends_on_ground


def test_survey_takeoff_and_camera_items() -> None:
    items = load_plan(SURVEY).items
    takeoff = items[0]
    assert (takeoff.frame, takeoff.z) == (3, 15.0)
    assert (takeoff.x, takeoff.y) == (473977420, 85455940)  # 47.397742e7, 8.545594e7
    assert math.isnan(takeoff.param4)  # QGC's null yaw: "vehicle default"
    assert (items[1].frame, items[1].param1, items[1].param3) == (2, 10.0, 1.0)
    assert (items[10].command, items[10].param1) == (206, 0.0)


def test_survey_is_a_60_by_40_m_lawnmower_at_15_m() -> None:
    wps = [it for it in load_plan(SURVEY).items if it.command == 16]
    assert all(it.frame == 3 and it.z == 15.0 for it in wps)
    ne = [_ne_m(it) for it in wps]
    norths = [n for n, _ in ne]
    easts = [e for _, e in ne]
    assert max(norths) - min(norths) == pytest.approx(40.0, abs=0.2)
    assert max(easts) - min(easts) == pytest.approx(60.0, abs=0.2)
    # Rows in pairs: both ends of a row share the latitude, rows 40/3 = 13.33 m apart.
    rows = [norths[k] for k in range(0, 8, 2)]
    assert [norths[k + 1] for k in range(0, 8, 2)] == pytest.approx(rows, abs=0.01)
    assert [b - a for a, b in itertools.pairwise(rows)] == pytest.approx([40 / 3] * 3, abs=0.05)


def test_ten_waypoints_is_a_100_m_loop_without_takeoff_or_rtl() -> None:
    plan = load_plan(TEN)
    assert [it.command for it in plan.items] == [16] * 10
    assert all(it.frame == 3 and it.z == 20.0 for it in plan.items)
    assert not plan.ends_on_ground
    ne = [_ne_m(it) for it in plan.items]
    perimeter = sum(
        math.dist(ne[k], ne[(k + 1) % 10]) for k in range(10)
    )  # decagon of radius 16 m: 10 * 2 * 16 * sin(18°) = 98.89 m
    assert perimeter == pytest.approx(98.89, abs=0.3)


def test_rtl_default_follows_the_plans_last_item() -> None:
    survey, ten = load_plan(SURVEY), load_plan(TEN)
    assert fly_plan.should_rtl(survey, None) is False  # ends with RTL already
    assert fly_plan.should_rtl(ten, None) is True
    assert fly_plan.should_rtl(ten, False) is False
    assert fly_plan.should_rtl(survey, True) is True


# --- plan reading errors and conversions -------------------------------------------------


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("{not json", "not JSON"),
        (json.dumps({"fileType": "Mission"}), "fileType"),
        (json.dumps({"fileType": "Plan", "mission": {}}), "mission.items"),
        (_plan_text([_wp([0, 0, 0, 0, 47.0, 8.0])]), "mission item 0: 'params' must be"),
        (_plan_text([_wp([0, 0, 0, 0, "47", 8.0, 10])]), "params[4]"),
        (_plan_text([_wp([0, 0, 0, 0, 95.0, 8.0, 10])]), "out of range"),
        (_plan_text([{"type": "Structure"}]), "unknown item type"),
        (_plan_text([{"type": "ComplexItem", "complexItemType": "survey"}]), "no generated"),
    ],
)
def test_bad_plans_name_the_problem(text: str, fragment: str) -> None:
    with pytest.raises(PlanFileError, match=r"bad\.plan") as exc:
        parse_plan(text, "bad.plan")
    assert fragment in str(exc.value)


def test_complex_items_are_flattened_in_order() -> None:
    survey = {
        "type": "ComplexItem",
        "complexItemType": "survey",
        "TransectStyleComplexItem": {
            "Items": [_wp([0, 0, 0, None, 47.1, 8.1, 30]), _wp([0, 0, 0, None, 47.2, 8.2, 30])]
        },
    }
    plan = parse_plan(_plan_text([_wp([0, 0, 0, None, 47.0, 8.0, 30]), survey]))
    assert [(it.seq, it.x) for it in plan.items] == [
        (0, 470000000),
        (1, 471000000),
        (2, 472000000),
    ]


def test_mission_frame_items_keep_raw_x_y() -> None:
    item = {"type": "SimpleItem", "command": 177, "frame": 2, "params": [1, 3, 0, 0, 0, 0, 0]}
    (jump,) = parse_plan(_plan_text([item])).items
    assert (jump.command, jump.param1, jump.param2, jump.x, jump.y) == (177, 1.0, 3.0, 0, 0)


def test_missing_plan_file_is_an_error_with_the_path(tmp_path: Path) -> None:
    with pytest.raises(PlanFileError, match=r"nope\.plan"):
        load_plan(tmp_path / "nope.plan")


def test_item_differences_tolerate_float32_and_nan_only() -> None:
    a = load_plan(SURVEY).items[0]
    f32 = struct.unpack("<f", struct.pack("<f", 15.3))[0]  # 15.300000190734863
    same = PlanItem(a.seq, 6, a.command, 0, 1, 0.0, 0.0, 0.0, math.nan, a.x, a.y, 15.0)
    assert item_differences(a, same) == []  # frame 6 is frame 3 with degE7 x/y
    assert (
        item_differences(
            PlanItem(0, 3, 16, 0, 1, 0, 0, 0, 0, 1, 2, 15.3),
            PlanItem(0, 3, 16, 0, 1, 0, 0, 0, 0, 1, 2, f32),
        )
        == []
    )
    other = PlanItem(a.seq, 3, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, a.x + 1, a.y, 15.0)
    assert item_differences(a, other) == [
        "command 22 != 16",
        "param4 nan != 0.0",
        f"x,y {a.x},{a.y} != {a.x + 1},{a.y}",
    ]


# --- argument parsing --------------------------------------------------------------------


def test_fly_plan_defaults_and_rtl_switches() -> None:
    p = fly_plan.build_parser()
    ns = p.parse_args(["m.plan"])
    opts = fly_plan.options_from_args(ns)
    assert (opts.url, opts.timeout_s, opts.rtl, opts.importer) == (
        "udpin://0.0.0.0:14540",
        30.0,
        None,
        "mavsdk",
    )
    assert p.parse_args(["m.plan", "--rtl"]).rtl is True
    assert p.parse_args(["m.plan", "--no-rtl"]).rtl is False


def test_pymavlink_defaults_and_verify() -> None:
    ns = fly_plan_pymavlink.build_parser().parse_args(["m.plan", "--verify", "--timeout", "5"])
    opts = fly_plan_pymavlink.options_from_args(ns)
    assert (opts.connect, opts.timeout_s, opts.verify, opts.rtl) == (
        "udpin:0.0.0.0:14540",
        5.0,
        True,
        None,
    )


@pytest.mark.parametrize("mod", [fly_plan, fly_plan_pymavlink, monitor])
def test_help_exits_zero_and_names_the_options(
    mod: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        mod.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--timeout" in out
    assert ("--connect" if mod is fly_plan_pymavlink else "--url") in out


@pytest.mark.parametrize("mod", [fly_plan, fly_plan_pymavlink])
def test_non_positive_timeout_is_a_usage_error(
    mod: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    assert mod.main([str(SURVEY), "--timeout", "0"]) == 2
    assert "--timeout must be > 0" in capsys.readouterr().err


@pytest.mark.parametrize("mod", [fly_plan, fly_plan_pymavlink])
def test_unreadable_plan_fails_before_connecting(
    mod: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.plan"
    bad.write_text("{}")
    assert mod.main([str(bad), "--timeout", "60"]) == 1  # returns at once: no 60 s wait
    assert "fileType must be 'Plan'" in capsys.readouterr().err


def _silent_port() -> int:
    return free_udp_port()


def test_fly_plan_without_vehicle_exits_1(capsys: pytest.CaptureFixture[str]) -> None:
    port = _silent_port()
    url = f"udpin://127.0.0.1:{port}"
    assert fly_plan.main([str(SURVEY), "--url", url, "--timeout", "0.5"]) == 1
    assert f"no vehicle answered on {url} within 0.5 s" in capsys.readouterr().err


def test_pymavlink_without_vehicle_exits_1(capsys: pytest.CaptureFixture[str]) -> None:
    conn = f"udpin:127.0.0.1:{_silent_port()}"
    assert fly_plan_pymavlink.main([str(SURVEY), "--connect", conn, "--timeout", "0.5"]) == 1
    assert f"no vehicle answered on {conn} within 0.5 s" in capsys.readouterr().err


def test_monitor_without_vehicle_exits_1(capsys: pytest.CaptureFixture[str]) -> None:
    url = f"udpin://127.0.0.1:{_silent_port()}"
    assert monitor.main(["--once", "--url", url, "--timeout", "0.5"]) == 1
    assert "no vehicle answered" in capsys.readouterr().err


# --- monitor's text and pymavlink helpers ------------------------------------------------


def test_monitor_snapshot_text() -> None:
    snap = monitor.Snapshot(
        sysid=1,
        lat_deg=47.397742,
        lon_deg=8.545594,
        rel_alt_m=15.04,
        vn_m_s=3.0,
        ve_m_s=4.0,
        vd_m_s=-0.5,
        flight_mode="MISSION",
        armed=True,
        in_air=True,
        landed_state="IN_AIR",
        mission_current=3,
        mission_total=12,
        gps_fix="FIX_3D",
        gps_sats=10,
    )
    text = monitor.format_snapshot(snap)
    assert "mode MISSION   ARMED   in air (IN_AIR)" in text
    assert "lat 47.3977420  lon 8.5455940  rel alt 15.0 m" in text
    assert "(ground 5.00 m/s)" in text  # hypot(3, 4)
    assert "mission   3/12" in text
    assert "battery   - V  - %" in text  # no battery message yet
    assert "mission   none" in monitor.format_snapshot(monitor.Snapshot())


def test_monitor_mission_line_without_a_downloaded_mission() -> None:
    # MISSION_CURRENT seen (seq 2) but the length unknown: MAVSDK learns it only by transfer.
    text = monitor.format_snapshot(monitor.Snapshot(mission_current=2))
    assert "mission   2/?" in text


def test_monitor_snapshot_is_complete_only_when_every_stream_arrived() -> None:
    full = monitor.Snapshot(
        lat_deg=47.4, battery_v=16.8, roll_deg=0.0, gps_fix="FIX_3D", landed_state="ON_GROUND"
    )
    assert full.complete
    assert not dataclasses.replace(full, gps_fix="NO_GPS").complete
    assert not dataclasses.replace(full, battery_v=math.nan).complete
    assert not dataclasses.replace(full, landed_state="UNKNOWN").complete


def test_monitor_arguments() -> None:
    ns = monitor.build_parser().parse_args(["--once", "--duration", "3", "--no-download", "-v"])
    assert (ns.url, ns.once, ns.duration, ns.no_download, ns.verbose) == (
        "udpin://0.0.0.0:14540",
        True,
        3.0,
        True,
        True,
    )
    assert fly_plan.build_parser().parse_args(["m.plan", "-v"]).verbose is True


def test_px4_mode_names() -> None:
    assert fly_plan_pymavlink.px4_mode_name(4 << 16 | 4 << 24) == "AUTO.MISSION"  # 67371008
    assert fly_plan_pymavlink.px4_mode_name(4 << 16 | 5 << 24) == "AUTO.RTL"
    assert fly_plan_pymavlink.px4_mode_name(3 << 16) == "POSCTL"


def test_sensor_health_needs_gyro_accel_mag_gps() -> None:
    all_bits = 0x1000_002F  # gyro 1, accel 2, mag 4, abs pressure 8, GPS 32, prearm
    assert fly_plan_pymavlink.sensors_healthy(all_bits, all_bits, all_bits)
    assert not fly_plan_pymavlink.sensors_healthy(all_bits, all_bits, all_bits & ~32)
    assert not fly_plan_pymavlink.sensors_healthy(all_bits & ~4, all_bits, all_bits)


def test_demo_vehicle_command() -> None:
    cmd = vehicle_command(None, Path("/tmp/logs"), 24550, Path("/s/fire.toml"))
    tail = cmd[cmd.index("run") :]
    assert tail == [
        "run",
        "--speedup",
        "max",
        "--log-dir",
        "/tmp/logs",
        "--exit-on-land",
        "--api-port",
        "24550",
        "--api-local-port",
        "0",
        "--no-gcs-link",
        "--scenario",
        "/s/fire.toml",
        "--seed",
        "0",
    ]
    assert vehicle_command(10.0, Path("x"), 1, Path("s"))[cmd.index("--speedup") + 1] == "10"
    seeded = vehicle_command(None, Path("x"), 1, Path("s"), seed=3)
    assert seeded[seeded.index("--seed") + 1] == "3"


def test_demo_takes_a_seed() -> None:
    from autopilot.sitl.cli import build_parser

    assert build_parser().parse_args(["demo", "--seed", "4"]).seed == 4
    assert build_parser().parse_args(["demo"]).seed == 0


def test_free_udp_port_can_be_bound() -> None:
    port = free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))


# --- pymavlink mission handshake against a scripted vehicle ------------------------------


class _Msg:
    def __init__(self, mtype: str, **fields: Any) -> None:
        self._type = mtype
        self.__dict__.update(fields)

    def get_type(self) -> str:
        return self._type

    def get_srcSystem(self) -> int:
        return 1

    def get_srcComponent(self) -> int:
        return 1


class _ScriptedVehicle:
    """Plays the vehicle's side of the mission protocol as the MAVLink spec describes it."""

    def __init__(self, drop_first_request: bool = False) -> None:
        self.inbox: deque[_Msg] = deque()
        self.stored: list[PlanItem] = []
        self._upload: list[PlanItem | None] = []
        self._drop = drop_first_request
        self.sent_items: list[int] = []

    # the conn / mav surface Link uses
    @property
    def mav(self) -> _ScriptedVehicle:
        return self

    def recv_match(self, blocking: bool, timeout: float) -> _Msg | None:
        return self.inbox.popleft() if self.inbox else None

    def heartbeat_send(self, *args: Any) -> None:
        pass

    def mission_count_send(self, ts: int, tc: int, count: int, mtype: int) -> None:
        self._upload = [None] * count
        if self._drop:
            self._drop = False  # lose the first request: the client must send COUNT again
            return
        self.inbox.append(_Msg("MISSION_REQUEST_INT", seq=0, mission_type=0))

    def mission_item_int_send(self, ts: int, tc: int, seq: int, *f: Any) -> None:
        self.sent_items.append(seq)
        self._upload[seq] = PlanItem(seq, *f)
        if seq + 1 < len(self._upload):
            self.inbox.append(_Msg("MISSION_REQUEST_INT", seq=seq + 1, mission_type=0))
        else:
            self.stored = [it for it in self._upload if it is not None]
            self.inbox.append(_Msg("MISSION_ACK", type=0, mission_type=0))

    def mission_request_list_send(self, ts: int, tc: int, mtype: int) -> None:
        self.inbox.append(_Msg("MISSION_COUNT", count=len(self.stored), mission_type=0))

    def mission_request_int_send(self, ts: int, tc: int, seq: int, mtype: int) -> None:
        it = self.stored[seq]
        self.inbox.append(_Msg("MISSION_ITEM_INT", **dataclasses.asdict(it)))

    def mission_ack_send(self, *args: Any) -> None:
        pass


def _link(vehicle: _ScriptedVehicle) -> fly_plan_pymavlink.Link:
    link = fly_plan_pymavlink.Link(vehicle, say=lambda _line: None)
    link.target_system = 1
    return link


def test_upload_then_download_round_trips_the_survey() -> None:
    items = load_plan(SURVEY).items
    vehicle = _ScriptedVehicle()
    link = _link(vehicle)
    link.upload(items)
    assert vehicle.sent_items == list(range(12))
    assert fly_plan_pymavlink.compare_missions(items, link.download()) == []


def test_upload_resends_count_when_no_request_comes(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fly_plan_pymavlink, "MISSION_STEP_WAIT_S", 0.05)
    items = load_plan(TEN).items
    vehicle = _ScriptedVehicle(drop_first_request=True)
    _link(vehicle).upload(items)
    assert vehicle.stored == list(items)


def test_upload_refusal_names_the_mission_result() -> None:
    vehicle = _ScriptedVehicle()
    vehicle.mission_count_send = lambda *a: vehicle.inbox.append(  # type: ignore[method-assign]
        _Msg("MISSION_ACK", type=4, mission_type=0)
    )
    with pytest.raises(fly_plan_pymavlink.FlightError, match="MAV_MISSION_NO_SPACE"):
        _link(vehicle).upload(load_plan(TEN).items)


def test_compare_missions_reports_count_and_field_mismatches() -> None:
    items = load_plan(TEN).items
    assert fly_plan_pymavlink.compare_missions(items, items[:9]) == [
        "vehicle holds 9 items, 10 were uploaded"
    ]
    moved = [*items[:9], PlanItem(9, 3, 16, 0, 1, 0.0, 0.0, 0.0, math.nan, 0, 0, 20.0)]
    (diff,) = fly_plan_pymavlink.compare_missions(items, moved)
    assert diff.startswith("item 9: x,y ")


# --- this reader agrees with MAVSDK's own QGC importer ------------------------------------


def test_builtin_reader_matches_mavsdk_importer(monkeypatch: pytest.MonkeyPatch) -> None:
    """MAVSDK needs a discovered system to import, so a pymavlink stand-in sends heartbeats."""
    import asyncio
    import threading

    monkeypatch.setenv("MAVLINK20", "1")
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    from pymavlink import mavutil

    port = free_udp_port()
    stop = threading.Event()
    beacon = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=1, source_component=1, dialect="common"
    )

    def beat() -> None:
        while not stop.wait(0.1):
            beacon.mav.heartbeat_send(13, 12, 1, 0, 3)  # hexarotor, PX4, custom mode

    async def imported() -> dict[str, list[tuple[Any, ...]]]:
        m = fly_plan.Mavsdk(
            fly_plan.Configuration.create_with_component_type(fly_plan.ComponentType.GROUND_STATION)
        )
        try:
            await m.add_any_connection(f"udpin://127.0.0.1:{port}")
            drone = await m.first_autopilot(timeout_s=5.0)
            assert drone is not None
            raw = MissionRawAsync(drone)
            out = {}
            for path in (SURVEY, TEN):
                data = await raw.import_qgroundcontrol_mission(str(path))
                out[path.name] = [_fields(it) for it in data.mission_items]
            raw.destroy()
            return out
        finally:
            m.destroy()

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        got = asyncio.run(imported())
    finally:
        stop.set()
        thread.join()
        beacon.close()
    for path in (SURVEY, TEN):
        ours = [_fields(it) for it in load_plan(path).items]
        assert got[path.name] == ours, path.name


def _fields(it: Any) -> tuple[Any, ...]:
    names = ("seq", "frame", "command", "current", "autocontinue", "x", "y", "mission_type")
    floats = tuple(
        "nan" if math.isnan(v) else round(v, 4)
        for v in (it.param1, it.param2, it.param3, it.param4, it.z)
    )
    return tuple(getattr(it, n) for n in names) + floats
