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
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np

from autopilot.commander.commander import Commander
from autopilot.commander.failure_injection import MAV_CMD_INJECT_FAILURE, FailureInjector
from autopilot.commander.motor_failure_detector import MotorFailureDetector
from autopilot.control.airframe_params import configured_drag_per_mass_1_s
from autopilot.control.cascade import ControlCascade
from autopilot.control.hover_thrust_estimator import HoverThrustEstimator
from autopilot.estimation.battery import BatteryEstimator
from autopilot.estimation.ekf import Ekf, EkfParams
from autopilot.estimation.estimator import DragWindEstimator, NavEstimator
from autopilot.lib.clock import US_PER_S, RateDivider, SimClock
from autopilot.lib.rotation import euler_from_quat
from autopilot.mavlink.camera_component import MAV_COMP_ID_CAMERA, CameraComponent
from autopilot.mavlink.codec import MAVLinkMessage
from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.events import (
    CommandRequest,
    MissionCleared,
    MissionSetCurrent,
    MissionStored,
    ParamChanged,
    PeerHeartbeat,
    VehicleMessage,
)
from autopilot.mavlink.gimbal_manager import (
    GUARDED_COMMANDS,
    MANAGER_COMMANDS,
    MANAGER_TYPES,
    GimbalManager,
)
from autopilot.mavlink.log_transfer import LogStore
from autopilot.mavlink.mission_store import MissionStore
from autopilot.mavlink.signing import MessageSigning
from autopilot.mavlink.telemetry import VehicleTelemetry, VibrationMonitor
from autopilot.msg.commander_events import (
    ACCEPTED,
    DENIED,
    SEV_WARNING,
    CommandOutcome,
    ItemReached,
    PayloadCommand,
    StatusText,
)
from autopilot.msg.estimate import Estimate
from autopilot.msg.mission_item import MISSION_TYPE_FENCE, MissionItem
from autopilot.msg.power import BatteryMonitorSample, EscStatus
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample
from autopilot.navigation.fence_check import map_obstacles, path_through_obstacle
from autopilot.navigation.geofence import GeofenceMonitor
from autopilot.navigation.mission_manager import (
    ClearMission,
    FlyMission,
    MissionManager,
    MissionOutput,
    ZonesChanged,
)
from autopilot.navigation.mission_validation import command_name, result_name, validate_item
from autopilot.navigation.zones import Zone
from autopilot.params.registry import ParamStore, default_store
from autopilot.payload.payload import (
    PAYLOAD_COMMANDS,
    FirePayload,
    FireReported,
)
from autopilot.sitl.fault_adapter import VehicleFaults
from autopilot.sitl.flight_log import FlightLog
from autopilot.sitl.maps import nav_map_from_scenario
from autopilot.sitl.payload_sim import PayloadSim
from autopilot.sitl.run_logs import save_run_logs
from autopilot.sitl.telemetry_adapter import StackTelemetryView
from autopilot.sitl.truth_override import TruthOverride
from autopilot.sitl.ulog_recorder import UlogRecorder
from autopilot.sitl.vehicle_config import (
    EKF_AUX_RATE_HZ,
    ESC_TELEMETRY_RATE_HZ,
    FAST_DT_S,
    FAST_DT_US,
    OUTER_RATE_HZ,
    SLOW_SENSOR_RATE_HZ,
    WIND_EST_RATE_HZ,
    VehicleConfig,
    fire_model,
)
from sim.battery_monitor import BatteryMonitor
from sim.collision import Collision, ObstacleContact
from sim.esc_telemetry import EscTelemetry
from sim.gnss_receiver import GnssReceiver, GnssSource
from sim.plant import PlantState, initial_state, stepper
from sim.sensors import SampleSource, SensorSuite
from sim.wind import WindModel, scenario_wind_params
from sim.world import World

if TYPE_CHECKING:
    from autopilot.sitl.shared_world import SharedWorld

