"""In-flight geofence: predicted and actual breaches, limits, hysteresis, hold points.

Defaults used in the hand computations: GF_PRED_T_S = 1 s, MPC_ACC_HOR = 3 m/s^2, vertical
braking 2 m/s^2, GF_HYST_M = 2 m, GF_HOLD_MARGIN = 5 m. At 5 m/s the braking distance is
5 * 1 + 5^2 / (2 * 3) = 9.1667 m.
"""

from __future__ import annotations

import math

import pytest

from autopilot.navigation import fence_check, geofence, mission_params
from autopilot.navigation.geofence import GeofenceBreach, GeofenceMonitor
from autopilot.navigation.zones import circle_zone, polygon_zone
from autopilot.params.registry import ParamStore

HOME = (0.0, 0.0, 0.0)
HELIPAD = circle_zone("hospital helipad", (-250.0, 250.0), 60.0, False, "scenario")
SCHOOL = polygon_zone(
    "school", [(100.0, 100.0), (100.0, 200.0), (200.0, 200.0), (200.0, 100.0)], False, "fence"
)
BRAKE_5_M_S = 5.0 * 1.0 + 25.0 / 6.0  # 9.1667 m


def monitor(**values: float) -> GeofenceMonitor:
    p = ParamStore(mission_params.PARAMS + geofence.PARAMS + fence_check.PARAMS)
    for k, v in values.items():
        p.set(k, v)
    m = GeofenceMonitor(p)
    m.set_zones((HELIPAD, SCHOOL))
    return m


def fly_east(
    m: GeofenceMonitor, e0: float, e1: float, speed: float = 5.0
) -> list[tuple[float, GeofenceBreach]]:
    """Fly along north = -250 from east e0 to e1 at 50 Hz; the events and where they came."""
    out: list[tuple[float, GeofenceBreach]] = []
    step = speed / 50.0 * (1.0 if e1 > e0 else -1.0)
    k = 0
    while True:
        e = e0 + k * step
        if (step > 0 and e > e1) or (step < 0 and e < e1):
            return out
        ev = m.update((-250.0, e, -30.0), (0.0, speed * math.copysign(1.0, step), 0.0),
                      k * 20_000, HOME, True)  # fmt: skip
        if ev is not None:
            out.append((e, ev))
        k += 1


def test_predicted_breach_comes_one_braking_distance_before_the_edge() -> None:
    m = monitor()
    events = fly_east(m, 150.0, 200.0)
    # the circle's west edge is at east 250 - 60 = 190; predicted once e + 9.1667 >= 190,
    # i.e. from e = 180.833 (the first 0.1 m step at or after it), actual at e = 190
    (e_pred, pred), (e_in, actual) = events
    assert pred.kind == "predicted" and actual.kind == "actual"
    assert 190.0 - BRAKE_5_M_S <= e_pred < 190.0 - BRAKE_5_M_S + 0.1
    assert e_in == pytest.approx(190.0, abs=0.05)
    assert pred.text == "Geofence: approaching 'hospital helipad', holding"
    assert len(pred.text) <= 50
    assert actual.text == "Geofence: inside 'hospital helipad', holding"
    assert pred.predicted_ned_m[1] == pytest.approx(e_pred + BRAKE_5_M_S)
    assert (pred.zone, pred.reason, pred.gf_action, pred.action) == (
        "hospital helipad",
        "exclusion",
        2,
        "hold",
    )
    assert [b.kind for b in m.breach_log] == ["predicted", "actual"]


def test_one_event_per_entry_and_a_new_one_after_leaving() -> None:
    m = monitor(GF_ACTION=1)
    # through the whole circle (east 190..310) and 20 m beyond: predicted + actual only
    assert [ev.kind for _, ev in fly_east(m, 150.0, 330.0)] == ["predicted", "actual"]
    # back west: out by more than the 2 m hysteresis, so this is a new approach and entry
    back = fly_east(m, 330.0, 250.0)
    assert [ev.kind for _, ev in back] == ["predicted", "actual"]
    # warn: the text has no action
    assert back[0][1].text == "Geofence: approaching 'hospital helipad'"


def test_hysteresis_keeps_an_edge_hover_from_repeating() -> None:
    # hovering on the west edge (east 190), the estimate wandering 0.4 m either side
    def hover(m: GeofenceMonitor) -> int:
        n = 0
        for k in range(20):
            e = 190.4 if k % 2 == 0 else 189.6
            n += m.update((-250.0, e, -30.0), (0.0, 0.0, 0.0), k * 20_000, HOME, True) is not None
        return n

    assert hover(monitor()) == 1  # 189.6 is within 2 m of the edge: still inside
    assert hover(monitor(GF_HYST_M=0.0)) == 10  # no hysteresis: every entry reports


