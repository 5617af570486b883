"""The commander: arming, flight modes, commands, failsafes and land detection, as PX4's.

Called at 50 Hz with the estimate; answers MAV_CMD requests with a :class:`CommandOutcome`
and produces the :class:`Setpoint` the control cascade flies. Mode semantics, command
results and texts follow PX4 (``src/modules/commander``, ``navigator``, flight tasks).

:class:`Commander` is the one public class. It holds the state machine (armed, the mode
and the one place a mode is entered and left, ``_switch``; the outbox of texts) and owns
a collaborator per concern, each with its own state: ``commands`` (commands.py, MAV_CMD
dispatch), ``failsafes`` (failsafe_glue.py, the triggers and the switches they cause),
``tasks`` (mode_tasks.py, what each mode flies), ``home`` (home.py) and ``follow``
(follow_glue.py); arming.py and modes.py hold the checks, which only read the state.
The collaborators act on the vehicle through ``_switch``, ``_arm``, ``_disarm`` and
``_request_mode``, so a command and a failsafe change modes the same way.
"""

from __future__ import annotations

import math
from typing import Final

from autopilot.commander.arming import EstimatorFault, arming_refusal, no_estimator_fault
from autopilot.commander.commands import CommandHandler, reject
from autopilot.commander.failsafe import BatteryLevel
from autopilot.commander.failsafe_glue import Failsafes
from autopilot.commander.follow_glue import FollowGlue
from autopilot.commander.home import HomePosition
from autopilot.commander.land_detector import LOW_THRUST_FRACTION, LandDetector
from autopilot.commander.manual import ManualInput
from autopilot.commander.mode_tasks import ModeTasks
from autopilot.commander.modes import mode_refusal
from autopilot.commander.onboard_trajectory import (
    OnboardTrajectory,
    TrajectoryReference,
    default_lead_s,
)
from autopilot.commander.px4_modes import FlightMode, base_mode
from autopilot.lib.geodesy import GeoOrigin
from autopilot.mavlink.events import CommandRequest
from autopilot.msg.commander_events import (
    ACCEPTED,
    SEV_INFO,
    SEV_WARNING,
    CommandOutcome,
    ItemReached,
    Outbound,
    StatusText,
)
from autopilot.msg.estimate import Estimate
from autopilot.msg.mission_item import MissionItem
from autopilot.msg.setpoint import IDLE, ControlMode, Setpoint
from autopilot.navigation.flight_tasks import ReturnPhase, ReturnTask
from autopilot.navigation.geofence import GeofenceBreach
from autopilot.navigation.mission_executor import ACTIVE, FlightPhase, MissionExecutor
from autopilot.navigation.offboard import OffboardInput
from autopilot.params.registry import ParamStore
from autopilot.payload.fire_tracking import DetectionSource, FollowTargetTask, GimbalPort

Vec3 = tuple[float, float, float]
NAN: Final = math.nan

# MAV_STATE, MAV_LANDED_STATE
MAV_STATE_STANDBY: Final = 3
MAV_STATE_ACTIVE: Final = 4
LANDED_ON_GROUND: Final = 1
LANDED_IN_AIR: Final = 2
LANDED_TAKEOFF: Final = 3
LANDED_LANDING: Final = 4

DT_MAX_S: Final = 0.2


def _finite(v: float) -> bool:
    return math.isfinite(v)


