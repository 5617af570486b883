"""The flight stack's a-priori map, built from the simulator's scenario.

The composition root is the one place that sees both sides: it hands the stack what a
real autopilot would be loaded with before flight (obstacles, no-fly zones, degraded
areas, terrain, the GNSS almanac and mask), never the simulator's objects themselves.
"""

from __future__ import annotations

from autopilot.lib.gnss_orbits import Almanac, Constellation
from autopilot.navigation.nav_map import NavMap
from autopilot.navigation.zones import zones_from_scenario
from sim.gnss_constellation import constellation_for
from sim.world import Scenario

DEFAULT_MASK_DEG = 10.0
"""The receiver's default elevation mask (GnssReceiverParams.elevation_mask_deg)."""


def nav_map_from_scenario(
    scenario: Scenario,
    constellation: Constellation | None = None,
    mask_deg: float = DEFAULT_MASK_DEG,
) -> NavMap:
    """The map of ``scenario`` about its home; the almanac is ``constellation``'s (the
    simulated receiver's; by default the scenario's ``[gnss] constellations``) with its
    elevation mask ``mask_deg``."""
    c = (
        constellation
        if constellation is not None
        else constellation_for(scenario.gnss_constellations)
    )
    return NavMap(
        home=scenario.home,
        obstacles=scenario.obstacles,
        zones=zones_from_scenario(scenario),
        degraded_areas=scenario.degraded_areas,
        almanac=Almanac(c.elements, c.start_epoch_s, mask_deg),
        terrain=scenario.terrain,
    )