def test_polygon_zone_predicted_then_actual() -> None:
    m = monitor()
    kinds = []
    for k in range(400):  # north from 80 at 5 m/s along east = 150
        n = 80.0 + k * 0.1
        ev = m.update((n, 150.0, -30.0), (5.0, 0.0, 0.0), k * 20_000, HOME, True)
        if ev is not None:
            kinds.append((n, ev.kind, ev.zone))
    # south edge north = 100: predicted from 100 - 9.1667 = 90.833, actual at 100
    assert [k[1:] for k in kinds] == [("predicted", "school"), ("actual", "school")]
    assert 90.833 <= kinds[0][0] < 90.95
    assert kinds[1][0] == pytest.approx(100.0, abs=0.05)


def test_no_prediction_when_gf_predict_is_off() -> None:
    m = monitor(GF_PREDICT=0)
    events = fly_east(m, 150.0, 200.0)
    assert [(round(e, 1), ev.kind) for e, ev in events] == [(190.0, "actual")]


def test_max_distance_predicted_and_actual() -> None:
    m = monitor(GF_MAX_HOR_DIST=100.0)
    m.set_zones(())
    got = []
    for k in range(300):  # north from 80 at 5 m/s
        n = 80.0 + k * 0.1
        ev = m.update((n, 0.0, -30.0), (5.0, 0.0, 0.0), k * 20_000, HOME, True)
        if ev is not None:
            got.append((n, ev))
    # predicted once n + 9.1667 > 100 (n > 90.833), actual once n > 100
    (n1, e1), (n2, e2) = got
    assert 90.833 < n1 <= 90.95 and e1.kind == "predicted"
    assert 100.0 < n2 <= 100.15 and e2.kind == "actual"
    assert e1.text == "Geofence: approaching max distance 100 m, holding"
    assert e2.cause == "Geofence: beyond max distance 100 m"


def test_max_altitude_predicted_from_the_climb_rate() -> None:
    m = monitor(GF_MAX_VER_DIST=50.0, GF_ACTION=3)
    m.set_zones(())
    got = []
    for k in range(600):  # climbing from 40 m at 2 m/s (NED down velocity -2)
        h = 40.0 + k * 0.04
        ev = m.update((0.0, 0.0, -h), (0.0, 0.0, -2.0), k * 20_000, HOME, True)
        if ev is not None:
            got.append((h, ev))
    # vertical braking: 2 * (1 + 2 / (2 * 2)) = 3 m, predicted from h > 47, actual h > 50
    (h1, e1), (h2, e2) = got
    assert 47.0 < h1 <= 47.05 and 50.0 < h2 <= 50.05
    assert e1.text == "Geofence: approaching max altitude 50 m, returning"
    assert e2.action == "return"


def test_inclusion_zone_exit() -> None:
    m = monitor()
    box = polygon_zone("field", [(-100.0, -100.0), (-100.0, 100.0), (100.0, 100.0),
                                 (100.0, -100.0)], True, "fence")  # fmt: skip
    m.set_zones((box,))
    got = []
    for k in range(1200):  # north from 0 at 5 m/s
        n = k * 0.1
        ev = m.update((n, 0.0, -30.0), (5.0, 0.0, 0.0), k * 20_000, HOME, True)
        if ev is not None:
            got.append((n, ev))
    # leaving predicted once n + 9.1667 > 100, outside at n = 100 (the edge itself may fall
    # either way) or the step after
    (n1, e1), (n2, e2) = got
    assert 90.833 < n1 <= 90.95 and e1.cause == "Geofence: leaving 'field'"
    assert 99.95 < n2 <= 100.15 and e2.cause == "Geofence: outside 'field'"


def test_gf_action_none_logs_without_reporting() -> None:
    m = monitor(GF_ACTION=0)
    assert fly_east(m, 150.0, 200.0) == []
    assert [b.kind for b in m.breach_log] == ["predicted", "actual"]


