"""AUTO.FOLLOW_TARGET for a fire: follow a ground-station target, or the fire front itself.

The mode is PX4's Follow Target (main 4, sub 8), which MAVSDK's FollowMe plugin starts
(``follow_me.start()``) and configures (``set_config`` writes the FLW_TGT_* parameters
below). Its target comes from one of two sources (docs/fire_tracking.md):

* **a ground-station target**: FOLLOW_TARGET messages (``follow_me.set_target_location``);
  the vehicle holds FLW_TGT_DST from it at the follow angle FLW_TGT_FA about the target's
  course (180 deg: behind), FLW_TGT_HT above home, as PX4's FlightTaskAutoFollowTarget;
* **the fire front it detects itself**, when no FOLLOW_TARGET came for
  :data:`GCS_TARGET_TIMEOUT_S`: from the payload's geolocated detections of the last
  FLW_FIRE_WIN seconds (the vehicle's own estimate of where fires are, never the truth)
  :func:`estimate_front` finds the front point (the recent detections nearest to the
  vehicle, false alarms removed by a neighbour count) and the outward normal (from the
  centroid of the burning area seen to the front point); the vehicle holds FLW_TGT_DST out
  along the normal on the unburned side, FLW_TGT_HT above home, moving with the front at
  its estimated normal speed, facing it with the camera pitched at -atan(h / d).
  Without recent detections it holds, and says so once.

Everything here is pure: detections, estimate, parameters and time in, a
:class:`FollowOutput` (setpoint, gimbal aim, texts) out. The commander owns the mode.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final, Protocol

import numpy as np
from numpy.typing import NDArray

from autopilot.lib.geodesy import GeoOrigin, wrap_pi
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.params.registry import ParamDef, ParamStore
from autopilot.payload.fire_detection import DetectionRecord

Vec3 = tuple[float, float, float]
PointNE = tuple[float, float]
NAN: Final = math.nan

GCS_TARGET_TIMEOUT_S: Final = 2.0
"""A FOLLOW_TARGET older than this is stale: the vehicle falls back to the fire front."""
RS_TIME_CONSTANT_S: Final = 10.0
"""FLW_TGT_RS 0..1 -> target filter time constant 0..10 s (PX4: 0 nervous, 1 sluggish)."""
ESTIMATE_PERIOD_S: Final = 0.5
"""The front is re-estimated at most this often (the camera's detector runs at 2 Hz)."""
AIM_PERIOD_S: Final = 0.2
VELOCITY_WINDOW_S: Final = 20.0
"""Front speed: least-squares slope of the front point over this long."""
MAX_FRONT_SPEED_M_S: Final = 5.0
NORMAL_TIME_CONSTANT_S: Final = 5.0
"""The front normal turns slowly (its jitter would swing the vehicle sideways)."""
COURSE_MIN_SPEED_M_S: Final = 0.5
"""A ground-station target slower than this keeps its last course (PX4's deadzone)."""
EST_CAP_POS: Final = 1
EST_CAP_VEL: Final = 2
GIMBAL_PITCHYAW: Final = 1000  # MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW
GIMBAL_YAW_IN_EARTH_FRAME: Final = 64

PARAMS: tuple[ParamDef, ...] = (
    ParamDef("FLW_TGT_HT", 30.0, 8.0, 500.0, "m",
             "Follow height above home (MAVSDK follow_height_m, min 8 as PX4)"),
    ParamDef("FLW_TGT_DST", 30.0, 1.0, 500.0, "m",
             "Follow distance: from the target, or stand-off from the fire front"),
    ParamDef("FLW_TGT_FA", 180.0, -180.0, 180.0, "deg",
             "Follow angle about the target's course, clockwise (0 ahead, 180 behind)"),
    ParamDef("FLW_TGT_RS", 0.1, 0.0, 1.0, "",
             "Responsiveness: target filter time constant = 10 s x this (0 nervous, 1 calm)"),
    ParamDef("FLW_TGT_ALT_M", 0, 0, 2, "",
             "Altitude mode: 0 constant above home, 1 terrain (as 0: flat map), "
             "2 track the target's altitude", True),
    ParamDef("FLW_TGT_MAX_VEL", 5.0, 0.0, 20.0, "m/s",
             "Max tangential speed swinging round the target when its course changes"),
    ParamDef("FLW_FIRE_WIN", 45.0, 5.0, 300.0, "s",
             "Fire-front source: detections of the last this many seconds form the fire"),
    ParamDef("FLW_FIRE_RECENT", 6.0, 1.0, 60.0, "s",
             "Fire-front source: detections this recent form the active edge (none: hold)"),
)  # fmt: skip
_DEFAULTS = {d.name: d.default for d in PARAMS}


def _param(params: ParamStore, name: str) -> float:
    """The parameter, or its default here when the registry does not hold this module."""
    return params.get(name) if name in params else _DEFAULTS[name]


@dataclass(frozen=True, slots=True)
class FollowConfig:
    """FLW_TGT_* (and the fire-front window) in SI units."""

    height_m: float = 30.0
    distance_m: float = 30.0
    angle_rad: float = math.pi
    responsiveness: float = 0.1
    altitude_mode: int = 0
    max_tangential_m_s: float = 5.0
    window_s: float = 45.0
    recent_s: float = 6.0
    cruise_m_s: float = 5.0
    """Speed limit of the approach (MPC_XY_CRUISE)."""

    @staticmethod
    def from_params(params: ParamStore) -> FollowConfig:
        cruise = params.get("MPC_XY_CRUISE") if "MPC_XY_CRUISE" in params else 5.0
        return FollowConfig(
            height_m=_param(params, "FLW_TGT_HT"),
            distance_m=_param(params, "FLW_TGT_DST"),
            angle_rad=math.radians(_param(params, "FLW_TGT_FA")),
            responsiveness=_param(params, "FLW_TGT_RS"),
            altitude_mode=round(_param(params, "FLW_TGT_ALT_M")),
            max_tangential_m_s=_param(params, "FLW_TGT_MAX_VEL"),
            window_s=_param(params, "FLW_FIRE_WIN"),
            recent_s=_param(params, "FLW_FIRE_RECENT"),
            cruise_m_s=cruise,
        )

    @property
    def filter_tau_s(self) -> float:
        return RS_TIME_CONSTANT_S * self.responsiveness


# ---- the payload as the commander sees it ---------------------------------------------------


class DetectionSource(Protocol):
    """The payload's tracker: every geolocated detection so far, in time order."""

    @property
    def records(self) -> Sequence[DetectionRecord]: ...


class GimbalPort(Protocol):
    """The payload's gimbal control (autopilot/payload/gimbal_control.GimbalController)."""

    def command(
        self, command_id: int, params7: Sequence[float], vehicle_yaw_rad: float
    ) -> bool: ...


# ---- ground-station target ------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GcsTarget:
    """One FOLLOW_TARGET, in NED about home; ``received_us`` on the commander's peer clock."""

    received_us: int
    pos_ned_m: Vec3
    """Down is NaN when the message carries no usable altitude."""
    vel_ned_m_s: Vec3 | None


def target_from_follow_target(msg: Any, origin: GeoOrigin, received_us: int) -> GcsTarget | None:
    """Decode FOLLOW_TARGET (lat/lon 1e-7 deg, alt AMSL m, vel NED m/s, est_capabilities);
    None when it has no valid position (peer input never raises)."""
    try:
        caps = int(getattr(msg, "est_capabilities", 0))
        lat = float(msg.lat) * 1e-7
        lon = float(msg.lon) * 1e-7
        alt = float(getattr(msg, "alt", NAN))
        vel = [float(v) for v in getattr(msg, "vel", (NAN, NAN, NAN))][:3]
    except (TypeError, ValueError, AttributeError):
        return None
    if not (caps & EST_CAP_POS and -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        return None
    if (lat == 0.0 and lon == 0.0) or len(vel) < 3:
        return None
    n, e, d = origin.to_ned(lat, lon, alt if math.isfinite(alt) else origin.alt_m)
    if not math.isfinite(alt):
        d = NAN
    v: Vec3 | None = None
    if caps & EST_CAP_VEL and all(math.isfinite(x) for x in vel):
        v = (vel[0], vel[1], vel[2])
    return GcsTarget(received_us, (n, e, d), v)


# ---- the fire front -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class FrontParams:
    """How :func:`estimate_front` reads the detections."""

    window_s: float = 45.0
    recent_s: float = 6.0
    cluster_radius_m: float = 10.0
    min_neighbours: int = 4
    """A detection with fewer window detections within ``cluster_radius_m`` is a false
    alarm (fire cells come in patches, false alarms one at a time)."""
    k_nearest: int = 5
    area_radius_m: float = 60.0
    """The burning area behind the front point: kept detections within this of it."""


@dataclass(frozen=True, slots=True)
class FrontEstimate:
    """The fire front near the vehicle, in NED metres about home."""

    time_s: float
    """Mean time of the detections that make the front point."""
    point_ne_m: PointNE
    normal_ne: PointNE
    """Unit vector from the burning area toward unburned ground."""
    centroid_ne_m: PointNE
    n_recent: int
    n_window: int


def detection_arrays(
    records: Sequence[DetectionRecord], start: int = 0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(time_s, reported_n_m, reported_e_m) of ``records[start:]`` (what the vehicle
    believes; the truth columns are never read)."""
    rows = records[start:]
    t = np.fromiter((r.time_s for r in rows), float, len(rows))
    n = np.fromiter((r.reported_n_m for r in rows), float, len(rows))
    e = np.fromiter((r.reported_e_m for r in rows), float, len(rows))
    return t, n, e


def estimate_front(
    time_s: NDArray[np.float64],
    north_m: NDArray[np.float64],
    east_m: NDArray[np.float64],
    vehicle_ne_m: PointNE,
    now_s: float,
    params: FrontParams | None = None,
) -> FrontEstimate | None:
    """The front point and outward normal from detections (None: no recent fire seen).

    1. window: detections in [now - window_s, now]; each needs ``min_neighbours`` others
       within ``cluster_radius_m`` in the window, else it is dropped as a false alarm;
    2. front point: the mean of the ``k_nearest`` recent (age <= recent_s) detections to
       the vehicle: seen from unburned ground, the nearest burning cells are the edge;
    3. normal: from the centroid of the kept detections within ``area_radius_m`` of the
       front point (the burning area behind it) to the front point; when the two coincide,
       toward the vehicle.
    """
    p = params if params is not None else FrontParams()
    win = (time_s >= now_s - p.window_s) & (time_s <= now_s)
    if np.count_nonzero(win) < p.min_neighbours + 1:
        return None
    t = time_s[win]
    pts = np.column_stack((north_m[win], east_m[win]))
    # the min_neighbours-th neighbour (the point itself is the 0th) lies within the radius
    from scipy.spatial import cKDTree  # here: importing scipy.spatial costs ~0.3 s

    dist, _ = cKDTree(pts).query(
        pts, k=[p.min_neighbours + 1], distance_upper_bound=p.cluster_radius_m
    )
    keep = np.isfinite(dist[:, 0])
    recent = keep & (t >= now_s - p.recent_s)
    if not recent.any():
        return None
    rp = pts[recent]
    rt = t[recent]
    vn, ve = vehicle_ne_m
    d2 = (rp[:, 0] - vn) ** 2 + (rp[:, 1] - ve) ** 2
    k = min(p.k_nearest, len(d2))
    near = np.argpartition(d2, k - 1)[:k] if k < len(d2) else np.arange(len(d2))
    point = rp[near].mean(axis=0)
    kept = pts[keep]
    area = kept[np.hypot(kept[:, 0] - point[0], kept[:, 1] - point[1]) <= p.area_radius_m]
    centroid = area.mean(axis=0)
    dn, de = float(point[0] - centroid[0]), float(point[1] - centroid[1])
    if math.hypot(dn, de) < 1.0:
        dn, de = vn - float(point[0]), ve - float(point[1])
    norm = math.hypot(dn, de)
    if norm < 1e-6:
        return None
    return FrontEstimate(
        float(rt[near].mean()),
        (float(point[0]), float(point[1])),
        (dn / norm, de / norm),
        (float(centroid[0]), float(centroid[1])),
        int(np.count_nonzero(recent)),
        int(np.count_nonzero(keep)),
    )


def front_speed_m_s(history: Sequence[tuple[float, PointNE]], normal_ne: PointNE) -> float:
    """Speed of the front along its normal: least-squares slope of the front point's
    projection on the normal over ``history`` (t, point). Motion along the front is left
    out: it is the vehicle's own choice of front point, not the fire's spread."""
    if len(history) < 3:
        return 0.0
    t0 = history[0][0]
    ts = [h[0] - t0 for h in history]
    ss = [h[1][0] * normal_ne[0] + h[1][1] * normal_ne[1] for h in history]
    tm = sum(ts) / len(ts)
    sm = sum(ss) / len(ss)
    var = sum((x - tm) ** 2 for x in ts)
    if var < 1.0:
        return 0.0
    slope = sum((x - tm) * (y - sm) for x, y in zip(ts, ss, strict=True)) / var
    return max(0.0, min(slope, MAX_FRONT_SPEED_M_S))


def gimbal_aim(
    vehicle_ned_m: Vec3, point_ne_m: PointNE, ground_down_m: float
) -> tuple[float, float]:
    """(pitch, yaw) in rad, earth frame, that put ``point_ne_m`` (on the ground at
    ``ground_down_m``) on the optical axis: pitch = -atan(h / d), yaw = bearing."""
    dn = point_ne_m[0] - vehicle_ned_m[0]
    de = point_ne_m[1] - vehicle_ned_m[1]
    h = max(ground_down_m - vehicle_ned_m[2], 0.0)
    return -math.atan2(h, math.hypot(dn, de)), math.atan2(de, dn)


def gimbal_command_params(pitch_rad: float, yaw_rad: float) -> tuple[float, ...]:
    """MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW params 1-7: pitch, yaw in earth frame (deg)."""
    return (math.degrees(pitch_rad), math.degrees(yaw_rad), NAN, NAN,
            float(GIMBAL_YAW_IN_EARTH_FRAME), NAN, NAN)  # fmt: skip


# ---- the task -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class FollowOutput:
    setpoint: Setpoint
    aim: tuple[float, float] | None
    """Gimbal (pitch, yaw) rad in the earth frame to command now, or None (unchanged)."""
    texts: tuple[str, ...]
    """Status texts to announce (each state change once)."""


class _Source:
    """Where the follow target comes from (the strings ``source`` reports)."""

    NONE: Final = "none"
    GCS: Final = "gcs"
    FIRE: Final = "fire"


class FollowTargetTask:
    """The Follow Target mode's setpoint generator; ``step`` once per outer tick."""

    __slots__ = (
        "_aim_due_s", "_angle", "_cfg", "_course", "_est_due_s", "_front", "_front_p",
        "_hist", "_hold", "_hold_said", "_normal", "_origin", "_source", "_speed",
        "_start", "_target", "_yaw",
    )  # fmt: skip

    def __init__(self, cfg: FollowConfig, est: Estimate, origin: GeoOrigin) -> None:
        self._cfg = cfg
        self._origin = origin
        self._front_p = FrontParams(window_s=cfg.window_s, recent_s=cfg.recent_s)
        x, y, z = est.pos_ned_m
        self._hold: Vec3 = (x, y, z)
        self._yaw = est.yaw_rad
        self._source = _Source.NONE
        self._target: PointNE | None = None  # filtered horizontal follow position
        self._front: FrontEstimate | None = None
        self._normal: PointNE = (1.0, 0.0)
        self._speed = 0.0
        self._hist: deque[tuple[float, PointNE]] = deque()
        self._course = NAN
        self._angle = NAN
        self._start = 0  # first record inside the window
        self._hold_said = False
        self._est_due_s = -math.inf
        self._aim_due_s = -math.inf

    @property
    def source(self) -> str:
        """ "gcs", "fire" or "none" (holding)."""
        return self._source

    @property
    def front(self) -> FrontEstimate | None:
        return self._front

    @property
    def front_speed_m_s(self) -> float:
        return self._speed

    def step(
        self,
        est: Estimate,
        now_us: int,
        dt_s: float,
        home_ned_m: Vec3,
        gcs: GcsTarget | None,
        peer_now_us: int,
        records: Sequence[DetectionRecord],
    ) -> FollowOutput:
        now_s = now_us * 1e-6
        texts: list[str] = []
        fresh = gcs is not None and (peer_now_us - gcs.received_us) <= GCS_TARGET_TIMEOUT_S * 1e6
        if fresh and gcs is not None:
            if self._source != _Source.GCS:
                texts.append("Follow target: following the ground station's target")
                self._switch_source(_Source.GCS)
            return self._step_gcs(est, dt_s, home_ned_m, gcs, peer_now_us, now_s, texts)
        if self._source == _Source.GCS:
            texts.append("Follow target: ground station target lost")
            self._switch_source(_Source.NONE, est)
        if now_s >= self._est_due_s:
            self._update_front(records, est, now_s)
        if self._front is None:
            if self._source == _Source.FIRE:
                self._switch_source(_Source.NONE, est)
                texts.append("Follow target: fire front lost, holding")
                self._hold_said = True
            elif not self._hold_said:
                texts.append("Follow target: no fire front detected, holding")
                self._hold_said = True
            aim = self._aim_last(est, home_ned_m, now_s)
            return FollowOutput(self._hold_sp(), aim, tuple(texts))
        if self._source != _Source.FIRE:
            d = math.dist(est.pos_ned_m[:2], self._front.point_ne_m)
            texts.append(f"Follow target: fire front {d:.0f} m away, following")
            self._switch_source(_Source.FIRE)
            self._hold_said = False
        return self._step_fire(est, dt_s, home_ned_m, now_s, texts)

    # -- state changes ---------------------------------------------------------------------
    def _switch_source(self, source: str, est: Estimate | None = None) -> None:
        self._source = source
        self._target = None
        self._course = NAN
        self._angle = NAN
        if est is not None:  # hold where the vehicle stops
            vn, ve, _ = est.vel_ned_m_s
            x, y, z = est.pos_ned_m
            k = 0.5  # ~ v / (2 a) with 1 m/s^2 braking for slow follow speeds
            self._hold = (x + vn * k, y + ve * k, z)
            self._yaw = est.yaw_rad

    def _hold_sp(self) -> Setpoint:
        return Setpoint(
            ControlMode.POSITION, pos_ned_m=self._hold, vel_ned_m_s=(0.0, 0.0, 0.0),
            yaw_rad=self._yaw,
        )  # fmt: skip

    # -- fire front ------------------------------------------------------------------------
    def _update_front(
        self, records: Sequence[DetectionRecord], est: Estimate, now_s: float
    ) -> None:
        self._est_due_s = now_s + ESTIMATE_PERIOD_S
        start = min(self._start, len(records))
        horizon = now_s - self._cfg.window_s
        while start < len(records) and records[start].time_s < horizon:
            start += 1
        self._start = start
        t, n, e = detection_arrays(records, start)
        x, y, _ = est.pos_ned_m
        front = estimate_front(t, n, e, (x, y), now_s, self._front_p)
        self._front = front
        if front is None:
            self._hist.clear()
            self._speed = 0.0
            return
        a = min(1.0, ESTIMATE_PERIOD_S / NORMAL_TIME_CONSTANT_S) if self._hist else 1.0
        nn = self._normal[0] + a * (front.normal_ne[0] - self._normal[0])
        ne = self._normal[1] + a * (front.normal_ne[1] - self._normal[1])
        norm = math.hypot(nn, ne)
        self._normal = (nn / norm, ne / norm) if norm > 1e-6 else front.normal_ne
        hist = self._hist
        hist.append((front.time_s, front.point_ne_m))
        while hist and hist[0][0] < front.time_s - VELOCITY_WINDOW_S:
            hist.popleft()
        self._speed = front_speed_m_s(hist, self._normal)

    def _step_fire(
        self, est: Estimate, dt_s: float, home: Vec3, now_s: float, texts: list[str]
    ) -> FollowOutput:
        front = self._front
        assert front is not None
        cfg = self._cfg
        nrm = self._normal
        v = self._speed
        lead = max(0.0, now_s - front.time_s)  # the front moved on since it was seen
        pn = front.point_ne_m[0] + nrm[0] * v * lead
        pe = front.point_ne_m[1] + nrm[1] * v * lead
        goal = (pn + nrm[0] * cfg.distance_m, pe + nrm[1] * cfg.distance_m)
        vel = (nrm[0] * v, nrm[1] * v)
        tgt = self._filter(goal, vel, dt_s)
        z = home[2] - cfg.height_m
        here = est.pos_ned_m
        yaw = math.atan2(pe - here[1], pn - here[0])
        self._yaw = yaw
        sp = Setpoint(
            ControlMode.POSITION,
            pos_ned_m=(tgt[0], tgt[1], z),
            vel_ned_m_s=(vel[0], vel[1], 0.0),
            yaw_rad=yaw,
            max_speed_m_s=max(cfg.cruise_m_s, 2.0 * v),
        )
        return FollowOutput(sp, self._aim_if_due(now_s, here, (pn, pe), home[2]), tuple(texts))

    def _aim_if_due(
        self, now_s: float, here: Vec3, point_ne_m: tuple[float, float], ground_down_m: float
    ) -> tuple[float, float] | None:
        """The gimbal aim at ``point_ne_m``, every AIM_PERIOD_S (None in between)."""
        if now_s < self._aim_due_s:
            return None
        self._aim_due_s = now_s + AIM_PERIOD_S
        return gimbal_aim(here, point_ne_m, ground_down_m)

    def _aim_last(self, est: Estimate, home: Vec3, now_s: float) -> tuple[float, float] | None:
        """Holding: keep the camera on where the front was last seen."""
        if not self._hist:
            return None
        return self._aim_if_due(now_s, est.pos_ned_m, self._hist[-1][1], home[2])

    def _filter(self, goal: PointNE, vel: PointNE, dt_s: float) -> PointNE:
        """First-order lag (FLW_TGT_RS) on the follow position, moved with the target's
        velocity so that steady motion is not lagged."""
        tau = self._cfg.filter_tau_s
        if self._target is None or tau <= dt_s:
            self._target = goal
            return goal
        tn = self._target[0] + vel[0] * dt_s
        te = self._target[1] + vel[1] * dt_s
        a = dt_s / tau
        self._target = (tn + a * (goal[0] - tn), te + a * (goal[1] - te))
        return self._target

    # -- ground-station target -------------------------------------------------------------
    def _step_gcs(
        self,
        est: Estimate,
        dt_s: float,
        home: Vec3,
        gcs: GcsTarget,
        peer_now_us: int,
        now_s: float,
        texts: list[str],
    ) -> FollowOutput:
        cfg = self._cfg
        here = est.pos_ned_m
        age = max(0.0, (peer_now_us - gcs.received_us) * 1e-6)
        tn, te, td = gcs.pos_ned_m
        vel: PointNE = (0.0, 0.0)
        if gcs.vel_ned_m_s is not None:
            vel = (gcs.vel_ned_m_s[0], gcs.vel_ned_m_s[1])
            tn += vel[0] * age
            te += vel[1] * age
        speed = math.hypot(vel[0], vel[1])
        if speed >= COURSE_MIN_SPEED_M_S:
            self._course = math.atan2(vel[1], vel[0])
        elif not math.isfinite(self._course):  # standing target: keep the vehicle's side
            self._course = math.atan2(te - here[1], tn - here[0])
        goal_angle = wrap_pi(self._course + cfg.angle_rad)
        if not math.isfinite(self._angle):
            self._angle = goal_angle
        else:  # swing round the target at no more than FLW_TGT_MAX_VEL
            rate = max(cfg.max_tangential_m_s, 0.1) / max(cfg.distance_m, 1.0)
            err = wrap_pi(goal_angle - self._angle)
            self._angle = wrap_pi(self._angle + max(-rate * dt_s, min(rate * dt_s, err)))
        c, s = math.cos(self._angle), math.sin(self._angle)
        goal = (tn + cfg.distance_m * c, te + cfg.distance_m * s)
        tgt = self._filter(goal, vel, dt_s)
        if cfg.altitude_mode == 2 and math.isfinite(td):
            z = td - cfg.height_m
        else:
            z = home[2] - cfg.height_m
        yaw = math.atan2(te - here[1], tn - here[0])
        if math.hypot(te - here[1], tn - here[0]) < 1.0:
            yaw = self._yaw
        self._yaw = yaw
        sp = Setpoint(
            ControlMode.POSITION,
            pos_ned_m=(tgt[0], tgt[1], z),
            vel_ned_m_s=(vel[0], vel[1], 0.0),
            yaw_rad=yaw,
            max_speed_m_s=max(cfg.cruise_m_s, 1.5 * speed),
        )
        ground = td if math.isfinite(td) else home[2]
        return FollowOutput(sp, self._aim_if_due(now_s, here, (tn, te), ground), tuple(texts))
