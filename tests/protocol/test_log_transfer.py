"""Log download over LinkEndpoint: listing, chunking, loss and re-request, bad requests,
pacing beside telemetry. The files are in memory (a LogStore double)."""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.log_transfer import LOG_DATA_LEN, LogFileInfo, LogTransfer
from tests.protocol.fake_gcs import VEHICLE, Gcs, LossyLink, make_vehicle, run

CHUNK = 512 * LOG_DATA_LEN  # MAVSDK's log_files chunk (kTableBins bins)


class MemoryStore:
    """Logs in memory; ``grow`` appends to one, as the run's .tlog grows."""

    def __init__(self, files: dict[str, bytes]) -> None:
        self.files = dict(files)
        self.erased = False
        self.lists = 0

    def list_logs(self) -> list[LogFileInfo]:
        self.lists += 1
        if self.erased:
            return []
        return [
            LogFileInfo(n, len(b), 1_700_000_000 + i) for i, (n, b) in enumerate(self.files.items())
        ]

    def read(self, name: str, offset: int, count: int) -> bytes:
        return self.files[name][offset : offset + count]

    def erase(self) -> None:
        self.erased = True


def _blob(n: int, seed: int = 0) -> bytes:
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


def _vehicle(files: dict[str, bytes]):  # type: ignore[no-untyped-def]
    veh = make_vehicle()
    store = MemoryStore(files)
    veh.endpoint.set_log_store(store)
    return veh, store


def _list(gcs: Gcs, start: int = 0, end: int = 0xFFFF) -> None:
    gcs.send(mavlink2.MAVLink_log_request_list_message(*VEHICLE, start, end))


def _req(gcs: Gcs, log_id: int, ofs: int, count: int) -> None:
    gcs.send(mavlink2.MAVLink_log_request_data_message(*VEHICLE, log_id, ofs, count))


def _assemble(gcs: Gcs, log_id: int, size: int) -> bytes:
    buf = bytearray(size)
    for m in gcs.of_type("LOG_DATA"):
        if m.id == log_id and m.count:
            buf[m.ofs : m.ofs + m.count] = bytes(m.data[: m.count])
    return bytes(buf)


def test_list_reports_every_log_with_size_and_time() -> None:
    files = {"a.tlog": _blob(1000), "b.bin": _blob(5, 1)}
    veh, _ = _vehicle(files)
    gcs = Gcs()
    _list(gcs)
    run(veh, gcs, 0, 50_000)
    entries = gcs.of_type("LOG_ENTRY")
    assert [(e.id, e.num_logs, e.last_log_num, e.size, e.time_utc) for e in entries] == [
        (0, 2, 1, 1000, 1_700_000_000),
        (1, 2, 1, 5, 1_700_000_001),
    ]


def test_list_range_and_no_logs() -> None:
    veh, _ = _vehicle({"a": b"x", "b": b"yy", "c": b"zzz"})
    gcs = Gcs()
    _list(gcs, 1, 1)
    run(veh, gcs, 0, 30_000)
    assert [(e.id, e.size) for e in gcs.of_type("LOG_ENTRY")] == [(1, 2)]
    empty = make_vehicle()  # no store: what a run without --log-dir serves
    gcs2 = Gcs()
    _list(gcs2)
    run(empty, gcs2, 0, 30_000)
    (e,) = gcs2.of_type("LOG_ENTRY")
    assert (e.id, e.num_logs, e.last_log_num, e.size) == (0, 0, 0, 0)


def test_whole_file_in_90_byte_chunks_with_short_last() -> None:
    data = _blob(1000)
    veh, _ = _vehicle({"a": data})
    gcs = Gcs()
    _list(gcs)
    _req(gcs, 0, 0, 0xFFFFFFFF)
    run(veh, gcs, 0, 200_000)
    msgs = [m for m in gcs.of_type("LOG_DATA")]
    assert [m.ofs for m in msgs] == list(range(0, 1000, 90))
    assert all(m.count == 90 for m in msgs[:-1]) and msgs[-1].count == 1000 % 90
    assert _assemble(gcs, 0, 1000) == data


def test_snapshot_at_listing_time_for_a_growing_file() -> None:
    data = _blob(500)
    veh, store = _vehicle({"flight.tlog": data})
    gcs = Gcs()
    _list(gcs)
    run(veh, gcs, 0, 20_000)
    store.files["flight.tlog"] = data + _blob(300, 2)  # written on after the listing
    _req(gcs, 0, 0, 0xFFFFFFFF)
    run(veh, gcs, 20_000, 100_000)
    assert sum(m.count for m in gcs.of_type("LOG_DATA")) == 500
    assert _assemble(gcs, 0, 500) == data
    _list(gcs)  # a new listing sees the new size
    run(veh, gcs, 120_000, 20_000)
    assert gcs.of_type("LOG_ENTRY")[-1].size == 800


def test_bad_id_and_offset_get_one_empty_log_data() -> None:
    veh, _ = _vehicle({"a": _blob(200)})
    gcs = Gcs()
    _list(gcs)
    run(veh, gcs, 0, 20_000)
    for log_id, ofs in ((7, 0), (0, 200), (0, 10_000)):
        gcs.received.clear()
        _req(gcs, log_id, ofs, 90)
        run(veh, gcs, 20_000, 50_000)
        assert [(m.id, m.ofs, m.count) for m in gcs.of_type("LOG_DATA")] == [(log_id, ofs, 0)]


