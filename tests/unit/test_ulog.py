"""The PX4 ULog of a flight: the encoder against pyulog, a crash-cut file, and a real flight
whose topics cover it from arming to landing with the stack's (not the simulator's) values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from autopilot.commander.px4_modes import FlightMode
from autopilot.sitl.ulog_recorder import ARMING_STATE_ARMED, NAV_STATE, TOPIC_FIELDS
from autopilot.sitl.ulog_writer import UlogWriter
from autopilot.sitl.vehicle import Vehicle
from autopilot.sitl.vehicle_config import VehicleConfig
from tests.unit.inproc_gcs import Gcs

ISSUE_TOPICS = (
    "vehicle_local_position",
    "vehicle_global_position",
    "vehicle_attitude",
    "vehicle_gps_position",
    "sensor_gps",
    "battery_status",
    "actuator_outputs",
    "vehicle_status",
    "estimator_status",
    "vehicle_local_position_setpoint",
)
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_LAND = 21
FLIGHT_TEXTS: list[str] = []
"""The STATUSTEXTs the ground station heard during the fixture's flight."""


def _write_sample_log(path: Path) -> None:
    w = UlogWriter(path, 1234)
    topic = w.define(
        "sample_topic",
        [("uint64_t", "timestamp"), ("float[3]", "xyz"), ("double", "lat"), ("uint8_t", "n"),
         ("bool", "ok"), ("int32_t", "count")],
    )  # fmt: skip
    w.info("sys_name", "hexsitl")
    w.param("MPC_XY_CRUISE", 5.5, is_int=False)
    w.param("BAT1_N_CELLS", 4, is_int=True)
    w.begin_data()
    for i in range(100):
        w.write(topic, (i * 10_000, 1.0 * i, -2.0, 0.5, 47.0 + i * 1e-7, i % 256, i % 2 == 0, -i))
    w.log(500_000, "Takeoff detected")
    w.param("MPC_XY_CRUISE", 7.0, is_int=False)
    w.close()


def test_encoder_round_trips_through_pyulog(tmp_path: Path) -> None:
    path = tmp_path / "sample.ulg"
    _write_sample_log(path)
    log = ULog(str(path))
    assert log.start_timestamp == 1234
    assert log.msg_info_dict["sys_name"] == "hexsitl"
    assert log.initial_parameters["MPC_XY_CRUISE"] == pytest.approx(5.5)
    assert log.initial_parameters["BAT1_N_CELLS"] == 4
    assert [(name, value) for _, name, value in log.changed_parameters] == [
        ("MPC_XY_CRUISE", pytest.approx(7.0))
    ]
    d = log.get_dataset("sample_topic").data
    assert list(d["timestamp"][:3]) == [0, 10_000, 20_000]
    np.testing.assert_allclose(d["xyz[0]"], np.arange(100.0))
    np.testing.assert_allclose(d["xyz[1]"], -2.0)
    np.testing.assert_allclose(d["lat"], 47.0 + np.arange(100) * 1e-7, rtol=0, atol=1e-12)
    assert list(d["n"][:3]) == [0, 1, 2] and list(d["ok"][:2]) == [1, 0]
    assert d["count"][99] == -99
    assert [m.message for m in log.logged_messages] == ["Takeoff detected"]


