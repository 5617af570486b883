"""GNSS model: the constellation's orbits and sky, DOP of known geometries, the receiver's
satellite count beside obstacles, fix type, error scaling, rate / latency, determinism,
outage and jamming areas, the HDOP map."""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.sensors import GPS_FIX_TYPE_3D_FIX, GPS_FIX_TYPE_NO_FIX, GnssFix
from sim.gnss_constellation import (
    MU_EARTH_M3_S2,
    OMEGA_EARTH_RAD_S,
    Constellation,
    OrbitElements,
    az_el_from,
    combined,
    galileo_constellation,
    geodetic_to_ecef,
    gps_constellation,
    multi_constellation,
)
from sim.gnss_receiver import (
    NO_FIX_DOP,
    GnssReceiver,
    GnssReceiverParams,
    dop,
    hdop_map,
    write_hdop_png,
)
from sim.plant import initial_state
from sim.vehicle_params import DEFAULT_VEHICLE
from sim.world import World, load_scenario, scenario_from_mapping

HOME = PX4_SITL_HOME
GPS = gps_constellation()
RP = GnssReceiverParams()


def box(n0: float, n1: float, e0: float, e1: float) -> list[list[float]]:
    return [[n0, e0], [n0, e1], [n1, e1], [n1, e0]]


def world_of(*obstacles: dict[str, Any], degraded: list[dict[str, Any]] | None = None) -> World:
    home = {"lat_deg": HOME.lat_deg, "lon_deg": HOME.lon_deg, "alt_m": HOME.alt_m}
    data: dict[str, Any] = {"home": home, "obstacles": list(obstacles)}
    if degraded:
        data["gps_degraded"] = degraded
    return World(scenario_from_mapping(data))


OPEN = world_of()
# a 60 m x 60 m block, 50 m tall, its west face at e = 0 from n = -30 to n = 30
TOWER = {"kind": "building", "height_m": 50.0, "polygon_ne_m": box(-30, 30, 0, 60)}


def receiver(
    world: World, seed: int = 1, constellation: Constellation | None = None, **kw: Any
) -> GnssReceiver:
    """The receiver of ``world``'s scenario (four constellations unless it says GPS)."""
    return GnssReceiver(replace(RP, **kw), world, np.random.default_rng(seed), constellation)


# --- constellation -------------------------------------------------------------------------


def eci_from_ecef(p: np.ndarray, t_s: float) -> np.ndarray:
    """Undo the Earth's rotation since the reference epoch (rotation about z by +theta)."""
    th = OMEGA_EARTH_RAD_S * t_s
    c, s = math.cos(th), math.sin(th)
    return np.stack((c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1], p[:, 2]), axis=1)


def test_gps_has_31_satellites_in_6_planes_at_55_degrees() -> None:
    assert len(GPS.prns) == 31
    assert GPS.prns == tuple(range(1, 32))
    t_quarter = GPS.elements[0].period_s / 4.0
    r0 = eci_from_ecef(GPS.positions_ecef(0.0), 0.0)
    r1 = eci_from_ecef(GPS.positions_ecef(t_quarter), t_quarter)
    h = np.cross(r0, r1)  # orbit normal (sin i sin O, -sin i cos O, cos i) times |r0 x r1|
    h /= np.linalg.norm(h, axis=1)[:, None]
    inclination_deg = np.degrees(np.arccos(h[:, 2]))
    assert inclination_deg == pytest.approx(np.full(31, 55.0), abs=1e-6)
    node_deg = np.degrees(np.arctan2(h[:, 0], -h[:, 1])) % 360.0
    planes = sorted({round(float(x), 3) for x in node_deg})
    assert len(planes) == 6
    gaps = np.diff([*planes, planes[0] + 360.0])
    assert gaps == pytest.approx(np.full(6, 60.0), abs=1e-3)


def test_orbit_radius_stays_within_perigee_and_apogee() -> None:
    for t in np.linspace(0.0, 86_400.0, 25):
        r = np.linalg.norm(GPS.positions_ecef(float(t)), axis=1)
        for el, ri in zip(GPS.elements, r, strict=True):
            a, e = el.semi_major_axis_m, el.eccentricity
            assert a * (1 - e) - 50.0 <= ri <= a * (1 + e) + 50.0


