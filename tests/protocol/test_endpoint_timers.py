"""The endpoint's cheap timers answer exactly as the full scans they replace.

The runner polls every fast tick (250 Hz, at hundreds of times real time), so the endpoint
remembers the next due stream (``_Scheduler``) and keeps a ``wake_us`` hint; these tests
hold both to the plain TelemetryScheduler and to ``next_timer_us``.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.endpoint import _Scheduler
from autopilot.mavlink.telemetry_scheduler import DEFAULT_RATES_HZ, TelemetryScheduler
from tests.protocol.fake_gcs import Gcs, make_vehicle, run

IDS = [*sorted(DEFAULT_RATES_HZ), mavlink2.MAVLINK_MSG_ID_HIGHRES_IMU]
op = st.one_of(
    st.tuples(st.just("due"), st.integers(0, 300_000)),
    st.tuples(st.just("peek"), st.integers(0, 3_000_000)),
    st.tuples(st.just("set"), st.sampled_from(IDS), st.sampled_from([-1, 0, 1_000, 40_000, 2e6])),
)


@settings(max_examples=300, deadline=None)
@given(st.lists(op, max_size=60))
def test_cached_scheduler_matches_the_scan(ops: list[tuple]) -> None:  # type: ignore[type-arg]
    plain, cached = TelemetryScheduler(), _Scheduler()
    now = 0
    for o in ops:
        if o[0] == "due":
            now += o[1]
            assert cached.due(now) == plain.due(now)
        elif o[0] == "peek":  # any time at or after the last due: the same answer
            t = now + o[1]
            assert cached.next_due_us(t) == plain.next_due_us(t)
        else:
            assert cached.set_interval(o[1], o[2]) == plain.set_interval(o[1], o[2])
        assert cached.next_due_us(now) == plain.next_due_us(now)


def test_cached_scheduler_with_no_streams_looks_a_second_ahead() -> None:
    s = _Scheduler()
    for msg_id in DEFAULT_RATES_HZ:
        s.set_interval(msg_id, -1)
    # nothing streamed: like the scan, "next" is always 1 s after the time asked about
    assert s.next_due_us(0) == 1_000_000
    assert s.next_due_us(5_000_000) == 6_000_000


def test_wake_hint_is_never_later_than_the_exact_timer() -> None:
    # a GCS that changes rates and asks for parameters while telemetry flows: at every
    # step the hint the runner polls is at or before what next_timer_us computes
    veh, gcs = make_vehicle(), Gcs()
    ep = veh.endpoint
    gcs.send(mavlink2.MAVLink_param_request_list_message(1, 1))
    gcs.send(mavlink2.MAVLink_command_long_message(1, 1, 511, 0, 30, 20_000, 0, 0, 0, 0, 0))
    for k in range(200):
        run(veh, gcs, k * 10_000, 10_000)
        sim = (k + 1) * 10_000
        assert ep.wake_us <= ep.next_timer_us(sim)
    assert len(gcs.of_type("ATTITUDE")) >= 99  # ATTITUDE every 20 ms for 2 s: 100


def test_send_and_receive_wake_the_link_at_once() -> None:
    veh, _ = make_vehicle(), Gcs()
    ep = veh.endpoint
    ep.outgoing(0, 0)
    assert ep.wake_us == 50_000  # next 20 Hz stream
    ep.send(mavlink2.MAVLink_mission_item_reached_message(3))
    assert ep.wake_us == 0
    ep.outgoing(1_000, 0)
    assert ep.wake_us == 50_000
    ep.receive(b"\x00garbage", 2_000, 0)
    assert ep.wake_us == 0
