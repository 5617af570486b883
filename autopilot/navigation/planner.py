"""Shortest safe 2-D route around exclusion zones, preferring good predicted GNSS.

Why a visibility graph: the shortest path among polygonal obstacles runs along straight
lines between obstacle corners, so the graph of mutually visible corners of the zones grown
by the margin holds it, and Dijkstra finds it. Two buffers make that exact enough:

* the *collision* shape of a zone is the zone grown by ``margin_m`` and made slightly
  larger than the true rounded buffer (its 16-per-quarter polygon circumscribes the arcs),
  so a line clear of it is clear of zone + margin;
* the *node* shape is grown a little more, with 4 segments per quarter, chosen so that its
  chords stay outside the collision shape: an edge between two adjacent node corners runs
  along the boundary and is valid (a visibility graph on the collision shape's own vertices
  would have every boundary edge touching it).

Around a circle this costs at most tan(pi/16) / (pi/16) - 1 = 1.3 % of the arc length.

GNSS: an edge costs ``length x (1 + weight x mean excess HDOP)``, the excess being
``max(0, HDOP_eff - hdop_ok)`` sampled every ~10 m from a precomputed grid
(:class:`GnssCostMap`, interpolated with scipy's RegularGridInterpolator). HDOP_eff folds
in what a plain HDOP misses: fewer than ``min_satellites`` seen (the EKF would refuse the
fix) or an outage count as :data:`NO_FIX_HDOP`; a GPS-degraded area's extra error adds as
sqrt(HDOP^2 + (extra / UERE)^2). So that routes can bend *around* a poor area (not only
around zones), the cost map carries candidate nodes: the corners of the degraded areas and
of every obstacle footprint, grown by a grid step or two.

Everything here is pure (no I/O, no clock); a planner for one set of zones, margin,
altitude and cost map is cached, so routing again costs only the start/goal edges.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Final

import numpy as np
import shapely
from numpy.typing import ArrayLike
from scipy.interpolate import RegularGridInterpolator
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from autopilot.lib.geodesy import GeoOrigin
from autopilot.lib.gnss_geometry import hdop_grid, map_grid
from autopilot.msg.mission_item import MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation.nav_map import NavMap
from autopilot.navigation.zones import Zone, polygon_zone

PointNE = tuple[float, float]


NO_FIX_HDOP: Final = 10.0
"""Effective HDOP where no usable fix is predicted (too few satellites, outage, jamming)."""
SAMPLE_STEP_M: Final = 10.0
"""Spacing of the HDOP samples along an edge and in a route's profile."""
COLLISION_QUAD_SEGS: Final = 16
NODE_QUAD_SEGS: Final = 4
_COLLISION_GROW: Final = 1.0 / math.cos(math.pi / (4 * COLLISION_QUAD_SEGS))
"""Vertices of a 16-per-quarter arc at r / cos(half step) circumscribe the radius-r arc."""
_NODE_GROW: Final = 1.0 / math.cos(math.pi / (4 * NODE_QUAD_SEGS))
"""Chords of a 4-per-quarter arc at r / cos(half step) stay outside radius r."""
_MITRE_LIMIT: Final = 2.0
"""Polygon corners become one node at the mitre (beveled beyond twice the margin): the
mitred outline contains the rounded one, so its edges are clear, and a corner costs one
node instead of an arc's five; turning a right angle on it is (2 - pi/2) x margin longer."""
_EPS_M: Final = 1e-3
_BIG_M: Final = 1e6
"""Half-size of the box whose complement of an inclusion zone is its collision shape."""


class NoRouteError(ValueError):
    """No safe route: the message says why (an end inside a zone names the zone)."""


def route_margin_m(eph_m: float, base_margin_m: float, eph_k: float) -> float:
    """PLN_MARGIN_M + PLN_EPH_K x eph: the worse the position is known, the wider the berth."""
    return base_margin_m + eph_k * max(0.0, eph_m)


