"""Fly a QGroundControl .plan with pymavlink alone: the mission protocol spelled out by hand.

Wait for the autopilot's heartbeat, upload the plan (MISSION_COUNT, answer each
MISSION_REQUEST_INT with MISSION_ITEM_INT, wait for MISSION_ACK), optionally download it
back and compare (``--verify``), arm (MAV_CMD_COMPONENT_ARM_DISARM), switch to AUTO.MISSION
(MAV_CMD_DO_SET_MODE 1/4/4), follow MISSION_CURRENT / MISSION_ITEM_REACHED, return to launch
if the plan does not end on the ground, and wait for EXTENDED_SYS_STATE to say ON_GROUND and
the heartbeat to say disarmed. Exit code 0 on success, 1 on any failure.

    python -m gcs_scripts.fly_plan_pymavlink gcs_scripts/missions/survey_demo.plan --verify
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

try:
    from gcs_scripts.plan_file import Plan, PlanFileError, PlanItem, item_differences, load_plan
except ImportError:  # run as a file from a checkout: python gcs_scripts/fly_plan_pymavlink.py
    from plan_file import (  # type: ignore[no-redef]
        Plan,
        PlanFileError,
        PlanItem,
        item_differences,
        load_plan,
    )

DEFAULT_CONNECT = "udpin:0.0.0.0:14540"
GCS_SYSID = 255
GCS_COMPID = 190  # MAV_COMP_ID_MISSIONPLANNER
AUTOPILOT_COMPID = 1

MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
MAV_MISSION_ACCEPTED = 0
MAV_MISSION_TYPE_MISSION = 0
MISSION_STATE_COMPLETE = 5
MAV_LANDED_STATE_ON_GROUND = 1
MAV_LANDED_STATE_IN_AIR = 2
MSG_HOME_POSITION = 242
MSG_EXTENDED_SYS_STATE = 245
SENSOR_BITS_NEEDED = 1 | 2 | 4 | 32  # 3D gyro, accel, mag, GPS
PX4_MAIN_AUTO = 4
PX4_SUB_MISSION = 4
PX4_SUB_RTL = 5
PX4_SUB_LAND = 6
PX4_MAIN_NAMES = {
    1: "MANUAL",
    2: "ALTCTL",
    3: "POSCTL",
    4: "AUTO",
    5: "ACRO",
    6: "OFFBOARD",
    7: "STABILIZED",
}
PX4_AUTO_NAMES = {
    1: "READY",
    2: "TAKEOFF",
    3: "LOITER",
    4: "MISSION",
    5: "RTL",
    6: "LAND",
    8: "FOLLOW_TARGET",
    9: "PRECLAND",
}

COMMAND_RETRIES = 3
COMMAND_ACK_WAIT_S = 1.0
MISSION_STEP_WAIT_S = 3.0
ARM_TRIES = 5
DISARM_AFTER_LANDED_S = 10.0
REPORT_EVERY_S = 2.0

Say = Callable[[str], None]


class FlightError(Exception):
    """A step failed; the message says which and why."""


def px4_mode_name(custom_mode: int) -> str:
    """PX4's custom_mode (main << 16 | sub << 24) as "AUTO.MISSION", "POSCTL", ..."""
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    name = PX4_MAIN_NAMES.get(main, f"MODE{main}")
    if main == PX4_MAIN_AUTO:
        return f"AUTO.{PX4_AUTO_NAMES.get(sub, str(sub))}"
    return name


@dataclass(slots=True)
class VehicleState:
    """What the messages seen so far say about the vehicle."""

    armed: bool = False
    custom_mode: int = 0
    landed_state: int = 0
    rel_alt_m: float = math.nan
    time_boot_ms: int | None = None
    battery_v: float = math.nan
    battery_pct: float = math.nan
    gps_fix: int = 0
    sensors_ok: bool = False
    home_seen: bool = False
    mission_seq: int = 0
    mission_total: int = 0
    mission_state: int = 0
    reached: set[int] = field(default_factory=set)

    @property
    def main_mode(self) -> int:
        return (self.custom_mode >> 16) & 0xFF

    @property
    def sub_mode(self) -> int:
        return (self.custom_mode >> 24) & 0xFF


def sensors_healthy(present: int, enabled: int, health: int) -> bool:
    """True when every present and enabled sensor we need reports healthy (MAVSDK's rule)."""
    watched = present & enabled & SENSOR_BITS_NEEDED
    return watched & ~health == 0 and present & SENSOR_BITS_NEEDED == SENSOR_BITS_NEEDED