def test_circular_orbit_radius_is_exactly_a() -> None:
    c = Constellation((OrbitElements(1, 26_560e3, 0.0, 0.9, 0.3, 0.0, 1.0),))
    for t in (0.0, 1234.5, 40_000.0):
        assert float(np.linalg.norm(c.positions_ecef(t))) == pytest.approx(26_560e3, rel=1e-12)


def test_period_is_11_h_58_min_and_the_orbit_closes() -> None:
    # T = 2 pi sqrt(a^3 / mu) = 2 pi sqrt(26.56e6^3 / 3.986005e14)
    #   = 2 pi sqrt(1.87364e22 / 3.986005e14) = 2 pi sqrt(4.70055e7) = 2 pi x 6856.06
    #   = 43,078 s = 11 h 57 min 58 s
    period = GPS.elements[0].period_s
    assert period == pytest.approx(2 * math.pi * math.sqrt(26_560e3**3 / MU_EARTH_M3_S2))
    assert period == pytest.approx(43_078.0, abs=2.0)
    assert 11 * 3600 + 57 * 60 < period < 11 * 3600 + 59 * 60
    # one period later every satellite is back at the same inertial position
    r0 = eci_from_ecef(GPS.positions_ecef(0.0), 0.0)
    r1 = eci_from_ecef(GPS.positions_ecef(period), period)
    assert np.abs(r1 - r0).max() < 1.0  # metres


def test_positions_agree_with_a_textbook_scalar_propagation() -> None:
    # classical elements -> perifocal -> ECI (R3(-O) R1(-i) R3(-w)) -> ECEF (R3(theta)),
    # Kepler's equation solved by fixed-point iteration to 1e-14
    t = 5_000.0
    got = GPS.positions_ecef(t)
    for k, el in enumerate(GPS.elements):
        n = math.sqrt(MU_EARTH_M3_S2 / el.semi_major_axis_m**3)
        m = el.mean_anomaly_rad + n * t
        ecc = m
        for _ in range(50):
            ecc = m + el.eccentricity * math.sin(ecc)
        a, e = el.semi_major_axis_m, el.eccentricity
        nu = 2 * math.atan2(
            math.sqrt(1 + e) * math.sin(ecc / 2), math.sqrt(1 - e) * math.cos(ecc / 2)
        )
        r = a * (1 - e * math.cos(ecc))
        u = el.arg_perigee_rad + nu
        o, i = el.raan_rad, el.inclination_rad
        x = r * (math.cos(o) * math.cos(u) - math.sin(o) * math.sin(u) * math.cos(i))
        y = r * (math.sin(o) * math.cos(u) + math.cos(o) * math.sin(u) * math.cos(i))
        z = r * math.sin(u) * math.sin(i)
        th = OMEGA_EARTH_RAD_S * t
        xe, ye = math.cos(th) * x + math.sin(th) * y, -math.sin(th) * x + math.cos(th) * y
        # the series Kepler solution is good to ~e^3 / 2 rad (~30 m along the orbit)
        assert math.dist((xe, ye, z), tuple(got[k])) < 100.0


def test_az_el_of_points_straight_up_north_and_east() -> None:
    lat, lon, alt = HOME.lat_deg, HOME.lon_deg, HOME.alt_m
    r = np.array(geodetic_to_ecef(lat, lon, alt))
    la, lo = math.radians(lat), math.radians(lon)
    up = np.array([math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)])
    north = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
    east = np.array([-math.sin(lo), math.cos(lo), 0.0])
    pts = np.stack((r + 2e7 * up, r + 1e6 * north, r + 1e6 * east, r + 1e6 * (north + up)))
    az, el = az_el_from(pts, lat, lon, alt)
    assert math.degrees(el[0]) == pytest.approx(90.0, abs=1e-6)
    assert (math.degrees(az[1]), math.degrees(el[1])) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert (math.degrees(az[2]), math.degrees(el[2])) == pytest.approx((90.0, 0.0), abs=1e-6)
    assert (math.degrees(az[3]), math.degrees(el[3])) == pytest.approx((0.0, 45.0), abs=1e-6)


