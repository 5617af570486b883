"""Plane polygon tests in (north_m, east_m): shared by the simulator's world and the stack.

Plain-float loops on tuples of vertices, because the GNSS receiver asks them about ten
times per satellite per fix and the geofence at the outer-loop rate: for polygons of a few
vertices a Python loop beats a shapely call's overhead.
"""

from __future__ import annotations

import math

PointNE = tuple[float, float]
"""(north, east) metres about home."""
PolygonNE = tuple[PointNE, ...]


def point_in_polygon(n_m: float, e_m: float, poly: PolygonNE) -> bool:
    """Even-odd rule (a point on an edge may fall either way)."""
    inside = False
    pn, pe = poly[-1]
    for qn, qe in poly:
        if (qe > e_m) != (pe > e_m) and n_m < pn + (e_m - pe) * (qn - pn) / (qe - pe):
            inside = not inside
        pn, pe = qn, qe
    return inside


def segments_cross(
    an: float, ae: float, bn: float, be: float, cn: float, ce: float, dn: float, de: float
) -> bool:
    """Do segments AB and CD intersect (touching counts)?"""
    d1 = (dn - cn) * (ae - ce) - (de - ce) * (an - cn)
    d2 = (dn - cn) * (be - ce) - (de - ce) * (bn - cn)
    if (d1 > 0.0 and d2 > 0.0) or (d1 < 0.0 and d2 < 0.0):
        return False
    d3 = (bn - an) * (ce - ae) - (be - ae) * (cn - an)
    d4 = (bn - an) * (de - ae) - (be - ae) * (dn - an)
    if (d3 > 0.0 and d4 > 0.0) or (d3 < 0.0 and d4 < 0.0):
        return False
    if d1 == 0.0 and d2 == 0.0:  # collinear: overlap of the projections
        return max(min(an, bn), min(cn, dn)) <= min(max(an, bn), max(cn, dn)) and max(
            min(ae, be), min(ce, de)
        ) <= min(max(ae, be), max(ce, de))
    return True


def segment_meets_box(
    n0: float, e0: float, n1: float, e1: float, nmin: float, nmax: float, emin: float, emax: float
) -> bool:
    """Liang–Barsky: does segment (n0, e0)-(n1, e1) meet the box [nmin, nmax] x [emin, emax]?"""
    t0, t1 = 0.0, 1.0
    for d, lo, hi, x in ((n1 - n0, nmin, nmax, n0), (e1 - e0, emin, emax, e0)):
        if d == 0.0:
            if x < lo or x > hi:
                return False
            continue
        a = (lo - x) / d
        b = (hi - x) / d
        if a > b:
            a, b = b, a
        if a > t0:
            t0 = a
        if b < t1:
            t1 = b
        if t0 > t1:
            return False
    return True


def distance_to_polygon_m(n_m: float, e_m: float, poly: PolygonNE) -> float:
    """Horizontal distance to the polygon (0 inside)."""
    if point_in_polygon(n_m, e_m, poly):
        return 0.0
    best = math.inf
    pn, pe = poly[-1]
    for qn, qe in poly:
        dn, de = qn - pn, qe - pe
        ll = dn * dn + de * de
        t = ((n_m - pn) * dn + (e_m - pe) * de) / ll if ll > 0.0 else 0.0
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
        x, y = pn + t * dn - n_m, pe + t * de - e_m
        d2 = x * x + y * y
        if d2 < best:
            best = d2
        pn, pe = qn, qe
    return math.sqrt(best)