class Link:
    """A pymavlink connection to one autopilot that keeps our heartbeat and its state."""

    def __init__(self, conn: Any, say: Say) -> None:
        self.conn = conn
        self.mav = conn.mav
        self.say = say
        self.state = VehicleState()
        self.target_system = 0
        self._next_heartbeat = 0.0

    def _heartbeat(self) -> None:
        now = time.monotonic()
        if now >= self._next_heartbeat:
            self._next_heartbeat = now + 1.0
            self.mav.heartbeat_send(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _observe(self, msg: Any) -> None:
        t = msg.get_type()
        s = self.state
        if t == "HEARTBEAT":
            if msg.get_srcComponent() == AUTOPILOT_COMPID:
                s.armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
                s.custom_mode = msg.custom_mode
        elif t == "EXTENDED_SYS_STATE":
            s.landed_state = msg.landed_state
        elif t == "GLOBAL_POSITION_INT":
            s.rel_alt_m = msg.relative_alt / 1000.0
            s.time_boot_ms = msg.time_boot_ms
        elif t == "SYS_STATUS":
            if msg.voltage_battery != 0xFFFF:
                s.battery_v = msg.voltage_battery / 1000.0
            if msg.battery_remaining >= 0:
                s.battery_pct = float(msg.battery_remaining)
            s.sensors_ok = sensors_healthy(
                msg.onboard_control_sensors_present,
                msg.onboard_control_sensors_enabled,
                msg.onboard_control_sensors_health,
            )
        elif t == "GPS_RAW_INT":
            s.gps_fix = msg.fix_type
        elif t == "HOME_POSITION":
            s.home_seen = True
        elif t == "MISSION_CURRENT":
            s.mission_seq = msg.seq
            s.mission_total = getattr(msg, "total", 0)
            s.mission_state = getattr(msg, "mission_state", 0)
        elif t == "MISSION_ITEM_REACHED":
            s.reached.add(msg.seq)
        elif t == "STATUSTEXT":
            self.say(f"vehicle says: {msg.text}")

    def recv(self, types: Iterable[str], timeout_s: float) -> Any | None:
        """The next message of one of ``types`` from the target, or None after the timeout."""
        wanted = set(types)
        deadline = time.monotonic() + timeout_s
        while True:
            self._heartbeat()
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.conn.recv_match(blocking=True, timeout=min(left, 0.2))
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if self.target_system and msg.get_srcSystem() != self.target_system:
                continue
            self._observe(msg)
            if msg.get_type() in wanted:
                return msg

    def pump(self, duration_s: float) -> None:
        """Read and observe everything for ``duration_s``."""
        self.recv((), duration_s)

    def wait_autopilot(self, timeout_s: float) -> int:
        """Wait for a heartbeat from an autopilot (compid 1); return its system id."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            msg = self.recv(("HEARTBEAT",), left)
            if (
                msg is not None
                and msg.get_srcComponent() == AUTOPILOT_COMPID
                and msg.autopilot != MAV_AUTOPILOT_INVALID
                and msg.type != MAV_TYPE_GCS
            ):
                self.target_system = msg.get_srcSystem()
                return self.target_system
        raise FlightError(f"no vehicle heartbeat within {timeout_s:g} s")

    def command(self, command: int, *params: float) -> int:
        """Send COMMAND_LONG (retrying) and return the MAV_RESULT of its COMMAND_ACK."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        for confirmation in range(COMMAND_RETRIES + 1):
            self.mav.command_long_send(
                self.target_system, AUTOPILOT_COMPID, command, confirmation, *p
            )
            deadline = time.monotonic() + COMMAND_ACK_WAIT_S
            while (left := deadline - time.monotonic()) > 0:
                ack = self.recv(("COMMAND_ACK",), left)
                if ack is None or ack.command != command:
                    continue
                if ack.result == MAV_RESULT_IN_PROGRESS:
                    deadline = time.monotonic() + COMMAND_ACK_WAIT_S
                    continue
                return int(ack.result)
        raise FlightError(f"no COMMAND_ACK for command {command}")

    def upload(self, items: Sequence[PlanItem]) -> None:
        """The mission upload handshake; raise FlightError unless the vehicle ACKs it."""
        mav, ts = self.mav, self.target_system
        count_sends = 0
        requested: set[int] = set()
        while True:
            if not requested:
                if count_sends > COMMAND_RETRIES:
                    raise FlightError("vehicle never requested a mission item")
                mav.mission_count_send(ts, AUTOPILOT_COMPID, len(items), MAV_MISSION_TYPE_MISSION)
                count_sends += 1
            msg = self.recv(
                ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), MISSION_STEP_WAIT_S
            )
            if msg is None:
                if requested:
                    raise FlightError(f"upload stalled after {len(requested)} items")
                continue
            if getattr(msg, "mission_type", 0) != MAV_MISSION_TYPE_MISSION:
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type != MAV_MISSION_ACCEPTED:
                    raise FlightError(f"upload refused: {mission_result_name(msg.type)}")
                if len(requested) < len(items):
                    raise FlightError(f"upload ACKed after {len(requested)}/{len(items)} items")
                return
            seq = msg.seq
            if not 0 <= seq < len(items):
                raise FlightError(f"vehicle requested item {seq} of {len(items)}")
            requested.add(seq)
            it = items[seq]
            mav.mission_item_int_send(
                ts,
                AUTOPILOT_COMPID,
                seq,
                it.frame,
                it.command,
                it.current,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x,
                it.y,
                it.z,
                MAV_MISSION_TYPE_MISSION,
            )

    def download(self) -> list[PlanItem]:
        """Read the vehicle's mission back with MISSION_REQUEST_LIST / _REQUEST_INT."""
        mav, ts = self.mav, self.target_system
        count_msg = None
        for _ in range(COMMAND_RETRIES + 1):
            mav.mission_request_list_send(ts, AUTOPILOT_COMPID, MAV_MISSION_TYPE_MISSION)
            count_msg = self.recv(("MISSION_COUNT",), MISSION_STEP_WAIT_S)
            if count_msg is not None:
                break
        if count_msg is None:
            raise FlightError("no MISSION_COUNT in answer to MISSION_REQUEST_LIST")
        items: list[PlanItem] = []
        for seq in range(count_msg.count):
            for _ in range(COMMAND_RETRIES + 1):
                mav.mission_request_int_send(ts, AUTOPILOT_COMPID, seq, MAV_MISSION_TYPE_MISSION)
                deadline = time.monotonic() + MISSION_STEP_WAIT_S
                got = None
                while got is None and (left := deadline - time.monotonic()) > 0:
                    m = self.recv(("MISSION_ITEM_INT",), left)
                    if m is not None and m.seq == seq:
                        got = m
                if got is not None:
                    items.append(
                        PlanItem(
                            got.seq,
                            got.frame,
                            got.command,
                            got.current,
                            got.autocontinue,
                            got.param1,
                            got.param2,
                            got.param3,
                            got.param4,
                            got.x,
                            got.y,
                            got.z,
                            getattr(got, "mission_type", 0),
                        )
                    )
                    break
            else:
                raise FlightError(f"mission item {seq} not received in download")
        mav.mission_ack_send(ts, AUTOPILOT_COMPID, MAV_MISSION_ACCEPTED, MAV_MISSION_TYPE_MISSION)
        return items