# Final: compiled, a literal is inlined instead of looked up in the module dict per use
MAV_COMP_ID_AUTOPILOT1: Final = 1
MAV_CMD_COMPONENT_ARM_DISARM: Final = 400
MAV_CMD_DO_SET_MODE: Final = 176
MAV_CMD_NAV_LAND: Final = 21
MAV_TYPE_GCS: Final = 6
SEV_CRITICAL: Final = 2
BATTERY_REPORT_HZ: Final = 5
NO_DUTY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""Not Final: as a Final float tuple, mypyc 2.4 raised NameError ("value for final name
was not set") when the compiled tick read it."""


class Vehicle:
    """Plant + flight stack + MAVLink endpoints, advanced one fast tick at a time."""

    def __init__(
        self,
        config: VehicleConfig,
        params: ParamStore | None = None,
        frame_sink: Callable[[bytes], None] | None = None,
        world: SharedWorld | None = None,
    ) -> None:
        """``world``: the fire and wind a fleet shares (autopilot/sitl/shared_world.py); the
        fleet then steps the wind once per tick and writes :attr:`wind_ned_m_s`."""
        self.config = config
        self.params = params if params is not None else default_store()
        self.params.set("MAV_SYS_ID", config.sysid)
        self.clock = SimClock()
        # children are numbered: spawning 7 keeps the first five streams of older runs
        sensor_seed, gnss_seed, wind_seed, fire_seed, camera_seed, battery_seed, esc_seed = (
            config.seed_sequence.spawn(7)
        )
        self.sensors: SampleSource = SensorSuite(
            config.sensors, config.home, np.random.default_rng(sensor_seed)
        )
        scenario = config.run_scenario
        self.world = World(scenario)
        self.obstacle_contact = ObstacleContact(scenario.obstacles, self.world.terrain_height_m)
        """The plant's contact with the world's obstacles (roofs are ground, walls stop)."""
        receiver = GnssReceiver(config.gnss, self.world, np.random.default_rng(gnss_seed))
        self.gnss_receiver: GnssSource = receiver
        """The receiver, or a wrapper around it once a GPS failure is injected."""
        self.plant: PlantState = initial_state(config.vehicle)
        if config.spawn_ned_m != (0.0, 0.0):  # a fleet's vehicle, standing apart
            sn, se = config.spawn_ned_m
            self.plant = replace(
                self.plant, pos_ned_m=(sn, se, -self.world.terrain_height_m(sn, se))
            )
        self.duty: tuple[float, ...] = NO_DUTY
        self.failed_motor_mask = 0
        if world is None:
            sw = scenario.wind
            wind_rng = np.random.default_rng(wind_seed)
            wp = scenario_wind_params(
                sw.speed_m_s, sw.from_deg, sw.w20_m_s, sw.gust_m_s, sw.gust_interval_s, wind_rng
            )
            self.wind_model = WindModel(wp, wind_rng)
            self._wind_varies = wp.turbulence_w20_m_s > 0.0 or bool(wp.gusts)
            self.wind_ned_m_s = wp.mean_ned_m_s
        else:  # the fleet samples the one wind before each tick
            self.wind_model = world.wind
            self._wind_varies = False
            self.wind_ned_m_s = world.wind_ned_m_s
        """The air's velocity at the vehicle (truth, fed to the plant's drag)."""
        self.nav = NavEstimator(
            Ekf(EkfParams.from_params(self.params.get), config.home, self.plant.pos_ned_m)
        )
        self.truth_override = TruthOverride(self.nav, lambda: self.plant)
        self.estimator: NavEstimator | TruthOverride = (
            self.truth_override if self.params.get_int("SYS_EST_TRUTH") == 1 else self.nav
        )
        """What the stack flies on: the NavEstimator, or truth (SYS_EST_TRUTH = 1)."""
        # the configured airframe's drag over mass (parameters, not the plant's truth)
        self.wind_estimator = DragWindEstimator(configured_drag_per_mass_1_s(self.params))
        self.commander = Commander(self.params, config.home)
        self.commander.estimator_fault = self._estimator_fault
        self.cascade = ControlCascade(self.params)
        self.hover_thrust_estimator = HoverThrustEstimator(self.params)
        self.failures = VehicleFaults(self, config.seed)
        """The simulator's side of failure injection (its failures in force)."""
        self.failure_injector = FailureInjector(self.params, self.failures)
        self.motor_fd = MotorFailureDetector(self.cascade.geometry, self.params)
        self.battery_monitor = BatteryMonitor(
            config.battery_monitor, np.random.default_rng(battery_seed)
        )
        self.esc_telemetry = EscTelemetry(
            config.esc_telemetry, config.vehicle, np.random.default_rng(esc_seed)
        )
        self.battery_estimator = BatteryEstimator(self.params)
        self._detected_mask = 0
        """The detector's mask last handed to the allocation (ControlCascade.failed_motor_mask)."""
        self._announced_home: tuple[bool, tuple[float, float, float]] = (False, (0.0, 0.0, 0.0))
        """The home last announced to the links: HOME_POSITION goes out when it changes."""
        self.missions = MissionStore()
        self.geofence = GeofenceMonitor(self.params)
        self.nav_map = nav_map_from_scenario(
            scenario, receiver.constellation, config.gnss.elevation_mask_deg
        )
        """The stack's a-priori map (obstacles, zones, degraded areas, almanac)."""
        self.commander.commands.ground_height_m = self.nav_map.field.terrain_height_m
        """Command targets under the map's ground are refused (commander/command_checks.py)."""
        obstacles = map_obstacles(self.nav_map.obstacles, self.nav_map.field.terrain_height_m)
        self.mission_manager = MissionManager(
            config.home, self.params, self.nav_map.zones, obstacles
        )
        """Upload checks, fence check and reroute: link -> manager -> commander."""
        self.geofence.set_zones(self.mission_manager.zones)
        self.payload_sim = PayloadSim(
            fire_model(scenario, fire_seed) if world is None else world.fire,
            np.random.default_rng(camera_seed),
            self.world.terrain_height_m,
        )
        """The camera and gimbal devices over the true fire (the simulator side)."""
        self.payload = FirePayload(
            config.home, self.payload_sim.camera_params.info(), self.nav_map.field.terrain_height_m
        )
        """The stack's payload. Its terrain is the navigation map's (the scenario's terrain
        as the a-priori map the vehicle carries: exact, and flat in the shipped scenarios)."""
        self.commander.attach_fire_payload(self.payload.tracker, self.payload.gimbal)
        self.commander.commands.path_check = partial(path_through_obstacle, obstacles)
        self.vibration = VibrationMonitor(FAST_DT_S)
        """The stack's vibration and clipping check on every IMU sample (VIBRATION)."""
        self.telemetry = VehicleTelemetry(StackTelemetryView(self, self.vibration))
        self.gimbal_manager = GimbalManager(self.payload.gimbal, lambda: self.estimate.yaw_rad)
        """Gimbal Protocol v2 on the autopilot's component (MAVSDK's gimbal plugin)."""
        self.telemetry.register(self.gimbal_manager.builders())
        self.links = [
            LinkEndpoint(
                config.sysid,
                MAV_COMP_ID_AUTOPILOT1,
                self.params,
                self.missions,
                self.telemetry,
                validate_item,
                self.mission_manager.validate_plan,
                frame_sink=frame_sink,
            )
            for _ in range(config.links)
        ]
        self.camera = CameraComponent(
            config.sysid, len(self.links), self._camera_command, self._camera_capture_state,
            lambda i, frame: self.links[i].send_frame(frame), config.home.alt_m,
            self.payload.camera,
        )  # fmt: skip
        """The thermal camera as MAVLink component 100 (camera protocol, detections)."""
        for i, link in enumerate(self.links):
            link.set_component_handler(MAV_COMP_ID_CAMERA, partial(self.camera.receive, i))
            link.add_heartbeat_follower(partial(self.camera.heartbeat_frame, i))
        self.signing = MessageSigning(self.params)
        """MAVLink 2 signing, shared by the links (no key until --signing-key or SETUP_SIGNING)."""
        for i, link in enumerate(self.links):
            link.set_signing(self.signing, link_id=i)
        self._outer = RateDivider(OUTER_RATE_HZ)
        self._slow = RateDivider(SLOW_SENSOR_RATE_HZ)
        self._aux = RateDivider(EKF_AUX_RATE_HZ)
        self._aux_odd = False
        self._wind_div = RateDivider(WIND_EST_RATE_HZ)
        self._esc_div = RateDivider(ESC_TELEMETRY_RATE_HZ)
        self._battery_div = RateDivider(BATTERY_REPORT_HZ)
        self.imu: ImuSample = self.sensors.imu(self.plant, 0)
        self.baro: BaroSample = self.sensors.baro(self.plant, 0)
        self.mag: MagSample = self.sensors.mag(self.plant, 0)
        self.gnss: GnssFix | None = None
        self.battery: BatteryMonitorSample = self.battery_monitor.sample(self.plant, 0)
        self.battery_estimator.update(self.battery)
        self.esc: EscStatus = self.esc_telemetry.sample(self.plant, NO_DUTY, 0, 0)
        self._step = stepper(config.vehicle)
        self.estimator.advance(0, self.imu)
        self.estimator.on_baro(self.baro)
        self.estimator.on_mag(self.mag)
        self.setpoint = self.commander.update(self.estimate, 0, 0.0)
        self.log = FlightLog()
        self.ulog: UlogRecorder | None = None
        self.text_listeners: list[Callable[[int, str], None]] = []
        """Called with (severity, text) for every STATUSTEXT the vehicle broadcasts (tools
        that watch a headless run the way a ground station would)."""
        self.outbox_listeners: list[Callable[[object], None]] = []
        """Called with every commander output (ItemReached, StatusText...) as it is handled."""
        """The PX4 ULog of the flight (``start_ulog``), None while not logging."""
        self.ever_airborne = False
        self._auto_start_pending = config.auto_start
        self.params.on_change(self._on_param_change)

    # ----------------------------------------------------------------- time
    @property
    def now_us(self) -> int:
        return self.clock.now_us

    @property
    def estimate(self) -> Estimate:
        """The estimate of the last outer-loop tick (at most 1 / OUTER_RATE_HZ old)."""
        return self.estimator.latest()

    def tick(self) -> None:
        """Advance one fast step: plant, IMU, estimate, (outer loop when due), inner loop.

        This runs 250 times per simulated second, so it is written for speed: the plant
        stepper has the vehicle constants bound (C when built), the EKF only accumulates
        the IMU sample (predicting every EKF2_PREDICT_US), the full Estimate is built only
        at the outer rate, and the inner loop gets the EKF's attitude and rates through
        ``NavEstimator.inner``."""
        now = self.clock.advance(FAST_DT_US)
        s = self.plant
        if self._wind_varies:
            self.wind_ned_m_s = self.wind_model.sample(s.pos_ned_m, s.vel_ned_m_s, now, FAST_DT_S)
        contact = self.obstacle_contact
        prev = s
        s = self._step(
            s, self.duty, FAST_DT_S, self.wind_ned_m_s, self.failed_motor_mask, contact.ground_d_m
        )
        s = contact.update(prev, s, now, FAST_DT_S)
        if contact.pending:
            self._on_collisions(contact.take())
        self.plant = s
        sensors = self.sensors
        imu = sensors.imu(s, now)
        self.imu = imu
        self.vibration.push(imu)
        estimator = self.estimator
        estimator.advance(now, imu)
        fix = self.gnss_receiver.gnss(s, now)
        if fix is not None:
            self.gnss = fix
            estimator.on_gnss(fix)
        slow = self._slow.due(now)
        if slow:
            self.baro = sensors.baro(s, now)
            self.mag = sensors.mag(s, now)
            if self._aux.due(now):
                self.battery = self.battery_monitor.sample(s, now)
                self.battery_estimator.update(self.battery)
                self._aux_odd = not self._aux_odd
                if self._aux_odd:
                    estimator.on_baro(self.baro)
                else:
                    estimator.on_mag(self.mag)
        cascade = self.cascade
        if self._outer.due(now):
            self._outer_loop(estimator.current(), now)
        if slow and self._esc_div.due(now):  # ESC telemetry -> detector -> allocation
            esc = self.esc_telemetry.sample(s, self.duty, self.failed_motor_mask, now)
            self.esc = esc
            mask = self.motor_fd.on_esc_status(
                esc, self.duty, self.battery_estimator.voltage_filtered_v, self.commander.armed
            )
            if mask != self._detected_mask:  # the allocation hears of changes only
                self._detected_mask = mask
                cascade.failed_motor_mask = mask
        duty = cascade.update_inner(
            estimator.inner(), self.battery_estimator.voltage_filtered_v, FAST_DT_S
        )
        # a disarm (or kill) between outer ticks stops the motors at once
        self.duty = duty if self.commander.armed else NO_DUTY

    def _on_collisions(self, collisions: list[Collision]) -> None:
        """The plant hit an obstacle: its rotors are struck (a side hit), the links hear of
        it naming the obstacle, the log records it. The stack learns only from its sensors."""
        for c in collisions:
            self.failed_motor_mask |= c.struck_motor_mask
            self.broadcast_statustext(
                SEV_CRITICAL,
                f"Collision with {c.kind} '{c.obstacle}' ({c.contact}, {c.speed_m_s:.1f} m/s)",
            )
            self.log.collisions.append(c)

    def _outer_loop(self, est: Estimate, now: int) -> None:
        was_armed = self.commander.armed
        was_mode = self.commander.mode  # the member, not custom_mode (an Enum lookup)
        airborne = self.commander.armed and not self.commander.landed
        breach = self.geofence.update(
            est.pos_ned_m, est.vel_ned_m_s, now, self.commander.home_ned_m, airborne
        )
        if breach is not None:
            self.commander.on_geofence_breach(breach, est, now)
        self.setpoint = self.commander.update(est, now, self.cascade.thrust_target)
        self.nav.set_at_rest(self.commander.land_detector.at_rest)  # the stack's own signal
        if self.commander.armed and not was_armed:
            self.cascade.reset()
        self.cascade.armed = self.commander.armed
        if self.commander.armed != was_armed or self.commander.mode is not was_mode:
            self._announce_state(now)  # a failsafe's mode change reaches clients at once
        home = (self.commander.home_valid, self.commander.home_ned_m)
        if home != self._announced_home:
            self._announced_home = home
            self._announce_home(now)
        hte = self.hover_thrust_estimator
        if not self.commander.armed:
            hte.reset()  # each flight starts from MPC_THR_HOVER (the cascade keeps the last)
        # the collective of the last tick made this tick's acceleration
        c = self.cascade
        drag = c.position.drag_per_mass_1_s
        hte.update(est, c.thrust_target, airborne, now, 1.0 / OUTER_RATE_HZ, drag)
        self.cascade.on_hover_thrust_estimate(hte.hover_thrust, hte.valid)
        self.cascade.update_outer(est, self.setpoint, 1.0 / OUTER_RATE_HZ)
        if self._wind_div.due(now):
            in_air = self.commander.armed and not self.commander.landed  # its own land detector
            self.wind_estimator.update(est, in_air, 1.0 / WIND_EST_RATE_HZ)
        if self._battery_div.due(now):
            be = self.battery_estimator
            self.commander.on_battery(be.remaining_frac, be.voltage_filtered_v, now)
        if self.motor_fd.land_requested:  # PX4 COM_ACT_FAIL_ACT = land
            self.motor_fd.acknowledge()
            self._command_self(MAV_CMD_NAV_LAND, (math.nan,) * 7, est, now)
            self.broadcast_statustext(SEV_CRITICAL, "Failsafe: motor failure, landing")
        s = self.plant
        _, _, yaw = euler_from_quat(s.quat_wxyz)
        # the stack's payload knows "in air" from the commander's land detector, not the plant
        self.payload.gimbal.step(now)  # rate setpoints (Gimbal Protocol v2)
        self.payload_sim.tick(self.payload, now, s.pos_ned_m, yaw, est, airborne)
        self._flush_payload()
        if not s.on_ground:
            self.ever_airborne = True
        if self._auto_start_pending:
            self._try_auto_start(est, now)
        self._flush_commander_outbox()
        self.log.append(now, self)
        if self.ulog is not None:
            self.ulog.record(now)

    def _broadcast(self, msg: MAVLinkMessage) -> None:
        """``msg`` to every link now (each link queues it for its next outgoing)."""
        for link in self.links:
            link.send(msg)

    def _announce_state(self, now: int) -> None:
        """Arming state or mode changed: tell every client at once, not at the next 1 Hz beat."""
        self._broadcast(self.telemetry.heartbeat(now))
        self._broadcast(self.telemetry.extended_sys_state(now))

    def _announce_home(self, now: int) -> None:
        """Home set or moved: HOME_POSITION to every client at once (as ArduPilot sends it on
        a change), not at the next 0.5 Hz slot of its stream; a client that connected before
        home was set (MAVSDK's ``home_position_ok``) learns it in the same tick."""
        msg = self.telemetry.home_position(now)
        if msg is not None:
            self._broadcast(msg)

    def _try_auto_start(self, est: Estimate, now: int) -> None:
        """Headless runs: arm and switch to AUTO.MISSION as a ground station would."""
        if self.commander.arming_refusal(est, now) is not None:
            return
        self._auto_start_pending = False
        nan = math.nan
        self._command_self(
            MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 0.0, nan, nan, nan, nan, nan), est, now
        )
        self._command_self(MAV_CMD_DO_SET_MODE, (1.0, 4.0, 4.0, nan, nan, nan, nan), est, now)
        self._flush_commander_outbox()

    def _command_self(self, cmd: int, params: tuple[float, ...], est: Estimate, now: int) -> None:
        """A command the vehicle gives itself (auto-start, motor-failure landing)."""
        p7 = (tuple(params) + (math.nan,) * 7)[:7]
        req = CommandRequest(cmd, p7, False, 0, self.config.sysid, MAV_COMP_ID_AUTOPILOT1, 0)  # type: ignore[arg-type]
        out = self.commander.handle_command(req, est, now)
        if out.text:
            self.broadcast_statustext(out.severity, out.text)

    def run_for(self, seconds: float) -> None:
        """Advance ``seconds`` of sim time (headless helper for tests and benchmarks)."""
        end = self.clock.now_us + round(seconds * US_PER_S)
        while self.clock.now_us < end:
            self.tick()

    def set_wind(self, model: WindModel, varies: bool) -> None:
        """Replace the world's wind from now on (a scheduled wind change, sim_events.py);
        ``varies``: it has turbulence or gusts, so the tick samples it."""
        self.wind_model = model
        self._wind_varies = varies
        self.wind_ned_m_s = model.params.mean_ned_m_s

    # -------------------------------------------------------------- MAVLink
    def set_frame_sink(self, sink: Callable[[bytes], None] | None) -> None:
        """Route every raw frame in and out of every link to ``sink`` (the .tlog)."""
        for link in self.links:
            link.set_frame_sink(sink)

    def set_log_store(self, store: LogStore | None) -> None:
        """The run's log files, served on every link (LOG_REQUEST_LIST / LOG_DATA)."""
        for link in self.links:
            link.set_log_store(store)

    def set_wall_time(self, wall_us: int) -> None:
        """The runner's wall clock, for timeouts that wait on a peer (see Commander)."""
        self.commander.set_peer_time(wall_us)

    def receive(self, link_index: int, data: bytes, wall_us: int) -> None:
        """Feed one datagram from a link and act on what it asked for."""
        self.commander.set_peer_time(wall_us)
        self._observe_for_missions()  # an upload's final check may plan a detour
        link = self.links[link_index]
        for ev in link.receive(data, self.clock.now_us, wall_us):
            if isinstance(ev, PeerHeartbeat):
                if ev.type == MAV_TYPE_GCS:
                    self.commander.on_gcs_heartbeat(wall_us)
                continue
            self._handle_event(link, ev)

    def _handle_event(self, link: LinkEndpoint, ev: object) -> None:
        now = self.clock.now_us
        if isinstance(ev, CommandRequest):
            was_armed = self.commander.armed
            was_mode = self.commander.custom_mode
            peer = (ev.source_system, ev.source_component)
            if ev.command == MAV_CMD_INJECT_FAILURE:
                out = self.failure_injector.handle(ev)
            elif ev.command in MANAGER_COMMANDS:
                out = self._gimbal_configure(ev.params, peer)
            elif ev.command in GUARDED_COMMANDS and not self.gimbal_manager.check_command(
                ev.command, ev.params, peer
            ):
                out = CommandOutcome(DENIED)
            elif ev.command in PAYLOAD_COMMANDS:
                ok = self.payload.handle(ev.command, ev.params, self.estimate, now, ev.is_int)
                out = CommandOutcome(ACCEPTED if ok else DENIED)
            else:
                out = self.commander.handle_command(ev, self.estimate, now)
            link.ack_command(ev, out.result)
            if self.commander.armed != was_armed:
                self.cascade.armed = self.commander.armed
            if self.commander.armed != was_armed or self.commander.custom_mode != was_mode:
                self._announce_state(now)
            if out.text:
                self.broadcast_statustext(out.severity, out.text)
            self._flush_commander_outbox()
        elif isinstance(ev, VehicleMessage) and ev.msg.get_type() in MANAGER_TYPES:
            self.gimbal_manager.on_message(ev.msg, now)
        elif isinstance(ev, VehicleMessage):
            self.commander.on_vehicle_message(ev.msg, self.estimate, now)
        elif isinstance(ev, MissionStored):
            self._observe_for_missions()
            self._apply_mission(self.mission_manager.on_stored(ev.mission_type, ev.items))
        elif isinstance(ev, MissionCleared):
            self._observe_for_missions()
            self._apply_mission(self.mission_manager.on_cleared(ev.mission_type))
        elif isinstance(ev, MissionSetCurrent):
            self.commander.on_mission_set_current(ev.seq)
        elif isinstance(ev, ParamChanged):
            pass  # components subscribed through ParamStore.on_change

    def _on_param_change(self, name: str, value: float) -> None:
        if name == "SYS_EST_TRUTH":
            self._select_estimator(round(value) == 1)

    def _estimator_fault(self) -> str | None:
        """The EKF's preflight verdict, unless the stack flies on truth (SYS_EST_TRUTH)."""
        return None if self.estimator is self.truth_override else self.nav.preflight_fault()

    def _select_estimator(self, truth: bool) -> None:
        """SYS_EST_TRUTH changed: fly on truth, or on the NavEstimator again, from now on."""
        if truth == (self.estimator is self.truth_override):
            return
        if truth:
            self.truth_override.activate(self.now_us, self.imu, self.gnss)
            self.estimator = self.truth_override
        else:
            self.estimator = self.nav
            self.nav.current()  # latest() must not serve an EKF estimate from before

    def outgoing(self, link_index: int, wall_us: int) -> list[bytes]:
        return self.links[link_index].outgoing(self.clock.now_us, wall_us)

    def broadcast_statustext(self, severity: int, text: str) -> None:
        self.log.events.append((self.clock.now_us, severity, text))  # events.csv
        for listener in self.text_listeners:
            listener(severity, text)
        for link in self.links:
            link.statustext(severity, text)
        if self.ulog is not None:
            self.ulog.log_text(self.clock.now_us, text, severity)

    def _flush_commander_outbox(self) -> None:
        for item in self.commander.drain_outbox():
            for listener in self.outbox_listeners:
                listener(item)
            if isinstance(item, StatusText):
                self.broadcast_statustext(item.severity, item.text)
            elif isinstance(item, ItemReached):
                self._broadcast(self.telemetry.mission_item_reached(item.seq))
            elif isinstance(item, PayloadCommand) and not self.payload.handle(
                item.command, item.params, self.estimate, self.now_us, xy_deg_e7=True
            ):
                self.broadcast_statustext(
                    SEV_WARNING, f"Mission: item {item.seq} payload command refused"
                )

    # ---------------------------------------------------------------- plans
    def preload_plan(self, path: Path) -> None:
        """Store a QGC .plan as if a ground station had uploaded it (bad items refused)."""
        from autopilot.sitl.qgc_plan import PlanError, load_plan

        plans = load_plan(path)
        for items in plans.values():
            for it in items:
                res = validate_item(it)
                if res != 0:
                    kind = ("mission", "fence", "rally")[it.mission_type]
                    raise PlanError(
                        f"{path}: {kind} item {it.seq}: {command_name(it.command)} refused"
                        f" ({result_name(res)})"
                    )
        self._observe_for_missions()
        manager = self.mission_manager
        for mtype in sorted(plans, key=lambda t: t != MISSION_TYPE_FENCE):  # fence first
            items = plans[mtype]
            if not items:
                continue
            res, text = manager.validate_plan(mtype, items)
            if res != 0:
                raise PlanError(f"{path}: {text}")
            self.missions.replace(mtype, items)
            self._apply_mission(manager.on_stored(mtype, items))

    # ------------------------------------------------------- fences and plans
    @property
    def zones(self) -> tuple[Zone, ...]:
        """Every fence the vehicle enforces: the scenario's no-fly zones and the uploaded
        fence (MAVLink fence protocol or a .plan's geoFence)."""
        return self.geofence.zones

    @property
    def uploaded_mission(self) -> tuple[MissionItem, ...]:
        """The mission as the ground station sent it (the executor may fly it rerouted)."""
        return self.mission_manager.uploaded

    def _observe_for_missions(self) -> None:
        """The mission manager plans from home with a margin that grows with eph."""
        self.mission_manager.observe(self.commander.home_ned_m, self.estimate.eph_m)

    def _apply_mission(self, outputs: list[MissionOutput]) -> None:
        """The mission manager's outputs, in order, to the commander, geofence and links."""
        for out in outputs:
            if isinstance(out, FlyMission):
                shown = self.commander.mission_seq_current
                if out.rerouted:
                    self.commander.on_mission_stored(out.items, out.uploaded)
                else:
                    self.commander.on_mission_stored(out.items)
                if out.keep_progress and 0 <= shown < len(out.uploaded):
                    self.commander.on_mission_set_current(shown)
            elif isinstance(out, ClearMission):
                self.commander.on_mission_cleared()
            elif isinstance(out, ZonesChanged):
                self.geofence.set_zones(out.zones)
            else:
                self.broadcast_statustext(out.severity, out.text)

    def _flush_payload(self) -> None:
        """Payload reports -> CAMERA_IMAGE_CAPTURED from the camera component (and a
        STATUSTEXT for each new fire and each merge of fires); the camera's heartbeat when
        due."""
        now = self.now_us
        for rep in self.payload.drain():
            if isinstance(rep, FireReported) and rep.new:
                t = rep.track
                self.broadcast_statustext(
                    SEV_WARNING,
                    f"Fire {t.track_id} at {t.lat_deg:.6f}, {t.lon_deg:.6f} "
                    f"({t.max_confidence:.0%})",
                )
            elif isinstance(rep, FireReported) and rep.merged:
                t = rep.track
                gone = ",".join(str(i) for i in rep.merged)
                self.broadcast_statustext(
                    SEV_WARNING,
                    f"Fire {gone} is Fire {t.track_id} at {t.lat_deg:.6f}, {t.lon_deg:.6f}",
                )
            g = self.payload.gimbal.attitude
            self.camera.report(rep, now, self.estimate.yaw_rad + g.yaw_rad, g.pitch_rad)

    def _gimbal_configure(self, params: tuple[float, ...], peer: tuple[int, int]) -> CommandOutcome:
        """DO_GIMBAL_MANAGER_CONFIGURE; a change of control goes out as GIMBAL_MANAGER_STATUS
        at once (MAVSDK's take_control reads it)."""
        ok, changed = self.gimbal_manager.configure(params, peer)
        if changed:
            msg = self.gimbal_manager.manager_status(self.now_us)
            for link in self.links:
                link.send(msg)
        return CommandOutcome(ACCEPTED if ok else DENIED)

    def _camera_command(self, command: int, params: tuple[float, ...]) -> bool:
        """A camera command addressed to component 100: the payload acts on it."""
        return self.payload.handle(command, params, self.estimate, self.now_us)

    def _camera_capture_state(self) -> tuple[float, bool]:
        """(photo interval s, video recording) for CAMERA_CAPTURE_STATUS."""
        p = self.payload
        return p.photo_interval_s, p.video_recording

    def start_ulog(self, path: Path, start_unix_us: int) -> UlogRecorder:
        """Stream the flight as a PX4 ULog into ``path`` from now on (the caller flushes)."""
        self.ulog = UlogRecorder(
            path,
            self.telemetry.view,
            self.params,
            lambda: self.plant,
            start_unix_us,
        )
        return self.ulog

    def save_logs(self, log_dir: Path, speedup: float | None = None) -> None:
        """Write the flight log and run.json (what the flight report needs) into log_dir."""
        save_run_logs(self, log_dir, speedup)

    @property
    def landed_and_disarmed(self) -> bool:
        return self.ever_airborne and not self.commander.armed and self.plant.on_ground

    def truth_altitude_m(self) -> float:
        return -self.plant.pos_ned_m[2]

    def horizontal_distance_from_home_m(self) -> float:
        n, e, _ = self.plant.pos_ned_m
        return math.hypot(n, e)