def test_geodetic_to_ecef_known_points() -> None:
    assert geodetic_to_ecef(0.0, 0.0, 0.0) == pytest.approx((6_378_137.0, 0.0, 0.0))
    # pole: b = a sqrt(1 - e2) = 6,356,752.3 m
    assert geodetic_to_ecef(90.0, 0.0, 0.0)[2] == pytest.approx(6_356_752.3, abs=0.1)


def test_open_sky_sees_8_to_12_satellites_above_10_degrees_most_of_the_day() -> None:
    counts = [
        len(GPS.visible_satellites(HOME.lat_deg, HOME.lon_deg, HOME.alt_m, float(t), 10.0))
        for t in range(0, 86_400, 120)
    ]
    in_range = sum(1 for c in counts if 8 <= c <= 12) / len(counts)
    assert in_range >= 0.9
    assert min(counts) >= 6
    assert all(c <= 14 for c in counts)


def test_start_epoch_shifts_the_sky() -> None:
    late = gps_constellation(start_epoch_s=3_600.0)
    assert np.allclose(late.positions_ecef(0.0), GPS.positions_ecef(3_600.0))


def test_galileo_and_combined() -> None:
    gal = galileo_constellation()
    assert len(gal.prns) == 24 and gal.prns[0] == 201
    # T = 2 pi sqrt(29.6e6^3 / mu) = 50,680 s = 14 h 05 min
    assert gal.elements[0].period_s == pytest.approx(50_680.0, abs=5.0)
    both = combined(GPS, gal)
    seen = both.visible_satellites(HOME.lat_deg, HOME.lon_deg, HOME.alt_m, 0.0, 10.0)
    gps_seen = GPS.visible_satellites(HOME.lat_deg, HOME.lon_deg, HOME.alt_m, 0.0, 10.0)
    assert len(seen) > len(gps_seen)
    with pytest.raises(ValueError, match="unique"):
        combined(GPS, GPS)


# --- DOP -----------------------------------------------------------------------------------


def test_dop_of_zenith_plus_three_on_the_horizon() -> None:
    # rows of G: zenith (0, 0, -1, 1); horizon at az 0, 120, 240: (-sin az, -cos az, 0, 1)
    # G^T G = diag-blocks [[1.5, 0], [0, 1.5]] (e, n) and [[1, -1], [-1, 4]] (u, clock)
    #   sum sin^2 = 0 + 3/4 + 3/4 = 1.5, sum cos^2 = 1 + 1/4 + 1/4 = 1.5, cross terms 0
    # inverse of [[1, -1], [-1, 4]] = [[4, 1], [1, 1]] / 3
    # HDOP = sqrt(2/3 + 2/3) = sqrt(4/3) = 1.1547, VDOP = sqrt(4/3), TDOP = sqrt(1/3),
    # PDOP = sqrt(8/3) = 1.633, GDOP = sqrt(3) = 1.732
    g = dop([(0.0, math.pi / 2), (0.0, 0.0), (2 * math.pi / 3, 0.0), (4 * math.pi / 3, 0.0)])
    assert g is not None
    assert g.hdop == pytest.approx(math.sqrt(4 / 3))
    assert g.vdop == pytest.approx(math.sqrt(4 / 3))
    assert g.tdop == pytest.approx(math.sqrt(1 / 3))
    assert g.pdop == pytest.approx(math.sqrt(8 / 3))
    assert g.gdop == pytest.approx(math.sqrt(3.0))


def test_dop_needs_four_and_a_non_degenerate_geometry() -> None:
    assert dop([(0.0, 1.0), (2.0, 0.5), (4.0, 0.5)]) is None
    # four satellites on one cone about the vertical: up and clock cannot be separated
    cone = [(k * math.pi / 2, math.radians(30.0)) for k in range(4)]
    assert dop(cone) is None


def reference_dop(dirs: list[tuple[float, float]]) -> tuple[float, float]:
    g = np.array(
        [
            [-math.cos(el) * math.sin(az), -math.cos(el) * math.cos(az), -math.sin(el), 1.0]
            for az, el in dirs
        ]
    )
    q = np.linalg.inv(g.T @ g)
    return math.sqrt(q[0, 0] + q[1, 1]), math.sqrt(q[2, 2])


sky_dirs = st.lists(
    st.tuples(st.floats(0.0, 2 * math.pi), st.floats(math.radians(10), math.radians(89))),
    min_size=4,
    max_size=14,
)


