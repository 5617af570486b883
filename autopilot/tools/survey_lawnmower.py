"""Lawnmower coverage of a polygon: boustrophedon lines at a camera swath's spacing, the area
split into cells around concave corners and holes (exclusion zones cut out), the cells
visited in the order that minimises the transit (Held-Karp up to a few cells)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from autopilot.navigation.zones import Zone, union_of_exclusions
from autopilot.tools.survey_exclusions import avoid_exclusions
from autopilot.tools.survey_geometry import TOL_M, PointNE, line_spacing_m, path_length_m

MIN_SEGMENT_M = 0.5
"""Survey line pieces shorter than this (a line grazing a vertex) are not flown."""


def min_width_bearing(polygon: BaseGeometry) -> tuple[float, float]:
    """(bearing_rad in [0, π), width_m): the direction of lines that minimises their count.

    The minimum width of a convex hull is attained with one hull edge flush to a caliper
    (rotating calipers), so trying every hull edge is exact.
    """
    hull = polygon.convex_hull
    if not isinstance(hull, Polygon):
        raise ValueError("the area has no extent (fewer than three distinct corners)")
    pts = np.asarray(hull.exterior.coords)[:-1]
    best = (0.0, math.inf)
    for i in range(len(pts)):
        d = pts[(i + 1) % len(pts)] - pts[i]
        length = float(np.hypot(*d))
        if length < TOL_M:
            continue
        u = d / length
        width = float(np.abs((pts - pts[i]) @ np.array([-u[1], u[0]])).max())
        if width < best[1] - 1e-9:
            best = (math.atan2(u[1], u[0]) % math.pi, width)
    return best


@dataclass(frozen=True)
class Lawnmower:
    """A planned coverage pattern and what it achieves."""

    waypoints_ne_m: tuple[PointNE, ...]
    """Flight order: each survey line's start and end (extended by the turn-around)."""
    lines_ne_m: tuple[tuple[PointNE, PointNE], ...]
    """The survey lines as flown (start, end), inside the area, without the extension."""
    swath_width_m: float
    line_spacing_m: float
    sweep_bearing_rad: float
    area: BaseGeometry
    """The polygon actually covered: the requested one minus the exclusion margins."""
    coverage_fraction: float
    """Area of (union of the swaths ∩ area) / area of the area."""
    path_length_m: float
    """From the first waypoint to the last, connecting legs included."""

    def swaths(self) -> BaseGeometry:
        """The ground the camera sees along the survey lines (flat-ended rectangles)."""
        return swath_union(self.lines_ne_m, self.swath_width_m)


def swath_union(lines: Sequence[tuple[PointNE, PointNE]], width_m: float) -> BaseGeometry:
    rects = [LineString(seg).buffer(0.5 * width_m, cap_style="flat") for seg in lines]
    return shapely.union_all(rects)


def _segments(area_rot: BaseGeometry, y: float, x0: float, x1: float) -> list[tuple[float, float]]:
    cut = LineString([(x0 - 1.0, y), (x1 + 1.0, y)]).intersection(area_rot)
    out: list[tuple[float, float]] = []
    for g in getattr(cut, "geoms", [cut]):
        if isinstance(g, LineString) and g.length >= MIN_SEGMENT_M:
            xs = [c[0] for c in g.coords]
            out.append((min(xs), max(xs)))
    return sorted(out)


def _cells(lines: list[list[tuple[float, float]]]) -> list[list[tuple[int, float, float]]]:
    """Boustrophedon decomposition: consecutive line pieces that overlap one-to-one in the
    along-line direction belong to one cell; a split or a merge (concave corner, hole)
    starts new cells, so back-and-forth flight never crosses outside the area."""
    cells: list[list[tuple[int, float, float]]] = []
    open_: dict[int, int] = {}
    prev: list[tuple[float, float]] = []

    def overlap(p: tuple[float, float], q: tuple[float, float]) -> bool:
        return min(p[1], q[1]) - max(p[0], q[0]) > 0.0

    for k, segs in enumerate(lines):
        new_open: dict[int, int] = {}
        for j, s in enumerate(segs):
            above = [i for i, p in enumerate(prev) if overlap(s, p)]
            if len(above) == 1 and above[0] in open_:
                below = [jj for jj, q in enumerate(segs) if overlap(q, prev[above[0]])]
                if below == [j]:
                    cid = open_[above[0]]
                    cells[cid].append((k, s[0], s[1]))
                    new_open[j] = cid
                    continue
            cells.append([(k, s[0], s[1])])
            new_open[j] = len(cells) - 1
        open_, prev = new_open, segs
    return cells


EXACT_ORDER_MAX_CELLS = 7
"""Up to this many cells the visiting order is optimal (Held-Karp over cells and entry
corners, ~0.1 s at 7); beyond, nearest entry first."""

Seg = tuple[PointNE, PointNE]


def _cell_path(
    cell: list[tuple[int, float, float]], ys: list[float], from_first: bool, left: bool
) -> list[Seg]:
    """The cell flown back and forth from one of its four corners."""
    out: list[Seg] = []
    for k, a, b in cell if from_first else cell[::-1]:
        out.append(((a, ys[k]), (b, ys[k])) if left else ((b, ys[k]), (a, ys[k])))
        left = not left
    return out


