"""In-flight geofence: breaches of the fence zones and the home limits, predicted and actual.

PX4 semantics (src/modules/navigator/geofence*, GeofenceBreachAvoidance): exclusion zones
must not be entered, the vehicle must stay inside at least one inclusion zone when any
exist, within GF_MAX_HOR_DIST of home and below GF_MAX_VER_DIST above home. GF_ACTION says
what a breach does, with PX4's values (0 none, 1 warn, 2 hold, 3 return, 4 terminate,
5 land).

Prediction (GF_PREDICT = 1): the vehicle is assumed to keep its velocity for a reaction
time and then brake at MPC_ACC_HOR, so it covers ``v * GF_PRED_T_S + v^2 / (2 MPC_ACC_HOR)``
along its velocity before it stops (vertically the same with the vertical trajectory
acceleration). PX4 uses the same model (a jerk-limited braking curve plus one 0.2 s check
interval); GF_PRED_T_S stands in for the interval, the mode switch and the jerk ramp. A
breach is *predicted* when that braking segment enters an exclusion zone, leaves every
inclusion zone or crosses a home limit, and *actual* when the position itself does.

Each zone and limit has a level — 0 clear, 1 predicted, 2 inside — that only reports when
it rises (one event per approach or entry) and falls only once the vehicle and its
prediction are GF_HYST_M clear of the zone, so a vehicle hovering on the edge does not
repeat the message. Every breach goes to :attr:`GeofenceMonitor.breach_log`.

Hot path: :meth:`GeofenceMonitor.update` runs at the outer-loop rate. Circles are analytic,
polygons are skipped by bounding box unless the braking segment is near them, and shapely's
prepared geometries answer only the near cases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from autopilot.commander.failsafe import Action
from autopilot.lib.polygon import point_in_polygon
from autopilot.navigation.flight_tasks import VERTICAL_ACC_M_S2
from autopilot.navigation.zones import Zone
from autopilot.params.registry import ParamDef, ParamStore

Vec3 = tuple[float, float, float]

# GF_ACTION values (PX4's geofence_params.c / GeofenceResult.msg)
GF_ACTION_NONE: Final = 0
GF_ACTION_WARN: Final = 1
GF_ACTION_HOLD: Final = 2
GF_ACTION_RTL: Final = 3
GF_ACTION_TERMINATE: Final = 4
GF_ACTION_LAND: Final = 5

GF_ACTIONS: dict[int, Action] = {
    GF_ACTION_NONE: "none",
    GF_ACTION_WARN: "warn",
    GF_ACTION_HOLD: "hold",
    GF_ACTION_RTL: "return",
    GF_ACTION_TERMINATE: "disarm",
    GF_ACTION_LAND: "land",
}
"""GF_ACTION to the commander's failsafe actions (Terminate stops the motors: 'disarm')."""

ACTION_VERBS: dict[Action, str] = {
    "none": "",
    "warn": "",
    "hold": "holding",
    "return": "returning",
    "land": "landing",
    "disarm": "terminating",
}

SEV_CRITICAL: Final = 2
"""MAV_SEVERITY of geofence messages (PX4 sends them as critical)."""

PARAMS: tuple[ParamDef, ...] = (
    ParamDef("GF_ACTION", 2, 0, 5, "",
             "Geofence breach action: 0 none, 1 warn, 2 Hold, 3 Return, 4 Terminate, 5 Land",
             True),
    ParamDef("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m",
             "Maximum horizontal distance from home (0: no limit)"),
    ParamDef("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m",
             "Maximum height above home (0: no limit)"),
    ParamDef("GF_PREDICT", 1, 0, 1, "",
             "Predict breaches from position and velocity (PX4's default is 0: experimental)",
             True),
    ParamDef("GF_PRED_T_S", 1.0, 0.0, 10.0, "s",
             "Prediction reaction time: speed is held this long before braking at MPC_ACC_HOR"),
    ParamDef("GF_HOLD_MARGIN", 5.0, 0.0, 100.0, "m",
             "A geofence hold point stays this far outside the fence"),
    ParamDef("GF_HYST_M", 2.0, 0.0, 50.0, "m",
             "A breach re-arms once the vehicle and its prediction are this far clear"),
)  # fmt: skip

