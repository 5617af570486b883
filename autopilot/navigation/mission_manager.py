"""Mission uploads: validation, the fence check and the reroute, one way to the navigator.

PX4 splits the same way: the MAVLink mission protocol stores a plan, the navigator's
mission feasibility checker accepts or refuses it, and the navigator flies what was
accepted. Here the link's final check calls :meth:`MissionManager.validate_plan`; a stored
mission or fence comes in as an event, and what the vehicle must pass on comes out as a
list of outputs, in order: :class:`FlyMission` and :class:`ClearMission` for the
commander's mission executor, :class:`ZonesChanged` for the geofence, ``StatusText`` for
the links. Nothing here reads the vehicle: the home, the estimate's eph (:meth:`observe`),
the parameters and the map's zones are handed in.

A mission crossing a zone, or passing through one of the map's obstacles below its top,
is refused with MAV_MISSION_DENIED naming the item and the zone or obstacle, unless
PLN_REROUTE = 1 and the planner finds a detour for every blocked leg: then it is accepted
and flown rerouted. A fence stored later re-checks the mission in flight.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.commander_events import SEV_INFO, SEV_WARNING, StatusText
from autopilot.msg.mission_item import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation.fence_check import MapObstacle, check_mission, obstacle_zones_for
from autopilot.navigation.mission_validation import validate_plan as validate_plan_items
from autopilot.navigation.zones import Zone, zones_from_fence_items
from autopilot.params.registry import ParamStore

Vec3 = tuple[float, float, float]
Items = tuple[MissionItem, ...]
Rerouter = Callable[..., Items]
"""``planner.reroute_mission``'s signature: (items, zones, origin, *, margin_m, launch_ne, ...)."""


class MissionRefused(Exception):
    """A mission that is blocked and may not or cannot be rerouted (MAV_MISSION_* result)."""

    def __init__(self, result: int, text: str) -> None:
        super().__init__(text)
        self.result = result
        self.text = text


@dataclass(frozen=True, slots=True)
class FlyMission:
    """Hand ``items`` to the navigator; ``uploaded`` is the plan as sent (``items`` is it
    rerouted when they differ). ``keep_progress``: a fence change re-planned the mission in
    place, so the current item stays where it was."""

    items: Items
    uploaded: Items
    keep_progress: bool = False

    @property
    def rerouted(self) -> bool:
        return self.items is not self.uploaded


@dataclass(frozen=True, slots=True)
class ClearMission:
    """The mission was cleared: the navigator drops it."""


@dataclass(frozen=True, slots=True)
class ZonesChanged:
    """The zones the geofence must enforce now (the map's and the uploaded fence's)."""

    zones: tuple[Zone, ...]


MissionOutput = FlyMission | ClearMission | ZonesChanged | StatusText


