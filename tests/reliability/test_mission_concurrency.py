"""Two ground stations upload at once to the real vehicle: one transfer at a time, as PX4.

A on the API link starts a 6-item upload and stalls after item 2; B on the GCS link sends
its MISSION_COUNT meanwhile and must get MISSION_ACK DENIED and a STATUSTEXT; A then
finishes and its plan is stored (read back by B); after that B's upload goes through.
"""

from __future__ import annotations

import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

from tests.integration.vehicle_process import free_udp_port, start_vehicle
from tests.reliability.mission_peer import Peer, item_key, plan_items


def test_concurrent_uploads_first_accepted_second_denied(tmp_path: Path) -> None:
    port_a, port_b = free_udp_port(), free_udp_port()
    a, b = Peer(port_a, 245), Peer(port_b, 246)
    vp = start_vehicle(tmp_path, client_port=port_a, gcs_port=port_b, speedup="1", log_dir=None)
    try:
        a.wait_heartbeat()
        b.wait_heartbeat()
        first, second = plan_items(6), plan_items(3, offset_e7=5000)
        # A: COUNT, then answer requests for items 0..2 only (the transfer stays open)
        a.start_upload(first)
        end = time.monotonic() + 5.0
        while time.monotonic() < end and not any(
            m.get_type() == "MISSION_REQUEST_INT" and m.seq == 3 for m in a.received
        ):
            a.answer(first, a.poll(0.05), upto=3)
        assert any(m.seq == 3 for m in a.of_type("MISSION_REQUEST_INT")), "A's upload stalled"
        # B: a second upload while A's is in progress
        b.start_upload(second)
        end = time.monotonic() + 3.0
        while time.monotonic() < end and not b.of_type("MISSION_ACK"):
            b.poll(0.05)
            a.answer(first, a.poll(0.01), upto=3)  # keep A alive (answers re-requests < 3)
        acks_b = b.of_type("MISSION_ACK")
        assert [m.type for m in acks_b] == [mavlink2.MAV_MISSION_DENIED]
        assert not b.of_type("MISSION_REQUEST_INT")  # B's upload never started
        texts = [m.text for m in b.of_type("STATUSTEXT")]
        assert any("refused: busy" in t and "246/190" in t for t in texts), texts
        # A's own transfer carries on untouched: the vehicle re-requests item 3 on its timer
        result, end = -1, time.monotonic() + 5.0
        while result < 0 and time.monotonic() < end:
            result = a.answer(first, a.poll(0.05), upto=None)
        assert result == mavlink2.MAV_MISSION_ACCEPTED
        assert [m.type for m in a.of_type("MISSION_ACK")] == [mavlink2.MAV_MISSION_ACCEPTED]
        stored = b.download()
        assert [item_key(m) for m in stored] == [
            item_key(mavlink2.MAVLink_mission_item_int_message(1, 1, *it)) for it in first
        ]
        # after A's transfer ended, B may upload
        assert b.upload(second) == mavlink2.MAV_MISSION_ACCEPTED
        stored = a.download()
        assert [item_key(m) for m in stored] == [
            item_key(mavlink2.MAVLink_mission_item_int_message(1, 1, *it)) for it in second
        ]
    finally:
        a.close()
        b.close()
        assert vp.stop() == 0, vp.console()
