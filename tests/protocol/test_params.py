"""Parameter protocol: list pacing and counts, read, set, refusals, int bytewise encoding."""

from __future__ import annotations

import struct

from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.events import ParamChanged
from autopilot.mavlink.param_protocol import int_to_wire, wire_to_int
from tests.protocol.fake_gcs import VEHICLE, Gcs, make_vehicle, run

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT32 = mavlink2.MAV_PARAM_TYPE_INT32


def test_request_list_sends_every_index_once_paced() -> None:
    veh, gcs = make_vehicle(extra_params=120), Gcs()  # 5 named + 120 filler = 125
    gcs.send(mavlink2.MAVLink_param_request_list_message(*VEHICLE))
    for f in gcs.take():
        veh.endpoint.receive(f, 0, 0)
    for k in range(1, 6):
        for f in veh.endpoint.outgoing(k * 10_000, k * 10_000):
            gcs.on_frame(f, 0)
    values = gcs.of_type("PARAM_VALUE")
    assert sorted(v.param_index for v in values) == list(range(125))
    assert {v.param_count for v in values} == {125}
    assert [v.param_index for v in values] == list(range(125))
    names = veh.params.names()
    assert all(v.param_id == names[v.param_index] for v in values)


def test_list_is_paced_at_most_50_per_call() -> None:
    veh, gcs = make_vehicle(extra_params=120), Gcs()
    gcs.send(mavlink2.MAVLink_param_request_list_message(*VEHICLE))
    veh.endpoint.receive(gcs.take()[0], 0, 0)
    counts = []
    for k in range(1, 5):
        frames = veh.endpoint.outgoing(k, k)
        counts.append(sum(1 for f in frames if gcs.codec.feed(f)[0].get_type() == "PARAM_VALUE"))
    assert counts == [50, 50, 25, 0]


def test_param_set_stores_and_echoes_with_same_type() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_param_set_message(*VEHICLE, b"MIS_TAKEOFF_ALT", 12.5, REAL32))
    run(veh, gcs, 0, 20_000)
    (pv,) = gcs.of_type("PARAM_VALUE")
    assert (pv.param_id, pv.param_value, pv.param_type) == ("MIS_TAKEOFF_ALT", 12.5, REAL32)
    assert pv.param_index == veh.params.index_of("MIS_TAKEOFF_ALT")
    assert veh.params.get("MIS_TAKEOFF_ALT") == 12.5
    assert veh.events == [ParamChanged("MIS_TAKEOFF_ALT", 12.5)]


def test_out_of_range_set_answers_old_value_and_reason() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_param_set_message(*VEHICLE, b"MIS_TAKEOFF_ALT", 250.0, REAL32))
    gcs.send(mavlink2.MAVLink_param_set_message(*VEHICLE, b"RTL_RETURN_ALT", float("nan"), REAL32))
    run(veh, gcs, 0, 20_000)
    a, b = gcs.of_type("PARAM_VALUE")
    assert (a.param_id, a.param_value) == ("MIS_TAKEOFF_ALT", 2.5)  # the default, unchanged
    assert (b.param_id, b.param_value) == ("RTL_RETURN_ALT", 60.0)
    texts = [m.text for m in gcs.of_type("STATUSTEXT")]
    assert any("MIS_TAKEOFF_ALT" in t and "outside" in t for t in texts)
    assert veh.events == []


def test_int_param_is_sent_bytewise_int32() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_param_request_read_message(*VEHICLE, b"NAV_DLL_ACT", -1))
    gcs.send(mavlink2.MAVLink_param_request_read_message(*VEHICLE, b"", 4))  # by index
    run(veh, gcs, 0, 20_000)
    a, b = gcs.of_type("PARAM_VALUE")
    # NAV_DLL_ACT = 2 -> bytes 02 00 00 00 -> as float32 the denormal 2 * 2**-149
    assert a.param_type == INT32 and a.param_value == 2 * 2.0**-149
    assert struct.pack("<f", a.param_value) == b"\x02\x00\x00\x00"
    # sorted names: MIS_TAKEOFF_ALT, NAV_DLL_ACT, RTL_RETURN_ALT, SYS_FAILURE_EN, TST_NEG
    assert b.param_id == "TST_NEG" and b.param_index == 4
    assert struct.pack("<f", b.param_value) == struct.pack("<i", -1)  # ff ff ff ff


def test_int_param_set_accepts_both_encodings() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_param_set_message(*VEHICLE, b"NAV_DLL_ACT", int_to_wire(5), INT32))
    run(veh, gcs, 0, 20_000)
    assert veh.params.get("NAV_DLL_ACT") == 5.0
    gcs.send(mavlink2.MAVLink_param_set_message(*VEHICLE, b"NAV_DLL_ACT", 3.0, REAL32))
    gcs.send(mavlink2.MAVLink_param_set_message(*VEHICLE, b"TST_NEG", int_to_wire(-42), INT32))
    run(veh, gcs, 20_000, 20_000)
    assert veh.params.get("NAV_DLL_ACT") == 3.0
    assert veh.params.get("TST_NEG") == -42.0
    echoes = gcs.of_type("PARAM_VALUE")
    assert [wire_to_int(e.param_value) for e in echoes] == [5, 3, -42]
    assert {e.param_type for e in echoes} == {INT32}


def test_unknown_param_is_not_answered_but_reported() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_param_set_message(*VEHICLE, b"NO_SUCH", 1.0, REAL32))
    gcs.send(mavlink2.MAVLink_param_request_read_message(*VEHICLE, b"NO_SUCH", -1))
    gcs.send(mavlink2.MAVLink_param_request_read_message(*VEHICLE, b"", 999))
    run(veh, gcs, 0, 20_000)
    assert gcs.of_type("PARAM_VALUE") == []
    assert "Unknown parameter NO_SUCH" in gcs.of_type("STATUSTEXT")[0].text


@given(st.integers(min_value=-4_194_304, max_value=2_139_095_040))
def test_bytewise_int_round_trip(v: int) -> None:
    # the whole range outside the signalling-NaN bit patterns survives a Python float
    assert wire_to_int(int_to_wire(v)) == v


def test_narrow_int_types_decode_sign() -> None:
    # INT8 -3 in the low byte: fd 00 00 00; UINT16 65535: ff ff 00 00
    assert wire_to_int(struct.unpack("<f", b"\xfd\x00\x00\x00")[0], 2) == -3
    assert wire_to_int(struct.unpack("<f", b"\xff\xff\x00\x00")[0], 3) == 65535