def obstacle_zones(nav_map: NavMap, altitude_m: float, clearance_m: float) -> tuple[Zone, ...]:
    """The map's obstacles (buildings, ridges, tree canopy) whose top is less than
    ``clearance_m`` below ``altitude_m`` (metres above home's ground), as exclusion zones:
    a route at that altitude must go round them, not through."""
    terrain = nav_map.field
    out: list[Zone] = []
    for ob in nav_map.obstacles:
        top_m = terrain.terrain_height_m(*ob.polygon_ne_m[0]) + ob.height_m
        if top_m > altitude_m - clearance_m:
            out.append(polygon_zone(f"obstacle {ob.name}", ob.polygon_ne_m, False, "obstacle"))
    return tuple(out)


# --- GNSS cost --------------------------------------------------------------------------------


class GnssCostMap:
    """Effective predicted HDOP on a grid (one layer per flight altitude), interpolated.

    ``hdop`` is (heights, north, east) or (north, east) for one height; NaN counts as
    :data:`NO_FIX_HDOP`. Compared by identity (it is a cache key)."""

    def __init__(
        self,
        north_m: ArrayLike,
        east_m: ArrayLike,
        hdop: ArrayLike,
        *,
        heights_m: ArrayLike = (0.0,),
        hdop_ok: float = 1.5,
        nodes_ne: Sequence[PointNE] = (),
    ) -> None:
        n = np.asarray(north_m, dtype=float)
        e = np.asarray(east_m, dtype=float)
        h = np.asarray(heights_m, dtype=float)
        grid = np.asarray(hdop, dtype=float)
        if grid.ndim == 2:
            grid = grid[None, :, :]
        if grid.shape != (h.size, n.size, e.size):
            raise ValueError(f"GnssCostMap: hdop shape {grid.shape} != {(h.size, n.size, e.size)}")
        grid = np.where(np.isfinite(grid), np.minimum(grid, NO_FIX_HDOP), NO_FIX_HDOP)
        self.north_m = n
        self.east_m = e
        self.heights_m = h
        self.hdop_grid = grid
        self.hdop_ok = float(hdop_ok)
        self.nodes_ne: tuple[PointNE, ...] = tuple((float(a), float(b)) for a, b in nodes_ne)
        """Candidate route corners around the poor areas (see the module docstring)."""
        excess = np.maximum(grid - self.hdop_ok, 0.0)
        axes = (n, e) if h.size == 1 else (h, n, e)
        vals = (grid[0], excess[0]) if h.size == 1 else (grid, excess)
        self._hdop = RegularGridInterpolator(axes, vals[0], bounds_error=False, fill_value=None)
        self._excess = RegularGridInterpolator(axes, vals[1], bounds_error=False, fill_value=None)

    def _points(self, ne: np.ndarray, altitude_m: float) -> np.ndarray:
        # outside the grid the edge value holds (clamped), not an extrapolation
        n = np.clip(ne[:, 0], self.north_m[0], self.north_m[-1])
        e = np.clip(ne[:, 1], self.east_m[0], self.east_m[-1])
        if self.heights_m.size == 1:
            return np.column_stack((n, e))
        h = np.full(n.shape, min(max(altitude_m, self.heights_m[0]), self.heights_m[-1]))
        return np.column_stack((h, n, e))

    def hdop(self, ne: np.ndarray, altitude_m: float) -> np.ndarray:
        """Effective predicted HDOP at (k, 2) points."""
        return np.asarray(self._hdop(self._points(ne, altitude_m)))

    def excess(self, ne: np.ndarray, altitude_m: float) -> np.ndarray:
        """max(0, HDOP_eff - hdop_ok) at (k, 2) points (what the route pays for)."""
        return np.asarray(self._excess(self._points(ne, altitude_m)))

    @classmethod
    def predict(
        cls,
        nav_map: NavMap,
        t_s: float,
        heights_m: Sequence[float],
        *,
        extent_m: float = 500.0,
        step_m: float = 5.0,
        hdop_ok: float = 1.5,
        min_satellites: int = 6,
        uere_m: float = 1.0,
    ) -> GnssCostMap:
        """The stack's own prediction over its map: the almanac's sky at sim time ``t_s``
        (seen from home, above the almanac's mask) past the map's obstacles at each height
        above ground, with the receiver's geometry (autopilot.lib.gnss_geometry);
        ``min_satellites`` as EKF2_REQ_NSATS, ``uere_m`` as the receiver's (a degraded
        area's extra error is converted to HDOP with it)."""
        grid = map_grid(extent_m, step_m)
        coords = np.asarray(grid)
        o = nav_map.home
        sky = nav_map.constellation.visible_satellites(
            o.lat_deg, o.lon_deg, o.alt_m, t_s, nav_map.almanac.mask_deg
        )
        layers = []
        nn, ee = np.meshgrid(coords, coords, indexing="ij")
        for h in heights_m:
            hd, count = hdop_grid(nav_map.field, sky, grid, h)
            hd = np.where(count >= min_satellites, hd, np.nan)
            for a in nav_map.degraded_areas:
                inside = shapely.contains_xy(Polygon(a.polygon_ne_m), nn, ee)
                if a.outage or a.jamming:
                    hd = np.where(inside, np.nan, hd)
                else:
                    eq = np.sqrt(hd * hd + (a.extra_error_m / uere_m) ** 2)
                    hd = np.where(inside, eq, hd)
            layers.append(hd)
        nodes = _area_corner_nodes(nav_map, offset_m=2.0 * step_m)
        return cls(coords, coords, np.stack(layers), heights_m=heights_m, hdop_ok=hdop_ok,
                   nodes_ne=nodes)  # fmt: skip


