"""Mission executor logic on teleported estimates: item order, frames, jumps, speeds."""

from __future__ import annotations

import math

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.commander_events import ItemReached, PayloadCommand, StatusText
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.mission_executor import (
    ACTIVE,
    COMPLETE,
    NO_MISSION,
    NOT_STARTED,
    MissionExecutor,
    plan_id,
)
from autopilot.params.registry import default_store

try:
    from tests.unit.test_commander_sim import estimate_at
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import estimate_at  # type: ignore[no-redef]

NAN = math.nan
HOME = (0.0, 0.0, 0.0)


def wp(seq: int, n: float, e: float, alt: float = 10.0, frame: int = 6, **kw: float) -> MissionItem:
    lat, lon, _ = PX4_SITL_HOME.to_geodetic(n, e, 0.0)
    return MissionItem(
        seq, frame, 16, int(kw.get("current", 0)), 1, kw.get("p1", 0.0), kw.get("p2", 0.0), 0.0,
        NAN, round(lat * 1e7), round(lon * 1e7), alt,
    )  # fmt: skip


def do(seq: int, cmd: int, p1: float = 0.0, p2: float = 0.0) -> MissionItem:
    return MissionItem(seq, 2, cmd, 0, 1, p1, p2, 0.0, 0.0, 0, 0, 0.0)


def executor() -> MissionExecutor:
    return MissionExecutor(default_store(), PX4_SITL_HOME)


def test_plan_id_identifies_the_content() -> None:
    a = (wp(0, 10.0, 0.0), wp(1, 20.0, 0.0))
    assert plan_id(()) == 0
    assert plan_id(a) == plan_id(tuple(a))
    assert plan_id(a) != plan_id((wp(0, 10.0, 0.0), wp(1, 20.0, 0.0, alt=11.0)))
    assert plan_id(a) != 0


def test_states_follow_the_plan() -> None:
    ex = executor()
    assert ex.state == NO_MISSION and ex.total == 0
    ex.set_plan((wp(0, 0.0, 0.0), wp(1, 5.0, 0.0, current=1)))
    assert ex.state == NOT_STARTED
    assert ex.current_seq == 1  # the item flagged current starts
    assert not ex.set_current(2)
    assert ex.set_current(0) and ex.current_seq == 0
    ex.clear()
    assert ex.state == NO_MISSION and ex.mission_id == 0


def test_item_altitude_frames() -> None:
    ex = executor()
    home = (0.0, 0.0, -2.0)  # home 2 m above the origin
    amsl = wp(0, 10.0, -5.0, alt=PX4_SITL_HOME.alt_m + 10.0, frame=0)
    rel = wp(0, 10.0, -5.0, alt=10.0, frame=6)
    n, e, d = ex.item_ned(amsl, home)
    assert abs(n - 10.0) < 0.02 and abs(e + 5.0) < 0.02  # degE7 is ~1 cm
    assert abs(d + 10.0) < 1e-9  # 10 m above the origin
    assert abs(ex.item_ned(rel, home)[2] + 12.0) < 1e-9  # 10 m above a home at -2 m


def test_waypoints_are_reached_in_order_when_the_vehicle_gets_there() -> None:
    ex = executor()
    ex.set_plan((wp(0, 0.0, 0.0), wp(1, 30.0, 0.0)))
    est = estimate_at((0.0, 0.0, -10.0))
    assert ex.activate(est, 0, HOME, landed=False) is None
    assert ex.state == ACTIVE
    ex.update(est, 20_000, 0.02, HOME, False)
    assert ex.drain() == [ItemReached(0)]
    ex.update(estimate_at((28.5, 0.5, -10.3)), 40_000, 0.02, HOME, False)  # inside 2 m
    out = ex.drain()
    assert out[0] == ItemReached(1)
    assert ex.state == COMPLETE
    assert StatusText(6, "Mission finished") in out


def test_acceptance_radius_param2_overrides_nav_acc_rad() -> None:
    ex = executor()
    ex.set_plan((wp(0, 30.0, 0.0, p2=5.0),))
    ex.activate(estimate_at((0.0, 0.0, -10.0)), 0, HOME, landed=False)
    ex.update(estimate_at((25.5, 0.0, -10.0)), 20_000, 0.02, HOME, False)  # 4.5 m away
    assert ex.drain()[0] == ItemReached(0)


