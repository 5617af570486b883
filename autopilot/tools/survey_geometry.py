"""Survey geometry shared by the patterns: a nadir camera's ground footprint, the line
spacing for a side overlap, and a path's length, in local metres about home (north_m, east_m).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

PointNE = tuple[float, float]
"""(north_m, east_m) about home."""
Point3 = tuple[float, float, float]
"""(north_m, east_m, altitude_m above home)."""

TOL_M = 1e-6
"""Lengths below this are zero (degenerate edges, grazing legs)."""


def footprint_width_m(altitude_m: float, hfov_rad: float) -> float:
    """Cross-track ground width seen by a nadir camera: 2·h·tan(hfov/2) over flat ground."""
    if not altitude_m > 0.0:
        raise ValueError(f"altitude {altitude_m:g} m must be > 0")
    if not 0.0 < hfov_rad < math.pi:
        raise ValueError(f"field of view {math.degrees(hfov_rad):g}° must be in (0, 180)")
    return 2.0 * altitude_m * math.tan(0.5 * hfov_rad)


def line_spacing_m(swath_width_m: float, overlap: float) -> float:
    """Distance between adjacent lines for a side overlap fraction: width × (1 - overlap)."""
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap {overlap:g} must be in [0, 1)")
    return swath_width_m * (1.0 - overlap)


def path_length_m(points: Sequence[Sequence[float]]) -> float:
    """Horizontal length of a polyline (altitude changes are not counted)."""
    a = np.asarray([(p[0], p[1]) for p in points], dtype=float)
    if len(a) < 2:
        return 0.0
    return float(np.hypot(*np.diff(a, axis=0).T).sum())
