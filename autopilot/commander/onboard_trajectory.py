"""Onboard trajectories: a time-parameterised reference flown in Offboard mode, no link.

Used by benchmarks and analytic references (navigation.trajectory): the reference is
sampled on the sim clock every outer tick and flown with velocity and acceleration
feedforward, as an offboard trajectory setpoint stream would be.
"""

from __future__ import annotations

from typing import Protocol

from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.params.registry import ParamStore

Vec3 = tuple[float, float, float]

# the parameters the default feedforward lead is derived from (position_control)
LEAD_PARAMS = ("MC_ROLL_P", "MC_PITCH_P", "MPC_XY_VEL_D_ACC", "MPC_VELD_LP")


class TrajectoryReference(Protocol):
    """A time-parameterised reference (navigation.trajectory): NED metres about its origin."""

    @property
    def duration_s(self) -> float: ...

    def sample(self, t_s: float) -> tuple[Vec3, Vec3, Vec3]: ...


def default_lead_s(params: ParamStore) -> float:
    """The feedforward lead from the attitude loop's lag and the velocity loop's D term
    (position_control.feedforward_lead_s); 0 s when those parameters are not registered."""
    from autopilot.control.position_control import attitude_lag_s, feedforward_lead_s

    if not all(n in params for n in LEAD_PARAMS):
        return 0.0
    lag_s = attitude_lag_s(params.get("MC_ROLL_P"), params.get("MC_PITCH_P"))
    return feedforward_lead_s(lag_s, params.get("MPC_XY_VEL_D_ACC"), params.get("MPC_VELD_LP"))


class OnboardTrajectory:
    """A trajectory being flown: sim time -> position setpoint with v and a feedforward.

    The acceleration is taken ``lead_s`` ahead of the position and velocity: a thrust
    vector commanded now is realised one attitude lag later (position_control.
    attitude_lag_s), so the feedforward asks now for what the reference needs then (a
    jerk feedforward, a(t + τ) ≈ a(t) + τ j(t), without differentiating). The position
    and velocity are the reference's at t: the lead moves no setpoint, the tracking error
    stays truth - p(t)."""

    __slots__ = ("_end", "_lead_s", "_origin", "_start_us", "_traj", "_yaw")

    def __init__(
        self,
        traj: TrajectoryReference,
        start_us: int,
        origin: Vec3,
        yaw_rad: float,
        lead_s: float = 0.0,
    ) -> None:
        self._traj = traj
        self._start_us = start_us
        self._origin = origin
        self._yaw = yaw_rad
        self._lead_s = lead_s
        self._end = traj.duration_s

    def setpoint(self, now_us: int) -> Setpoint:
        t = (now_us - self._start_us) * 1e-6
        end = self._end
        tc = min(max(t, 0.0), end)
        p, v, a = self._traj.sample(tc)
        if t > end:
            v = a = (0.0, 0.0, 0.0)
        elif self._lead_s > 0.0:
            # not past the end: the reference stops there (its last point is held)
            a = self._traj.sample(min(tc + self._lead_s, end))[2]
        o = self._origin
        return Setpoint(
            ControlMode.POSITION,
            pos_ned_m=(o[0] + p[0], o[1] + p[1], o[2] + p[2]),
            vel_ned_m_s=v,
            acc_ned_m_s2=a,
            yaw_rad=self._yaw,
        )
