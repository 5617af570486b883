"""An in-process ground station for vehicle tests: MAVLink bytes in and out, its own
wall clock, and the messages the vehicle sent (STATUSTEXT, HEARTBEAT modes, acks)."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.sitl.vehicle import Vehicle

NAN = math.nan
STEP_S = 0.02  # one outer-loop tick
NAV_WAYPOINT, TAKEOFF = 16, 22
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID = 6, 8
ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED


class Gcs:
    """A ground station on link 0 with its own wall clock; keeps what the vehicle said."""

    def __init__(self, v: Vehicle, speedup: float = 1.0) -> None:
        self.v = v
        self.speedup = speedup
        self.tx = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        self.rx = mav.MAVLink(None)
        self.wall_us = 0
        self.alive = True
        self.next_heartbeat_us = 0
        self.last_heartbeat_wall_us = -1
        self.heartbeats_sim_s: list[float] = []  # when each GCS heartbeat went out
        self.texts: list[tuple[float, int, str]] = []  # (sim s, severity, text)
        self.beats: list[tuple[float, int, int]] = []  # (sim s, custom_mode, base_mode)

    def send(self, msg: mav.MAVLink_message) -> None:
        self.v.receive(0, bytes(msg.pack(self.tx)), self.wall_us)

    def read(self) -> list[mav.MAVLink_message]:
        got: list[mav.MAVLink_message] = []
        t = self.v.now_us / 1e6
        for frame in self.v.outgoing(0, self.wall_us):
            for m in self.rx.parse_buffer(frame) or []:
                kind = m.get_type()
                if kind == "STATUSTEXT":
                    self.texts.append((t, m.severity, m.text))
                elif kind == "HEARTBEAT" and m.get_srcComponent() == 1:  # the autopilot's
                    self.beats.append((t, m.custom_mode, m.base_mode))
                got.append(m)
        return got

    def command(self, command: int, *params: float) -> int:
        """COMMAND_LONG; returns the COMMAND_ACK result."""
        p = [*params, *([NAN] * (7 - len(params)))]
        self.send(mav.MAVLink_command_long_message(1, 1, command, 0, *p))
        for m in self.read():
            if m.get_type() == "COMMAND_ACK" and m.command == command:
                return int(m.result)
        raise AssertionError(f"no COMMAND_ACK for {command}")

    def command_int(
        self, command: int, frame: int, params: tuple[float, float, float, float],
        x: int, y: int, z: float,
    ) -> int:  # fmt: skip
        """COMMAND_INT (x/y degE7 as on the wire); returns the COMMAND_ACK result."""
        self.send(mav.MAVLink_command_int_message(1, 1, frame, command, 0, 0, *params, x, y, z))
        for m in self.read():
            if m.get_type() == "COMMAND_ACK" and m.command == command:
                return int(m.result)
        raise AssertionError(f"no COMMAND_ACK for {command}")

    def param_set(self, name: str, value: float) -> None:
        self.send(mav.MAVLink_param_set_message(1, 1, name.encode(), value, 9))
        self.read()
        assert self.v.params.get(name) == pytest.approx(value)

    def upload_mission(
        self, points_ne_m: list[tuple[float, float]], alt_m: float, expect: int = 0
    ) -> int:
        """NAV_TAKEOFF to ``alt_m`` over home, then a waypoint at each point (relative alt,
        1 m acceptance, yaw kept). Returns the MISSION_ACK type (asserted == ``expect``)."""
        items = [(TAKEOFF, 0.0, 0.0, 0.0)] + [(NAV_WAYPOINT, 1.0, n, e) for n, e in points_ne_m]
        return self.upload(items, alt_m, 0, expect)

    def upload_fence_circle(self, center_ne_m: tuple[float, float], radius_m: float,
                            inclusion: bool = False, expect: int = 0) -> int:  # fmt: skip
        """One fence circle (5003 inclusion / 5004 exclusion) over the fence protocol."""
        cmd = 5003 if inclusion else 5004
        return self.upload([(cmd, radius_m, *center_ne_m)], 0.0, 1, expect)

    def upload(self, items: list[tuple[int, float, float, float]], alt_m: float,
               mission_type: int, expect: int = 0) -> int:  # fmt: skip
        """(command, param, n, e) items: param is param2 (acceptance) for mission items,
        param1 (radius) for fence circles."""
        home = self.v.config.home
        self.send(mav.MAVLink_mission_count_message(1, 1, len(items), mission_type))
        got = self.read()
        for _ in range(200):
            for m in got:
                kind = m.get_type()
                if kind == "MISSION_REQUEST_INT":
                    cmd, p, n, e = items[m.seq]
                    lat, lon, _ = home.to_geodetic(n, e, 0.0)
                    x, y = round(lat * 1e7), round(lon * 1e7)
                    if mission_type == 0:
                        frame, p1234 = FRAME_GLOBAL_RELATIVE_ALT_INT, (0.0, p, 0.0, NAN)
                    else:
                        frame, p1234 = 0, (p, 0.0, 0.0, 0.0)
                    self.send(
                        mav.MAVLink_mission_item_int_message(
                            1, 1, m.seq, frame, cmd, 0, 1, *p1234, x, y, alt_m, mission_type
                        )
                    )
                elif kind == "MISSION_ACK":
                    assert m.type == expect, m
                    return int(m.type)
            got = self.read() or self.step()
        raise AssertionError("upload did not finish")

    def step(self) -> list[mav.MAVLink_message]:
        """One outer tick of sim time (the wall clock moves by STEP_S / speedup); returns
        the messages the vehicle sent meanwhile."""
        self.v.run_for(STEP_S)
        self.wall_us += round(STEP_S * 1e6 / self.speedup)
        self.v.set_wall_time(self.wall_us)
        if self.alive and self.wall_us >= self.next_heartbeat_us:
            # QGC's heartbeat: MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE
            hb = mav.MAVLink_heartbeat_message(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
            self.send(hb)
            self.last_heartbeat_wall_us = self.wall_us
            self.heartbeats_sim_s.append(self.v.now_us / 1e6)
            self.next_heartbeat_us = self.wall_us + 1_000_000
        return self.read()

    def fly(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Step for ``seconds`` of sim time or until ``until()``; returns whether it came."""
        end = self.v.now_us + round(seconds * 1e6)
        while self.v.now_us < end:
            self.step()
            if until is not None and until():
                return True
        return False

    def said(self, text: str) -> float:
        """Sim time of the first STATUSTEXT starting with ``text`` (fails if never said)."""
        for t, _, s in self.texts:
            if s.startswith(text):
                return t
        raise AssertionError(f"never said {text!r}; said {[s for _, _, s in self.texts]}")

    def mode_at(self, custom_mode: int) -> float:
        """Sim time of the first HEARTBEAT reporting ``custom_mode`` while armed."""
        for t, cm, bm in self.beats:
            if cm == custom_mode and bm & ARMED_FLAG:
                return t
        raise AssertionError(f"no armed HEARTBEAT in mode {custom_mode:#x}")

    @property
    def mode(self) -> int:
        return self.beats[-1][1]

    @property
    def armed(self) -> bool:
        return bool(self.beats[-1][2] & ARMED_FLAG)

    def failsafe_texts(self) -> list[str]:
        return [s for _, _, s in self.texts if s.startswith("Failsafe")]