def _order_cells(
    cells: list[list[tuple[int, float, float]]], ys: list[float], start: PointNE
) -> list[Seg]:
    """Visit order and entry corner of every cell minimising the transit between cells,
    from ``start`` and back to it (the vehicle returns home)."""
    if not cells:
        return []
    opts = [
        [_cell_path(c, ys, f, lft) for f in (True, False) for lft in (True, False)] for c in cells
    ]

    def dist(p: PointNE, q: PointNE) -> float:
        return math.hypot(q[0] - p[0], q[1] - p[1])

    n = len(cells)
    if n > EXACT_ORDER_MAX_CELLS:
        todo, pos, greedy = set(range(n)), start, []
        while todo:
            c, o = min(
                ((c, o) for c in todo for o in range(4)),
                key=lambda co: dist(pos, opts[co[0]][co[1]][0][0]),
            )
            todo.discard(c)
            greedy.extend(opts[c][o])
            pos = greedy[-1][1]
        return greedy
    inf = math.inf
    full = (1 << n) - 1
    cost = [[[inf] * 4 for _ in range(n)] for _ in range(1 << n)]
    prev: dict[tuple[int, int, int], tuple[int, int]] = {}
    for c in range(n):
        for o in range(4):
            cost[1 << c][c][o] = dist(start, opts[c][o][0][0])
    for mask in range(1, 1 << n):
        for c in range(n):
            if not mask >> c & 1:
                continue
            for o in range(4):
                here = cost[mask][c][o]
                if here == inf:
                    continue
                end = opts[c][o][-1][1]
                for c2 in range(n):
                    if mask >> c2 & 1:
                        continue
                    m2 = mask | 1 << c2
                    for o2 in range(4):
                        v = here + dist(end, opts[c2][o2][0][0])
                        if v < cost[m2][c2][o2] - 1e-9:
                            cost[m2][c2][o2] = v
                            prev[(m2, c2, o2)] = (c, o)
    _, c, o = min(
        (cost[full][c][o] + dist(opts[c][o][-1][1], start), c, o)
        for c in range(n)
        for o in range(4)
    )
    order: list[tuple[int, int]] = []
    mask = full
    while True:
        order.append((c, o))
        back = prev.get((mask, c, o))
        if back is None:
            break
        mask &= ~(1 << c)
        c, o = back
    out: list[Seg] = []
    for c, o in reversed(order):
        out.extend(opts[c][o])
    return out


def lawnmower(
    polygon: Polygon,
    swath_width_m: float,
    overlap: float,
    *,
    bearing_rad: float | None = None,
    zones: Sequence[Zone] = (),
    margin_m: float = 5.0,
    turnaround_m: float = 0.0,
    start_ne_m: PointNE = (0.0, 0.0),
) -> Lawnmower:
    """Cover ``polygon`` minus the exclusion ``zones`` (grown by ``margin_m``).

    Lines run along ``bearing_rad`` (clockwise from north; default: the minimum-width
    direction of the area) and are placed symmetrically across the area with the outer
    swath edges inside or on its boundary: n = ceil((W - w) / s) + 1 lines for an area W
    wide, swath w, spacing s. ``turnaround_m`` extends each line beyond both ends so the
    vehicle is straight and at speed over the area. Connecting legs that would cross a
    zone are bent around it (:func:`avoid_exclusions`).
    """
    if not swath_width_m > 0.0:
        raise ValueError(f"swath width {swath_width_m:g} m must be > 0")
    if turnaround_m < 0.0:
        raise ValueError(f"turn-around {turnaround_m:g} m must be >= 0")
    spacing = line_spacing_m(swath_width_m, overlap)
    area: BaseGeometry = polygon
    if any(not z.inclusion for z in zones):
        area = polygon.difference(union_of_exclusions(zones, margin_m))
    if area.is_empty or area.area <= 0.0:
        raise ValueError("nothing to cover: the polygon lies inside the exclusion zones")
    if bearing_rad is None:
        bearing_rad, _ = min_width_bearing(area)
    rot = affinity.rotate(area, -bearing_rad, origin=(0.0, 0.0), use_radians=True)
    x0, y0, x1, y1 = rot.bounds
    width = y1 - y0
    n = 1 if width <= swath_width_m else math.ceil((width - swath_width_m) / spacing - 1e-9) + 1
    mid = 0.5 * (y0 + y1)
    ys = [mid + (k - 0.5 * (n - 1)) * spacing for k in range(n)]
    lines = [_segments(rot, y, x0, x1) for y in ys]
    c, s = math.cos(-bearing_rad), math.sin(-bearing_rad)
    start_rot = (c * start_ne_m[0] - s * start_ne_m[1], s * start_ne_m[0] + c * start_ne_m[1])
    segs_rot = _order_cells(_cells(lines), ys, start_rot)
    if not segs_rot:
        raise ValueError("the area is too thin for one survey line")

    cb, sb = math.cos(bearing_rad), math.sin(bearing_rad)

    def back(p: PointNE) -> PointNE:
        return (cb * p[0] - sb * p[1], sb * p[0] + cb * p[1])

    segs = [(back(p), back(q)) for p, q in segs_rot]
    wps: list[PointNE] = []
    for (pa, pb), (qa, qb) in zip(segs_rot, segs, strict=True):
        sign = 1.0 if pb[0] >= pa[0] else -1.0
        wps.append(back((pa[0] - sign * turnaround_m, pa[1])) if turnaround_m > 0 else qa)
        wps.append(back((pb[0] + sign * turnaround_m, pb[1])) if turnaround_m > 0 else qb)
    if zones:
        wps = [(p[0], p[1]) for p in avoid_exclusions(wps, zones, margin_m)[0]]
    cover = swath_union(segs, swath_width_m).intersection(area).area / area.area
    return Lawnmower(
        waypoints_ne_m=tuple(wps),
        lines_ne_m=tuple(segs),
        swath_width_m=swath_width_m,
        line_spacing_m=spacing,
        sweep_bearing_rad=bearing_rad,
        area=area,
        coverage_fraction=float(cover),
        path_length_m=path_length_m(wps),
    )