@settings(max_examples=200, deadline=None)
@given(sky_dirs)
def test_dop_matches_numpy_inverse(dirs: list[tuple[float, float]]) -> None:
    g = dop(dirs)
    gm = np.array(
        [
            [-math.cos(e) * math.sin(a), -math.cos(e) * math.cos(a), -math.sin(e), 1.0]
            for a, e in dirs
        ]
    )
    if np.linalg.cond(gm.T @ gm) > 1e6:
        return  # near-singular draws: both answers are dominated by rounding
    assert g is not None
    h, v = reference_dop(dirs)
    assert g.hdop == pytest.approx(h, rel=1e-6)
    assert g.vdop == pytest.approx(v, rel=1e-6)


@settings(max_examples=200, deadline=None)
@given(sky_dirs, st.tuples(st.floats(0.0, 2 * math.pi), st.floats(0.2, 1.5)))
def test_one_more_satellite_never_worsens_dop(
    dirs: list[tuple[float, float]], extra: tuple[float, float]
) -> None:
    # G^T G only grows (in the positive-semidefinite order) with a row, so its inverse
    # shrinks, and with it every diagonal element: no DOP can rise
    g0, g1 = dop(dirs), dop([*dirs, extra])
    if g0 is None:
        return
    assert g1 is not None
    for name in ("gdop", "pdop", "hdop", "vdop", "tdop"):
        assert getattr(g1, name) <= getattr(g0, name) * (1 + 1e-9)


# --- receiver ------------------------------------------------------------------------------


def test_open_sky_fix_sees_every_satellite_above_the_mask_and_eph_is_uere_x_hdop() -> None:
    rx = receiver(OPEN)
    t_us = 7_200_000_000  # 2 h
    fix = rx.measure((0.0, 0.0, -2.0), (0.0, 0.0, 0.0), t_us)
    lat, lon, alt = HOME.to_geodetic(0.0, 0.0, -2.0)
    expected = rx.constellation.visible_satellites(
        lat, lon, alt, t_us * 1e-6, RP.elevation_mask_deg
    )
    assert fix.fix_type == GPS_FIX_TYPE_3D_FIX
    # the default receiver tracks GPS + Galileo + GLONASS + BeiDou: at 2 h from Zurich
    # 10 GPS + 6 Galileo + 7 GLONASS + 7 BeiDou = 30 above 10 degrees (GPS alone: 10)
    assert len(rx.constellation.prns) == 31 + 24 + 24 + 24
    assert fix.satellites == len(expected) >= 16
    g = dop([(a, e) for _, a, e in expected])
    assert g is not None
    assert fix.hdop == pytest.approx(g.hdop)
    assert fix.eph_m == pytest.approx(RP.uere_m * g.hdop)  # no multipath in the open
    assert fix.epv_m == pytest.approx(RP.uere_m * g.vdop)
    assert {s.prn for s in rx.tracked} == {p for p, _, _ in expected}


def test_satellite_count_drops_beside_a_tall_obstacle_and_recovers_in_the_open() -> None:
    # the required test: walk at 2 m height along n = 0 from e = -200 toward the
    # tower's west face (e = 0), stop 2 m short, and walk back out. The face hides the
    # whole eastern half of the sky below atan(48 / 2) = 87.6 deg (all but satellites
    # within atan(2 / 30) = 3.8 deg of north or south, which pass beside the 60 m face: the
    # GPS sky of these hours has none there).
    w = world_of(TOWER)
    for hour in (0, 5, 11, 17):
        rx = receiver(w, constellation=GPS)
        t0 = hour * 3_600_000_000
        counts: dict[float, int] = {}
        for k, e in enumerate([-200.0, -100.0, -50.0, -20.0, -2.0, -20.0, -50.0, -200.0]):
            fix = rx.measure((0.0, e, -2.0), (0.0, 0.0, 0.0), t0 + k * 100_000)
            counts.setdefault(e, fix.satellites)
            if k > 4:  # on the way back: the same count as on the way in
                assert fix.satellites == counts[e]
        open_sky = counts[-200.0]
        lat, lon, alt = HOME.to_geodetic(0.0, -200.0, -2.0)
        sky = rx.constellation.visible_satellites(lat, lon, alt, t0 * 1e-6, 10.0)
        east_half = sum(1 for _, az, _ in sky if 0.0 < az < math.pi)
        assert open_sky == len(sky)
        assert counts[-2.0] <= open_sky - east_half  # at the wall: the east is gone
        assert counts[-2.0] <= open_sky - 2
        assert counts[-200.0] >= counts[-50.0] >= counts[-20.0] >= counts[-2.0]