REASON_EXCLUSION: Final = "exclusion"
REASON_INCLUSION: Final = "inclusion"
REASON_MAX_DISTANCE: Final = "max_distance"
REASON_MAX_ALTITUDE: Final = "max_altitude"

KIND_PREDICTED: Final = "predicted"
KIND_ACTUAL: Final = "actual"

MAX_LOG: Final = 4096
"""Breach log entries kept (each entry is an approach or an entry, so this is plenty)."""

_MIN_SPEED_M_S: Final = 0.1
"""Below this horizontal speed the braking direction is undefined: hold where it is."""


@dataclass(frozen=True, slots=True)
class GeofenceBreach:
    """One breach: which zone or limit, predicted or actual, and what to do about it."""

    time_us: int
    zone: str
    """The zone's name, or 'max distance 500 m' / 'max altitude 120 m'."""
    reason: str
    """'exclusion', 'inclusion', 'max_distance' or 'max_altitude'."""
    kind: str
    """'predicted' (the braking segment breaches) or 'actual' (the position does)."""
    gf_action: int
    action: Action
    pos_ned_m: Vec3
    predicted_ned_m: Vec3
    """Where the vehicle would stop (the end of the braking segment)."""
    hold_ned_m: Vec3
    """A safe point to hold at (see :meth:`GeofenceMonitor.safe_hold_point`)."""
    cause: str
    """STATUSTEXT without the action, e.g. "Geofence: approaching 'hospital helipad'"."""

    @property
    def text(self) -> str:
        """The full STATUSTEXT, e.g. "Geofence: approaching 'hospital helipad', holding"."""
        verb = ACTION_VERBS[self.action]
        return f"{self.cause}, {verb}" if verb else self.cause

    @property
    def severity(self) -> int:
        return SEV_CRITICAL


