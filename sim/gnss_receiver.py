"""A GNSS receiver whose fix is as good or as bad as the sky it sees from where it is.

Each fix: the satellites of the constellation above the elevation mask, minus those whose
line of sight a building, ridge or the terrain blocks (tree canopy only weakens them);
their geometry gives the DOP; the position error is a unit Gauss–Markov process scaled by
UERE x DOP, plus a faster multipath process near reflecting walls, plus a GPS-degraded
area's extra error; fewer than 4 satellites, an outage or jamming give no fix. Fixes come
at ``rate_hz`` and are delivered ``latency_s`` after their measurement, as
:class:`sim.sensors.GnssFix` so the receiver can replace the first simple GNSS model.

The constellation is the scenario's (``[gnss] constellations``; by default GPS, Galileo,
GLONASS and BeiDou, ~30 satellites above the mask in open sky) unless one is passed in.

Cost: the satellites' directions change by ~0.01 degree per second, so the sky (az, el of
every satellite, ~100 us with numpy for 103 satellites) is recomputed once per
``sky_update_s`` into a :class:`SkySnapshot`; a fix then tests only the satellites above
the mask against the world and reuses the snapshot's DOP while the set seen is unchanged
(figures in docs/gnss_model.md).

The satellite geometry (sky view past obstacles, DOP) is :mod:`autopilot.lib.gnss_geometry`,
shared with the flight stack's HDOP prediction; its names are re-exported here.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Final, Protocol

import numpy as np

from autopilot.lib.gnss_geometry import (
    Dop,
    SatelliteInfo,
    Sky,
    SkySnapshot,
    dop,
    hdop_grid,
    map_grid,
    sky_view,
)
from autopilot.msg.sensors import GPS_FIX_TYPE_3D_FIX, GPS_FIX_TYPE_NO_FIX, GnssFix
from sim.gnss_constellation import Constellation, constellation_for
from sim.world import World

if TYPE_CHECKING:
    from sim.plant import PlantState

__all__ = [
    "NO_FIX_ACCURACY_M",
    "NO_FIX_DOP",
    "Dop",
    "GnssReceiver",
    "GnssReceiverParams",
    "GnssSource",
    "SatelliteInfo",
    "Sky",
    "dop",
    "hdop_map",
    "sky_view",
    "write_hdop_png",
]

Vec3 = tuple[float, float, float]

NO_FIX_DOP: Final = 99.99
"""DOP reported without a fix (NMEA's largest); finite so MAVLink packing never fails."""
NO_FIX_ACCURACY_M: Final = 999.0
_SQRT_HALF: Final = math.sqrt(0.5)


@dataclass(frozen=True, slots=True)
class GnssReceiverParams:
    rate_hz: float = 10.0
    latency_s: float = 0.1
    """Receiver + transport delay (PX4's EKF2_GPS_DELAY default is 110 ms)."""
    elevation_mask_deg: float = 10.0
    """u-blox default minimum elevation is 10 degrees (CFG-NAVSPG-INFIL_MINELEV)."""
    uere_m: float = 1.0
    """User equivalent range error, 1 sigma: eph = UERE x HDOP, epv = UERE x VDOP. With
    HDOP ~0.9 in open sky that is ~0.6 m per horizontal axis, the figure the first GNSS
    model (sim.sensors) used; a plain u-blox M8 (2.5 m CEP) corresponds to UERE ~3 m."""
    pos_corr_time_s: float = 30.0
    """Correlation time of the atmospheric / orbit / clock part of the error."""
    multipath_sigma_m: float = 3.0
    """Horizontal 1-sigma multipath error right against a wall taller than the antenna."""
    multipath_decay_m: float = 10.0
    """Multipath exposure falls as exp(-distance / decay) away from a reflector."""
    multipath_corr_time_s: float = 5.0
    """Multipath changes faster than the atmosphere (geometry of reflections)."""
    canopy_uere_factor: float = 3.0
    """Range error of a satellite seen through tree canopy, relative to a clear one."""
    range_rate_sigma_m_s: float = 0.05
    """Doppler range-rate error: velocity sigma per axis = this x DOP (u-blox 0.05 m/s)."""
    max_pdop: float = 20.0
    """Above this PDOP a receiver does not report a fix (geometry too poor)."""
    sky_update_s: float = 1.0
    """How often the satellite directions are recomputed."""

    def __post_init__(self) -> None:
        for name in (
            "rate_hz",
            "uere_m",
            "pos_corr_time_s",
            "multipath_decay_m",
            "multipath_corr_time_s",
            "canopy_uere_factor",
            "max_pdop",
            "sky_update_s",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"GnssReceiverParams.{name} must be > 0, got {v!r}")
        for name in ("latency_s", "multipath_sigma_m", "range_rate_sigma_m_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"GnssReceiverParams.{name} must be >= 0, got {v!r}")
        if not 0.0 <= self.elevation_mask_deg < 90.0:
            raise ValueError("GnssReceiverParams.elevation_mask_deg must be in [0, 90)")


class GnssSource(Protocol):
    """What the vehicle asks for a fix each tick: a :class:`GnssReceiver`, or a wrapper
    around one (``sim.failures.FailingGnss``, a test's glitching receiver; composed, since
    interpreted code cannot subclass the compiled receiver)."""

    def gnss(self, s: PlantState, time_us: int) -> GnssFix | None: ...


class GnssReceiver:
    """One receiver flying through ``world``; nothing here reads a clock."""

    def __init__(
        self,
        params: GnssReceiverParams,
        world: World,
        rng: np.random.Generator,
        constellation: Constellation | None = None,
    ) -> None:
        self.params = params
        self.world = world
        self.constellation = (
            constellation
            if constellation is not None
            else constellation_for(world.scenario.gnss_constellations)
        )
        self._rng = rng
        self._mask_rad = math.radians(params.elevation_mask_deg)
        self._period_us = round(1e6 / params.rate_hz)
        self._latency_us = round(params.latency_s * 1e6)
        self._sky_period_us = round(params.sky_update_s * 1e6)
        self._snapshot = SkySnapshot(())
        self._sky_until_us: int | None = None
        self._next_us: int | None = None
        self._pending: deque[GnssFix] = deque()
        self._wake_us = -1
        z = rng.standard_normal(6).tolist()
        self._slow = z[0:3]
        """Unit-variance Gauss–Markov states (n, e, d) of the slow error."""
        self._mp = z[3:6]
        """Unit-variance Gauss–Markov states of the multipath error."""
        self._last_meas_us: int | None = None
        origin = world.origin
        self._last_pos: Vec3 = (origin.lat_deg, origin.lon_deg, origin.alt_m)
        self.tracked: tuple[SatelliteInfo, ...] = ()
        """Satellites tracked at the last measurement (for GPS_STATUS)."""
        self.last_dop: Dop | None = None
        self.jamming = False
        """The last measurement was inside a jamming area (PX4 reports a jamming state)."""

    # scheduling (the same contract as SensorSuite.gnss) -------------------------------------
    def gnss(self, s: PlantState, time_us: int) -> GnssFix | None:
        """A fix when one is due, else None: drop-in for :meth:`SensorSuite.gnss`."""
        if time_us < self._wake_us:
            return None
        return self.update(s.pos_ned_m, s.vel_ned_m_s, time_us)

    def update(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3, time_us: int) -> GnssFix | None:
        """Measure at ``rate_hz``; return the newest fix whose latency has elapsed."""
        if time_us < self._wake_us:
            return None
        if self._next_us is None:
            self._next_us = time_us
        if time_us >= self._next_us:
            self._pending.append(self.measure(pos_ned_m, vel_ned_m_s, time_us))
            self._next_us += self._period_us
            if self._next_us <= time_us:  # time jumped: resume the cadence from now
                self._next_us = time_us + self._period_us
        fix: GnssFix | None = None
        pending = self._pending
        lat_us = self._latency_us
        while pending and pending[0].time_us + lat_us <= time_us:
            fix = pending.popleft()
        wake = self._next_us
        if pending and pending[0].time_us + lat_us < wake:
            wake = pending[0].time_us + lat_us
        self._wake_us = wake
        return fix

    # one measurement ------------------------------------------------------------------------
    def sky(self, pos_ned_m: Vec3, time_us: int) -> tuple[tuple[int, float, float], ...]:
        """Satellites above the mask (cached for ``sky_update_s``)."""
        return self.snapshot(pos_ned_m, time_us).sky

    def snapshot(self, pos_ned_m: Vec3, time_us: int) -> SkySnapshot:
        """The sky above the mask and its cached views (recomputed every ``sky_update_s``)."""
        until = self._sky_until_us
        if until is None or time_us >= until or time_us < until - self._sky_period_us:
            lat, lon, alt = self.world.origin.to_geodetic(*pos_ned_m)
            az, el = self.constellation.az_el(lat, lon, alt, time_us * 1e-6)
            m = self._mask_rad
            self._snapshot = SkySnapshot(
                [
                    (p, a, e)
                    for p, a, e in zip(
                        self.constellation.prns, az.tolist(), el.tolist(), strict=True
                    )
                    if e > m
                ]
            )
            self._sky_until_us = time_us + self._sky_period_us
        return self._snapshot

    def measure(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3, time_us: int) -> GnssFix:
        """The fix the receiver computes for a true position / velocity at ``time_us``."""
        sp = self.params
        last = self._last_meas_us
        dt = 0.0 if last is None or time_us <= last else (time_us - last) * 1e-6
        self._last_meas_us = time_us
        z = self._rng.standard_normal(9).tolist()
        # unit Gauss–Markov states: x <- phi x + sqrt(1 - phi^2) n keeps unit variance
        phi = math.exp(-dt / sp.pos_corr_time_s)
        q = math.sqrt(1.0 - phi * phi)
        sl = self._slow
        sl[0] = phi * sl[0] + q * z[0]
        sl[1] = phi * sl[1] + q * z[1]
        sl[2] = phi * sl[2] + q * z[2]
        phi = math.exp(-dt / sp.multipath_corr_time_s)
        q = math.sqrt(1.0 - phi * phi)
        mp = self._mp
        mp[0] = phi * mp[0] + q * z[3]
        mp[1] = phi * mp[1] + q * z[4]
        mp[2] = phi * mp[2] + q * z[5]

        world = self.world
        n, e, d = pos_ned_m
        area = world.degraded_area_at(n, e)
        self.jamming = area is not None and area.jamming
        if area is not None and (area.outage or area.jamming):
            self.tracked = ()
            self.last_dop = None
            return self._no_fix(time_us, 0)
        snap = self.snapshot(pos_ned_m, time_us)
        tracked = snap.view(world, pos_ned_m)
        self.tracked = tracked
        used = len(tracked)
        g = snap.dop_of(tracked) if used >= 4 else None
        self.last_dop = g
        if g is None or g.pdop > sp.max_pdop:
            return self._no_fix(time_us, used)

        n_att = sum(1 for s in tracked if s.attenuated)
        uere = sp.uere_m * (1.0 + (sp.canopy_uere_factor - 1.0) * n_att / used)
        base_h = uere * g.hdop
        base_v = uere * g.vdop
        extra2 = area.extra_error_m**2 if area is not None else 0.0
        mpath = sp.multipath_sigma_m * world.multipath_exposure(pos_ned_m, sp.multipath_decay_m)
        slow_h = math.sqrt(base_h * base_h + extra2) * _SQRT_HALF
        slow_v = math.sqrt(base_v * base_v + extra2)
        mp_h = mpath * _SQRT_HALF
        lat, lon, alt = world.origin.to_geodetic(
            n + slow_h * sl[0] + mp_h * mp[0],
            e + slow_h * sl[1] + mp_h * mp[1],
            d + slow_v * sl[2] + mpath * mp[2],
        )
        self._last_pos = (lat, lon, alt)
        vel_scale = sp.range_rate_sigma_m_s * uere / sp.uere_m
        svh = vel_scale * g.hdop * _SQRT_HALF
        svv = vel_scale * g.vdop
        vn, ve, vd = vel_ned_m_s
        vel = (vn + svh * z[6], ve + svh * z[7], vd + svv * z[8])
        return GnssFix(
            time_us=time_us,
            lat_deg=lat,
            lon_deg=lon,
            alt_amsl_m=alt,
            vel_ned_m_s=vel,
            fix_type=GPS_FIX_TYPE_3D_FIX,
            satellites=used,
            eph_m=math.sqrt(base_h * base_h + extra2 + mpath * mpath),
            epv_m=math.sqrt(base_v * base_v + extra2 + mpath * mpath),
            hdop=g.hdop,
            vdop=g.vdop,
            cog_rad=math.atan2(vel[1], vel[0]) % (2.0 * math.pi),
        )

    def _no_fix(self, time_us: int, satellites: int) -> GnssFix:
        """No fix: the last position (consumers must look at fix_type), no velocity."""
        lat, lon, alt = self._last_pos
        return GnssFix(
            time_us=time_us,
            lat_deg=lat,
            lon_deg=lon,
            alt_amsl_m=alt,
            vel_ned_m_s=(0.0, 0.0, 0.0),
            fix_type=GPS_FIX_TYPE_NO_FIX,
            satellites=satellites,
            eph_m=NO_FIX_ACCURACY_M,
            epv_m=NO_FIX_ACCURACY_M,
            hdop=NO_FIX_DOP,
            vdop=NO_FIX_DOP,
            cog_rad=0.0,
        )


# --- the predicted-HDOP map ----------------------------------------------------------------


def hdop_map(
    world: World,
    t_s: float,
    extent_m: float,
    step_m: float,
    *,
    height_agl_m: float = 2.0,
    mask_deg: float = 10.0,
    constellation: Constellation | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted HDOP and satellite count on a square grid about home at sim time ``t_s``
    (the constellation is the scenario's unless one is given).

    Rows run south to north (row i at north = -extent + i step), columns west to east; the
    antenna is ``height_agl_m`` above the terrain. HDOP is NaN where fewer than 4
    satellites are seen. The sky is computed once at home: across a few kilometres the
    satellites' directions differ by less than 0.01 degree."""
    c = (
        constellation
        if constellation is not None
        else constellation_for(world.scenario.gnss_constellations)
    )
    o = world.origin
    sky = c.visible_satellites(o.lat_deg, o.lon_deg, o.alt_m, t_s, mask_deg)
    return hdop_grid(world, sky, map_grid(extent_m, step_m), height_agl_m)


def write_hdop_png(
    path: Path | str,
    world: World,
    hdop: np.ndarray,
    count: np.ndarray,
    extent_m: float,
    title: str = "",
) -> None:
    """Two panels (HDOP, satellites) with obstacle, no-fly and degraded outlines.
    Needs matplotlib (not a runtime dependency of hexsitl)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 6), constrained_layout=True)
    ext = (-extent_m, extent_m, -extent_m, extent_m)  # x = east, y = north
    panels = (
        (hdop, "HDOP (white: no fix)", "viridis", 0.5, 3.0),
        (count, "satellites tracked", "magma", 0.0, float(max(1, count.max()))),
    )
    for ax, (data, label, cmap, vmin, vmax) in zip(axes, panels, strict=True):
        im = ax.imshow(data, origin="lower", extent=ext, cmap=cmap, vmin=vmin, vmax=vmax)
        fig.colorbar(im, ax=ax, shrink=0.8, label=label)
        for ob in world.scenario.obstacles:
            xs = [v[1] for v in ob.polygon_ne_m] + [ob.polygon_ne_m[0][1]]
            ys = [v[0] for v in ob.polygon_ne_m] + [ob.polygon_ne_m[0][0]]
            style = "g-" if ob.kind == "canopy" else "w-"
            ax.plot(xs, ys, style, lw=1.0)
        for a in world.scenario.degraded_areas:
            xs = [v[1] for v in a.polygon_ne_m] + [a.polygon_ne_m[0][1]]
            ys = [v[0] for v in a.polygon_ne_m] + [a.polygon_ne_m[0][0]]
            ax.plot(xs, ys, "c--", lw=1.0)
        for z in world.scenario.no_fly_zones:
            if z.polygon_ne_m is not None:
                xs = [v[1] for v in z.polygon_ne_m] + [z.polygon_ne_m[0][1]]
                ys = [v[0] for v in z.polygon_ne_m] + [z.polygon_ne_m[0][0]]
                ax.plot(xs, ys, "r-", lw=1.2)
            elif z.center_ne_m is not None:
                ax.add_patch(
                    plt.Circle(
                        (z.center_ne_m[1], z.center_ne_m[0]), z.radius_m, fill=False, color="r"
                    )
                )
        ax.plot([0.0], [0.0], "r+", ms=10)
        ax.set_xlabel("east of home (m)")
        ax.set_ylabel("north of home (m)")
        ax.set_xlim(-extent_m, extent_m)
        ax.set_ylim(-extent_m, extent_m)
    if title:
        fig.suptitle(title)
    fig.savefig(str(path), dpi=100)
    plt.close(fig)