def test_fewer_than_four_satellites_gives_no_fix() -> None:
    # a 10 m x 10 m courtyard between 100 m walls: from its centre a satellite must be above
    # atan(100 / 5) = 87 deg (toward a wall) .. atan(100 / 7.07) = 86 deg (a corner)
    walls = [
        {"kind": "building", "height_m": 100.0, "polygon_ne_m": box(-30, -5, -30, 30)},
        {"kind": "building", "height_m": 100.0, "polygon_ne_m": box(5, 30, -30, 30)},
        {"kind": "building", "height_m": 100.0, "polygon_ne_m": box(-5, 5, -30, -5)},
        {"kind": "building", "height_m": 100.0, "polygon_ne_m": box(-5, 5, 5, 30)},
    ]
    rx = receiver(world_of(*walls))
    first = rx.measure((100.0, 100.0, -2.0), (1.0, 0.0, 0.0), 0)  # in the open
    assert first.fix_type == GPS_FIX_TYPE_3D_FIX
    fix = rx.measure((0.0, 0.0, -2.0), (1.0, 0.0, 0.0), 100_000)
    assert fix.satellites < 4
    assert fix.fix_type == GPS_FIX_TYPE_NO_FIX
    assert fix.hdop == NO_FIX_DOP
    assert fix.vel_ned_m_s == (0.0, 0.0, 0.0)
    assert (fix.lat_deg, fix.lon_deg) == (first.lat_deg, first.lon_deg)  # last known
    assert rx.last_dop is None


def test_outage_and_jamming_areas() -> None:
    areas = [
        {"name": "tunnel", "polygon_ne_m": box(0, 10, 0, 10), "outage": True},
        {"name": "jammer", "polygon_ne_m": box(20, 30, 0, 10), "jamming": True},
        {"name": "noisy", "polygon_ne_m": box(40, 50, 0, 10), "extra_error_m": 4.0},
    ]
    rx = receiver(world_of(degraded=areas))
    t = 3_600_000_000
    out = rx.measure((5.0, 5.0, -2.0), (0.0, 0.0, 0.0), t)
    assert (out.fix_type, out.satellites, rx.jamming) == (GPS_FIX_TYPE_NO_FIX, 0, False)
    jam = rx.measure((25.0, 5.0, -2.0), (0.0, 0.0, 0.0), t + 100_000)
    assert (jam.fix_type, jam.satellites, rx.jamming) == (GPS_FIX_TYPE_NO_FIX, 0, True)
    noisy = rx.measure((45.0, 5.0, -2.0), (0.0, 0.0, 0.0), t + 200_000)
    assert noisy.fix_type == GPS_FIX_TYPE_3D_FIX and not rx.jamming
    # eph = sqrt((UERE HDOP)^2 + extra^2)
    assert noisy.eph_m == pytest.approx(math.hypot(RP.uere_m * noisy.hdop, 4.0))
    clear = rx.measure((-45.0, 5.0, -2.0), (0.0, 0.0, 0.0), t + 300_000)
    assert clear.eph_m == pytest.approx(RP.uere_m * clear.hdop)


def test_canopy_keeps_the_satellites_but_inflates_the_error() -> None:
    trees = {"kind": "canopy", "height_m": 20.0, "polygon_ne_m": box(-100, 100, -100, 100)}
    rx = receiver(world_of(trees), multipath_sigma_m=0.0)
    t = 3_600_000_000
    under = rx.measure((0.0, 0.0, -2.0), (0.0, 0.0, 0.0), t)
    assert all(s.attenuated for s in rx.tracked)
    above = rx.measure((0.0, 0.0, -25.0), (0.0, 0.0, 0.0), t + 100_000)
    assert not any(s.attenuated for s in rx.tracked)
    assert under.satellites == above.satellites
    # every satellite through canopy: UERE x canopy_uere_factor (3)
    assert under.eph_m == pytest.approx(3.0 * RP.uere_m * under.hdop)
    assert above.eph_m == pytest.approx(RP.uere_m * above.hdop)