def mission_result_name(code: int) -> str:
    from pymavlink.dialects.v20 import common

    entry = common.enums["MAV_MISSION_RESULT"].get(code)
    return entry.name if entry is not None else str(code)


def command_result_name(code: int) -> str:
    from pymavlink.dialects.v20 import common

    entry = common.enums["MAV_RESULT"].get(code)
    return entry.name if entry is not None else str(code)


def compare_missions(sent: Sequence[PlanItem], got: Sequence[PlanItem]) -> list[str]:
    """Human-readable differences between the uploaded and the downloaded mission."""
    if len(sent) != len(got):
        return [f"vehicle holds {len(got)} items, {len(sent)} were uploaded"]
    out: list[str] = []
    for a, b in zip(sent, got, strict=True):
        out.extend(f"item {a.seq}: {d}" for d in item_differences(a, b))
    return out


@dataclass(frozen=True, slots=True)
class Options:
    plan: Path
    connect: str = DEFAULT_CONNECT
    timeout_s: float = 30.0
    health_timeout_s: float = 120.0
    flight_timeout_s: float = 1800.0
    rtl: bool | None = None
    verify: bool = False


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fly_plan_pymavlink",
        description="Upload a QGroundControl .plan with plain pymavlink, fly it and land.",
    )
    p.add_argument("plan", type=Path, help="QGroundControl .plan file")
    p.add_argument(
        "--connect", default=DEFAULT_CONNECT, help=f"pymavlink connection ({DEFAULT_CONNECT})"
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="seconds to wait for the vehicle's heartbeat (30)",
    )
    p.add_argument(
        "--health-timeout",
        type=float,
        default=120.0,
        metavar="S",
        help="seconds to wait for sensors, GPS and home (120)",
    )
    p.add_argument(
        "--flight-timeout",
        type=float,
        default=1800.0,
        metavar="S",
        help="seconds (wall clock) the whole flight may take (1800)",
    )
    p.add_argument(
        "--rtl",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="return to launch when the mission is finished (default: only if "
        "the plan does not end with a land or RTL item)",
    )
    p.add_argument(
        "--verify",
        action="store_true",
        help="download the mission after the upload and check that it matches",
    )
    return p