def _area_corner_nodes(nav_map: NavMap, offset_m: float) -> list[PointNE]:
    """Corners of degraded areas and obstacle footprints grown by ``offset_m`` (mitred)."""
    polys = [a.polygon_ne_m for a in nav_map.degraded_areas]
    polys += [o.polygon_ne_m for o in nav_map.obstacles]
    out: list[PointNE] = []
    for p in polys:
        grown = Polygon(p).buffer(offset_m, join_style="mitre", mitre_limit=2.0)
        if isinstance(grown, Polygon):
            out.extend((float(x), float(y)) for x, y in grown.exterior.coords[:-1])
    return out


# --- the route --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Route:
    points_ne: list[PointNE]
    """Start, the corners turned at, goal."""
    length_m: float
    predicted_hdop_profile: list[tuple[float, float]]
    """(distance along the route, effective HDOP) every ~10 m; empty without a cost map."""
    max_hdop: float
    """NaN without a cost map."""
    detoured: bool
    """The route is not the straight line from start to goal."""
    cost: float
    """What the planner minimised: length weighted by the GNSS excess."""

    @property
    def straight_m(self) -> float:
        (n0, e0), (n1, e1) = self.points_ne[0], self.points_ne[-1]
        return math.hypot(n1 - n0, e1 - e0)

    @property
    def detour_ratio(self) -> float:
        """Route length over the straight distance (1 for a straight route)."""
        s = self.straight_m
        return self.length_m / s if s > 0.0 else 1.0


@dataclass(frozen=True)
class _Shape:
    zone: Zone
    collision: BaseGeometry
    """Zone + margin (exclusion) or the complement of zone - margin (inclusion)."""
    raw: BaseGeometry
    """The zone itself (exclusion) or its complement (inclusion), margin 0."""
    node_ring: BaseGeometry | None


def _zone_shape(z: Zone, margin_m: float) -> _Shape:
    big = box(-_BIG_M, -_BIG_M, _BIG_M, _BIG_M)
    if z.circle_center_ne_m is not None:
        c: BaseGeometry = Point(z.circle_center_ne_m)
        r = z.circle_radius_m
    else:
        c, r = z.geometry, 0.0
    if not z.inclusion:
        m_c = (r + margin_m) * _COLLISION_GROW + _EPS_M
        collision = c.buffer(m_c, COLLISION_QUAD_SEGS)
        if r > 0.0:
            nodes = c.buffer(m_c * _NODE_GROW + _EPS_M, NODE_QUAD_SEGS)
            raw = c.buffer(r * _COLLISION_GROW, COLLISION_QUAD_SEGS)
        else:
            nodes = c.buffer(m_c + _EPS_M, join_style="mitre", mitre_limit=_MITRE_LIMIT)
            raw = c
        return _Shape(z, collision, raw, nodes.boundary)
    # inclusion: the allowed region shrunk by the margin; the nodes lie just inside it
    if r > 0.0:
        allowed = c.buffer(r - margin_m, COLLISION_QUAD_SEGS) if r > margin_m else Polygon()
        inner = (r - margin_m) * math.cos(math.pi / (4 * COLLISION_QUAD_SEGS)) - _EPS_M
        nodes = c.buffer(inner, NODE_QUAD_SEGS) if inner > 0.0 else Polygon()
        raw = big.difference(c.buffer(r, COLLISION_QUAD_SEGS))
    else:
        m_c = margin_m * _COLLISION_GROW + _EPS_M
        allowed = c.buffer(-m_c, COLLISION_QUAD_SEGS)
        nodes = c.buffer(-(m_c + _EPS_M), join_style="mitre", mitre_limit=_MITRE_LIMIT)
        raw = big.difference(c)
    if allowed.is_empty:
        raise NoRouteError(f"inclusion zone '{z.name}' is narrower than twice the margin")
    return _Shape(z, big.difference(allowed), raw, None if nodes.is_empty else nodes.boundary)