def test_request_end_stops_and_re_request_of_any_chunk_works() -> None:
    data = _blob(20 * 90)
    veh, _ = _vehicle({"a": data})
    gcs = Gcs()
    _list(gcs)
    _req(gcs, 0, 0, 0xFFFFFFFF)
    gcs.send(mavlink2.MAVLink_log_request_end_message(*VEHICLE))
    run(veh, gcs, 0, 100_000)
    assert gcs.of_type("LOG_DATA") == []  # ended before the first outgoing call
    for ofs in (900, 0, 1710, 900):
        gcs.received.clear()
        _req(gcs, 0, ofs, 90)
        run(veh, gcs, 100_000, 30_000)
        (m,) = gcs.of_type("LOG_DATA")
        assert (m.ofs, m.count, bytes(m.data)) == (ofs, 90, data[ofs : ofs + 90])


def test_erase_empties_the_list() -> None:
    veh, store = _vehicle({"a": _blob(10)})
    gcs = Gcs()
    gcs.send(mavlink2.MAVLink_log_erase_message(*VEHICLE))
    _list(gcs)
    run(veh, gcs, 0, 30_000)
    assert store.erased
    assert [e.num_logs for e in gcs.of_type("LOG_ENTRY")] == [0]


def test_mavsdk_like_download_survives_loss_both_ways() -> None:
    """The client as MAVSDK's log_files: one 512-bin chunk at a time; when the last bin
    arrives or 0.5 s pass without data, re-request the first missing range."""
    size = 2 * CHUNK + 4321
    data = _blob(size, 3)
    veh, _ = _vehicle({"flight.tlog": data})
    gcs = Gcs()
    up = LossyLink(0.2, np.random.default_rng(1))
    down = LossyLink(0.1, np.random.default_rng(2))
    _list(gcs)
    run(veh, gcs, 0, 100_000)
    buf = bytearray(size)
    have = [False] * (-(-size // LOG_DATA_LEN))
    chunk = 0
    seen = 0
    last_rx = 0
    wall = 100_000

    def missing_range() -> tuple[int, int] | None:
        lo = chunk * 512
        hi = min(lo + 512, len(have))
        first = next((b for b in range(lo, hi) if not have[b]), None)
        if first is None:
            return None
        end = next((b for b in range(first, hi) if have[b]), hi)
        return first * LOG_DATA_LEN, (end - first) * LOG_DATA_LEN

    _req(gcs, 0, 0, CHUNK)
    while not all(have) and wall < 120_000_000:
        wall = run(veh, gcs, wall, 10_000, up=up, down=down)
        new = gcs.of_type("LOG_DATA")[seen:]
        seen += len(new)
        for m in new:
            last_rx = wall
            if m.count:
                buf[m.ofs : m.ofs + m.count] = bytes(m.data[: m.count])
                have[m.ofs // LOG_DATA_LEN] = True
        while chunk * 512 < len(have) and missing_range() is None:
            chunk += 1
            if chunk * 512 < len(have):
                _req(gcs, 0, chunk * CHUNK, CHUNK)
        rng = missing_range()
        last_bin = min(chunk * 512 + 511, len(have) - 1)
        if rng is not None and (
            wall - last_rx >= 500_000 or any(m.ofs // LOG_DATA_LEN == last_bin for m in new)
        ):
            _req(gcs, 0, *rng)
            last_rx = wall
    assert all(have)
    assert bytes(buf) == data
    assert down.lost > 0 and up.lost > 0  # the loss really happened


def test_paced_per_call_and_telemetry_keeps_its_rate() -> None:
    veh, _ = _vehicle({"a": _blob(200_000)})
    veh.endpoint.scheduler.set_interval(mavlink2.MAVLINK_MSG_ID_ATTITUDE, 20_000)  # 50 Hz
    gcs = Gcs()
    _list(gcs)
    _req(gcs, 0, 0, 0xFFFFFFFF)
    per_call: list[int] = []
    ep = veh.endpoint
    for k in range(1, 101):  # 1 s in 10 ms calls
        for f in gcs.take():
            ep.receive(f, k * 10_000, k * 10_000)
        frames = ep.outgoing(k * 10_000, k * 10_000)
        before = len(gcs.of_type("LOG_DATA"))
        for f in frames:
            gcs.on_frame(f, k * 10_000)
        per_call.append(len(gcs.of_type("LOG_DATA")) - before)
    # the rate (2000 B per 10 ms) allows 22 a call: the per-call cap of 16 binds, and the
    # first call's LOG_ENTRY takes one of its 16 places
    assert per_call == [15] + [16] * 99
    assert len(gcs.of_type("ATTITUDE")) >= 49  # telemetry not starved


def test_rate_cap_on_wall_time() -> None:
    lt = LogTransfer(rate_bytes_s=9000.0, max_per_call=50)
    store = MemoryStore({"a": _blob(100_000)})
    lt.set_store(store)
    lt.handle(mavlink2.MAVLink_log_request_list_message(*VEHICLE, 0, 0xFFFF))
    lt.handle(mavlink2.MAVLink_log_request_data_message(*VEHICLE, 0, 0, 100_000))
    n = 0
    for k in range(1, 1001):  # 1 s of wall time in 1 ms calls
        n += sum(1 for m in lt.due(k * 1000) if m.get_type() == "LOG_DATA")
    # 9000 B/s = 100 LOG_DATA/s, plus the initial burst (one call's worth: 50)
    assert 100 <= n <= 100 + 50