def test_jump_loop_without_waypoints_ends_the_mission_with_a_warning() -> None:
    ex = executor()
    ex.set_plan((do(0, 177, 1, -1), do(1, 177, 0, -1)))
    ex.activate(estimate_at((0.0, 0.0, -10.0)), 0, HOME, landed=False)
    assert ex.state == COMPLETE
    assert StatusText(4, "Mission: DO_JUMP loop without waypoints") in ex.drain()


def test_payload_items_go_to_the_payload_in_order() -> None:
    ex = executor()
    ex.set_plan((do(0, 2000), wp(1, 0.0, 0.0), do(2, 2000), do(3, 206)))
    ex.activate(estimate_at((0.0, 0.0, -10.0)), 0, HOME, landed=False)
    ex.update(estimate_at((0.0, 0.0, -10.0)), 20_000, 0.02, HOME, False)
    out = ex.drain()
    assert ex.payload_log == [(0, 2000), (2, 2000), (3, 206)]
    cmds = [(o.seq, o.command) for o in out if isinstance(o, PayloadCommand)]
    assert cmds == [(0, 2000), (2, 2000), (3, 206)]
    assert [o.seq for o in out if isinstance(o, ItemReached)] == [0, 1, 2, 3]


def test_a_rerouted_plan_reports_progress_in_the_uploaded_numbering() -> None:
    # uploaded: wp0, wp1 (a leg crossing a zone); flown: wp0, detour, wp1
    uploaded = (wp(0, 0.0, 0.0), wp(1, 60.0, 0.0))
    flown = (wp(0, 0.0, 0.0), wp(1, 30.0, 20.0), wp(2, 60.0, 0.0))
    ex = executor()
    ex.set_plan(flown, uploaded)
    assert ex.total == 2 and ex.mission_id == plan_id(uploaded)
    est = estimate_at((0.0, 0.0, -10.0))
    ex.activate(est, 0, HOME, landed=False)
    ex.update(est, 20_000, 0.02, HOME, False)  # item 0 reached, the detour leg begins
    assert ex.current_seq == 1 and ex.shown_seq == 1  # the detour shows as item 1
    for t in range(2, 3000):
        pos = ex._leg.end if ex._leg is not None else est.pos_ned_m
        ex.update(estimate_at(pos), t * 20_000, 0.02, HOME, False)
    reached = [o.seq for o in ex.drain() if isinstance(o, ItemReached)]
    assert reached == [0, 1]  # the detour waypoint is never announced
    assert ex.set_current(1) and ex.current_seq == 1  # item 1 starts with its detour


def test_fly_through_speed_depends_on_the_turn() -> None:
    # cruise 5 m/s: straight on keeps 5, a 45 deg turn keeps 5 cos 45 = 3.54, 90 deg stops
    for (n2, e2), expected in [((60.0, 0.0), 5.0), ((60.0, 30.0), 5.0 * math.cos(math.pi / 4)),
                               ((30.0, 30.0), 0.0)]:  # fmt: skip
        ex = executor()
        ex.set_plan((wp(0, 0.0, 0.0), wp(1, 30.0, 0.0), wp(2, n2, e2)))
        est = estimate_at((0.0, 0.0, -10.0))
        ex.activate(est, 0, HOME, landed=False)
        ex.update(est, 20_000, 0.02, HOME, False)  # reach item 0, leg to item 1 begins
        leg = ex._leg
        assert leg is not None
        assert abs(leg._end_speed - expected) < 0.02


def test_hold_time_is_measured_from_arrival() -> None:
    ex = executor()
    ex.set_plan((wp(0, 0.0, 0.0, p1=2.0), wp(1, 0.0, 0.0)))
    est = estimate_at((0.0, 0.0, -10.0))
    ex.activate(est, 0, HOME, landed=False)
    ex.update(est, 1_000_000, 0.02, HOME, False)  # arrives at t = 1 s
    assert ex.drain() == []
    ex.update(est, 2_980_000, 0.02, HOME, False)
    assert ex.drain() == []
    ex.update(est, 3_000_000, 0.02, HOME, False)  # 2 s after arrival
    assert ex.drain()[0] == ItemReached(0)
