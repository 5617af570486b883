"""Solid obstacles: the plant's contact with buildings, tree canopy and ridges.

The world's obstacles are vertical prisms (footprint polygon, top height). After every
plant step :meth:`ObstacleContact.update` tests the new position against them:

- over a footprint at or above its top, the top is the ground: :attr:`ground_d_m` is what
  the next plant step takes as its ground plane, so the contact model of ``sim.ground``
  (touchdown levels the vehicle and zeroes its velocity, lift-off needs thrust > weight)
  holds on a roof, a canopy or a ridge exactly as on the field;
- inside a footprint below its top, the vehicle has flown into a wall: it is put back at
  the last position outside (the wall stops it), its horizontal velocity is zeroed, the
  accelerometer feels that stop (the step's velocity change over dt, the impact an IMU
  sees), and the rotors are struck (:attr:`Collision.struck_motor_mask`): a propeller
  that touches a wall breaks, so the vehicle falls.

Every first contact is a :class:`Collision` in :attr:`ObstacleContact.pending` for the
composition root to announce and log; nothing here knows the flight stack.

Cost: a spatial hash of ``CELL_M`` cells over the footprints' bounding boxes, so a step
above every top is one comparison and one elsewhere a float key and a dict lookup (with
the call, ~0.3 us with no obstacles and ~0.8 us among them, ~1-2 % of a tick); only a
cell an obstacle covers tests its polygon. A step moves < 0.1 m at
25 m/s, so testing the end position alone cannot tunnel through a footprint metres wide.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Final

from autopilot.lib.obstacle_field import Obstacle
from autopilot.lib.polygon import point_in_polygon
from sim.plant import PlantState

Vec3 = tuple[float, float, float]

CELL_M: Final = 10.0
"""Spatial hash cell (metres): footprints are tens of metres, a step is centimetres."""
TOP_TOL_M: Final = 1e-6
"""A vehicle resting on a top is at exactly -top (the plant sets d = ground_d)."""
CEILING_MARGIN_M: Final = 1.0
"""Above the highest top by this much nothing can be touched within one step."""
STRUCK_ALL_MOTORS: Final = 0x3F
"""A side impact breaks every propeller (bit i = rotor i+1), as the plant's failure mask."""
REPEAT_AFTER_US: Final = 1_000_000
"""Contact with the same obstacle is reported again only after this long without it."""


@dataclass(frozen=True, slots=True)
class Collision:
    """The first contact with an obstacle (what the links and the log are told)."""

    time_us: int
    obstacle: str
    kind: str
    """The obstacle's kind: 'building', 'canopy' or 'ridge'."""
    contact: str
    """'side' (flew into it: the rotors are struck) or 'top' (came down onto it)."""
    pos_ned_m: Vec3
    speed_m_s: float
    """The vehicle's speed just before the contact."""
    struck_motor_mask: int


class _Solid:
    __slots__ = ("emax", "emin", "is_box", "kind", "name", "nmax", "nmin", "poly", "top_m")

    def __init__(self, obstacle: Obstacle, base_m: float) -> None:
        p = obstacle.polygon_ne_m
        self.name = obstacle.name
        self.kind = obstacle.kind
        self.poly = p
        self.top_m = base_m + obstacle.height_m
        self.nmin = min(v[0] for v in p)
        self.nmax = max(v[0] for v in p)
        self.emin = min(v[1] for v in p)
        self.emax = max(v[1] for v in p)
        self.is_box = len(p) == 4 and all(
            (a[0] == b[0]) != (a[1] == b[1]) for a, b in zip(p, p[1:] + p[:1], strict=True)
        )

    def contains(self, n_m: float, e_m: float) -> bool:
        if not (self.nmin <= n_m <= self.nmax and self.emin <= e_m <= self.emax):
            return False
        return self.is_box or point_in_polygon(n_m, e_m, self.poly)


