"""Satellite geometry seen from a point: the sky view past obstacles and the DOP it gives.

Pure maths shared by the simulated receiver (``sim.gnss_receiver``: what the antenna sees
on each fix) and the flight stack (its predicted-HDOP map for the planner, computed from
the a-priori map and almanac): one implementation, so for the same map point, sky and
height the prediction equals what the receiver would compute.

Records here are ``@dataclass(init=False)`` with ``Final`` fields and a written-out
``__init__``: mypyc compiles that constructor natively (a dataclass-generated one is an
interpreted call per object, ~0.7 us); mypy keeps the fields read-only, so hashing them
by value (``unsafe_hash``) stays as safe as it was when they were frozen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, NamedTuple

import numpy as np

from autopilot.lib.obstacle_field import LOS_ATTENUATED, LOS_CLEAR, ObstacleField

Vec3 = tuple[float, float, float]
Sky = Sequence[tuple[int, float, float]]
"""(prn, az_rad, el_rad) of satellites above the mask."""


@dataclass(init=False, slots=True, unsafe_hash=True)
class Dop:
    gdop: Final[float]
    pdop: Final[float]
    hdop: Final[float]
    vdop: Final[float]
    tdop: Final[float]

    def __init__(self, gdop: float, pdop: float, hdop: float, vdop: float, tdop: float) -> None:
        self.gdop = gdop
        self.pdop = pdop
        self.hdop = hdop
        self.vdop = vdop
        self.tdop = tdop


class SatelliteInfo(NamedTuple):
    """One tracked satellite (for GPS_STATUS); a NamedTuple because ~10 are made per fix."""

    prn: int
    az_rad: float
    el_rad: float
    snr_db_hz: float
    """Carrier-to-noise density: ~36 dB-Hz at 10 degrees up to ~48 at zenith, -10 through
    canopy (typical of a patch antenna; only reported, not used by the error model)."""
    attenuated: bool


def dop(directions: Sequence[tuple[float, float]]) -> Dop | None:
    """DOPs from (az_rad, el_rad) of the satellites used; None below 4 or when singular.

    Geometry matrix rows (ENU unit vector from receiver to satellite, negated, and 1 for
    the clock): G = [-cos el sin az, -cos el cos az, -sin el, 1]; Q = (G^T G)^-1;
    HDOP = sqrt(Q_ee + Q_nn), VDOP = sqrt(Q_uu), PDOP = sqrt(HDOP^2 + VDOP^2),
    TDOP = sqrt(Q_tt), GDOP = sqrt(PDOP^2 + TDOP^2).

    Plain floats: the 10 sums of G^T G, a 4x4 Cholesky factor L and the diagonal of
    Q = L^-T L^-1 (~10 us, against ~90 us for numpy's inv and condition number on 4x4)."""
    if len(directions) < 4:
        return None
    a00 = a01 = a02 = a03 = a11 = a12 = a13 = a22 = a23 = 0.0
    for az, el in directions:
        ce = math.cos(el)
        x = -ce * math.sin(az)
        y = -ce * math.cos(az)
        z = -math.sin(el)
        a00 += x * x
        a01 += x * y
        a02 += x * z
        a03 += x
        a11 += y * y
        a12 += y * z
        a13 += y
        a22 += z * z
        a23 += z
    a33 = float(len(directions))
    # Cholesky A = L L^T; a pivot that vanishes relative to its diagonal means a singular
    # geometry (e.g. all satellites on one cone about the vertical)
    eps = 1e-9
    if a00 <= eps:
        return None
    l00 = math.sqrt(a00)
    l10, l20, l30 = a01 / l00, a02 / l00, a03 / l00
    p11 = a11 - l10 * l10
    if p11 <= eps * a11:
        return None
    l11 = math.sqrt(p11)
    l21 = (a12 - l20 * l10) / l11
    l31 = (a13 - l30 * l10) / l11
    p22 = a22 - l20 * l20 - l21 * l21
    if p22 <= eps * a22:
        return None
    l22 = math.sqrt(p22)
    l32 = (a23 - l30 * l20 - l31 * l21) / l22
    p33 = a33 - l30 * l30 - l31 * l31 - l32 * l32
    if p33 <= eps * a33:
        return None
    l33 = math.sqrt(p33)
    # W = L^-1 (lower triangular); Q_jj = sum_i W_ij^2
    w00 = 1.0 / l00
    w11 = 1.0 / l11
    w22 = 1.0 / l22
    w33 = 1.0 / l33
    w10 = -l10 * w00 * w11
    w21 = -l21 * w11 * w22
    w20 = -(l20 * w00 + l21 * w10) * w22
    w32 = -l32 * w22 * w33
    w31 = -(l31 * w11 + l32 * w21) * w33
    w30 = -(l30 * w00 + l31 * w10 + l32 * w20) * w33
    qe = w00 * w00 + w10 * w10 + w20 * w20 + w30 * w30
    qn = w11 * w11 + w21 * w21 + w31 * w31
    qu = w22 * w22 + w32 * w32
    qt = w33 * w33
    h2 = qe + qn
    return Dop(
        gdop=math.sqrt(h2 + qu + qt),
        pdop=math.sqrt(h2 + qu),
        hdop=math.sqrt(h2),
        vdop=math.sqrt(qu),
        tdop=math.sqrt(qt),
    )


def _clear_info(prn: int, az: float, el: float) -> SatelliteInfo:
    return SatelliteInfo(prn, az, el, 33.0 + 15.0 * math.sin(el), False)


def _canopy_info(prn: int, az: float, el: float) -> SatelliteInfo:
    return SatelliteInfo(prn, az, el, 23.0 + 15.0 * math.sin(el), True)


def sky_view(world: ObstacleField, sky: Sky, p_ned: Vec3) -> list[SatelliteInfo]:
    """The satellites of ``sky`` whose line of sight from ``p_ned`` is not blocked."""
    out: list[SatelliteInfo] = []
    ray = world.ray_obstruction
    for prn, az, el in sky:
        los = ray(p_ned, az, el)
        if los == LOS_CLEAR:
            out.append(_clear_info(prn, az, el))
        elif los == LOS_ATTENUATED:
            out.append(_canopy_info(prn, az, el))
    return out


class SkySnapshot:
    """One sky (the satellites above the mask, recomputed about once a second) with what
    every fix until the next update would otherwise redo: each satellite's clear and
    through-canopy :class:`SatelliteInfo`, and the DOP of the whole sky and of the last
    set seen. With ~30 satellites of four constellations a fix in open sky then costs
    the ray tests only; :meth:`view` and :meth:`dop_of` equal :func:`sky_view` and
    :func:`dop` exactly (the same objects' values, the same arithmetic)."""

    __slots__ = ("_all", "_all_done", "_all_dop", "_last", "_last_dop", "_rows", "sky")

    def __init__(self, sky: Sky) -> None:
        self.sky = tuple(sky)
        self._rows = tuple(
            (prn, az, el, _clear_info(prn, az, el), _canopy_info(prn, az, el))
            for prn, az, el in self.sky
        )
        self._all = tuple(r[3] for r in self._rows)
        self._all_dop: Dop | None = None
        self._all_done = False
        self._last: tuple[SatelliteInfo, ...] | None = None
        self._last_dop: Dop | None = None

    def view(self, world: ObstacleField, p_ned: Vec3) -> tuple[SatelliteInfo, ...]:
        """The satellites whose line of sight from ``p_ned`` is not blocked (in sky order)."""
        if world.sky_clear_from(p_ned):
            return self._all
        ray = world.ray_obstruction
        out: list[SatelliteInfo] = []
        clear = 0
        for _prn, az, el, c_info, a_info in self._rows:
            los = ray(p_ned, az, el)
            if los == LOS_CLEAR:
                out.append(c_info)
                clear += 1
            elif los == LOS_ATTENUATED:
                out.append(a_info)
        return self._all if clear == len(self._rows) else tuple(out)

    def dop_of(self, seen: tuple[SatelliteInfo, ...]) -> Dop | None:
        """:func:`dop` of ``seen`` (a result of :meth:`view`), cached for the whole sky and
        for the last set: the set changes only when the antenna crosses a shadow's edge."""
        if seen is self._all:
            if not self._all_done:
                self._all_dop = dop([(s.az_rad, s.el_rad) for s in seen])
                self._all_done = True
            return self._all_dop
        if seen != self._last:
            self._last = seen
            self._last_dop = dop([(s.az_rad, s.el_rad) for s in seen])
        return self._last_dop


def map_grid(extent_m: float, step_m: float) -> Sequence[float]:
    """Cell-centre coordinates -extent .. +extent (inclusive when it falls on a step)."""
    if not (extent_m > 0.0 and step_m > 0.0):
        raise ValueError("map_grid: extent_m and step_m must be > 0")
    k = math.floor(extent_m / step_m + 1e-9)
    return [i * step_m for i in range(-k, k + 1)]


def hdop_grid(
    field: ObstacleField, sky: Sky, coords_m: Sequence[float], height_agl_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """HDOP and satellite count at every (north, east) of ``coords_m`` x ``coords_m``.

    Rows run south to north, columns west to east; the antenna is ``height_agl_m`` above
    the terrain. HDOP is NaN where fewer than 4 satellites are seen. One sky for the whole
    grid: across a few kilometres the satellites' directions differ by < 0.01 degree."""
    hd = np.full((len(coords_m), len(coords_m)), np.nan)
    count = np.zeros((len(coords_m), len(coords_m)), dtype=np.int64)
    snap = SkySnapshot(sky)  # the receiver's views and DOP, cached where the sky is open
    for i, n in enumerate(coords_m):
        for j, e in enumerate(coords_m):
            p = (n, e, -(field.terrain_height_m(n, e) + height_agl_m))
            seen = snap.view(field, p)
            count[i, j] = len(seen)
            g = snap.dop_of(seen)
            if g is not None:
                hd[i, j] = g.hdop
    return hd, count
