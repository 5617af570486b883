"""The simulated vehicle in one object, with no I/O: plant, sensors, flight stack, links.

``tick()`` advances the one sim clock by a fast step (plant + attitude/rate loop); the
outer loop (commander, mission, position control) and the slow sensors run on dividers of
the same clock. Bytes come in through ``receive()`` and go out through ``outgoing()``;
the runner moves them over UDP and paces the clock (real time, N x, or as fast as the CPU
allows). This split keeps every run reproducible: with no peer and the same seed, the same
sequence of ticks gives the same flight log bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from autopilot.clock import US_PER_S, RateDivider, SimClock
from autopilot.commander import Commander
from autopilot.commander_events import ItemReached, StatusText
from autopilot.control.cascade import ControlCascade
from autopilot.estimate import Estimate
from autopilot.estimator import TruthAnchoredEstimator, inner_view
from autopilot.flight_log import FlightLog
from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.events import (
    CommandRequest,
    MissionCleared,
    MissionSetCurrent,
    MissionStored,
    ParamChanged,
    VehicleMessage,
)
from autopilot.mavlink.mission_store import MissionStore
from autopilot.mission_item import MISSION_TYPE_MISSION
from autopilot.mission_validation import validate_item, validate_plan
from autopilot.params import ParamStore, default_store
from autopilot.telemetry_source import VehicleTelemetry
from sim.geodesy import PX4_SITL_HOME, GeoOrigin
from sim.plant import PlantState, initial_state, stepper
from sim.sensors import BaroSample, GnssFix, ImuSample, MagSample, SensorParams, SensorSuite
from sim.vehicle_params import DEFAULT_VEHICLE, VehicleParams

FAST_RATE_HZ = 250
OUTER_RATE_HZ = 50
SLOW_SENSOR_RATE_HZ = 50
FAST_DT_US = US_PER_S // FAST_RATE_HZ
_FAST_DT_S = FAST_DT_US / US_PER_S

MAV_COMP_ID_AUTOPILOT1 = 1
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_DO_SET_MODE = 176
NO_DUTY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """Everything that fixes a run: identity, home, airframe, seed, preloaded plans."""

    instance: int = 0
    home: GeoOrigin = PX4_SITL_HOME
    vehicle: VehicleParams = DEFAULT_VEHICLE
    sensors: SensorParams = field(default_factory=SensorParams)
    seed: int = 0
    links: int = 2
    auto_start: bool = False  # arm and start the stored mission once arming checks pass

    @property
    def sysid(self) -> int:
        return 1 + self.instance


class Vehicle:
    """Plant + flight stack + MAVLink endpoints, advanced one fast tick at a time."""

    def __init__(
        self,
        config: VehicleConfig,
        params: ParamStore | None = None,
        frame_sink: Callable[[bytes], None] | None = None,
    ) -> None:
        self.config = config
        self.params = params if params is not None else default_store()
        self.params.set("MAV_SYS_ID", config.sysid)
        self.clock = SimClock()
        seeds = np.random.SeedSequence(config.seed)
        (sensor_seed,) = seeds.spawn(1)
        self.sensors = SensorSuite(config.sensors, config.home, np.random.default_rng(sensor_seed))
        self.plant: PlantState = initial_state(config.vehicle)
        self.duty: tuple[float, ...] = NO_DUTY
        self.failed_motor_mask = 0
        self.wind_ned_m_s = (0.0, 0.0, 0.0)
        self.estimator = TruthAnchoredEstimator(use_truth=self.params.get_int("SYS_EST_TRUTH") == 1)
        self.commander = Commander(self.params, config.home)
        self.cascade = ControlCascade(self.params, config.vehicle)
        self.missions = MissionStore()
        self.telemetry = VehicleTelemetry(self)
        self.links = [
            LinkEndpoint(
                config.sysid,
                MAV_COMP_ID_AUTOPILOT1,
                self.params,
                self.missions,
                self.telemetry,
                validate_item,
                validate_plan,
                frame_sink=frame_sink,
            )
            for _ in range(config.links)
        ]
        self._outer = RateDivider(OUTER_RATE_HZ)
        self._slow = RateDivider(SLOW_SENSOR_RATE_HZ)
        self.imu: ImuSample = self.sensors.imu(self.plant, 0)
        self.baro: BaroSample = self.sensors.baro(self.plant, 0)
        self.mag: MagSample = self.sensors.mag(self.plant, 0)
        self.gnss: GnssFix | None = None
        self._step = stepper(config.vehicle)
        self.estimator.advance(
            0, self.imu, self.plant.pos_ned_m, self.plant.vel_ned_m_s, self.plant.quat_wxyz
        )
        self.setpoint = self.commander.update(self.estimate, 0, 0.0)
        self.log = FlightLog()
        self.ever_airborne = False
        self._auto_start_pending = config.auto_start
        self.params.on_change(self._on_param_change)

    # ----------------------------------------------------------------- time
    @property
    def now_us(self) -> int:
        return self.clock.now_us

    @property
    def estimate(self) -> Estimate:
        """The estimate of the current tick (built on first use, then cached)."""
        return self.estimator.current()

    def tick(self) -> None:
        """Advance one fast step: plant, IMU, estimate, (outer loop when due), inner loop.

        This runs 250 times per simulated second, so it is written for speed: the plant
        stepper has the vehicle constants bound (C when built), the full Estimate is built
        only when the outer loop or telemetry reads it, and the inner loop gets the
        attitude and rates it needs through ``inner_view``."""
        now = self.clock.advance(FAST_DT_US)
        s = self._step(
            self.plant, self.duty, _FAST_DT_S, self.wind_ned_m_s, self.failed_motor_mask, 0.0
        )
        self.plant = s
        sensors = self.sensors
        imu = sensors.imu(s, now)
        self.imu = imu
        fix = sensors.gnss(s, now)
        if fix is not None:
            self.gnss = fix
            self.estimator.on_gnss(
                fix, s.pos_ned_m, self.config.home.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m)
            )
        self.estimator.advance(now, imu, s.pos_ned_m, s.vel_ned_m_s, s.quat_wxyz)
        if self._slow.due(now):
            self.baro = sensors.baro(s, now)
            self.mag = sensors.mag(s, now)
        cascade = self.cascade
        if self._outer.due(now):
            self._outer_loop(self.estimator.current(), now)
        duty = cascade.update_inner(
            inner_view(s.quat_wxyz, imu.gyro_rad_s), s.battery_voltage_v, _FAST_DT_S
        )
        # a disarm (or kill) between outer ticks stops the motors at once
        self.duty = duty if self.commander.armed else NO_DUTY

    def _outer_loop(self, est: Estimate, now: int) -> None:
        was_armed = self.commander.armed
        self.setpoint = self.commander.update(est, now, self.cascade.thrust_target)
        if self.commander.armed and not was_armed:
            self.cascade.reset()
        self.cascade.armed = self.commander.armed
        if self.commander.armed != was_armed:
            self._announce_state(now)
        self.cascade.update_outer(est, self.setpoint, 1.0 / OUTER_RATE_HZ)
        if not self.plant.on_ground:
            self.ever_airborne = True
        if self._auto_start_pending:
            self._try_auto_start(est, now)
        self._flush_commander_outbox()
        self.log.append(now, self)

    def _announce_state(self, now: int) -> None:
        """Arming state changed: tell every client at once instead of at the next 1 Hz beat."""
        for build in (self.telemetry.heartbeat, self.telemetry.extended_sys_state):
            msg = build(now)
            for link in self.links:
                link.send(msg)

    def _try_auto_start(self, est: Estimate, now: int) -> None:
        """Headless runs: arm and switch to AUTO.MISSION as a ground station would."""
        if self.commander.arming_refusal(est, now) is not None:
            return
        self._auto_start_pending = False
        nan = math.nan
        for cmd, p in (
            (MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 0.0, nan, nan, nan, nan, nan)),
            (MAV_CMD_DO_SET_MODE, (1.0, 4.0, 4.0, nan, nan, nan, nan)),
        ):
            req = CommandRequest(cmd, p, False, 0, self.config.sysid, MAV_COMP_ID_AUTOPILOT1, 0)
            out = self.commander.handle_command(req, est, now)
            if out.text:
                self.broadcast_statustext(out.severity, out.text)
        self._flush_commander_outbox()

    def run_for(self, seconds: float) -> None:
        """Advance ``seconds`` of sim time (headless helper for tests and benchmarks)."""
        end = self.clock.now_us + round(seconds * US_PER_S)
        while self.clock.now_us < end:
            self.tick()

    # -------------------------------------------------------------- MAVLink
    def set_frame_sink(self, sink: Callable[[bytes], None] | None) -> None:
        """Route every raw frame in and out of every link to ``sink`` (the .tlog)."""
        for link in self.links:
            link.set_frame_sink(sink)

    def set_wall_time(self, wall_us: int) -> None:
        """The runner's wall clock, for timeouts that wait on a peer (see Commander)."""
        self.commander.set_peer_time(wall_us)

    def receive(self, link_index: int, data: bytes, wall_us: int) -> None:
        """Feed one datagram from a link and act on what it asked for."""
        self.commander.set_peer_time(wall_us)
        link = self.links[link_index]
        for ev in link.receive(data, self.clock.now_us, wall_us):
            self._handle_event(link, ev)

    def _handle_event(self, link: LinkEndpoint, ev: object) -> None:
        now = self.clock.now_us
        if isinstance(ev, CommandRequest):
            was_armed = self.commander.armed
            out = self.commander.handle_command(ev, self.estimate, now)
            link.ack_command(ev, out.result)
            if self.commander.armed != was_armed:
                self.cascade.armed = self.commander.armed
                self._announce_state(now)
            if out.text:
                self.broadcast_statustext(out.severity, out.text)
            self._flush_commander_outbox()
        elif isinstance(ev, VehicleMessage):
            self.commander.on_vehicle_message(ev.msg, self.estimate, now)
        elif isinstance(ev, MissionStored):
            if ev.mission_type == MISSION_TYPE_MISSION:
                self.commander.on_mission_stored(ev.items)
        elif isinstance(ev, MissionCleared):
            if ev.mission_type == MISSION_TYPE_MISSION:
                self.commander.on_mission_cleared()
        elif isinstance(ev, MissionSetCurrent):
            self.commander.on_mission_set_current(ev.seq)
        elif isinstance(ev, ParamChanged):
            pass  # components subscribed through ParamStore.on_change

    def _on_param_change(self, name: str, value: float) -> None:
        if name == "SYS_EST_TRUTH":
            self.estimator.use_truth = round(value) == 1

    def outgoing(self, link_index: int, wall_us: int) -> list[bytes]:
        return self.links[link_index].outgoing(self.clock.now_us, wall_us)

    def broadcast_statustext(self, severity: int, text: str) -> None:
        for link in self.links:
            link.statustext(severity, text)

    def _flush_commander_outbox(self) -> None:
        for item in self.commander.drain_outbox():
            if isinstance(item, StatusText):
                self.broadcast_statustext(item.severity, item.text)
            elif isinstance(item, ItemReached):
                msg = self.telemetry.mission_item_reached(item.seq)
                for link in self.links:
                    link.send(msg)

    # ---------------------------------------------------------------- plans
    def preload_plan(self, path: Path) -> None:
        """Store a QGC .plan as if a ground station had uploaded it (bad items refused)."""
        from autopilot.qgc_plan import PlanError, load_plan

        plans = load_plan(path)
        for mtype, items in plans.items():
            if not items:
                continue
            for it in items:
                res = validate_item(it)
                if res != 0:
                    raise PlanError(f"{path}: item {it.seq} (command {it.command}) refused: {res}")
            res, text = validate_plan(mtype, items)
            if res != 0:
                raise PlanError(f"{path}: {text}")
            self.missions.replace(mtype, items)
            if mtype == MISSION_TYPE_MISSION:
                self.commander.on_mission_stored(items)

    @property
    def landed_and_disarmed(self) -> bool:
        return self.ever_airborne and not self.commander.armed and self.plant.on_ground

    def truth_altitude_m(self) -> float:
        return -self.plant.pos_ned_m[2]

    def horizontal_distance_from_home_m(self) -> float:
        n, e, _ = self.plant.pos_ned_m
        return math.hypot(n, e)