def test_a_file_cut_mid_message_reads_up_to_the_cut(tmp_path: Path) -> None:
    """What kill -9 leaves: the bytes flushed so far, possibly ending inside a message."""
    path = tmp_path / "sample.ulg"
    _write_sample_log(path)
    raw = path.read_bytes()
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(raw[: len(raw) * 2 // 3 + 7])
    d = ULog(str(cut)).get_dataset("sample_topic").data
    assert 40 < len(d["timestamp"]) < 100
    np.testing.assert_allclose(d["xyz[0]"], np.arange(len(d["timestamp"])))


def test_define_after_data_is_refused(tmp_path: Path) -> None:
    w = UlogWriter(tmp_path / "x.ulg", 0)
    w.begin_data()
    with pytest.raises(RuntimeError, match="after the data section"):
        w.define("late", [("uint64_t", "timestamp")])
    w.close()


def test_topics_start_with_timestamp() -> None:
    for name, fields in TOPIC_FIELDS.items():
        assert fields[0] == ("uint64_t", "timestamp"), name


@pytest.fixture(scope="module")
def flight_ulog(tmp_path_factory: pytest.TempPathFactory) -> tuple[ULog, float, float]:
    """Take off to 10 m, hover, land; returns the ULog, the arm and the disarm sim times."""
    path = tmp_path_factory.mktemp("ulog") / "flight.ulg"
    v = Vehicle(VehicleConfig(links=1))
    v.params.set("MIS_TAKEOFF_ALT", 10.0)
    recorder = v.start_ulog(path, 0)
    try:
        gcs = Gcs(v)
        assert gcs.fly(30.0, until=lambda: v.commander.arming_refusal(v.estimate, v.now_us) is None)
        assert gcs.command(MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        arm_s = v.now_us / 1e6
        assert gcs.command(MAV_CMD_NAV_TAKEOFF) == 0
        gcs.fly(20.0)
        assert gcs.command(MAV_CMD_NAV_LAND) == 0
        assert gcs.fly(40.0, until=lambda: not v.commander.armed)
        disarm_s = v.now_us / 1e6
        gcs.fly(2.0)
        FLIGHT_TEXTS.extend(text for _, _, text in gcs.texts)
    finally:
        recorder.close()
    return ULog(str(path)), arm_s, disarm_s


def test_flight_ulog_has_px4_topics_over_the_whole_flight(
    flight_ulog: tuple[ULog, float, float],
) -> None:
    log, arm_s, disarm_s = flight_ulog
    names = {d.name for d in log.data_list}
    assert set(ISSUE_TOPICS) <= names
    for name in ISSUE_TOPICS:
        t_s = log.get_dataset(name).data["timestamp"] / 1e6
        assert t_s[0] < arm_s and t_s[-1] > disarm_s, name
        assert np.all(np.diff(t_s) >= 0), name


def test_flight_ulog_values_follow_the_flight(flight_ulog: tuple[ULog, float, float]) -> None:
    log, arm_s, disarm_s = flight_ulog
    status = log.get_dataset("vehicle_status").data
    t = status["timestamp"] / 1e6
    armed = status["arming_state"] == ARMING_STATE_ARMED
    assert not armed[t < arm_s - 0.5].any() and armed[(t > arm_s + 0.5) & (t < disarm_s - 1)].all()
    assert NAV_STATE[FlightMode.TAKEOFF] in set(status["nav_state"])
    assert NAV_STATE[FlightMode.LAND] in set(status["nav_state"])
    lp = log.get_dataset("vehicle_local_position").data
    gt = log.get_dataset("vehicle_local_position_groundtruth").data
    assert min(lp["z"]) == pytest.approx(-10.0, abs=1.0)
    # the estimate is the stack's, not a copy of the truth, yet close to it
    assert not np.array_equal(lp["z"], gt["z"])
    np.testing.assert_allclose(lp["z"], gt["z"], atol=1.0)
    gps = log.get_dataset("vehicle_gps_position").data
    assert (gps["fix_type"] >= 3).all() and (gps["satellites_used"] > 5).all()
    bat = log.get_dataset("battery_status").data
    assert bat["discharged_mah"][-1] > bat["discharged_mah"][0]
    out = log.get_dataset("actuator_outputs").data
    flying = (out["timestamp"] / 1e6 > arm_s + 3) & (out["timestamp"] / 1e6 < disarm_s - 3)
    assert out["noutputs"][0] == 6
    assert (out["output[0]"][flying] > 1100).all() and (out["output[5]"][flying] < 2000).all()


def test_flight_ulog_keeps_the_console_messages(flight_ulog: tuple[ULog, float, float]) -> None:
    """Every STATUSTEXT the vehicle broadcast is also a logged string, at its sim time."""
    log, _, _ = flight_ulog
    logged = [m.message for m in log.logged_messages]
    assert logged[0].startswith("hexsitl: logging started")
    assert len(logged) > 1
    assert set(logged[1:]) <= set(FLIGHT_TEXTS)
    assert set(FLIGHT_TEXTS) <= set(logged)