def _ring_points(g: BaseGeometry | None) -> list[PointNE]:
    if g is None or g.is_empty:
        return []
    xy = shapely.get_coordinates(g)
    return [(float(a), float(b)) for a, b in xy]


class RoutePlanner:
    """The visibility graph of one set of zones at one margin, altitude and GNSS cost."""

    def __init__(
        self,
        zones: Sequence[Zone],
        *,
        margin_m: float,
        altitude_m: float = 0.0,
        gnss_cost: GnssCostMap | None = None,
        weight: float = 0.0,
    ) -> None:
        if not (math.isfinite(margin_m) and margin_m >= 0.0):
            raise ValueError(f"margin_m must be >= 0, got {margin_m!r}")
        if not (math.isfinite(weight) and weight >= 0.0):
            raise ValueError(f"weight must be >= 0, got {weight!r}")
        self.zones = tuple(zones)
        self.margin_m = margin_m
        self.altitude_m = altitude_m
        self.gnss_cost = gnss_cost
        self.weight = weight
        self._shapes = [_zone_shape(z, margin_m) for z in self.zones]
        for sh in self._shapes:
            shapely.prepare(sh.collision)
            shapely.prepare(sh.raw)
        self._tree = shapely.STRtree([sh.collision for sh in self._shapes])
        pts: list[PointNE] = []
        for s in self._shapes:
            pts.extend(_ring_points(s.node_ring))
        if gnss_cost is not None and weight > 0.0:
            pts.extend(gnss_cost.nodes_ne)
        cand = np.asarray(pts, dtype=float).reshape(-1, 2)
        if cand.shape[0]:
            cand = np.unique(np.round(cand, 6), axis=0)
            hit = self._tree.query(shapely.points(cand), predicate="intersects")
            keep = np.ones(cand.shape[0], dtype=bool)
            keep[hit[0]] = False
            cand = cand[keep]
        self.nodes = cand
        n = cand.shape[0]
        iu, ju = np.triu_indices(n, k=1)
        a, b = cand[iu], cand[ju]
        clear = self._clear(a, b, skip=())
        self._static = (iu[clear], ju[clear], self._edge_costs(a[clear], b[clear]))

    # --- geometry -------------------------------------------------------------------------
    def _clear(self, a: np.ndarray, b: np.ndarray, skip: Collection[int]) -> np.ndarray:
        """Which segments a[k]-b[k] avoid every collision shape; shapes in ``skip`` are
        replaced by their raw zone (an end point inside that zone's margin may leave it).

        Bounding boxes first (STRtree), then per shape the zone itself (few vertices: a
        line through it is blocked) and only the rest against the finely rounded buffer."""
        ok = np.ones(a.shape[0], dtype=bool)
        if a.shape[0] == 0:
            return ok
        lines = shapely.linestrings(np.stack((a, b), axis=1))
        li, gi = self._tree.query(lines)
        order = np.argsort(gi, kind="stable")
        li, gi = li[order], gi[order]
        bounds = np.searchsorted(gi, np.arange(len(self._shapes) + 1))
        for k, sh in enumerate(self._shapes):
            sel = li[bounds[k] : bounds[k + 1]]
            if sel.size == 0:
                continue
            hit = shapely.intersects(sh.raw, lines[sel])
            ok[sel[hit]] = False
            if k in skip:
                continue
            rest = sel[~hit]
            if rest.size:
                ok[rest[shapely.intersects(sh.collision, lines[rest])]] = False
        return ok

    def segment_clear(self, a_ne: PointNE, b_ne: PointNE) -> bool:
        """Does the straight segment keep the margin from every zone?"""
        return bool(self._clear(np.asarray([a_ne], float), np.asarray([b_ne], float), ())[0])

    def _edge_costs(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        length = np.hypot(*(b - a).T)
        m = self.gnss_cost
        if m is None or self.weight == 0.0 or a.shape[0] == 0:
            return length
        # k equal sub-segments of <= SAMPLE_STEP_M per edge, excess at their midpoints
        k = np.maximum(np.ceil(length / SAMPLE_STEP_M).astype(np.int64), 1)
        edge = np.repeat(np.arange(a.shape[0]), k)
        start = np.cumsum(k) - k
        t = (np.arange(edge.size) - start[edge] + 0.5) / k[edge]
        p = a[edge] + (b[edge] - a[edge]) * t[:, None]
        mean_excess = np.add.reduceat(m.excess(p, self.altitude_m), start) / k
        return length * (1.0 + self.weight * mean_excess)

    def _end_check(self, p: PointNE, what: str) -> list[int]:
        """Refuse an end inside a zone; return the shapes whose margin band holds it."""
        for s in self._shapes:
            z = s.zone
            inside = z.contains_ne(*p)
            if not z.inclusion and inside:
                raise NoRouteError(f"{what} ({p[0]:.1f}, {p[1]:.1f}) is inside zone '{z.name}'")
            if z.inclusion and not inside:
                raise NoRouteError(
                    f"{what} ({p[0]:.1f}, {p[1]:.1f}) is outside inclusion zone '{z.name}'"
                )
        hit = self._tree.query(Point(p), predicate="intersects")
        return [int(i) for i in np.atleast_1d(hit)]

    # --- routing --------------------------------------------------------------------------
    def route(self, start_ne: PointNE, goal_ne: PointNE) -> Route:
        """The cheapest route; NoRouteError if an end is in a zone or nothing connects."""
        s = (float(start_ne[0]), float(start_ne[1]))
        g = (float(goal_ne[0]), float(goal_ne[1]))
        skip_s = self._end_check(s, "start")
        skip_g = self._end_check(g, "goal")
        nodes = self.nodes
        n = nodes.shape[0]
        si, gi = n, n + 1
        rows, cols, costs = [self._static[0]], [self._static[1]], [self._static[2]]
        for idx, p, skip in ((si, s, skip_s), (gi, g, skip_g)):
            pa = np.broadcast_to(np.asarray(p), nodes.shape)
            ok = self._clear(pa, nodes, skip)
            j = np.flatnonzero(ok)
            rows.append(np.full(j.size, idx))
            cols.append(j)
            costs.append(self._edge_costs(pa[ok], nodes[ok]))
        direct = self._clear(np.asarray([s]), np.asarray([g]), sorted(set(skip_s) | set(skip_g)))
        if direct[0]:
            rows.append(np.asarray([si]))
            cols.append(np.asarray([gi]))
            costs.append(self._edge_costs(np.asarray([s]), np.asarray([g])))
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        w = np.maximum(np.concatenate(costs), 1e-9)  # a zero weight would read as no edge
        graph = coo_matrix((np.r_[w, w], (np.r_[r, c], np.r_[c, r])), shape=(n + 2, n + 2))
        dist, pred = dijkstra(graph.tocsr(), indices=si, return_predecessors=True)
        if not math.isfinite(dist[gi]):
            raise NoRouteError(
                f"no route from ({s[0]:.1f}, {s[1]:.1f}) to ({g[0]:.1f}, {g[1]:.1f}) "
                f"keeping {self.margin_m:.1f} m from the zones"
            )
        path = [gi]
        while path[-1] != si:
            path.append(int(pred[path[-1]]))
        path.reverse()
        pts = [s] + [(float(nodes[k, 0]), float(nodes[k, 1])) for k in path[1:-1]] + [g]
        return self._make_route(pts, float(dist[gi]))

    def _make_route(self, pts: list[PointNE], cost: float) -> Route:
        return describe_path(pts, gnss_cost=self.gnss_cost, altitude_m=self.altitude_m, cost=cost)


def describe_path(
    points_ne: Sequence[PointNE],
    *,
    gnss_cost: GnssCostMap | None = None,
    altitude_m: float = 0.0,
    cost: float | None = None,
) -> Route:
    """A polyline as a :class:`Route` (length, HDOP profile); ``cost`` defaults to length."""
    pts = [(float(n), float(e)) for n, e in points_ne]
    if len(pts) < 2:
        raise ValueError("describe_path: need at least two points")
    xy = np.asarray(pts)
    seg = np.hypot(*np.diff(xy, axis=0).T)
    length = float(seg.sum())
    profile: list[tuple[float, float]] = []
    max_hdop = math.nan
    if gnss_cost is not None:
        d, p = _polyline_samples(xy, seg)
        h = gnss_cost.hdop(p, altitude_m)
        profile = [(float(a), float(b)) for a, b in zip(d, h, strict=True)]
        max_hdop = float(h.max())
    return Route(pts, length, profile, max_hdop, len(pts) > 2, length if cost is None else cost)


def _polyline_samples(xy: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances and points every <= SAMPLE_STEP_M along a polyline, both ends included."""
    ds: list[np.ndarray] = []
    ps: list[np.ndarray] = []
    d0 = 0.0
    for i, length in enumerate(seg):
        k = max(1, math.ceil(length / SAMPLE_STEP_M))
        t = np.arange(k) / k
        ds.append(d0 + t * length)
        ps.append(xy[i] + (xy[i + 1] - xy[i]) * t[:, None])
        d0 += float(length)
    ds.append(np.asarray([d0]))
    ps.append(xy[-1:])
    return np.concatenate(ds), np.concatenate(ps)


@lru_cache(maxsize=16)
def _planner(
    zones: tuple[Zone, ...],
    margin_m: float,
    altitude_m: float,
    gnss_cost: GnssCostMap | None,
    weight: float,
) -> RoutePlanner:
    return RoutePlanner(zones, margin_m=margin_m, altitude_m=altitude_m, gnss_cost=gnss_cost,
                        weight=weight)  # fmt: skip


def plan_route(
    start_ne: PointNE,
    goal_ne: PointNE,
    zones: Sequence[Zone],
    *,
    margin_m: float,
    altitude_m: float = 0.0,
    gnss_cost: GnssCostMap | None = None,
    weight: float = 0.0,
) -> Route:
    """The cheapest route from start to goal (metres north/east of home) that keeps
    ``margin_m`` from every exclusion zone and inside every inclusion zone; the graph is
    cached per (zones, margin, altitude, cost map, weight)."""
    planner = _planner(tuple(zones), float(margin_m), float(altitude_m), gnss_cost, float(weight))
    return planner.route(start_ne, goal_ne)


# --- missions ---------------------------------------------------------------------------------

NAV_WAYPOINT: Final = 16
NAV_LOITER_UNLIM: Final = 17
NAV_LOITER_TIME: Final = 19
NAV_RETURN_TO_LAUNCH: Final = 20
NAV_LAND: Final = 21
NAV_TAKEOFF: Final = 22
DO_JUMP: Final = 177
_NAV_POSITION = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF})
_AMSL_FRAMES = frozenset({0, 5})
DETOUR_ACCEPT_M: Final = 1.0
"""Acceptance radius of an inserted corner: the vehicle cuts it by at most this much, so
the route is planned with this much more margin."""


@dataclass(frozen=True)
class _Leg:
    end_index: int
    """Index (in the input) of the item the leg flies to; waypoints go just before it."""
    start_ne: PointNE
    end_ne: PointNE
    template: MissionItem
    """Item whose frame and altitude the inserted waypoints copy."""


def _mission_legs(
    items: Sequence[MissionItem], origin: GeoOrigin, launch_ne: PointNE
) -> list[_Leg]:
    legs: list[_Leg] = []
    prev = launch_ne
    last_pos: MissionItem | None = None
    for i, it in enumerate(items):
        if it.command in _NAV_POSITION:
            if it.x == 0 and it.y == 0 and it.command in (NAV_TAKEOFF, NAV_LAND):
                if it.command == NAV_TAKEOFF:
                    last_pos = it
                continue  # straight up or down where the vehicle is
            n, e, _ = origin.to_ned(it.lat_deg, it.lon_deg, origin.alt_m)
            tmpl = it if it.command != NAV_LAND or last_pos is None else last_pos
            legs.append(_Leg(i, prev, (n, e), tmpl))
            prev = (n, e)
            if it.command != NAV_LAND:
                last_pos = it
        elif it.command == NAV_RETURN_TO_LAUNCH and last_pos is not None:
            legs.append(_Leg(i, prev, launch_ne, last_pos))
            prev = launch_ne
    return legs


def mission_path_ne(
    items: Sequence[MissionItem], origin: GeoOrigin, launch_ne: PointNE = (0.0, 0.0)
) -> list[PointNE]:
    """The horizontal path a mission flies (launch, each position item, RTL to launch), in
    list order (DO_JUMP loops are not unrolled)."""
    legs = _mission_legs(items, origin, launch_ne)
    return [launch_ne] + [leg.end_ne for leg in legs]


def _height_above_home(it: MissionItem, origin: GeoOrigin) -> float:
    return it.z - origin.alt_m if it.frame in _AMSL_FRAMES else it.z


def reroute_mission(
    items: Sequence[MissionItem],
    zones: Sequence[Zone],
    origin: GeoOrigin,
    *,
    margin_m: float,
    legs: Collection[int] | None = None,
    gnss_cost: GnssCostMap | None = None,
    weight: float = 0.0,
    launch_ne: PointNE = (0.0, 0.0),
    acceptance_m: float = DETOUR_ACCEPT_M,
) -> tuple[MissionItem, ...]:
    """The mission with NAV_WAYPOINTs inserted before the end of each rerouted leg.

    ``legs``: sequence numbers of the items ending the legs to route (None: every leg whose
    straight line comes within the margin of a zone). A leg starts at the previous item with
    a position (``launch_ne`` for the first; RTL flies to it). Inserted waypoints copy the
    frame and altitude of the leg's end (the previous position item's for LAND and RTL),
    have ``acceptance_m`` radius and the route keeps ``margin_m + acceptance_m``; items are
    renumbered and DO_JUMP targets follow their item. A leg reached by a DO_JUMP is routed
    from the item before it in the list, not from the jump. NoRouteError names the item."""
    src = tuple(items)
    m = margin_m + acceptance_m
    inserts: dict[int, list[MissionItem]] = {}
    for leg in _mission_legs(src, origin, launch_ne):
        seq = src[leg.end_index].seq
        alt = _height_above_home(leg.template, origin)
        planner = _planner(tuple(zones), float(m), float(alt), gnss_cost, float(weight))
        if legs is None:
            if planner.segment_clear(leg.start_ne, leg.end_ne):
                continue
        elif seq not in legs:
            continue
        try:
            route = planner.route(leg.start_ne, leg.end_ne)
        except NoRouteError as exc:
            raise NoRouteError(f"mission item {seq}: {exc}") from None
        t = leg.template
        new: list[MissionItem] = []
        for n, e in route.points_ne[1:-1]:
            lat, lon, _ = origin.to_geodetic(n, e, 0.0)
            new.append(MissionItem(0, t.frame, NAV_WAYPOINT, 0, 1, 0.0, acceptance_m, 0.0,
                                   math.nan, round(lat * 1e7), round(lon * 1e7), t.z,
                                   MISSION_TYPE_MISSION))  # fmt: skip
        if new:
            inserts[leg.end_index] = new
    out: list[MissionItem] = []
    new_index: dict[int, int] = {}
    for i, it in enumerate(src):
        out.extend(inserts.get(i, ()))
        new_index[it.seq] = len(out)
        out.append(it)
    result = []
    for k, it in enumerate(out):
        p1 = it.param1
        if it.command == DO_JUMP and int(p1) in new_index:
            p1 = float(new_index[int(p1)])
        result.append(replace(it, seq=k, current=1 if k == 0 else 0, param1=p1))
    return tuple(result)