class MissionManager:
    """Owns the uploaded mission, the enforced zones and the plan cache of one vehicle."""

    def __init__(
        self,
        home: GeoOrigin,
        params: ParamStore,
        map_zones: tuple[Zone, ...],
        obstacles: tuple[MapObstacle, ...] = (),
        reroute: Rerouter | None = None,
    ) -> None:
        """``reroute``: the detour planner (default ``planner.reroute_mission``, imported on
        first use); a test passes its own to watch the calls."""
        self._reroute = reroute
        self.home = home
        self.obstacles = obstacles
        """The map's obstacles: a leg below a top is refused, or rerouted round it."""
        """The local frame's origin (mission items are converted about it)."""
        self.params = params
        self.map_zones = map_zones
        """The a-priori map's no-fly zones and geofences (always enforced)."""
        self.zones: tuple[Zone, ...] = map_zones
        """Every zone enforced: the map's, then the uploaded fence's."""
        self.uploaded: Items = ()
        """The mission as the ground station sent it (it may be flown rerouted)."""
        self._home_ned_m: Vec3 = (0.0, 0.0, 0.0)
        self._eph_m = 0.0
        self._cache: tuple[tuple[Items, Vec3], tuple[Zone, ...], Items | None] | None = None

    def observe(self, home_ned_m: Vec3, eph_m: float) -> None:
        """The vehicle's home (NED about ``home``) and horizontal accuracy, before anything
        that may plan: the reroute launches from home and keeps PLN_EPH_K x eph more berth
        (a non-finite eph, before the first fix, counts as 0)."""
        self._home_ned_m = home_ned_m
        self._eph_m = eph_m if math.isfinite(eph_m) else 0.0

    # ---------------------------------------------------------------- the link's check
    def validate_plan(self, mission_type: int, items: Items) -> tuple[int, str]:
        """The upload's final check (the link's plan validator): item rules, then every
        flown leg against the zones, rerouting if PLN_REROUTE allows."""
        res, text = validate_plan_items(mission_type, items)
        if res != 0 or mission_type != MISSION_TYPE_MISSION or not items:
            return res, text
        try:
            self._plan_for(items, remember=True)
        except MissionRefused as exc:
            return exc.result, exc.text
        return 0, ""

    # ------------------------------------------------------------------ stored / cleared
    def on_stored(self, mission_type: int, items: Items) -> list[MissionOutput]:
        """A mission or fence was stored (accepted upload or preloaded plan)."""
        if mission_type == MISSION_TYPE_MISSION:
            return self._store(items)
        if mission_type == MISSION_TYPE_FENCE:
            return self._set_fence(items)
        return []

    def on_cleared(self, mission_type: int) -> list[MissionOutput]:
        if mission_type == MISSION_TYPE_MISSION:
            self.uploaded = ()
            return [ClearMission()]
        if mission_type == MISSION_TYPE_FENCE:
            return self._set_fence(())
        return []

    def _set_fence(self, fence_items: Items) -> list[MissionOutput]:
        """Enforce the new fence, and re-plan the mission against it if one is stored."""
        self.zones = self.map_zones + zones_from_fence_items(fence_items, self.home)
        out: list[MissionOutput] = [ZonesChanged(self.zones)]
        if self.uploaded:
            out += self._store(self.uploaded, keep_progress=True)
        return out

    def _store(self, items: Items, keep_progress: bool = False) -> list[MissionOutput]:
        """The mission for the navigator, rerouted when a leg is blocked; a mission that a
        later fence blocks beyond rerouting is kept as it is, with a warning."""
        self.uploaded = items
        out: list[MissionOutput] = []
        try:
            routed = self._plan_for(items) if items else None
        except MissionRefused as exc:
            out.append(StatusText(SEV_WARNING, exc.text))
            routed = None
        if routed is None:
            out.append(FlyMission(items, items, keep_progress))
        else:
            out.append(FlyMission(routed, items, keep_progress))
            added = len(routed) - len(items)
            out.append(
                StatusText(SEV_INFO, f"Mission: {added} detour waypoints around no-fly zones")
            )
        return out

    # ------------------------------------------------------------------------ planning
    def _plan_for(self, items: Items, remember: bool = False) -> Items | None:
        """None when the mission is clear of the zones, else its rerouted form; raises
        MissionRefused when it is blocked and may not or cannot be rerouted.

        An upload asks twice in a row, the final check (``remember``) and then storing it:
        the check's answer serves the very next call if it has the same items, zones and
        home (nothing else changes in between), so the fence check and the planner run once.
        """
        h = self._home_ned_m
        zones = self.zones
        cached, self._cache = self._cache, None
        if cached is not None and cached[1] is zones and cached[0] == (items, h):
            return cached[2]
        routed = self._plan_uncached(items, zones, h)
        if remember:
            self._cache = ((items, h), zones, routed)
        return routed

    def _plan_uncached(self, items: Items, zones: tuple[Zone, ...], h: Vec3) -> Items | None:
        p = self.params
        obstacles = self.obstacles
        fc = check_mission(items, zones, self.home, (h[0], h[1]), p, h[2], obstacles)
        if fc.accepted:
            return None
        reroutable = all(b.kind == "leg" for b in fc.blocked_legs)
        if p.get_int("PLN_REROUTE") != 1 or not reroutable:
            raise MissionRefused(fc.result, fc.text)
        # here, not at import: the planner pulls in scipy (~0.3 s of start-up)
        from autopilot.navigation.planner import NoRouteError, reroute_mission, route_margin_m

        margin = route_margin_m(self._eph_m, p.get("PLN_MARGIN_M"), p.get("PLN_EPH_K"))
        around = zones + obstacle_zones_for(fc, obstacles)  # the blocking obstacles too
        try:
            routed = (self._reroute or reroute_mission)(
                items, around, self.home, margin_m=margin, launch_ne=(h[0], h[1])
            )
        except NoRouteError as exc:
            raise MissionRefused(fc.result, f"{fc.text}; no detour: {exc}") from None
        again = check_mission(routed, zones, self.home, (h[0], h[1]), p, h[2], obstacles)
        if not again.accepted:
            raise MissionRefused(fc.result, f"{fc.text}; detour blocked: {again.text}")
        return routed
