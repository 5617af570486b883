"""A kinematic stand-in for the vehicle, so commander tests fly without physics.

The double follows a Setpoint the way a well-tuned cascade would, to first order: the
velocity command is the feedforward plus KP times the position error, and the velocity
approaches it with time constant TAU. The ground is z = 0 (NED, home at the origin). The
thrust it reports is what a real cascade would show the land detector: hover in the air,
low when pressed onto the ground or idling. Other test modules import it from here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from autopilot.commander.commander import Commander
from autopilot.lib.geodesy import PX4_SITL_HOME, GeoOrigin, wrap_pi
from autopilot.mavlink.events import CommandRequest
from autopilot.msg.commander_events import ItemReached, Outbound, StatusText
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.params.registry import ParamStore, default_store

KP = 1.0  # 1/s: position error to velocity
TAU_S = 0.15  # velocity response time constant
HOVER = 0.5  # thrust reported while flying
DT_US = 20_000  # 50 Hz
G = 9.80665
NAN = math.nan


def _nz(v: float) -> float:
    return 0.0 if math.isnan(v) else v


def estimate_at(
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    *,
    vel: tuple[float, float, float] = (0.0, 0.0, 0.0),
    yaw_rad: float = 0.0,
    time_us: int = 0,
    **flags: bool,
) -> Estimate:
    """An Estimate of a level vehicle; ``flags`` override the health/validity booleans."""
    q = (math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad))
    return Estimate(
        time_us=time_us,
        pos_ned_m=pos,
        vel_ned_m_s=vel,
        quat_wxyz=q,
        roll_rad=0.0,
        pitch_rad=0.0,
        yaw_rad=yaw_rad,
        rates_body_rad_s=(0.0, 0.0, 0.0),
        accel_body_m_s2=(0.0, 0.0, -G),
        **flags,
    )


class KinematicVehicle:
    """First-order setpoint follower with a ground at z = 0."""

    def __init__(self, pos: tuple[float, float, float] = (0.0, 0.0, 0.0), yaw: float = 0.0):
        self.pos = list(pos)
        self.vel = [0.0, 0.0, 0.0]
        self.yaw = yaw
        self.on_ground = pos[2] >= 0.0
        self.pressed = True  # on the ground and not asked to climb

    def step(self, sp: Setpoint, dt_s: float) -> None:
        cmd = [0.0, 0.0, 0.0]
        if sp.mode is ControlMode.IDLE:
            if not self.on_ground:
                cmd = [self.vel[0], self.vel[1], self.vel[2] + G * TAU_S]  # falling
        elif sp.mode in (ControlMode.POSITION, ControlMode.VELOCITY):
            for i in range(3):
                ff = _nz(sp.vel_ned_m_s[i]) + _nz(sp.acc_ned_m_s2[i]) * TAU_S
                p = sp.pos_ned_m[i]
                cmd[i] = ff + (KP * (p - self.pos[i]) if sp.mode is ControlMode.POSITION and
                               not math.isnan(p) else 0.0)  # fmt: skip
        else:  # attitude / rates: vertical only, thrust against gravity
            cmd = [self.vel[0], self.vel[1], self.vel[2] + G * (1.0 - sp.thrust / HOVER) * TAU_S]
        for i in range(3):
            self.vel[i] += (cmd[i] - self.vel[i]) * min(1.0, dt_s / TAU_S)
            self.pos[i] += self.vel[i] * dt_s
        if self.pos[2] >= 0.0:
            self.pos[2] = 0.0
            if self.vel[2] >= 0.0:  # pressed onto the ground: friction stops it
                self.vel = [0.0, 0.0, 0.0]
            self.on_ground = True
        else:
            self.on_ground = False
        self.pressed = self.on_ground and self.vel[2] >= 0.0
        if not math.isnan(sp.yaw_rad):
            self.yaw = wrap_pi(self.yaw + wrap_pi(sp.yaw_rad - self.yaw) * min(1.0, dt_s / 0.3))
        elif not math.isnan(sp.yaw_rate_rad_s):
            self.yaw = wrap_pi(self.yaw + sp.yaw_rate_rad_s * dt_s)

    def thrust(self, sp: Setpoint) -> float:
        if sp.mode is ControlMode.IDLE:
            return 0.0
        if sp.mode in (ControlMode.ATTITUDE, ControlMode.RATES):
            return sp.thrust
        return 0.1 if self.pressed else HOVER

    def estimate(self, time_us: int, **flags: bool) -> Estimate:
        return estimate_at(
            (self.pos[0], self.pos[1], self.pos[2]),
            vel=(self.vel[0], self.vel[1], self.vel[2]),
            yaw_rad=self.yaw,
            time_us=time_us,
            **flags,
        )


def command(cmd: int, *params: float, is_int: bool = False, frame: int = 0) -> CommandRequest:
    """A CommandRequest with params padded by NaN ("use default") to seven."""
    p = tuple(float(x) for x in params) + (NAN,) * (7 - len(params))
    return CommandRequest(cmd, p, is_int, frame, 255, 190, 0)  # type: ignore[arg-type]


@dataclass
class Sim:
    """Commander + kinematic vehicle on a 50 Hz clock; records what the commander says."""

    params: ParamStore = field(default_factory=default_store)
    origin: GeoOrigin = PX4_SITL_HOME
    flags: dict[str, bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.cmdr = Commander(self.params, self.origin)
        self.vehicle = KinematicVehicle()
        self.now_us = 0
        self.sp = Setpoint(ControlMode.IDLE)
        self.texts: list[str] = []
        self.reached: list[int] = []
        self.track: list[tuple[int, tuple[float, float, float], Setpoint]] = []
        self.tick()

    @property
    def est(self) -> Estimate:
        return self.vehicle.estimate(self.now_us, **self.flags)

    def tick(self) -> None:
        est = self.est
        self.sp = self.cmdr.update(est, self.now_us, self.vehicle.thrust(self.sp))
        self._collect(self.cmdr.drain_outbox())
        self.vehicle.step(self.sp, DT_US * 1e-6)
        self.now_us += DT_US
        self.track.append((self.now_us, tuple(self.vehicle.pos), self.sp))  # type: ignore[arg-type]

    def _collect(self, out: list[Outbound]) -> None:
        for o in out:
            if isinstance(o, StatusText):
                self.texts.append(o.text)
            elif isinstance(o, ItemReached):
                self.reached.append(o.seq)

    def run(self, seconds: float, until: Callable[[Sim], bool] | None = None) -> float:
        """Advance up to ``seconds``; stop early when ``until`` holds. Returns elapsed s."""
        start = self.now_us
        end = self.now_us + round(seconds * 1e6)
        while self.now_us < end:
            self.tick()
            if until is not None and until(self):
                break
        return (self.now_us - start) * 1e-6

    def do(self, req: CommandRequest) -> int:
        out = self.cmdr.handle_command(req, self.est, self.now_us)
        if out.text:
            self.texts.append(out.text)
        return out.result

    def send(self, msg: object) -> None:
        self.cmdr.on_vehicle_message(msg, self.est, self.now_us)

    @property
    def alt_m(self) -> float:
        return -self.vehicle.pos[2]


# ---- the double itself ---------------------------------------------------------------------


def test_double_follows_a_position_setpoint() -> None:
    v = KinematicVehicle()
    sp = Setpoint(ControlMode.POSITION, pos_ned_m=(10.0, -5.0, -3.0))
    for _ in range(500):  # 10 s; error decays like exp(-KP t) = exp(-10) ~ 5e-5
        v.step(sp, 0.02)
    assert math.dist(v.pos, (10.0, -5.0, -3.0)) < 0.01
    assert not v.on_ground


def test_double_rests_on_the_ground_when_idle_and_falls_when_idle_in_the_air() -> None:
    v = KinematicVehicle()
    for _ in range(50):
        v.step(Setpoint(ControlMode.IDLE), 0.02)
    assert v.pos == [0.0, 0.0, 0.0]
    assert v.thrust(Setpoint(ControlMode.IDLE)) == 0.0
    air = KinematicVehicle((0.0, 0.0, -20.0))
    for _ in range(50):  # 1 s of free fall, explicit Euler: g dt^2 (1 + ... + 50)
        air.step(Setpoint(ControlMode.IDLE), 0.02)
    # = 9.80665 * 0.0004 * 1275 = 5.001 m (exact free fall: g / 2 = 4.903 m)
    assert abs(-air.pos[2] - (20.0 - 5.001)) < 0.01