def test_multipath_beside_a_wall_raises_eph() -> None:
    rx = receiver(world_of(TOWER))
    t = 3_600_000_000
    near = rx.measure((0.0, -5.0, -2.0), (0.0, 0.0, 0.0), t)
    # exposure exp(-5 / 10) = 0.607: multipath sigma 3 m x 0.607 = 1.82 m, root-sum-square
    mp = RP.multipath_sigma_m * math.exp(-5.0 / RP.multipath_decay_m)
    assert near.eph_m == pytest.approx(math.hypot(RP.uere_m * near.hdop, mp))


def test_horizontal_error_statistics_match_eph() -> None:
    # short correlation times make the 4000 samples nearly independent:
    # E[dn^2 + de^2] = eph^2 (per axis eph / sqrt 2)
    rx = receiver(OPEN, seed=5, pos_corr_time_s=0.01, multipath_corr_time_s=0.01)
    t0 = 3_600_000_000
    sq = []
    ephs = []
    vel_sq = []
    for k in range(4000):
        f = rx.measure((0.0, 0.0, -2.0), (3.0, 0.0, 0.0), t0 + k * 100_000)
        n, e, _ = HOME.to_ned(f.lat_deg, f.lon_deg, f.alt_amsl_m)
        sq.append(n * n + (e * e))
        ephs.append(f.eph_m)
        vel_sq.append((f.vel_ned_m_s[0] - 3.0) ** 2 + f.vel_ned_m_s[1] ** 2)
    rms = math.sqrt(sum(sq) / len(sq))
    eph_rms = math.sqrt(sum(x * x for x in ephs) / len(ephs))
    assert rms == pytest.approx(eph_rms, rel=0.08)
    # velocity: per horizontal axis 0.05 m/s x HDOP / sqrt 2
    vel_rms = math.sqrt(sum(vel_sq) / len(vel_sq))
    assert vel_rms == pytest.approx(RP.range_rate_sigma_m_s * eph_rms / RP.uere_m, rel=0.08)


def test_error_is_correlated_over_the_correlation_time() -> None:
    # consecutive fixes 0.1 s apart with a 30 s correlation time differ by a small step:
    # sigma of the step = sigma sqrt(2 (1 - exp(-0.1 / 30))) = 0.082 sigma
    rx = receiver(OPEN, seed=2)
    t0 = 3_600_000_000
    prev = None
    steps = []
    for k in range(200):
        f = rx.measure((0.0, 0.0, -2.0), (0.0, 0.0, 0.0), t0 + k * 100_000)
        n, e, _ = HOME.to_ned(f.lat_deg, f.lon_deg, f.alt_amsl_m)
        if prev is not None and f.satellites == prev[2]:
            steps.append(math.hypot(n - prev[0], e - prev[1]))
        prev = (n, e, f.satellites)
    assert steps
    assert max(steps) < 0.5 * f.eph_m


def test_rate_latency_and_the_plant_state_entry_point() -> None:
    rx = receiver(OPEN)
    s = initial_state(DEFAULT_VEHICLE)
    got: list[tuple[int, GnssFix]] = []
    for t in range(0, 1_000_001, 4_000):  # a 250 Hz caller for 1 s
        f = rx.gnss(s, t)
        if f is not None:
            got.append((t, f))
    # measured at 0, 0.1, ... 0.9 s, each delivered 0.1 s later: 0.1 .. 1.0 s
    assert [t for t, _ in got] == [100_000 * k for k in range(1, 11)]
    assert [f.time_us for _, f in got] == [100_000 * k for k in range(10)]


def test_same_seed_same_fixes_and_different_seed_different() -> None:
    w = World(load_scenario("urban"))  # through the canyon street
    path = [(float(k), 150.0 - k, -10.0) for k in range(0, 300, 3)]

    def run(seed: int) -> list[GnssFix]:
        rx = GnssReceiver(RP, w, np.random.default_rng(seed))
        return [rx.measure(p, (1.0, -1.0, 0.0), 100_000 * k) for k, p in enumerate(path)]

    a, b, c = run(11), run(11), run(12)
    assert a == b
    assert a != c


