"""Each failsafe through the whole in-process vehicle: it triggers, says so on the MAVLink link
(STATUSTEXT), shows in the HEARTBEAT's custom_mode and ends as its parameter says.

A ground station on link 0 is played by :class:`Gcs`: it owns a wall clock that runs
``speedup`` times slower than sim time, sends a HEARTBEAT every wall second while alive and
reads every frame the vehicle sends. Commands, parameters and the mission go in as MAVLink
bytes (COMMAND_LONG, PARAM_SET, the MISSION_COUNT / MISSION_REQUEST_INT handshake). The sim
advances one outer-loop tick (20 ms) per step. Figures below measured with seed 0.
"""

from __future__ import annotations

import math

import pytest

from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.battery import state_of_charge
from sim.failures import tilt_rad
from tests.unit.inproc_gcs import Gcs

NAN = math.nan
STEP_S = 0.02  # one outer-loop tick
ARM, TAKEOFF, SET_MODE, INJECT_FAILURE = 400, 22, 176, 420
NAV_WAYPOINT = 16
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID = 6, 8
FAILURE_UNIT_GPS, FAILURE_UNIT_BATTERY, FAILURE_UNIT_MOTOR = 4, 100, 101
FAILURE_OFF, FAILURE_WRONG = 1, 4
ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED


def px4_mode(main: int, sub: int) -> int:
    """HEARTBEAT custom_mode as PX4 packs it: main << 16 | sub << 24."""
    return main << 16 | sub << 24


AUTO_LOITER, AUTO_MISSION = px4_mode(4, 3), px4_mode(4, 4)
AUTO_RTL, AUTO_LAND = px4_mode(4, 5), px4_mode(4, 6)
MISSION_NE_M = [(100.0, 0.0), (100.0, 100.0), (0.0, 100.0)]
"""A 20 m square north then east of home, 300 m at MPC_XY_CRUISE: ~60 s of flying."""


def flying_mission(seed: int = 0, speedup: float = 1.0, **params: float) -> tuple[Vehicle, Gcs]:
    """Vehicle armed and flying the 20 m mission for 20 s (about 35 m north of home)."""
    v = Vehicle(VehicleConfig(links=1, seed=seed))
    v.params.set("SYS_FAILURE_EN", 1)  # reboot-required in PX4: set before "boot"
    v.params.set("RTL_RETURN_ALT", 20.0)  # return at mission height (default 60 m climbs)
    gcs = Gcs(v, speedup)
    for name, value in params.items():
        gcs.param_set(name, value)
    gcs.upload_mission(MISSION_NE_M, 20.0)
    assert gcs.fly(30.0, until=lambda: v.commander.arming_refusal(v.estimate, v.now_us) is None)
    assert gcs.command(ARM, 1.0) == 0
    assert gcs.command(SET_MODE, 1.0, 4.0, 4.0) == 0  # custom, AUTO, MISSION
    gcs.fly(20.0)
    assert gcs.mode == AUTO_MISSION and gcs.armed
    assert v.truth_altitude_m() > 15.0
    return v, gcs