class Commander:
    """Vehicle state machine; everything the telemetry reports is a plain attribute."""

    def __init__(self, params: ParamStore, origin: GeoOrigin) -> None:
        self._params = params
        self._origin = origin
        self.mission = MissionExecutor(params, origin)
        self.offboard = OffboardInput(origin)
        self.manual = ManualInput()
        self.land_detector = LandDetector(params)
        self.armed = False
        self.mode = FlightMode.LOITER  # PX4 SITL without RC shows Hold after boot
        self.setpoint: Setpoint = IDLE
        self.reboot_requested = False
        self.home = HomePosition()
        self.estimator_fault: EstimatorFault = no_estimator_fault
        """The estimator's own preflight verdict (set by the composition root)."""
        self._outbox: list[Outbound] = []
        self._peer_us: int | None = None
        self.failsafes = Failsafes(self, params)
        self._est: Estimate | None = None
        self._last_us = -1
        self._landed_since_us = 0
        self._taken_off = False
        self.tasks = ModeTasks(self)
        self.follow = FollowGlue()
        self.commands = CommandHandler(self)

    # ---- read-only state for telemetry ----------------------------------------------------

    @property
    def main_mode(self) -> int:
        return self.mode.main

    @property
    def sub_mode(self) -> int:
        return self.mode.sub

    @property
    def custom_mode(self) -> int:
        return self.mode.custom_mode

    @property
    def base_mode(self) -> int:
        return base_mode(self.mode, self.armed)

    @property
    def system_status(self) -> int:
        return MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY

    @property
    def landed(self) -> bool:
        return self.land_detector.landed

    @property
    def landed_state(self) -> int:
        if not self.armed or self.land_detector.landed:
            return LANDED_ON_GROUND
        mode = self.mode
        if mode is FlightMode.TAKEOFF:
            return LANDED_TAKEOFF
        if mode is FlightMode.LAND:
            return LANDED_LANDING
        rtl = self.tasks.rtl
        if mode is FlightMode.RTL and rtl is not None and rtl.phase is ReturnPhase.LAND:
            return LANDED_LANDING
        if mode is FlightMode.MISSION:
            phase = self.mission.phase
            if phase is FlightPhase.TAKEOFF:
                return LANDED_TAKEOFF
            if phase is FlightPhase.LANDING:
                return LANDED_LANDING
        return LANDED_IN_AIR

    @property
    def payload_commands(self) -> int:
        """Camera and gimbal commands accepted with no payload in front (commands.py)."""
        return self.commands.payload_commands

    @property
    def home_valid(self) -> bool:
        return self.home.valid

    @property
    def home_ned_m(self) -> Vec3:
        return self.home.ned_m

    @property
    def home_yaw_rad(self) -> float:
        return self.home.yaw_rad

    @property
    def home_lat_deg(self) -> float:
        return self._origin.to_geodetic(*self.home.ned_m)[0]

    @property
    def home_lon_deg(self) -> float:
        return self._origin.to_geodetic(*self.home.ned_m)[1]

    @property
    def home_alt_m(self) -> float:
        return self._origin.to_geodetic(*self.home.ned_m)[2]

    @property
    def battery_remaining(self) -> float:
        """State of charge 0..1 as the battery model last said (NaN: not yet)."""
        return self.failsafes.battery_remaining

    @property
    def battery_voltage_v(self) -> float:
        return self.failsafes.battery_voltage_v

    @property
    def battery_level(self) -> BatteryLevel:
        return self.failsafes.battery_level

    @property
    def mission_seq_current(self) -> int:
        return self.mission.shown_seq

    @property
    def mission_total(self) -> int:
        return self.mission.total

    @property
    def mission_state(self) -> int:
        return self.mission.state

    @property
    def mission_id(self) -> int:
        return self.mission.mission_id

    @property
    def _rtl(self) -> ReturnTask | None:
        """The Return task of the last return (tests watch its phases)."""
        return self.tasks.rtl

    def target_global(self) -> tuple[float, float, float] | None:
        """The position setpoint as (lat deg, lon deg, alt AMSL m), None when not commanded."""
        p = self.setpoint.pos_ned_m
        if self.setpoint.mode is not ControlMode.POSITION or not all(_finite(v) for v in p):
            return None
        return self._origin.to_geodetic(*p)

    def drain_outbox(self) -> list[Outbound]:
        out = self._outbox
        out.extend(self.mission.drain())
        self._outbox = []
        return out

    # ---- mission plan ---------------------------------------------------------------------

    def on_mission_stored(
        self, items: tuple[MissionItem, ...], uploaded: tuple[MissionItem, ...] | None = None
    ) -> None:
        """A new plan. Flying a mission, PX4 continues with the new plan from its start.
        ``uploaded``: the plan as sent when ``items`` is it rerouted (MissionExecutor)."""
        flying = self.mode is FlightMode.MISSION and self.mission.state == ACTIVE
        self.mission.set_plan(items, uploaded)
        if flying and self._est is not None:
            self._activate_mission_or_hold(self._est, self._last_us)

    def on_mission_cleared(self) -> None:
        flying = self.mode is FlightMode.MISSION and self.mission.state == ACTIVE
        self.mission.clear()
        if flying and self._est is not None:
            self._switch(FlightMode.LOITER, self._est, self._last_us, "Mission cleared, holding")

    def on_mission_set_current(self, seq: int) -> None:
        if not self.mission.set_current(seq):
            return
        if self.mode is FlightMode.MISSION and self.armed and self._est is not None:
            self._activate_mission_or_hold(self._est, self._last_us)

    def _activate_mission_or_hold(self, est: Estimate, now_us: int) -> None:
        refusal = self.mission.activate(est, now_us, self.home.ned_m, self.landed)
        if refusal is not None:
            self._switch(FlightMode.LOITER, est, now_us, refusal)

    # ---- vehicle messages -----------------------------------------------------------------

    def set_peer_time(self, wall_us: int) -> None:
        """Wall time for timeouts that wait on a ground station (offboard, manual sticks).

        Peers stream on the wall clock, so at a speed-up their setpoints arrive further
        apart in sim time; judging their freshness on the wall clock keeps `--speedup N`
        from tripping COM_OF_LOSS_T / COM_RC_LOSS_T. Without it (pure tests), sim time.
        """
        self._peer_us = wall_us

    def _peer_now(self, now_us: int) -> int:
        return now_us if self._peer_us is None else self._peer_us

    def on_gcs_heartbeat(self, peer_wall_us: int) -> None:
        """A HEARTBEAT from a ground station (MAV_TYPE_GCS) on any link, at wall time ``us``.

        Starts data-link-loss supervision (COM_DL_LOSS_T, NAV_DLL_ACT); after a loss it is
        announced as regained. The failsafe mode itself stays until the user changes mode,
        as PX4's (ClearCondition::OnModeChangeOrDisarm).
        """
        if self._peer_us is None or peer_wall_us > self._peer_us:
            self._peer_us = peer_wall_us
        if self.failsafes.link.heartbeat(peer_wall_us, max(self._last_us, 0)):
            self._outbox.append(StatusText(SEV_INFO, "Data link regained"))

    @property
    def gcs_connected(self) -> bool:
        """A GCS heartbeat was seen and is not older than COM_DL_LOSS_T."""
        return self.failsafes.gcs_connected

    def on_battery(self, remaining_frac: float, voltage_v: float, now_us: int) -> None:
        """The battery model's state of charge (0..1) and voltage, at 1-5 Hz.

        The warning level (BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR) is worked out here;
        the next :meth:`update` announces it and acts on it (COM_LOW_BAT_ACT). Values that
        are not finite (unknown charge) are ignored.
        """
        self.failsafes.on_battery(remaining_frac, voltage_v)

    def on_vehicle_message(self, msg: object, est: Estimate, now_us: int) -> None:
        """Offboard setpoints and MANUAL_CONTROL; anything else is ignored."""
        get_type = getattr(msg, "get_type", None)
        kind = get_type() if callable(get_type) else None
        if kind == "MANUAL_CONTROL":
            self.manual.on_message(msg, self._peer_now(now_us))
        elif kind == "FOLLOW_TARGET":
            self.follow.on_follow_target(msg, self._origin, self._peer_now(now_us))
        else:
            self.offboard.on_message(msg, est, self._peer_now(now_us), self.home.ned_m)

    # ---- commands -------------------------------------------------------------------------

    def handle_command(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        """Answer one COMMAND_LONG/COMMAND_INT; never raises on peer input."""
        self._est = est
        return self.commands.handle(req, est, now_us)

    # ---- arming ---------------------------------------------------------------------------

    def arming_refusal(
        self, est: Estimate, now_us: int, mode: FlightMode | None = None
    ) -> str | None:
        """Why arming is refused now (the STATUSTEXT), or None when it is allowed."""
        return arming_refusal(self, est, now_us, self.mode if mode is None else mode)

    def _arm(self, est: Estimate, now_us: int) -> None:
        self.armed = True
        self._taken_off = False
        self.failsafes.on_arm()
        self._landed_since_us = now_us
        if est.global_position_valid:
            self.home.set(est.pos_ned_m, est.yaw_rad)
        self.tasks.yaw = est.yaw_rad
        self.tasks.activate(self.mode, est, now_us)
        if self.mode is FlightMode.MISSION and self.mission.state != ACTIVE:
            self._switch(FlightMode.LOITER, est, now_us)

    def _disarm(self, reason: str) -> None:
        self.armed = False
        self._taken_off = False
        self._outbox.append(StatusText(SEV_INFO, f"Disarmed by {reason}"))
        self.mission.pause()
        if self.mode in (FlightMode.LAND, FlightMode.RTL, FlightMode.TAKEOFF, FlightMode.ORBIT,
                         FlightMode.FOLLOW_TARGET):  # fmt: skip
            self.mode = FlightMode.LOITER
        self.follow.task = None
        self.tasks.on_disarm()

    # ---- modes ----------------------------------------------------------------------------

    def _mode_refusal(self, mode: FlightMode, est: Estimate, now_us: int) -> str | None:
        return mode_refusal(self, mode, est, now_us)

    def _request_mode(
        self, mode: FlightMode, est: Estimate, now_us: int, restart: bool = False
    ) -> CommandOutcome:
        """A mode change a command asked for: idempotent, refused with PX4's reason."""
        if mode is self.mode and not restart:
            return CommandOutcome(ACCEPTED)
        reason = mode_refusal(self, mode, est, now_us)
        if reason is not None:
            return reject(reason)
        if mode is FlightMode.MISSION and self.armed:
            refusal = self.mission.activate(est, now_us, self.home.ned_m, self.landed)
            if refusal is not None:
                return reject(refusal)
            self.tasks.leave(self.mode)
            self.mode = mode
            return CommandOutcome(ACCEPTED)
        self._switch(mode, est, now_us)
        return CommandOutcome(ACCEPTED)

    def _switch(
        self,
        mode: FlightMode,
        est: Estimate,
        now_us: int,
        text: str | None = None,
        severity: int = SEV_WARNING,
    ) -> None:
        """Enter ``mode`` now (commands and failsafes); ``text`` is announced."""
        if mode is not self.mode:
            self.tasks.leave(self.mode)
        self.mode = mode
        if text is not None:
            self._outbox.append(StatusText(severity, text))
        self.tasks.activate(mode, est, now_us)

    # ---- geofence -------------------------------------------------------------------------

    def on_geofence_breach(self, breach: GeofenceBreach, est: Estimate, now_us: int) -> None:
        """A predicted or actual fence breach (navigation/geofence.py): act as GF_ACTION says.

        Hold stops at the monitor's safe point outside the zone rather than at the plain
        stopping point, so a predicted breach never becomes an actual one."""
        self.failsafes.on_geofence_breach(breach, est, now_us)

    # ---- follow target (payload/fire_tracking.py) -----------------------------------------

    def attach_fire_payload(self, detections: DetectionSource, gimbal: GimbalPort) -> None:
        """The payload's detections (the fire-front source of Follow Target) and gimbal."""
        self.follow.attach(detections, gimbal)

    @property
    def follow_task(self) -> FollowTargetTask | None:
        """The Follow Target task while that mode is active (its source, front estimate)."""
        return self.follow.task if self.mode is FlightMode.FOLLOW_TARGET else None

    # ---- onboard trajectories ---------------------------------------------------------------

    def follow_trajectory(
        self,
        traj: TrajectoryReference,
        start_us: int,
        origin_ned_m: Vec3,
        yaw_rad: float,
        ff_lead_s: float | None = None,
    ) -> str | None:
        """Fly ``traj`` (p, v, a about ``origin_ned_m``) from ``start_us`` in Offboard mode.

        The reference is sampled on the sim clock every outer tick and flown with velocity
        and acceleration feedforward, as an offboard trajectory setpoint stream would be but
        without a link in between (benchmarks, analytic references). The acceleration is
        taken ``ff_lead_s`` ahead (None: derived from the attitude loop's lag and the
        velocity loop's D term, see position_control.feedforward_lead_s; 0: no lead). It
        ends when the mode is left; after ``traj.duration_s`` the last point is held.
        Returns a refusal text.
        """
        est = self._est
        if not self.armed or self.landed:
            return "Trajectory denied: vehicle not flying"
        if est is None or not est.local_position_valid:
            return "Trajectory denied: no local position"
        if ff_lead_s is None:
            ff_lead_s = default_lead_s(self._params)
        elif not (math.isfinite(ff_lead_s) and ff_lead_s >= 0.0):
            return "Trajectory denied: feedforward lead must be >= 0 s"
        self._switch(FlightMode.OFFBOARD, est, start_us)  # leaving a mode clears the old one
        self.tasks.trajectory = OnboardTrajectory(traj, start_us, origin_ned_m, yaw_rad, ff_lead_s)
        return None

    @property
    def trajectory_active(self) -> bool:
        return self.tasks.trajectory is not None and self.mode is FlightMode.OFFBOARD

    # ---- tick -----------------------------------------------------------------------------

    def _wants_down(self, est: Estimate) -> bool:
        sp = self.setpoint
        if sp.mode is ControlMode.IDLE:
            return True
        if sp.mode in (ControlMode.ATTITUDE, ControlMode.RATES):
            hover = self._params.get("MPC_THR_HOVER") if "MPC_THR_HOVER" in self._params else 0.5
            return sp.thrust < LOW_THRUST_FRACTION * hover
        vz = sp.vel_ned_m_s[2]
        pz = sp.pos_ned_m[2]
        return (_finite(vz) and vz > 0.1) or (_finite(pz) and pz - est.pos_ned_m[2] > 0.2)

    def update(self, est: Estimate, now_us: int, collective_thrust_norm: float) -> Setpoint:
        """One 50 Hz tick: land detector, failsafes, auto-disarm, then the active mode."""
        dt_s = (
            0.02 if self._last_us < 0 else min(max((now_us - self._last_us) * 1e-6, 0.0), DT_MAX_S)
        )
        self._last_us = now_us
        self._est = est
        if not self.home.valid and est.global_position_valid and self.estimator_fault() is None:
            self.home.set(est.pos_ned_m, est.yaw_rad)
        was_landed = self.land_detector.landed
        landed = self.land_detector.update(
            est, dt_s, collective_thrust_norm, self.armed, self._wants_down(est)
        )
        if self.armed and was_landed != landed:
            if landed:
                self._landed_since_us = now_us
                self._outbox.append(StatusText(SEV_INFO, "Landing detected"))
            else:
                self._taken_off = True
                self._outbox.append(StatusText(SEV_INFO, "Takeoff detected"))
        self.failsafes.check(est, now_us)
        if self.armed and landed:
            p = self._params
            delay_s = p.get("COM_DISARM_LAND") if self._taken_off else p.get("COM_DISARM_PRFLT")
            if delay_s > 0.0 and now_us - self._landed_since_us >= delay_s * 1e6:
                self._disarm("landing" if self._taken_off else "auto preflight disarming")
        if not self.armed:
            self.setpoint = IDLE
            return IDLE
        sp = self.tasks.run(est, now_us, dt_s, landed)
        self.setpoint = sp
        return sp


__all__ = [
    "LANDED_IN_AIR",
    "LANDED_LANDING",
    "LANDED_ON_GROUND",
    "LANDED_TAKEOFF",
    "MAV_STATE_ACTIVE",
    "MAV_STATE_STANDBY",
    "CommandOutcome",
    "Commander",
    "ItemReached",
    "Outbound",
    "StatusText",
]
