"""Fire spread over a grid: the stencil of moves and the arrival times (Dijkstra).

Arrival time = minimum travel time over the cells, on a graph whose edges are the stencil's
moves with the travel time of the spread ellipse in their direction (scipy.sparse.csgraph);
a move never jumps over a cell that cannot burn, nor slips between two touching ones.
sim/fire.py's :class:`~sim.fire.FireModel` builds the per-cell ellipses and asks here.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

STENCIL_RADIUS = 5
"""Moves up to 5 cells away (80 directions): see stencil() and docs/fire_model.md."""
_START_OFFSET_S = 1.0
"""Added to the super-source edges: a sparse graph cannot hold a zero-weight edge."""


@dataclass(frozen=True, slots=True)
class StencilStep:
    """One stencil move (dr, dc) and the cells its straight segment crosses."""

    dr: int
    dc: int
    cells: tuple[tuple[int, int, float], ...]
    """(row offset, column offset, fraction of the segment's length in that cell)."""
    corners: tuple[tuple[int, int, int, int], ...]
    """Grid vertices the segment passes through, as the two cells beside it there (at
    least one of them must burn, or fire would slip between two touching barrier cells)."""


def _step(dr: int, dc: int) -> StencilStep:
    """Walk the segment from cell centre (0, 0) to (dr, dc) across the cell boundaries
    (at half-integers), splitting its length between the cells it passes through."""
    cuts = {0.0, 1.0}
    for d in (dr, dc):
        for m in range(-abs(d), abs(d) + 1):
            s = (m + 0.5) / d if d else -1.0
            if 0.0 < s < 1.0:
                cuts.add(round(s, 12))
    ss = sorted(cuts)
    cells: list[tuple[int, int, float]] = []
    for s0, s1 in itertools.pairwise(ss):
        mid = 0.5 * (s0 + s1)
        cell = (round(mid * dr), round(mid * dc))
        if cells and cells[-1][:2] == cell:
            cells[-1] = (*cell, cells[-1][2] + s1 - s0)
        else:
            cells.append((*cell, s1 - s0))
    corners = []
    for a, b in itertools.pairwise(cells):
        if a[0] != b[0] and a[1] != b[1]:  # a diagonal hop: the segment met a vertex
            corners.append((b[0], a[1], a[0], b[1]))
    return StencilStep(dr, dc, tuple(cells), tuple(corners))


def stencil(radius: int) -> tuple[StencilStep, ...]:
    """All moves (dr, dc) with max(|dr|, |dc|) <= radius and gcd 1: radius 1 is the
    8-neighbour stencil, 2 the 16-neighbour one, 5 has 80 moves (directions at most
    11.3 deg apart next to the axes, closer elsewhere). A wind-driven ellipse seen from
    its rear focus is narrow, so the coarse stencils cut it badly: at 8 m/s wind over
    grass (L/B 4.7) radius 2 burns 49 % of the exact ellipse's area, radius 5 96 %."""
    return tuple(
        _step(dr, dc)
        for dr in range(-radius, radius + 1)
        for dc in range(-radius, radius + 1)
        if (dr, dc) != (0, 0) and math.gcd(dr, dc) == 1
    )


@functools.lru_cache(maxsize=8)
def cached_stencil(radius: int) -> tuple[StencilStep, ...]:
    """stencil(radius), built once per radius (every FireModel of a run shares it)."""
    if radius < 1:
        raise ValueError(f"stencil_radius must be >= 1, got {radius}")
    return stencil(radius)


def shifted(a: NDArray[np.float64], dr: int, dc: int, fill: float) -> NDArray[np.float64]:
    """b[r, c] = a[r + dr, c + dc], ``fill`` outside the grid."""
    out = np.full_like(a, fill)
    rows, cols = a.shape
    out[max(0, -dr) : rows - max(0, dr), max(0, -dc) : cols - max(0, dc)] = a[
        max(0, dr) : rows + min(0, dr), max(0, dc) : cols + min(0, dc)
    ]
    return out


def arrival_times(
    steps: tuple[StencilStep, ...],
    cell_m: float,
    burnable: NDArray[np.bool_],
    r0: NDArray[np.float64],
    head: NDArray[np.float64],
    ecc: NDArray[np.float64],
    bearing: NDArray[np.float64],
    start: dict[int, float],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Minimum travel time (s) from the ignition cells ``start`` (flat index row * cols +
    col -> ignition time, s) over the moves ``steps`` (Dijkstra), and the ray rate (m/s)
    into each reached cell (the edge length over the edge's travel time). ``r0``, ``head``
    (m/s), ``ecc`` and ``bearing`` (rad) are the per-cell spread ellipses."""
    rows, cols = r0.shape
    n = rows * cols
    ok = burnable
    with np.errstate(divide="ignore", invalid="ignore"):
        slow = np.where(ok, 1.0 / (head * (1.0 - ecc)), 0.0)
    src_l: list[NDArray[np.int64]] = []
    dst_l: list[NDArray[np.int64]] = []
    w_l: list[NDArray[np.float64]] = []
    idx = np.arange(n, dtype=np.int64).reshape(rows, cols)
    okf = ok.astype(np.float64)
    for st in steps:
        theta = math.atan2(st.dc, st.dr)
        length = cell_m * math.hypot(st.dr, st.dc)
        # travel time per metre in this direction, inf where nothing burns
        inv = np.where(ok, (1.0 - ecc * np.cos(theta - bearing)) * slow, np.inf)
        cost = np.zeros((rows, cols))
        for cr, cc, f in st.cells:
            cost += f * shifted(inv, cr, cc, np.inf)
        for ar, ac, br, bc in st.corners:
            side = shifted(okf, ar, ac, 0.0) + shifted(okf, br, bc, 0.0)
            cost[side == 0.0] = np.inf
        r, cidx = np.nonzero(np.isfinite(cost))
        if r.size == 0:
            continue
        src_l.append(idx[r, cidx])
        dst_l.append(idx[r + st.dr, cidx + st.dc])
        w_l.append(length * cost[r, cidx])
    arrival = np.full((rows, cols), np.inf)
    rate = np.zeros((rows, cols))
    if not start:
        return arrival, rate
    src_l.append(np.full(len(start), n, dtype=np.int64))
    dst_l.append(np.fromiter(start, dtype=np.int64))
    w_l.append(np.fromiter(start.values(), dtype=np.float64) + _START_OFFSET_S)
    src = np.concatenate(src_l)
    dst = np.concatenate(dst_l)
    weight = np.concatenate(w_l)
    graph = csr_array((weight, (src, dst)), shape=(n + 1, n + 1))
    dist, pred = dijkstra(graph, directed=True, indices=n, return_predecessors=True)
    dist = dist[:n]
    pred = pred[:n]
    reached = np.isfinite(dist)
    arrival.flat[reached] = dist[reached] - _START_OFFSET_S
    # ray rate into each reached cell from its predecessor (ignition cells: no-wind rate)
    cells = np.nonzero(reached & (pred != n) & (pred >= 0))[0]
    pc = pred[cells]
    dn = (cells // cols - pc // cols) * cell_m
    de = (cells % cols - pc % cols) * cell_m
    rate.flat[cells] = np.hypot(dn, de) / (dist[cells] - dist[pc])
    first = np.nonzero(reached & (pred == n))[0]
    rate.flat[first] = r0.flat[first]
    return arrival, rate