class _Shape:
    """One zone prepared for fast tests: circles analytic; polygons as vertex tuples with
    bounding boxes (a shapely call costs ~6 µs, a short pure-Python ring walk less), for
    the zone itself and for its hysteresis band (grown for exclusions, shrunk for
    inclusions, mitred so it keeps the zone's vertex count)."""

    __slots__ = (
        "ce", "cn", "convex", "emax", "emin", "geom", "hemax", "hemin", "hgeom", "hnmax",
        "hnmin", "hring", "inclusion", "is_circle", "name", "nmax", "nmin", "r", "r2", "ring",
    )  # fmt: skip

    def __init__(self, zone: Zone, hyst_m: float) -> None:
        self.name = zone.name
        self.inclusion = zone.inclusion
        self.is_circle = zone.circle_center_ne_m is not None
        self.cn, self.ce = zone.circle_center_ne_m or (0.0, 0.0)
        self.r = zone.circle_radius_m
        self.r2 = self.r * self.r
        geom: BaseGeometry = zone.geometry
        self.geom = geom
        self.nmin, self.emin, self.nmax, self.emax = (float(v) for v in geom.bounds)
        self.convex = self.is_circle or geom.convex_hull.area <= geom.area * (1.0 + 1e-9)
        if self.is_circle or hyst_m <= 0.0:
            self.hgeom = geom
        else:
            grow = -hyst_m if self.inclusion else hyst_m
            self.hgeom = geom.buffer(grow, join_style="mitre")
        self.ring = _ring(geom)
        self.hring = _ring(self.hgeom)
        if self.hgeom.is_empty:
            self.hnmin = self.hemin = math.inf
            self.hnmax = self.hemax = -math.inf
        else:
            self.hnmin, self.hemin, self.hnmax, self.hemax = (float(v) for v in self.hgeom.bounds)

    def contains(self, n: float, e: float, hyst: bool, hyst_m: float) -> bool:
        """Is the point inside the zone (or its hysteresis band when ``hyst``)?"""
        if self.is_circle:
            dn = n - self.cn
            de = e - self.ce
            r = self.r + (-hyst_m if self.inclusion else hyst_m) if hyst else self.r
            return r > 0.0 and dn * dn + de * de <= r * r
        if hyst:
            if not (self.hnmin <= n <= self.hnmax and self.hemin <= e <= self.hemax):
                return False
            ring, geom = self.hring, self.hgeom
        else:
            if not (self.nmin <= n <= self.nmax and self.emin <= e <= self.emax):
                return False
            ring, geom = self.ring, self.geom
        if ring is not None:
            return point_in_polygon(n, e, ring)
        return bool(shapely.contains_xy(geom, n, e))

    def segment_hits(
        self, n0: float, e0: float, n1: float, e1: float, hyst: bool, hyst_m: float
    ) -> bool:
        """Does segment (n0, e0)-(n1, e1) meet the exclusion zone (grown when ``hyst``)?"""
        if self.is_circle:
            r = self.r + hyst_m if hyst else self.r
            dn = n0 - self.cn
            de = e0 - self.ce
            sn = n1 - n0
            se = e1 - e0
            ll = sn * sn + se * se
            t = 0.0 if ll <= 0.0 else min(1.0, max(0.0, -(dn * sn + de * se) / ll))
            qn = dn + t * sn
            qe = de + t * se
            return qn * qn + qe * qe <= r * r
        if hyst:
            ring, geom, nmin, nmax = self.hring, self.hgeom, self.hnmin, self.hnmax
            emin, emax = self.hemin, self.hemax
        else:
            ring, geom, nmin, nmax = self.ring, self.geom, self.nmin, self.nmax
            emin, emax = self.emin, self.emax
        if max(n0, n1) < nmin or min(n0, n1) > nmax or max(e0, e1) < emin or min(e0, e1) > emax:
            return False
        if ring is None:
            return bool(geom.intersects(LineString(((n0, e0), (n1, e1)))))
        return (
            point_in_polygon(n1, e1, ring)
            or point_in_polygon(n0, e0, ring)
            or _crosses_ring(n0, e0, n1, e1, ring)
        )

    def covers_segment(self, n0: float, e0: float, n1: float, e1: float, hyst: bool) -> bool:
        """Both ends inside an inclusion zone: is the segment inside too (concave polygons)?"""
        if self.convex or (n0 == n1 and e0 == e1):
            return True
        ring = self.hring if hyst else self.ring
        if ring is None:
            geom = self.hgeom if hyst else self.geom
            return bool(geom.covers(LineString(((n0, e0), (n1, e1)))))
        return not _crosses_ring(n0, e0, n1, e1, ring)

    def entry_distance_m(self, n: float, e: float, un: float, ue: float, length_m: float) -> float:
        """Distance along the unit ray (un, ue) from (n, e) to this exclusion zone's edge
        (inf if the ray's first ``length_m`` metres stay out; 0 if already inside)."""
        if self.is_circle:
            dn = n - self.cn
            de = e - self.ce
            c = dn * dn + de * de - self.r2
            if c <= 0.0:
                return 0.0
            b = dn * un + de * ue
            disc = b * b - c
            if disc < 0.0 or b > 0.0:
                return math.inf
            s = -b - math.sqrt(disc)
            return s if s <= length_m else math.inf
        line = LineString(((n, e), (n + un * length_m, e + ue * length_m)))
        if self.contains(n, e, False, 0.0):
            return 0.0
        hit = shapely.intersection(line, self.geom.boundary)
        if hit.is_empty:
            return math.inf
        pts = shapely.get_coordinates(hit)
        return float(min((p[0] - n) * un + (p[1] - e) * ue for p in pts))

    def exit_distance_m(self, n: float, e: float, un: float, ue: float, length_m: float) -> float:
        """Distance along the ray from inside this inclusion zone to its edge (inf: stays)."""
        if self.is_circle:
            dn = n - self.cn
            de = e - self.ce
            b = dn * un + de * ue
            c = dn * dn + de * de - self.r2
            s = -b + math.sqrt(max(b * b - c, 0.0))
            return s if s <= length_m else math.inf
        line = LineString(((n, e), (n + un * length_m, e + ue * length_m)))
        hit = shapely.intersection(line, self.geom.boundary)
        if hit.is_empty:
            return math.inf
        pts = shapely.get_coordinates(hit)
        return float(min((p[0] - n) * un + (p[1] - e) * ue for p in pts))

    def push_out(self, n: float, e: float, margin_m: float) -> tuple[float, float]:
        """From inside this exclusion zone, the nearest point ``margin_m`` outside it."""
        if self.is_circle:
            dn = n - self.cn
            de = e - self.ce
            d = math.hypot(dn, de)
            un, ue = (dn / d, de / d) if d > 1e-9 else (1.0, 0.0)
            k = self.r + margin_m
            return (self.cn + un * k, self.ce + ue * k)
        grown = self.geom.buffer(margin_m) if margin_m > 0.0 else self.geom
        q = nearest_points(grown.exterior, Point(n, e))[0]
        return (float(q.x), float(q.y))