def test_bad_params_are_refused() -> None:
    with pytest.raises(ValueError, match="rate_hz"):
        GnssReceiverParams(rate_hz=0.0)
    with pytest.raises(ValueError, match="elevation_mask_deg"):
        GnssReceiverParams(elevation_mask_deg=90.0)


def test_one_fix_costs_well_under_300_us() -> None:
    # among the urban scenario's buildings with its GPS-only receiver (every ray tested)
    rx = GnssReceiver(RP, World(load_scenario("urban")), np.random.default_rng(0))
    points = [(0.0, 0.0, -2.0), (55.0, -35.0, -2.0), (50.0, 150.0, -5.0), (0.0, -300.0, -2.0)]
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for k in range(400):
            rx.measure(points[k % 4], (1.0, 0.0, 0.0), 100_000 * k)
        best = min(best, (time.perf_counter() - t0) / 400)
    assert best < 300e-6  # measured ~110 us on the 2-core machine


def test_four_constellations_in_open_sky_cost_what_gps_did() -> None:
    # ~30 satellites instead of ~9: the sky snapshot skips the rays where nothing can block
    # and reuses its DOP, so a 10 Hz fix stays ~50 us (GPS alone ~45 us; the old per-fix
    # rays and DOP of 9 satellites cost ~100 us)
    rx = receiver(OPEN)
    assert len(rx.constellation.prns) == 103
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for k in range(400):
            rx.measure((0.0, 0.0, -10.0 - k % 3), (1.0, 0.0, 0.0), 100_000 * k)
        best = min(best, (time.perf_counter() - t0) / 400)
    assert rx.last_dop is not None and len(rx.tracked) >= 16
    assert best < 150e-6


def test_the_sky_snapshot_equals_the_plain_sky_view_and_dop() -> None:
    # the cached views must be exactly what sky_view and dop compute, in the open and in
    # the shadows of the urban scenario (canopy included)
    from autopilot.lib.gnss_geometry import SkySnapshot, sky_view

    w = World(load_scenario("urban"))
    o = w.origin
    sky = multi_constellation().visible_satellites(o.lat_deg, o.lon_deg, o.alt_m, 900.0, 10.0)
    snap = SkySnapshot(sky)
    rng = np.random.default_rng(4)
    for k in range(300):
        p = (float(rng.uniform(-400, 400)), float(rng.uniform(-400, 400)), -2.0 - k % 50)
        got = snap.view(w, p)
        want = sky_view(w, sky, p)
        assert list(got) == want
        g, d = snap.dop_of(got), dop([(s.az_rad, s.el_rad) for s in want])
        assert g == d
    assert snap.view(OPEN, (0.0, 0.0, 0.5)) == tuple(sky_view(OPEN, sky, (0.0, 0.0, 0.5)))


# --- HDOP map ------------------------------------------------------------------------------


def test_hdop_map_of_the_urban_scenario(tmp_path: Path) -> None:
    w = World(load_scenario("urban"))  # the old default world, GPS only
    assert w.scenario.gnss_constellations == ("gps",)
    hd, count = hdop_map(w, 3_600.0, 300.0, 20.0)
    assert hd.shape == count.shape == (31, 31)  # -300 .. 300 step 20
    # row i is north -300 + 20 i, column j east -300 + 20 j: home is the centre (15, 15)
    sky = GPS.visible_satellites(HOME.lat_deg, HOME.lon_deg, HOME.alt_m, 3_600.0, 10.0)
    assert count[0, 0] == len(sky)  # south-west corner is open
    # the tower's footprint (n 40..70, e -70..-40) holds (n 60, e -60): row 18, column 12
    assert count[18, 12] == 0 and math.isnan(hd[18, 12])
    # (n -40, e 60): row 13, column 18, inside the lab (n -60..-30, e 40..80)
    assert count[13, 18] == 0
    assert np.nanmax(hd) > 2.0 * np.nanmin(hd)  # the map does vary over the area
    png = tmp_path / "hdop.png"
    write_hdop_png(png, w, hd, count, 300.0, "default")
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image as mpimg

    img = mpimg.imread(str(png))
    assert img.shape[0] > 100 and img.shape[1] > 100