def options_from_args(ns: argparse.Namespace) -> Options:
    for name in ("timeout", "health_timeout", "flight_timeout"):
        if getattr(ns, name) <= 0:
            raise FlightError(f"--{name.replace('_', '-')} must be > 0")
    return Options(
        ns.plan, ns.connect, ns.timeout, ns.health_timeout, ns.flight_timeout, ns.rtl, ns.verify
    )


def _wait_ready(link: Link, timeout_s: float, say: Say) -> None:
    link.mav.command_long_send(
        link.target_system,
        AUTOPILOT_COMPID,
        MAV_CMD_REQUEST_MESSAGE,
        0,
        MSG_HOME_POSITION,
        0,
        0,
        0,
        0,
        0,
        0,
    )
    link.mav.command_long_send(
        link.target_system,
        AUTOPILOT_COMPID,
        MAV_CMD_SET_MESSAGE_INTERVAL,
        0,
        MSG_EXTENDED_SYS_STATE,
        500_000,
        0,
        0,
        0,
        0,
        0,
    )
    deadline = time.monotonic() + timeout_s
    s = link.state
    while not (s.sensors_ok and s.gps_fix >= 3 and s.home_seen):
        if time.monotonic() > deadline:
            raise FlightError(
                f"vehicle not ready within {timeout_s:g} s (sensors ok: {s.sensors_ok}, "
                f"GPS fix type {s.gps_fix}, home received: {s.home_seen})"
            )
        link.pump(0.5)
    say("vehicle ready: sensors healthy, 3D fix, home set")


def _arm(link: Link, say: Say) -> None:
    for attempt in range(1, ARM_TRIES + 1):
        result = link.command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if result == MAV_RESULT_ACCEPTED:
            say("armed")
            return
        if attempt == ARM_TRIES:
            raise FlightError(f"arming refused: {command_result_name(result)}")
        say(f"arming refused ({command_result_name(result)}), retrying")
        link.pump(1.0)


def _fly(link: Link, opts: Options, plan: Plan, say: Say) -> None:
    items = plan.items
    rtl = (not plan.ends_on_ground) if opts.rtl is None else opts.rtl
    _wait_ready(link, opts.health_timeout_s, say)
    link.upload(items)
    say(f"uploaded {len(items)} items")
    if opts.verify:
        diffs = compare_missions(items, link.download())
        if diffs:
            raise FlightError("downloaded mission differs: " + "; ".join(diffs[:5]))
        say(f"verified: the vehicle holds the same {len(items)} items")
    _arm(link, say)
    result = link.command(
        MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_MAIN_AUTO, PX4_SUB_MISSION
    )
    if result != MAV_RESULT_ACCEPTED:
        raise FlightError(f"AUTO.MISSION refused: {command_result_name(result)}")
    say("mode AUTO.MISSION: mission started")
    _watch(link, opts, len(items), rtl, say)