class _Level:
    """The reported level of one zone or limit: 0 clear, 1 predicted, 2 inside."""

    __slots__ = ("level",)

    def __init__(self) -> None:
        self.level = 0


class GeofenceMonitor:
    """Checks position and velocity against the zones and home limits at the outer rate.

    ``set_zones`` takes every zone together (fence protocol, .plan and scenario); ``update``
    returns at most one new breach per call (the most severe; all are logged) and None
    when nothing new happened. GF_ACTION 0 logs breaches but returns none.
    """

    def __init__(self, params: ParamStore) -> None:
        self._params = params
        self._hyst_m = params.get("GF_HYST_M")
        self._excl: list[_Shape] = []
        self._incl: list[_Shape] = []
        self._zones: tuple[Zone, ...] = ()
        self._excl_lv: list[int] = []  # level per exclusion zone: 0 clear, 1 predicted, 2 in
        self._incl_lv = _Level()
        self._incl_last = -1  # the inclusion zone the vehicle was last seen inside
        self._dist_lv = _Level()
        self._alt_lv = _Level()
        self.breach_log: list[GeofenceBreach] = []
        self.breach_count = 0
        self._raised = False  # some level is above 0 (reset() has work to do)
        params.on_change(self._on_param)

    def _on_param(self, name: str, value: float) -> None:
        if name == "GF_HYST_M":
            self._hyst_m = value
            self.set_zones(self._zones)  # the grown / shrunk geometries depend on it

    @property
    def zones(self) -> tuple[Zone, ...]:
        return self._zones

    def set_zones(self, zones: tuple[Zone, ...]) -> None:
        """Replace all zones (an upload or a scenario); zone breach levels start again."""
        self._zones = tuple(zones)
        shapes = [_Shape(z, self._hyst_m) for z in self._zones]
        self._excl = [s for s in shapes if not s.inclusion]
        self._incl = [s for s in shapes if s.inclusion]
        self._excl_lv = [0] * len(self._excl)
        self._incl_lv = _Level()
        self._incl_last = -1

    def reset(self) -> None:
        """Landed or disarmed: every level clears, so the next flight reports afresh."""
        self._excl_lv = [0] * len(self._excl)
        self._incl_lv.level = 0
        self._dist_lv.level = 0
        self._alt_lv.level = 0
        self._raised = False

    # ---- prediction ----------------------------------------------------------------------

    def braking_point(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> Vec3:
        """Where the vehicle stops: v t_react + v^2 / (2 a) along its velocity (see module)."""
        p = self._params
        t_r = p.get("GF_PRED_T_S")
        a = max(p.get("MPC_ACC_HOR"), 0.1)
        vn, ve, vd = vel_ned_m_s
        k = t_r + math.sqrt(vn * vn + ve * ve) / (2.0 * a)
        kz = t_r + abs(vd) / (2.0 * VERTICAL_ACC_M_S2)
        return (pos_ned_m[0] + vn * k, pos_ned_m[1] + ve * k, pos_ned_m[2] + vd * kz)

    # ---- per tick ------------------------------------------------------------------------

    def update(
        self, pos_ned_m: Vec3, vel_ned_m_s: Vec3, now_us: int, home_ned_m: Vec3, airborne: bool
    ) -> GeofenceBreach | None:
        """One outer tick: a new breach to act on, or None."""
        if not airborne:
            if self._raised:
                self.reset()
            return None
        p = self._params
        max_h = p.get("GF_MAX_HOR_DIST")
        max_v = p.get("GF_MAX_VER_DIST")
        excl = self._excl
        incl = self._incl
        if not excl and not incl and max_h <= 0.0 and max_v <= 0.0:
            return None
        n, e, d = pos_ned_m
        vn, ve, vd = vel_ned_m_s
        if p.get("GF_PREDICT") >= 0.5:
            t_r = p.get("GF_PRED_T_S")
            k = t_r + math.sqrt(vn * vn + ve * ve) / (2.0 * max(p.get("MPC_ACC_HOR"), 0.1))
            pn = n + vn * k
            pe = e + ve * k
            pd = d + vd * (t_r + abs(vd) / (2.0 * VERTICAL_ACC_M_S2))
        else:
            pn, pe, pd = n, e, d
        hyst_m = self._hyst_m
        new: list[tuple[int, str, str]] = []  # (level, zone, reason)
        # exclusion zones (circles inline, polygons rejected by box first: the common case)
        sn = pn - n
        se = pe - e
        ll = sn * sn + se * se
        smin_n, smax_n = (n, pn) if n <= pn else (pn, n)
        smin_e, smax_e = (e, pe) if e <= pe else (pe, e)
        levels = self._excl_lv
        for i, z in enumerate(excl):
            old = levels[i]
            if z.is_circle:
                dn = n - z.cn
                de = e - z.ce
                if dn * dn + de * de <= z.r2:
                    level = 2
                else:
                    t = 0.0 if ll <= 0.0 else min(1.0, max(0.0, -(dn * sn + de * se) / ll))
                    qn = dn + t * sn
                    qe = de + t * se
                    level = 1 if qn * qn + qe * qe <= z.r2 else 0
            elif old == 0 and (
                smax_n < z.nmin or smin_n > z.nmax or smax_e < z.emin or smin_e > z.emax
            ):
                continue
            elif z.contains(n, e, False, hyst_m):
                level = 2
            elif ll > 0.0 and z.segment_hits(n, e, pn, pe, False, hyst_m):
                level = 1
            else:
                level = 0
            if level > old:
                levels[i] = level
                new.append((level, z.name, REASON_EXCLUSION))
            elif level < old:
                if z.contains(n, e, True, hyst_m):
                    lh = 2
                else:
                    lh = 1 if z.segment_hits(n, e, pn, pe, True, hyst_m) else 0
                levels[i] = min(old, lh)
        # inclusion zones: inside at least one, now and at the braking point
        if incl:
            level = self._inclusion_level(n, e, pn, pe, False)
            lv = self._incl_lv
            if level > lv.level:
                lv.level = level
                last = incl[self._incl_last].name if self._incl_last >= 0 else "fence area"
                new.append((level, last, REASON_INCLUSION))
            elif level < lv.level:
                lv.level = min(lv.level, self._inclusion_level(n, e, pn, pe, True))
        # home limits
        if max_h > 0.0:
            hn, he = n - home_ned_m[0], e - home_ned_m[1]
            qn, qe = pn - home_ned_m[0], pe - home_ned_m[1]
            r_now = hn * hn + he * he
            r_pred = qn * qn + qe * qe
            self._limit(self._dist_lv, r_now, r_pred, max_h * max_h,
                        max(max_h - hyst_m, 0.0) ** 2, max_h, REASON_MAX_DISTANCE,
                        new)  # fmt: skip
        if max_v > 0.0:
            h_now = home_ned_m[2] - d
            h_pred = home_ned_m[2] - min(d, pd)
            self._limit(self._alt_lv, h_now, h_pred, max_v, max_v - hyst_m, max_v,
                        REASON_MAX_ALTITUDE, new)  # fmt: skip
        if not new:
            return None
        self._raised = True
        return self._report(new, now_us, pos_ned_m, vel_ned_m_s, (pn, pe, pd), home_ned_m)

    def _inclusion_level(self, n: float, e: float, pn: float, pe: float, hyst: bool) -> int:
        hyst_m = self._hyst_m
        now_in = -1
        for i, z in enumerate(self._incl):
            if z.contains(n, e, hyst, hyst_m):
                now_in = i
                break
        if not hyst and now_in >= 0:
            self._incl_last = now_in
        if now_in < 0:
            return 2
        if pn == n and pe == e:
            return 0
        for z in self._incl:
            if z.contains(pn, pe, hyst, hyst_m) and (
                z.contains(n, e, hyst, hyst_m) is False or z.covers_segment(n, e, pn, pe, hyst)
            ):
                return 0
        return 1

    @staticmethod
    def _limit(
        lv: _Level,
        now: float,
        pred: float,
        limit: float,
        limit_h: float,
        shown_m: float,
        reason: str,
        new: list[tuple[int, str, str]],
    ) -> None:
        level = 2 if now > limit else (1 if pred > limit else 0)
        if level > lv.level:
            lv.level = level
            what = "distance" if reason == REASON_MAX_DISTANCE else "altitude"
            new.append((level, f"max {what} {shown_m:.0f} m", reason))
        elif level < lv.level:
            lh = 2 if now > limit_h else (1 if pred > limit_h else 0)
            lv.level = min(lv.level, lh)

    def _report(
        self,
        new: list[tuple[int, str, str]],
        now_us: int,
        pos: Vec3,
        vel: Vec3,
        pred: Vec3,
        home: Vec3,
    ) -> GeofenceBreach | None:
        gf_action = self._params.get_int("GF_ACTION")
        action = GF_ACTIONS.get(gf_action, "warn")
        hold = self.safe_hold_point(pos, vel, home)
        best: GeofenceBreach | None = None
        for level, zone, reason in new:
            kind = KIND_ACTUAL if level == 2 else KIND_PREDICTED
            ev = GeofenceBreach(now_us, zone, reason, kind, gf_action, action, pos, pred, hold,
                                _cause(reason, kind, zone))  # fmt: skip
            self.breach_count += 1
            if len(self.breach_log) < MAX_LOG:
                self.breach_log.append(ev)
            if best is None or (level == 2 and best.kind == KIND_PREDICTED):
                best = ev
        return None if action == "none" else best

    # ---- hold point ----------------------------------------------------------------------

    def safe_hold_point(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3, home_ned_m: Vec3) -> Vec3:
        """Where to hold so the vehicle stops before the fence (PX4's multicopter loiter point).

        The braking point, unless the way there meets an exclusion zone, the edge of the
        inclusion zone or the distance limit: then the first such crossing pulled back
        GF_HOLD_MARGIN along the track (behind the current position if it is that close).
        Inside an exclusion zone already: the nearest point GF_HOLD_MARGIN outside it.
        Height: the braking height, capped GF_HOLD_MARGIN below GF_MAX_VER_DIST.
        """
        p = self._params
        margin = p.get("GF_HOLD_MARGIN")
        n, e, _ = pos_ned_m
        bn, be, bd = self.braking_point(pos_ned_m, vel_ned_m_s)
        max_v = p.get("GF_MAX_VER_DIST")
        hold_d = bd
        if max_v > 0.0:
            hold_d = max(hold_d, home_ned_m[2] - max(max_v - margin, 0.0))
        for z in self._excl:
            if z.contains(n, e, False, 0.0):
                qn, qe = z.push_out(n, e, margin)
                return (qn, qe, hold_d)
        length = math.hypot(bn - n, be - e)
        vh = math.hypot(vel_ned_m_s[0], vel_ned_m_s[1])
        if vh < _MIN_SPEED_M_S or length <= 0.0:
            return (n, e, hold_d)
        un, ue = (bn - n) / length, (be - e) / length
        s = length
        for z in self._excl:
            s = min(s, z.entry_distance_m(n, e, un, ue, length) - margin)
        for z in self._incl:
            if z.contains(n, e, False, 0.0):
                s = min(s, z.exit_distance_m(n, e, un, ue, length) - margin)
                break
        max_h = p.get("GF_MAX_HOR_DIST")
        if max_h > 0.0:
            hn, he = n - home_ned_m[0], e - home_ned_m[1]
            b = hn * un + he * ue
            c = hn * hn + he * he - max_h * max_h
            s_lim = -b + math.sqrt(max(b * b - c, 0.0))
            s = min(s, s_lim - margin)
        return (n + un * s, e + ue * s, hold_d)


def _ring(geom: BaseGeometry) -> tuple[tuple[float, float], ...] | None:
    """The vertices of a polygon without holes (None: use shapely for this geometry)."""
    if not isinstance(geom, Polygon) or geom.is_empty or len(geom.interiors) > 0:
        return None
    return tuple((float(x), float(y)) for x, y in geom.exterior.coords[:-1])


def _crosses_ring(
    n0: float, e0: float, n1: float, e1: float, ring: tuple[tuple[float, float], ...]
) -> bool:
    """Does the segment touch any edge of the ring (orientation tests, touching counts)?"""
    sn = n1 - n0
    se = e1 - e0
    pn, pe = ring[-1]
    for qn, qe in ring:
        d1 = sn * (pe - e0) - se * (pn - n0)
        d2 = sn * (qe - e0) - se * (qn - n0)
        if (d1 > 0.0 and d2 > 0.0) or (d1 < 0.0 and d2 < 0.0):
            pn, pe = qn, qe
            continue
        en = qn - pn
        ee = qe - pe
        d3 = en * (e0 - pe) - ee * (n0 - pn)
        d4 = en * (e1 - pe) - ee * (n1 - pn)
        if (d3 > 0.0 and d4 > 0.0) or (d3 < 0.0 and d4 < 0.0):
            pn, pe = qn, qe
            continue
        if d1 == 0.0 and d2 == 0.0:  # collinear: do the projections overlap?
            if max(min(n0, n1), min(pn, qn)) <= min(max(n0, n1), max(pn, qn)) and max(
                min(e0, e1), min(pe, qe)
            ) <= min(max(e0, e1), max(pe, qe)):
                return True
            pn, pe = qn, qe
            continue
        return True
    return False


def _cause(reason: str, kind: str, zone: str) -> str:
    predicted = kind == KIND_PREDICTED
    if reason == REASON_EXCLUSION:
        return f"Geofence: {'approaching' if predicted else 'inside'} '{zone}'"
    if reason == REASON_INCLUSION:
        return f"Geofence: {'leaving' if predicted else 'outside'} '{zone}'"
    if reason == REASON_MAX_DISTANCE:
        return f"Geofence: {'approaching' if predicted else 'beyond'} {zone}"
    return f"Geofence: {'approaching' if predicted else 'above'} {zone}"


__all__ = [
    "GF_ACTIONS",
    "PARAMS",
    "GeofenceBreach",
    "GeofenceMonitor",
]
