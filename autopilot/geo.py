"""The flight stack's view of geodesy: the same tangent plane the world uses."""

from sim.geodesy import PX4_SITL_HOME, GeoOrigin, wrap_pi

__all__ = ["PX4_SITL_HOME", "GeoOrigin", "wrap_pi"]