def _watch(link: Link, opts: Options, count: int, rtl: bool, say: Say) -> None:
    s = link.state
    start = time.monotonic()
    deadline = start + opts.flight_timeout_s
    printed: set[int] = set()
    finished = rtl_sent = disarm_sent = False
    takeoff_ms: int | None = None
    takeoff_wall: float | None = None
    landed_since: float | None = None
    last_report = -math.inf
    max_alt = 0.0
    flown, wall = "?", math.nan
    while True:
        now = time.monotonic()
        if now > deadline:
            raise FlightError(f"flight not over within {opts.flight_timeout_s:g} s")
        link.pump(0.25)
        for seq in sorted(s.reached - printed):
            printed.add(seq)
            say(f"mission item {seq + 1}/{count} reached")
        airborne = s.landed_state == MAV_LANDED_STATE_IN_AIR or s.rel_alt_m > 1.0
        if airborne and takeoff_wall is None:
            takeoff_wall, takeoff_ms = now, s.time_boot_ms
            say("airborne")
        if math.isfinite(s.rel_alt_m):
            max_alt = max(max_alt, s.rel_alt_m)
        if not finished and (s.mission_state == MISSION_STATE_COMPLETE or count - 1 in s.reached):
            finished = True
            say("mission finished")
        in_rtl_or_land = s.main_mode == PX4_MAIN_AUTO and s.sub_mode in (PX4_SUB_RTL, PX4_SUB_LAND)
        if finished and rtl and not rtl_sent and airborne and not in_rtl_or_land:
            result = link.command(MAV_CMD_NAV_RETURN_TO_LAUNCH)
            if result != MAV_RESULT_ACCEPTED:
                raise FlightError(f"return to launch refused: {command_result_name(result)}")
            rtl_sent = True
            say("returning to launch")
        on_ground = s.landed_state == MAV_LANDED_STATE_ON_GROUND
        if takeoff_wall is not None and on_ground:
            if landed_since is None:
                landed_since = now
                say("landed")
                if takeoff_ms is not None and s.time_boot_ms is not None:
                    flown = f"{(s.time_boot_ms - takeoff_ms) / 1000.0:.1f}"
                wall = now - takeoff_wall
            if not s.armed:
                say("disarmed")
                say("summary:")
                say(f"  items reached: {len(s.reached)}/{count}")
                say(f"  flight time: {flown} s (vehicle clock), {wall:.1f} s (wall)")
                say(f"  max relative altitude: {max_alt:.1f} m")
                say(
                    f"  mission finished: {'yes' if finished else 'no'}"
                    f"{', RTL commanded' if rtl_sent else ''}"
                )
                return
            if now - landed_since > DISARM_AFTER_LANDED_S and not disarm_sent:
                say("still armed on the ground: disarming")
                link.command(MAV_CMD_COMPONENT_ARM_DISARM, 0)
                disarm_sent = True
        else:
            landed_since = None
        if finished and not rtl and airborne:
            say("mission finished in the air; leaving the vehicle in its hold")
            return
        if not s.armed and takeoff_wall is None and now - start > 15.0:
            raise FlightError("vehicle disarmed before taking off")
        if now - last_report >= REPORT_EVERY_S:
            last_report = now
            say(
                f"  mode {px4_mode_name(s.custom_mode):<14} alt {s.rel_alt_m:6.1f} m  "
                f"battery {s.battery_v:.2f} V {s.battery_pct:.0f}%  "
                f"item {s.mission_seq}/{count}"
            )


def run(opts: Options, say: Say = print, err: Say | None = None) -> int:
    """The whole flight as an exit code: 0 on success, 1 with one error line otherwise."""
    err = err or say
    try:
        plan = load_plan(opts.plan)
    except PlanFileError as exc:
        err(f"fly_plan_pymavlink: error: {exc}")
        return 1
    if not plan.items:
        err(f"fly_plan_pymavlink: error: {opts.plan}: the mission has no items")
        return 1
    os.environ.setdefault("MAVLINK20", "1")  # mavutil picks its wire version from this
    from pymavlink import mavutil

    try:
        conn = mavutil.mavlink_connection(
            opts.connect, source_system=GCS_SYSID, source_component=GCS_COMPID, dialect="common"
        )
    except Exception as exc:  # mavutil raises anything from OSError to ValueError here
        err(f"fly_plan_pymavlink: error: cannot open {opts.connect}: {exc}")
        return 1
    try:
        link = Link(conn, say)
        say(f"waiting for a vehicle heartbeat on {opts.connect} ...")
        try:
            sysid = link.wait_autopilot(opts.timeout_s)
        except FlightError:
            err(
                f"fly_plan_pymavlink: error: no vehicle answered on {opts.connect} "
                f"within {opts.timeout_s:g} s"
            )
            return 1
        say(f"connected to system {sysid}")
        _fly(link, opts, plan, say)
        return 0
    except FlightError as exc:
        err(f"fly_plan_pymavlink: error: {exc}")
        return 1
    finally:
        conn.close()


def main(argv: Sequence[str] | None = None) -> int:
    ns = build_parser().parse_args(argv)
    try:
        opts = options_from_args(ns)
    except FlightError as exc:
        print(f"fly_plan_pymavlink: error: {exc}", file=sys.stderr)
        return 2

    def say(line: str) -> None:
        print(line, flush=True)

    def err(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    try:
        return run(opts, say, err)
    except KeyboardInterrupt:
        err("fly_plan_pymavlink: interrupted")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