def horizontal_m(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


# ---- data-link loss (COM_DL_LOSS_T = 10 s, NAV_DLL_ACT) -----------------------------------


def silence_until_lost(v: Vehicle, gcs: Gcs) -> float:
    """Stop the heartbeats; return the wall seconds from the last one to the loss."""
    gcs.alive = False
    last_us = gcs.last_heartbeat_wall_us
    assert gcs.fly(15.0, until=lambda: not v.commander.gcs_connected)
    return (gcs.wall_us - last_us) / 1e6


def test_data_link_loss_with_nav_dll_act_2_returns_lands_and_disarms() -> None:
    v, gcs = flying_mission(NAV_DLL_ACT=2)
    waited_s = silence_until_lost(v, gcs)
    # lost on the first outer tick with more than COM_DL_LOSS_T of both wall and sim time
    # since the last heartbeat; the commander sees the wall time one 20 ms step late
    assert 10.0 < waited_s <= 10.0 + 2 * STEP_S
    t_lost = gcs.said("Connection to ground station lost")
    assert gcs.said("Failsafe: data link lost, returning") == t_lost
    assert gcs.fly(120.0, until=lambda: v.landed_and_disarmed)
    # the mode change goes out in a HEARTBEAT at once (not at the next 1 Hz beat):
    # the same 20 ms step as the STATUSTEXT
    assert gcs.mode_at(AUTO_RTL) == t_lost
    assert gcs.said("Landing detected") < gcs.said("Disarmed by landing")
    gcs.fly(1.0)
    assert not gcs.armed
    # RTL lands on home as the estimate had it at arming, flying the estimate of now: two
    # open-sky GNSS-level errors (eph ~1 m each) apart from the true home (measured 1.8 m)
    assert v.horizontal_distance_from_home_m() < 3.0
    assert gcs.failsafe_texts() == ["Failsafe: data link lost, returning"]


def test_data_link_loss_with_nav_dll_act_0_only_warns_and_the_mission_goes_on() -> None:
    v, gcs = flying_mission(NAV_DLL_ACT=0)
    silence_until_lost(v, gcs)
    gcs.said("Connection to ground station lost")
    gcs.fly(10.0)
    assert gcs.mode == AUTO_MISSION and gcs.armed
    assert gcs.failsafe_texts() == []
    # heartbeats again: announced, and nothing else changes
    gcs.alive = True
    gcs.fly(1.0)
    assert gcs.said("Data link regained") > gcs.said("Connection to ground station lost")
    assert v.commander.gcs_connected and gcs.mode == AUTO_MISSION


def test_no_false_loss_at_100x_while_heartbeats_arrive_on_the_wall_clock() -> None:
    # 1 Hz of wall time at 100x is one heartbeat per 100 s of sim time, 10 x COM_DL_LOSS_T:
    # the sim clock alone would call the link lost 10 s after each heartbeat
    v, gcs = flying_mission(speedup=100.0, NAV_DLL_ACT=2)
    gcs.fly(100.0)  # 20 + 100 s of sim = 1.2 s of wall time: heartbeats at wall 0 and 1 s
    gaps_s = [
        b - a for a, b in zip(gcs.heartbeats_sim_s[:-1], gcs.heartbeats_sim_s[1:], strict=True)
    ]
    assert len(gaps_s) >= 1 and min(gaps_s) == pytest.approx(100.0, abs=0.1)
    assert v.commander.gcs_connected
    assert not any("ground station" in s for _, _, s in gcs.texts)
    assert gcs.failsafe_texts() == [] and gcs.armed
    assert gcs.mode in (AUTO_MISSION, AUTO_LOITER)


def test_no_false_loss_when_the_wall_clock_jumps_during_a_stall() -> None:
    # the process stalls 30 s of wall time (laptop suspended) while sim time stands still;
    # the heartbeats queued meanwhile arrive at once afterwards: not a link loss, because
    # the sim clock saw only one tick between heartbeats
    v, gcs = flying_mission(NAV_DLL_ACT=2)
    gcs.wall_us += 30_000_000
    gcs.next_heartbeat_us = gcs.wall_us + round(STEP_S * 1e6)  # the backlog, a step later
    gcs.fly(5.0)
    assert v.commander.gcs_connected and gcs.failsafe_texts() == []
    assert gcs.mode == AUTO_MISSION


# ---- battery (BAT_LOW_THR 0.15, BAT_CRIT_THR 0.07, BAT_EMERGEN_THR 0.05, COM_LOW_BAT_ACT) ---
# The failsafe acts on the battery estimator's charge (autopilot.estimation.battery), not on
# the plant's: a WRONG battery (a failed cell) loses charge the coulomb count cannot see, so
# the estimate learns of it from the voltage, within seconds.


def true_charge(v: Vehicle) -> float:
    return state_of_charge(v.config.vehicle.battery, v.plant.charge_used_c)


def estimate_follows(v: Vehicle) -> bool:
    return abs(v.telemetry.battery_remaining_frac() - true_charge(v)) < 0.01


def said_yet(gcs: Gcs, text: str) -> bool:
    return any(s.startswith(text) for _, _, s in gcs.texts)


def test_critical_battery_with_com_low_bat_act_2_lands_where_it_is_and_disarms() -> None:
    v, gcs = flying_mission(COM_LOW_BAT_ACT=2)
    remaining = true_charge(v)
    assert 0.9 < remaining < 1.0  # ~0.975 after 20 s of flight
    assert estimate_follows(v)  # the coulomb count and the voltage agree
    # each battery WRONG injection halves the remaining charge: 0.975 -> 0.49 -> 0.24 ->
    # 0.12 (< 0.15: low) -> 0.061 (< 0.07: critical, > 0.05: not yet emergency)
    for _ in range(3):
        assert gcs.command(INJECT_FAILURE, FAILURE_UNIT_BATTERY, FAILURE_WRONG) == 0
        gcs.fly(1.0)
    assert true_charge(v) == pytest.approx(remaining / 8, rel=0.02)
    assert gcs.fly(15.0, until=lambda: estimate_follows(v))  # measured (seed 0): 2.5 s
    gcs.fly(0.5)  # judged at 5 Hz, announced at the next outer tick
    gcs.said("Low battery level, return advised")
    assert gcs.mode == AUTO_MISSION and gcs.failsafe_texts() == []  # low only warns
    assert gcs.command(INJECT_FAILURE, FAILURE_UNIT_BATTERY, FAILURE_WRONG) == 0
    assert gcs.fly(15.0, until=lambda: said_yet(gcs, "Critical battery level"))
    at_failsafe = v.plant.pos_ned_m
    t_crit = gcs.said("Critical battery level, land now")
    # the level is judged at 5 Hz (BATTERY_REPORT_HZ) and announced at the next outer tick
    assert gcs.said("Failsafe: critical battery, landing") == t_crit
    assert 0.0 <= gcs.mode_at(AUTO_LAND) - t_crit <= 1.0 + STEP_S
    assert gcs.fly(60.0, until=lambda: v.landed_and_disarmed)
    # lands where it was when the failsafe fired: it only brakes from ~5 m/s (measured 5.9 m)
    assert horizontal_m(v.plant.pos_ned_m, at_failsafe) < 10.0
    assert v.horizontal_distance_from_home_m() > 30.0  # not back home


def test_critical_battery_with_com_low_bat_act_3_returns_home_and_disarms() -> None:
    # thresholds raised over MAVLink: 0.975 / 2 = 0.49 < BAT_CRIT_THR 0.5 -> critical at once
    v, gcs = flying_mission(COM_LOW_BAT_ACT=3)
    gcs.param_set("BAT_LOW_THR", 0.5)
    gcs.param_set("BAT_CRIT_THR", 0.5)
    gcs.fly(1.0)
    assert gcs.failsafe_texts() == []  # 0.975 is above every level
    assert gcs.command(INJECT_FAILURE, FAILURE_UNIT_BATTERY, FAILURE_WRONG) == 0
    assert gcs.fly(15.0, until=lambda: said_yet(gcs, "Critical battery level"))
    t_crit = gcs.said("Critical battery level, land now")
    assert gcs.said("Failsafe: critical battery, returning") == t_crit
    assert 0.0 <= gcs.mode_at(AUTO_RTL) - t_crit <= 1.0 + STEP_S
    assert gcs.fly(90.0, until=lambda: v.landed_and_disarmed)
    assert v.horizontal_distance_from_home_m() < 3.0  # as the data-link return above
    # 0.49 stays far above BAT_EMERGEN_THR 0.05: the return was never cut short
    assert gcs.failsafe_texts() == ["Failsafe: critical battery, returning"]


# ---- GNSS loss ---------------------------------------------------------------------------


def hold_at_20_m(seed: int) -> tuple[Vehicle, Gcs]:
    v = Vehicle(VehicleConfig(links=1, seed=seed))
    v.params.set("SYS_FAILURE_EN", 1)
    v.params.set("MIS_TAKEOFF_ALT", 20.0)
    gcs = Gcs(v)
    assert gcs.fly(30.0, until=lambda: v.commander.arming_refusal(v.estimate, v.now_us) is None)
    assert gcs.command(ARM, 1.0) == 0
    assert gcs.command(TAKEOFF) == 0
    gcs.fly(20.0)
    assert gcs.mode == AUTO_LOITER and abs(v.truth_altitude_m() - 20.0) < 1.5
    return v, gcs


def test_gps_off_while_holding_announces_and_starts_descending() -> None:
    v, gcs = hold_at_20_m(seed=0)
    assert gcs.command(INJECT_FAILURE, FAILURE_UNIT_GPS, FAILURE_OFF) == 0
    t_off = v.now_us / 1e6
    gcs.fly(10.0)
    # the EKF dead-reckons for EKF2_NOAID_TOUT (5 s), then both the global and the local
    # position are invalid at once: hence "no position" (not "no global position") and
    # PX4's Descend, shown as AUTO.LAND (measured 4.92 s)
    t_fs = gcs.said("Failsafe: no position, descending")
    assert 4.0 < t_fs - t_off < 5.5
    assert 0.0 <= gcs.mode_at(AUTO_LAND) - t_fs <= 1.0 + STEP_S
    # descending at MPC_LAND_SPEED (0.7 m/s) on the baro: ~3 m in the first 5 s after it
    assert v.truth_altitude_m() < 18.5
    assert v.plant.vel_ned_m_s[2] == pytest.approx(0.7, abs=0.2)


@pytest.mark.parametrize("seed", [0, 1, 3, 5])
def test_gps_off_while_holding_lands_within_10_m_of_where_it_was(seed: int) -> None:
    # bound: PX4's Descend flies level on the estimated attitude; a tilt error dtheta of the
    # free-running estimate then drifts at g*dtheta/c terminal speed, c = drag / mass =
    # 1.0 / 2.02 = 0.495 1/s: 0.35 m/s for 1 deg. 5 s to the failsafe + 20 m / 0.7 m/s
    # = ~34 s -> 12 m for 1 deg, 10 m allows 0.85 deg (the motor-failure bound)
    v, gcs = hold_at_20_m(seed)
    at_failure = v.plant.pos_ned_m
    assert gcs.command(INJECT_FAILURE, FAILURE_UNIT_GPS, FAILURE_OFF) == 0
    drift = [0.0]

    def landed_or_gone() -> bool:
        drift[0] = max(drift[0], horizontal_m(v.plant.pos_ned_m, at_failure))
        return v.landed_and_disarmed or drift[0] > 10.0

    assert gcs.fly(90.0, until=landed_or_gone)
    print(f"seed {seed}: drifted {drift[0]:.1f} m before landing")
    assert drift[0] < 10.0, f"drifted {drift[0]:.1f} m"
    assert v.landed_and_disarmed


# ---- motor failure -----------------------------------------------------------------------


def test_motor_off_in_a_mission_makes_the_vehicle_land_by_itself() -> None:
    v, gcs = flying_mission()
    at_failure = v.plant.pos_ned_m
    assert gcs.command(INJECT_FAILURE, FAILURE_UNIT_MOTOR, FAILURE_OFF, 3.0) == 0
    t_fail = v.now_us / 1e6
    max_tilt = [0.0]

    def landed() -> bool:
        max_tilt[0] = max(max_tilt[0], tilt_rad(v.plant.quat_wxyz))
        return v.landed_and_disarmed

    assert gcs.fly(60.0, until=landed)
    # the ESC-speed detector (FD_ACT_MOT_TOUT 80 ms + spin-down) asks, the vehicle lands
    # itself (PX4 COM_ACT_FAIL_ACT = land): measured 120 ms
    t_land = gcs.said("Failsafe: motor failure, landing")
    assert 0.05 <= t_land - t_fail <= 0.25
    assert 0.0 <= gcs.mode_at(AUTO_LAND) - t_land <= 1.0 + STEP_S
    # five rotors, braking from cruise: measured 5.3 m from the failure, tilt < 25 deg
    assert horizontal_m(v.plant.pos_ned_m, at_failure) < 10.0
    assert math.degrees(max_tilt[0]) < 45.0
    assert math.degrees(tilt_rad(v.plant.quat_wxyz)) < 10.0
    assert gcs.failsafe_texts() == ["Failsafe: motor failure, landing"]
