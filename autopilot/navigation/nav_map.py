"""The navigation map: the a-priori world data handed to the flight stack at start.

Like the maps and almanac a real autopilot is loaded with (PX4 reads its geofence and
terrain from files before flight), this is all the stack knows of the world beyond its
sensors: obstacle footprints with their heights, the no-fly zones and standing geofences,
the areas where GNSS is known to be degraded, the terrain, and the GNSS almanac with the
receiver's elevation mask. The composition root builds it from the scenario
(``autopilot.sitl.maps.nav_map_from_scenario``); nothing here knows the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from autopilot.lib.geodesy import GeoOrigin
from autopilot.lib.gnss_orbits import Almanac, Constellation
from autopilot.lib.obstacle_field import DegradedArea, Obstacle, ObstacleField, Terrain
from autopilot.navigation.zones import Zone


@dataclass(frozen=True, eq=False)
class NavMap:
    """Frozen a-priori map (NED metres about ``home``); compared and hashed by identity,
    since the planner caches per map."""

    home: GeoOrigin
    obstacles: tuple[Obstacle, ...]
    """Buildings, ridges and canopy as footprints with heights above the terrain."""
    zones: tuple[Zone, ...]
    """The standing no-fly zones and geofences (exclusion or inclusion), source 'scenario'."""
    degraded_areas: tuple[DegradedArea, ...]
    """Where GNSS is known to be worse than the sky view explains (or lost)."""
    almanac: Almanac
    terrain: Terrain
    """Flat or a height grid, metres up from home's ground."""

    @cached_property
    def field(self) -> ObstacleField:
        """The obstacles and terrain prepared for line-of-sight queries (built once)."""
        return ObstacleField(self.terrain, self.obstacles)

    @cached_property
    def constellation(self) -> Constellation:
        """The almanac's satellites, ready to propagate."""
        return self.almanac.constellation()
