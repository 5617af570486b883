"""The stack's a-priori map: built from the scenario by the composition root, and its HDOP
prediction is the simulated receiver's geometry over the same map (one implementation in
autopilot.lib.gnss_geometry), so prediction and simulation agree point for point."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from autopilot.lib.gnss_geometry import hdop_grid, map_grid
from autopilot.navigation.planner import GnssCostMap
from autopilot.navigation.zones import zones_from_scenario
from autopilot.sitl.maps import nav_map_from_scenario
from sim.gnss_constellation import galileo_constellation, gps_constellation, multi_constellation
from sim.gnss_receiver import GnssReceiver, GnssReceiverParams, hdop_map
from sim.world import World, default_scenario, load_scenario

T_S = 3_600.0


def test_the_map_carries_what_the_scenario_declares_and_the_receiver_almanac() -> None:
    sc = load_scenario("urban")  # buildings, GPS only
    m = nav_map_from_scenario(sc)
    assert m.home == sc.home
    assert [o.name for o in m.obstacles] == [o.name for o in sc.obstacles]
    assert [o.height_m for o in m.obstacles] == [o.height_m for o in sc.obstacles]
    assert [z.name for z in m.zones] == [z.name for z in zones_from_scenario(sc)]
    assert "hospital helipad" in {z.name for z in m.zones}
    assert [a.name for a in m.degraded_areas] == ["radio mast interference"]
    gps = gps_constellation()
    assert m.almanac.elements == gps.elements and m.almanac.mask_deg == 10.0
    # another constellation and mask are handed over as they are
    gal = nav_map_from_scenario(sc, galileo_constellation(), mask_deg=15.0)
    assert gal.constellation.prns == galileo_constellation().prns
    assert gal.almanac.mask_deg == 15.0


def test_stack_hdop_grid_equals_the_simulators_map_everywhere() -> None:
    sc = load_scenario("urban")  # buildings, GPS only
    nav = nav_map_from_scenario(sc)
    o = nav.home
    sky = nav.constellation.visible_satellites(o.lat_deg, o.lon_deg, o.alt_m, T_S, 10.0)
    for h in (2.0, 15.0):
        stack_hd, stack_n = hdop_grid(nav.field, sky, map_grid(300.0, 20.0), h)
        sim_hd, sim_n = hdop_map(World(sc), T_S, 300.0, 20.0, height_agl_m=h)
        np.testing.assert_array_equal(stack_n, sim_n)
        np.testing.assert_array_equal(stack_hd, sim_hd)  # NaN where < 4 satellites, both
        assert stack_n.min() < stack_n.max()  # obstacles do shade part of the grid


def test_predicted_hdop_equals_the_receivers_dop_at_a_shaded_point() -> None:
    # (n 50, e 110) 2 m up, 12 m west of the canyon's 24 m west block: 5 of the 8
    # satellites above the mask (HDOP ~3.4 against ~1 in the open). The receiver computes
    # its sky at the point (120 m from home: satellite directions differ by ~120 m /
    # 20,000 km ~ 1e-5 rad), the stack at home, so the HDOPs agree far better than 0.1 %.
    sc = load_scenario("urban")  # buildings, GPS only
    nav = nav_map_from_scenario(sc)
    rx = GnssReceiver(GnssReceiverParams(), World(sc), np.random.default_rng(0))
    fix = rx.measure((50.0, 110.0, -2.0), (0.0, 0.0, 0.0), round(T_S * 1e6))
    assert rx.last_dop is not None
    cost = GnssCostMap.predict(nav, T_S, [2.0], extent_m=300.0, step_m=10.0, min_satellites=4)
    predicted = cost.hdop(np.asarray([[50.0, 110.0]]), 2.0)[0]
    assert predicted == pytest.approx(rx.last_dop.hdop, rel=1e-3)
    assert fix.hdop == pytest.approx(predicted, rel=1e-3)
    o = nav.home
    sky = nav.constellation.visible_satellites(o.lat_deg, o.lon_deg, o.alt_m, T_S, 10.0)
    _, n = hdop_grid(nav.field, sky, [50.0, 110.0], 2.0)
    assert n[0, 1] == fix.satellites < len(sky)  # row n = 50, column e = 110


def test_obstacle_field_of_the_map_blocks_the_same_rays_as_the_world() -> None:
    sc = load_scenario("urban")  # buildings, GPS only
    nav = nav_map_from_scenario(sc)
    w = World(sc)
    rng = np.random.default_rng(3)
    for _ in range(200):
        p = (float(rng.uniform(-300, 300)), float(rng.uniform(-300, 300)), -2.0)
        az, el = float(rng.uniform(0, 2 * math.pi)), float(rng.uniform(0.05, 1.5))
        assert nav.field.ray_obstruction(p, az, el) == w.ray_obstruction(p, az, el)


def test_the_default_almanac_is_the_default_receivers_four_constellations() -> None:
    sc = default_scenario()
    nav = nav_map_from_scenario(sc)
    rx = GnssReceiver(GnssReceiverParams(), World(sc), np.random.default_rng(0))
    assert nav.almanac.elements == rx.constellation.elements
    assert nav.almanac.elements == multi_constellation().elements
    o = nav.home
    sky = nav.constellation.visible_satellites(o.lat_deg, o.lon_deg, o.alt_m, T_S, 10.0)
    fix = rx.measure((0.0, 0.0, -2.0), (0.0, 0.0, 0.0), round(T_S * 1e6))
    # open sky at 1 h: 8 GPS + 7 Galileo + 9 GLONASS + 7 BeiDou = 31 above the mask, all used
    assert fix.satellites == len(sky) >= 16


def test_navigation_imports_nothing_from_the_simulator() -> None:
    # in a fresh interpreter, so modules other tests loaded do not hide a transitive import
    code = (
        "import importlib, pkgutil, sys\n"
        "import autopilot.navigation as n\n"
        "for m in pkgutil.iter_modules(n.__path__):\n"
        "    importlib.import_module('autopilot.navigation.' + m.name)\n"
        "print(sorted(k for k in sys.modules if k == 'sim' or k.startswith('sim.')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