def test_on_the_ground_nothing_and_levels_reset() -> None:
    m = monitor()
    assert m.update((-250.0, 250.0, 0.0), (0.0, 0.0, 0.0), 0, HOME, False) is None
    inside = m.update((-250.0, 250.0, -5.0), (0.0, 0.0, 0.0), 1, HOME, True)
    assert inside is not None and inside.kind == "actual"
    m.update((-250.0, 250.0, 0.0), (0.0, 0.0, 0.0), 2, HOME, False)  # landed
    again = m.update((-250.0, 250.0, -5.0), (0.0, 0.0, 0.0), 3, HOME, True)
    assert again is not None  # a new flight reports afresh


def test_safe_hold_point_stops_outside_the_zone() -> None:
    m = monitor()
    # far from everything: the braking point, 9.1667 m ahead
    far = m.safe_hold_point((-250.0, 100.0, -30.0), (0.0, 5.0, 0.0), HOME)
    assert far == pytest.approx((-250.0, 100.0 + BRAKE_5_M_S, -30.0))
    # 9 m before the edge at 190: entry 9 m ahead, pulled back 5 m -> hold at 185
    near = m.safe_hold_point((-250.0, 181.0, -30.0), (0.0, 5.0, 0.0), HOME)
    assert near == pytest.approx((-250.0, 185.0, -30.0))
    assert HELIPAD.distance_m(near[0], near[1]) == pytest.approx(5.0)
    # 2 m before the edge: behind the current position, 5 m outside
    close = m.safe_hold_point((-250.0, 188.0, -30.0), (0.0, 5.0, 0.0), HOME)
    assert close[1] == pytest.approx(185.0)
    # polygon: north at 5 m/s from 92, south edge at 100 -> hold at 95
    poly = m.safe_hold_point((92.0, 150.0, -30.0), (5.0, 0.0, 0.0), HOME)
    assert poly == pytest.approx((95.0, 150.0, -30.0))
    # inside the circle at 50 m from the centre: pushed out radially to 60 + 5 = 65 m
    inside = m.safe_hold_point((-250.0, 200.0, -30.0), (0.0, 5.0, 0.0), HOME)
    assert inside == pytest.approx((-250.0, 185.0, -30.0))


def test_breach_event_carries_the_hold_point() -> None:
    m = monitor()
    (_, pred), _ = fly_east(m, 150.0, 200.0)
    # entry at 190 is 190 - e_pred (< 9.1667) ahead: hold 5 m before the edge
    assert pred.hold_ned_m[1] == pytest.approx(185.0)
    assert not HELIPAD.contains_ne(pred.hold_ned_m[0], pred.hold_ned_m[1])


def test_hold_point_under_max_distance_and_altitude() -> None:
    m = monitor(GF_MAX_HOR_DIST=100.0, GF_MAX_VER_DIST=50.0)
    m.set_zones(())
    # north at 5 m/s from 92: the limit is 8 m ahead -> hold at 100 - 5 = 95
    hold = m.safe_hold_point((92.0, 0.0, -30.0), (5.0, 0.0, 0.0), HOME)
    assert hold == pytest.approx((95.0, 0.0, -30.0))
    # climbing at 2 m/s at 48 m: braking height 51 m, capped at 50 - 5 = 45 m
    up = m.safe_hold_point((0.0, 0.0, -48.0), (0.0, 0.0, -2.0), HOME)
    assert up[2] == pytest.approx(-45.0)


def test_update_fast_path_calls_no_shapely(monkeypatch: pytest.MonkeyPatch) -> None:
    """Far from the polygons the per-tick path stays in plain floats (a shapely call costs
    ~6 µs; measured: ~13 µs per update with these 5 zones, see the report)."""
    zones = (HELIPAD, SCHOOL, circle_zone("c2", (0.0, -300.0), 40.0, False, "fence"),
             polygon_zone("L", [(300.0, -100.0), (300.0, 0.0), (350.0, 0.0), (350.0, -50.0),
                                (400.0, -50.0), (400.0, -100.0)], False, "fence"),
             polygon_zone("field", [(-700.0, -700.0), (-700.0, 700.0), (700.0, 700.0),
                                    (700.0, -700.0)], True, "fence"))  # fmt: skip
    m = monitor()
    m.set_zones(zones)

    def forbidden(*args: object, **kwargs: object) -> bool:
        raise AssertionError("shapely called on the fast path")

    monkeypatch.setattr(geofence.shapely, "contains_xy", forbidden)
    monkeypatch.setattr(geofence, "LineString", forbidden)
    for k in range(50):
        assert m.update((0.0, 0.0, -30.0), (3.0, 3.0, 0.0), k, HOME, True) is None
