"""Failsafes as PX4 defines them: each triggers, announces itself, switches to the mode its
parameter names, and ends as that mode ends (landed and disarmed), on the kinematic double.

Data-link loss (COM_DL_LOSS_T, NAV_DLL_ACT), position loss / poor accuracy (COM_POS_FS_EPH),
battery (BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR, COM_LOW_BAT_ACT) and offboard loss.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.commander.failsafe import (
    BatteryLevel,
    LinkMonitor,
    PositionMonitor,
    battery_action,
    battery_level,
)
from autopilot.commander.px4_modes import FlightMode
from autopilot.msg.commander_events import (
    ACCEPTED,
    SEV_CRITICAL,
    SEV_EMERGENCY,
    SEV_INFO,
    SEV_WARNING,
    TEMPORARILY_REJECTED,
    Outbound,
    StatusText,
)
from autopilot.msg.setpoint import ControlMode

try:
    from tests.unit.test_commander_sim import DT_US, Sim, command
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import DT_US, Sim, command  # type: ignore[no-redef]

ARM, TAKEOFF, LAND, RTL, SET_MODE, REPOSITION = 400, 22, 21, 20, 176, 192
NAN = math.nan
S = 1_000_000


class FsSim(Sim):
    """The Sim with a wall clock running ``speedup`` times slower than sim time, an optional
    GCS sending HEARTBEAT at 1 Hz of wall time, and every STATUSTEXT kept with its severity."""

    def __post_init__(self) -> None:
        self.said: list[tuple[int, str]] = []
        self.wall_us = 0
        self.speedup = 1.0
        self.gcs_alive = False
        self.next_hb_us = 0
        super().__post_init__()

    def tick(self) -> None:
        self.wall_us += round(DT_US / self.speedup)
        if self.gcs_alive and self.wall_us >= self.next_hb_us:
            self.cmdr.on_gcs_heartbeat(self.wall_us)
            self.next_hb_us = self.wall_us + S
        self.cmdr.set_peer_time(self.wall_us)
        super().tick()

    def _collect(self, out: list[Outbound]) -> None:
        super()._collect(out)
        self.said.extend((o.severity, o.text) for o in out if isinstance(o, StatusText))

    def start_gcs(self) -> None:
        self.gcs_alive = True
        self.next_hb_us = self.wall_us

    def severity_of(self, text: str) -> int:
        return next(sev for sev, t in self.said if t == text)


def flying(alt_m: float = 10.0, north_m: float = 0.0, gcs: bool = False) -> FsSim:
    """Armed, holding at ``alt_m`` above home and ``north_m`` north of it."""
    sim = FsSim()
    p = sim.params
    p.set("MIS_TAKEOFF_ALT", alt_m)
    p.set("RTL_RETURN_ALT", alt_m)  # return at the current height: quick tests
    p.set("RTL_DESCEND_ALT", min(alt_m, 5.0))
    if gcs:
        sim.start_gcs()
        sim.tick()
    assert sim.do(command(ARM, 1)) == ACCEPTED
    assert sim.do(command(TAKEOFF)) == ACCEPTED
    sim.run(60, until=lambda s: s.cmdr.mode is FlightMode.LOITER)
    if north_m:
        lat, lon, alt = sim.origin.to_geodetic(north_m, 0.0, -alt_m)
        req = command(REPOSITION, -1, 1, 0, NAN, lat * 1e7, lon * 1e7, alt, is_int=True, frame=5)
        assert sim.do(req) == ACCEPTED
        sim.run(60, until=lambda s: math.dist(s.vehicle.pos, (north_m, 0.0, -alt_m)) < 0.2)
    sim.run(1)
    return sim


def land_and_disarm(sim: FsSim, limit_s: float = 200.0) -> None:
    sim.run(limit_s, until=lambda s: not s.cmdr.armed)
    assert not sim.cmdr.armed and sim.alt_m == 0.0
    assert "Disarmed by landing" in sim.texts


# ---- data-link loss ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("nav_dll_act", "mode_after", "text"),
    [
        (1, FlightMode.LOITER, "Failsafe: data link lost, holding position"),
        (2, FlightMode.RTL, "Failsafe: data link lost, returning"),
        (3, FlightMode.LAND, "Failsafe: data link lost, landing"),
        (5, FlightMode.LOITER, "Failsafe: data link lost, disarming"),  # Terminate
        (6, FlightMode.LOITER, "Failsafe: data link lost, disarming"),
    ],
)
def test_data_link_loss_acts_as_nav_dll_act_says(
    nav_dll_act: int, mode_after: FlightMode, text: str
) -> None:
    sim = flying(10.0, north_m=30.0, gcs=True)
    sim.params.set("NAV_DLL_ACT", nav_dll_act)
    sim.gcs_alive = False
    last_hb_us = sim.next_hb_us - S
    sim.run(20, until=lambda s: text in s.texts)
    # COM_DL_LOSS_T = 10 s after the last heartbeat (one 20 ms tick of slack)
    assert abs((sim.wall_us - last_hb_us) * 1e-6 - 10.0) <= 0.021
    assert sim.severity_of("Connection to ground station lost") == SEV_WARNING
    assert sim.severity_of(text) == SEV_CRITICAL
    assert sim.cmdr.mode is mode_after
    assert sim.cmdr.armed == (nav_dll_act < 5)


def test_data_link_loss_disabled_only_announces() -> None:
    sim = flying(10.0, gcs=True)
    assert sim.params.get_int("NAV_DLL_ACT") == 0  # PX4's default
    sim.gcs_alive = False
    sim.run(15)
    assert "Connection to ground station lost" in sim.texts
    assert sim.cmdr.mode is FlightMode.LOITER and sim.cmdr.armed


def test_data_link_loss_return_lands_at_home_and_disarms_and_regain_keeps_returning() -> None:
    sim = flying(10.0, north_m=40.0, gcs=True)
    sim.params.set("NAV_DLL_ACT", 2)
    sim.gcs_alive = False
    sim.run(12)
    assert sim.cmdr.mode is FlightMode.RTL
    sim.start_gcs()  # the GCS is back
    sim.tick()
    assert sim.said[-1] == (SEV_INFO, "Data link regained")
    assert sim.cmdr.mode is FlightMode.RTL  # PX4: kept until the user changes mode
    land_and_disarm(sim)
    assert math.hypot(sim.vehicle.pos[0], sim.vehicle.pos[1]) < 0.3


def test_after_regain_the_user_can_take_over_and_a_new_loss_triggers_again() -> None:
    sim = flying(10.0, north_m=20.0, gcs=True)
    sim.params.set("NAV_DLL_ACT", 2)
    sim.gcs_alive = False
    sim.run(12)
    sim.start_gcs()
    sim.run(1)
    assert sim.do(command(SET_MODE, 1, 4, 3)) == ACCEPTED  # the user: Hold
    sim.run(3)
    assert sim.cmdr.mode is FlightMode.LOITER
    sim.gcs_alive = False
    sim.run(12)
    assert sim.cmdr.mode is FlightMode.RTL
    assert sim.texts.count("Failsafe: data link lost, returning") == 2


def test_no_data_link_failsafe_before_a_gcs_was_ever_seen() -> None:
    sim = flying(10.0)
    sim.params.set("NAV_DLL_ACT", 2)
    sim.run(30)
    assert sim.cmdr.mode is FlightMode.LOITER
    assert "Connection to ground station lost" not in sim.texts


def test_data_link_loss_while_disarmed_or_landing_only_announces() -> None:
    sim = FsSim()
    sim.params.set("NAV_DLL_ACT", 3)
    sim.start_gcs()
    sim.run(1)
    sim.gcs_alive = False
    sim.run(12)
    assert "Connection to ground station lost" in sim.texts and not sim.cmdr.armed
    landing = flying(20.0, gcs=True)
    landing.params.set("NAV_DLL_ACT", 2)
    assert landing.do(command(LAND)) == ACCEPTED
    landing.gcs_alive = False
    landing.run(12)
    assert landing.cmdr.mode is FlightMode.LAND  # PX4 ignores the loss while landing
    assert "Failsafe: data link lost, returning" not in landing.texts


@pytest.mark.parametrize("speedup", [100.0, 0.01])
def test_no_false_data_link_loss_at_any_speedup(speedup: float) -> None:
    # at 100x, 100 s of sim time pass between two 1 Hz heartbeats; at 0.01x, 100 heartbeats
    # arrive per 20 ms tick. Neither is a loss: the wall clock says the GCS is there.
    sim = flying(10.0, gcs=True)
    sim.params.set("NAV_DLL_ACT", 3)
    sim.speedup = speedup
    sim.run(300 if speedup > 1 else 3)
    assert "Connection to ground station lost" not in sim.texts
    assert sim.cmdr.mode is FlightMode.LOITER


def test_a_wall_clock_stall_with_heartbeats_queued_is_no_data_link_loss() -> None:
    # the process stalls 30 s of wall time (sim time barely moves); the queued heartbeats are
    # read only after the next tick: the sim clock has not waited COM_DL_LOSS_T
    sim = flying(10.0, gcs=True)
    sim.params.set("NAV_DLL_ACT", 3)
    sim.gcs_alive = False
    sim.wall_us += 30 * S
    sim.tick()
    sim.start_gcs()
    sim.run(5)
    assert "Connection to ground station lost" not in sim.texts


def test_data_link_loss_at_a_speedup_trips_after_com_dl_loss_t_of_wall_time() -> None:
    sim = flying(10.0, gcs=True)
    sim.params.set("NAV_DLL_ACT", 1)
    sim.speedup = 10.0
    sim.gcs_alive = False
    last_hb_us = sim.next_hb_us - S
    sim.run(200, until=lambda s: "Connection to ground station lost" in s.texts)
    # 10 s of wall time = 100 s of sim time; a tick is 2 ms of wall time here
    assert abs((sim.wall_us - last_hb_us) * 1e-6 - 10.0) <= 0.003


def test_arming_needs_a_gcs_when_data_link_loss_is_enabled() -> None:
    sim = FsSim()
    sim.params.set("NAV_DLL_ACT", 2)
    assert sim.do(command(ARM, 1)) == TEMPORARILY_REJECTED
    assert sim.texts[-1] == "Arming denied: no connection to the ground control station"
    sim.start_gcs()
    sim.tick()
    assert sim.do(command(ARM, 1)) == ACCEPTED


# ---- position loss and poor accuracy -------------------------------------------------------


@pytest.mark.parametrize(
    ("flags", "text"),
    [
        ({"global_position_valid": False}, "Failsafe: no global position, landing"),
        ({"eph_m": 6.0}, "Failsafe: no global position, landing"),  # COM_POS_FS_EPH 5 m
        (
            {"global_position_valid": False, "local_position_valid": False},
            "Failsafe: no position, descending",
        ),
    ],
)
@pytest.mark.parametrize("mode", ["hold", "mission-like return"])
def test_position_loss_in_an_auto_mode_lands(flags: dict[str, float], text: str, mode: str) -> None:
    sim = flying(10.0, north_m=30.0)
    if mode != "hold":
        assert sim.do(command(RTL)) == ACCEPTED
        sim.run(2)
    sim.flags.update(flags)  # type: ignore[arg-type]
    sim.tick()
    assert sim.cmdr.mode is FlightMode.LAND
    assert sim.said[-1] == (SEV_CRITICAL, text)
    land_and_disarm(sim)


def test_without_any_position_the_descent_has_no_horizontal_target() -> None:
    sim = flying(10.0, north_m=30.0)
    sim.flags.update(global_position_valid=False, local_position_valid=False)
    sim.run(2)
    sp = sim.sp
    assert sp.mode is ControlMode.VELOCITY and all(math.isnan(v) for v in sp.pos_ned_m)
    # PX4's Descend: MPC_LAND_SPEED, whatever the height, level (zero horizontal
    # acceleration, no horizontal velocity loop on a dead-reckoned velocity)
    vn, ve, vd = sp.vel_ned_m_s
    assert math.isnan(vn) and math.isnan(ve) and vd == sim.params.get("MPC_LAND_SPEED")
    assert sp.acc_ned_m_s2[:2] == (0.0, 0.0)


def test_position_back_keeps_landing_and_hold_needs_a_second_of_good_position() -> None:
    sim = flying(20.0)
    sim.flags["eph_m"] = 8.0  # type: ignore[assignment]
    sim.tick()
    assert sim.cmdr.mode is FlightMode.LAND
    sim.flags["eph_m"] = 0.5  # type: ignore[assignment]
    sim.run(0.5)
    # PX4's 1 s probation: a position that failed is not used again at once
    assert sim.do(command(SET_MODE, 1, 4, 3)) == TEMPORARILY_REJECTED
    assert sim.texts[-1] == "Hold mode denied: no global position"
    sim.run(0.6)
    assert sim.cmdr.mode is FlightMode.LAND  # no jump back: the user decides
    assert sim.said[-1] == (SEV_INFO, "Global position regained, staying in Land")
    assert sim.do(command(SET_MODE, 1, 4, 3)) == ACCEPTED


def test_position_mode_without_local_position_falls_back_to_altitude() -> None:
    from pymavlink.dialects.v20 import common as mavlink2

    sim = flying(10.0)
    centred = mavlink2.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0)
    sim.send(centred)
    assert sim.do(command(SET_MODE, 1, 3)) == ACCEPTED
    sim.flags["local_position_valid"] = False
    sim.send(centred)
    sim.tick()
    assert sim.cmdr.mode is FlightMode.ALTCTL
    assert sim.said[-1] == (SEV_CRITICAL, "Failsafe: no local position, switching to Altitude")


def test_poor_accuracy_on_the_ground_triggers_nothing() -> None:
    sim = FsSim()
    sim.flags["eph_m"] = 9.0  # type: ignore[assignment]
    sim.run(2)
    assert not any(t.startswith("Failsafe") for t in sim.texts)


# ---- battery -------------------------------------------------------------------------------


def test_battery_levels_from_the_thresholds() -> None:
    # BAT_LOW_THR 0.15, BAT_CRIT_THR 0.07, BAT_EMERGEN_THR 0.05
    def lvl(r: float, prev: BatteryLevel = BatteryLevel.NONE) -> BatteryLevel:
        return battery_level(r, 0.15, 0.07, 0.05, prev)

    assert lvl(0.50) is BatteryLevel.NONE
    assert lvl(0.14) is BatteryLevel.LOW
    assert lvl(0.06) is BatteryLevel.CRITICAL
    assert lvl(0.04) is BatteryLevel.EMERGENCY
    # easing needs the threshold + 0.02: 0.16 < 0.17 stays low, 0.17 is clear
    assert lvl(0.16, BatteryLevel.LOW) is BatteryLevel.LOW
    assert lvl(0.17, BatteryLevel.LOW) is BatteryLevel.NONE
    # from emergency at 0.08: clear of emergency (0.07) but not of critical (0.09)
    assert lvl(0.08, BatteryLevel.EMERGENCY) is BatteryLevel.CRITICAL


@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.sampled_from(list(BatteryLevel)))
def test_battery_level_is_monotone_and_worsens_at_once(a: float, b: float, prev: int) -> None:
    lo, hi = min(a, b), max(a, b)
    p = BatteryLevel(prev)
    assert battery_level(lo, 0.15, 0.07, 0.05, p) >= battery_level(hi, 0.15, 0.07, 0.05, p)
    fresh = battery_level(lo, 0.15, 0.07, 0.05, BatteryLevel.NONE)
    assert battery_level(lo, 0.15, 0.07, 0.05, p) >= fresh  # never better than the charge


@pytest.mark.parametrize(
    ("act", "level", "action"),
    [
        (0, BatteryLevel.LOW, "warn"),
        (2, BatteryLevel.LOW, "warn"),
        (0, BatteryLevel.CRITICAL, "warn"),
        (1, BatteryLevel.CRITICAL, "return"),
        (2, BatteryLevel.CRITICAL, "land"),
        (3, BatteryLevel.CRITICAL, "return"),
        (0, BatteryLevel.EMERGENCY, "warn"),
        (1, BatteryLevel.EMERGENCY, "return"),
        (2, BatteryLevel.EMERGENCY, "land"),
        (3, BatteryLevel.EMERGENCY, "land"),
        (3, BatteryLevel.NONE, "none"),
    ],
)
def test_battery_action_table_is_px4s(act: int, level: BatteryLevel, action: str) -> None:
    assert battery_action(act, level) == action


@pytest.mark.parametrize(
    ("act", "remaining", "mode_after", "said"),
    [
        (0, 0.10, FlightMode.LOITER, (SEV_WARNING, "Low battery level, return advised")),
        (3, 0.10, FlightMode.LOITER, (SEV_WARNING, "Low battery level, return advised")),
        (0, 0.06, FlightMode.LOITER, (SEV_CRITICAL, "Critical battery level, land now")),
        (1, 0.06, FlightMode.RTL, (SEV_CRITICAL, "Failsafe: critical battery, returning")),
        (2, 0.06, FlightMode.LAND, (SEV_CRITICAL, "Failsafe: critical battery, landing")),
        (3, 0.06, FlightMode.RTL, (SEV_CRITICAL, "Failsafe: critical battery, returning")),
        (3, 0.04, FlightMode.LAND, (SEV_CRITICAL, "Failsafe: emergency battery, landing")),
    ],
)
def test_battery_failsafe_acts_as_com_low_bat_act_says(
    act: int, remaining: float, mode_after: FlightMode, said: tuple[int, str]
) -> None:
    sim = flying(10.0, north_m=20.0)
    sim.params.set("COM_LOW_BAT_ACT", act)
    sim.cmdr.on_battery(remaining, 14.0, sim.now_us)
    sim.tick()
    assert said in sim.said
    assert sim.cmdr.mode is mode_after
    if mode_after is not FlightMode.LOITER:
        land_and_disarm(sim)


def test_battery_emergency_during_the_critical_return_lands_now() -> None:
    sim = flying(10.0, north_m=60.0)
    sim.params.set("COM_LOW_BAT_ACT", 3)
    sim.cmdr.on_battery(0.06, 14.2, sim.now_us)
    sim.run(3)
    assert sim.cmdr.mode is FlightMode.RTL
    sim.cmdr.on_battery(0.04, 13.9, sim.now_us)
    sim.tick()
    assert sim.cmdr.mode is FlightMode.LAND
    assert (SEV_EMERGENCY, "Emergency battery level, land immediately") in sim.said
    land_and_disarm(sim)
    assert sim.vehicle.pos[0] > 30.0  # landed where it was, not at home


def test_battery_recovery_is_announced_and_the_failsafe_mode_stays() -> None:
    sim = flying(10.0, north_m=20.0)
    sim.params.set("COM_LOW_BAT_ACT", 3)
    sim.cmdr.on_battery(0.06, 14.2, sim.now_us)
    sim.tick()
    assert sim.cmdr.mode is FlightMode.RTL
    sim.cmdr.on_battery(0.5, 16.0, sim.now_us)  # e.g. SIM_BAT_MIN_PCT raised in flight
    sim.tick()
    assert sim.said[-1] == (SEV_INFO, "Battery level recovered")
    assert sim.cmdr.mode is FlightMode.RTL
    # the same level again is a new event: it announces and acts again
    assert sim.do(command(SET_MODE, 1, 4, 3)) == ACCEPTED
    sim.cmdr.on_battery(0.06, 14.2, sim.now_us)
    sim.tick()
    assert sim.cmdr.mode is FlightMode.RTL
    assert sim.texts.count("Failsafe: critical battery, returning") == 2


def test_battery_noise_at_a_threshold_announces_once() -> None:
    sim = flying(10.0)
    for r in (0.149, 0.151, 0.149, 0.155, 0.148):
        sim.cmdr.on_battery(r, 15.0, sim.now_us)
        sim.tick()
    assert sim.texts.count("Low battery level, return advised") == 1


def test_battery_level_reached_before_arming_only_warns() -> None:
    sim = FsSim()
    sim.params.set("COM_LOW_BAT_ACT", 2)
    sim.cmdr.on_battery(0.06, 14.2, sim.now_us)
    assert sim.do(command(ARM, 1)) == TEMPORARILY_REJECTED
    assert sim.texts[-1] == "Arming denied: low battery"
    sim.cmdr.on_battery(0.12, 14.6, sim.now_us)  # low: arming allowed, warned after arming
    sim.params.set("MIS_TAKEOFF_ALT", 5.0)
    assert sim.do(command(ARM, 1)) == ACCEPTED
    assert sim.do(command(TAKEOFF)) == ACCEPTED
    sim.run(20, until=lambda s: s.cmdr.mode is FlightMode.LOITER)
    assert sim.texts.count("Low battery level, return advised") == 1
    sim.cmdr.on_battery(0.06, 14.2, sim.now_us)  # worse than at arming: acts
    sim.tick()
    assert sim.cmdr.mode is FlightMode.LAND


def test_unknown_battery_values_are_ignored() -> None:
    sim = flying(10.0)
    for r in (NAN, -1.0, 2.0, math.inf):
        sim.cmdr.on_battery(r, NAN, sim.now_us)
        sim.tick()
    assert sim.cmdr.battery_level is BatteryLevel.NONE
    assert math.isnan(sim.cmdr.battery_remaining)


# ---- offboard loss in the same structure ---------------------------------------------------


def test_offboard_loss_is_announced_as_a_failsafe() -> None:
    from pymavlink.dialects.v20 import common as mavlink2

    sim = flying(10.0)
    sim.params.set("COM_OBL_RC_ACT", 3)  # Return
    hover = mavlink2.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 1, 0b0000_1101_1100_0111, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.0
    )
    sim.send(hover)
    assert sim.do(command(SET_MODE, 1, 6)) == ACCEPTED
    sim.run(2)
    assert sim.cmdr.mode is FlightMode.RTL
    assert (SEV_CRITICAL, "Failsafe: offboard lost, returning") in sim.said


# ---- the monitors on their own -------------------------------------------------------------


def test_link_monitor_needs_both_clocks_to_have_waited() -> None:
    m = LinkMonitor()
    assert not m.check(100 * S, 100 * S, 10.0)  # no GCS seen yet
    m.heartbeat(0, 0)
    assert not m.check(11 * S, 1 * S, 10.0)  # wall waited, sim did not
    assert not m.check(1 * S, 11 * S, 10.0)  # sim waited, wall did not
    assert m.check(11 * S, 11 * S, 10.0) and m.lost
    assert not m.check(12 * S, 12 * S, 10.0)  # fires once
    assert m.heartbeat(12 * S, 12 * S) and not m.lost  # regained


def test_position_monitor_probation() -> None:
    m = PositionMonitor()
    assert m.update(True, 0.5, 5.0, 0)
    assert not m.update(True, 5.1, 5.0, 1 * S)
    assert not m.update(True, 0.5, 5.0, 1 * S + 999_999)
    assert m.update(True, 0.5, 5.0, 2 * S)
    assert not m.update(True, NAN, 5.0, 3 * S)  # an unknown accuracy fails