class ObstacleContact:
    """Tests each plant state against the obstacles; holds the ground for the next step."""

    __slots__ = ("_cells", "_grid", "_last", "ground_d_m", "pending")

    def __init__(
        self,
        obstacles: Sequence[Obstacle],
        terrain_height_m: Callable[[float, float], float],
        cell_m: float = CELL_M,
    ) -> None:
        solids = [_Solid(o, terrain_height_m(*o.polygon_ne_m[0])) for o in obstacles]
        self.ground_d_m = 0.0
        """The ground plane for the next plant step (NED d: minus the top under the vehicle,
        0 for the field)."""
        self.pending: list[Collision] = []
        """New contacts since the composition root last took them."""
        self._last: tuple[str, str, int] = ("", "", -REPEAT_AFTER_US)
        self._cells: dict[float, tuple[_Solid, ...]] = {}
        """Cell index i * stride + j (i north, j east from the grid's corner) -> solids; a
        float key of the same value finds the same entry (equal values hash equal)."""
        self._grid = (0.0, 0.0, cell_m, 0, -math.inf)
        """(n0, e0, cell, stride, ceiling): the grid's south-west corner, cell size, cells
        per row and the highest top + CEILING_MARGIN_M, one tuple to unpack per step."""
        if not solids:
            return
        n0 = min(s.nmin for s in solids)
        e0 = min(s.emin for s in solids)
        stride = int((max(s.emax for s in solids) - e0) // cell_m) + 1
        ceiling = max(s.top_m for s in solids) + CEILING_MARGIN_M
        self._grid = (n0, e0, cell_m, stride, ceiling)
        cells: dict[float, list[_Solid]] = {}
        for s in solids:
            for i in range(int((s.nmin - n0) // cell_m), int((s.nmax - n0) // cell_m) + 1):
                for j in range(int((s.emin - e0) // cell_m), int((s.emax - e0) // cell_m) + 1):
                    cells.setdefault(i * stride + j, []).append(s)
        self._cells = {k: tuple(v) for k, v in cells.items()}

    def update(self, prev: PlantState, s: PlantState, now_us: int, dt_s: float) -> PlantState:
        """The state after contact with any obstacle (``s`` itself when there is none);
        sets :attr:`ground_d_m` for the next step and queues new contacts."""
        if s.on_ground and not prev.on_ground:
            s = _impact(prev, s, dt_s)
        n, e, d = s.pos_ned_m
        n0, e0, size, stride, ceiling = self._grid
        if -d > ceiling:
            self.ground_d_m = 0.0
            return s
        # a float key equals (and hashes as) the int one; a point off the grid maps to
        # no cell or a wrong one, whose solids then reject it exactly: nothing is missed
        cell = self._cells.get(((n - n0) // size) * stride + (e - e0) // size)
        if cell is None:
            self.ground_d_m = 0.0
            return s
        up = -d
        ground = 0.0
        for solid in cell:
            if not solid.contains(n, e):
                continue
            top = solid.top_m
            if up >= top - TOP_TOL_M:
                if -top < ground:
                    ground = -top
                if s.on_ground and not prev.on_ground:
                    self._report(solid, "top", s, prev, now_us, 0)
                continue
            if solid.contains(prev.pos_ned_m[0], prev.pos_ned_m[1]):
                continue  # started inside (a vehicle placed there): nothing to push it out to
            s = _stopped_at_wall(prev, s, dt_s)
            self._report(solid, "side", s, prev, now_us, STRUCK_ALL_MOTORS)
            self.ground_d_m = 0.0
            return s
        self.ground_d_m = ground
        return s

    def _report(
        self, solid: _Solid, contact: str, s: PlantState, prev: PlantState, now_us: int, mask: int
    ) -> None:
        name, last_contact, last_us = self._last
        self._last = (solid.name, contact, now_us)
        if name == solid.name and last_contact == contact and now_us - last_us <= REPEAT_AFTER_US:
            return  # the same contact going on (pushed against the wall while falling)
        vn, ve, vd = prev.vel_ned_m_s
        speed = math.sqrt(vn * vn + ve * ve + vd * vd)
        self.pending.append(
            Collision(now_us, solid.name, solid.kind, contact, s.pos_ned_m, speed, mask)
        )

    def take(self) -> list[Collision]:
        """The contacts queued since the last call (the composition root's inbox)."""
        out, self.pending = self.pending, []
        return out


def _plus_earth_force(s: PlantState, fn: float, fe: float, fd: float) -> Vec3:
    """``s``'s body specific force plus an earth-frame one (rotated by R^T)."""
    qw, qx, qy, qz = s.quat_wxyz
    ax, ay, az = s.accel_body_m_s2
    return (
        ax + (1.0 - 2.0 * (qy * qy + qz * qz)) * fn + 2.0 * (qx * qy + qw * qz) * fe
        + 2.0 * (qx * qz - qw * qy) * fd,
        ay + 2.0 * (qx * qy - qw * qz) * fn + (1.0 - 2.0 * (qx * qx + qz * qz)) * fe
        + 2.0 * (qy * qz + qw * qx) * fd,
        az + 2.0 * (qx * qz + qw * qy) * fn + 2.0 * (qy * qz - qw * qx) * fe
        + (1.0 - 2.0 * (qx * qx + qy * qy)) * fd,
    )  # fmt: skip


def _impact(prev: PlantState, s: PlantState, dt_s: float) -> PlantState:
    """A touchdown (field or top): the constraint stops the vehicle within the step, and
    the accelerometer reads that stop (-v / dt), so an estimator integrating it loses the
    velocity as the body did instead of believing it still falls."""
    vn, ve, vd = prev.vel_ned_m_s
    k = -1.0 / dt_s
    return replace(s, accel_body_m_s2=_plus_earth_force(s, vn * k, ve * k, vd * k))


def _stopped_at_wall(prev: PlantState, s: PlantState, dt_s: float) -> PlantState:
    """``s`` moved back to ``prev``'s horizontal position with no horizontal velocity; the
    accelerometer reads the stop (minus the lost velocity over the step, body frame)."""
    n0, e0, _ = prev.pos_ned_m
    vn, ve, vd = s.vel_ned_m_s
    k = -1.0 / dt_s
    accel = _plus_earth_force(s, vn * k, ve * k, 0.0)
    return replace(
        s, pos_ned_m=(n0, e0, s.pos_ned_m[2]), vel_ned_m_s=(0.0, 0.0, vd), accel_body_m_s2=accel
    )
