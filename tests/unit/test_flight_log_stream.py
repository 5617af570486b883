"""The streamed run logs: the flight log appended to flight_log.bin at each flush and
dropped from memory, readable after a crash up to the last complete row; detections,
events, breaches and run.json flushed beside it; the same flight bit for bit whether
streamed or kept in memory; the report drawn from a log dir cut short."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from autopilot.lib.config_error import ConfigError
from autopilot.sitl.flight_log import (
    COLUMNS,
    STREAM_FILE,
    FlightLog,
    load_flight_log,
    read_stream,
    stream_header,
)
from autopilot.sitl.run_logs import RunLogStream, save_run_logs
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.report_inputs import load_inputs

ROW_BYTES = 8 * len(COLUMNS)  # 40 float64 = 320 bytes a row
OUTER_HZ = 50


def fake_rows(n: int, start: int = 0) -> list[tuple[float, ...]]:
    return [tuple(float(i * 100 + j) + 0.1 for j in range(len(COLUMNS))) for i in
            range(start, start + n)]  # fmt: skip


def test_header_aligns_rows_to_8_bytes_and_names_the_columns() -> None:
    h = stream_header()
    assert len(h) % 8 == 0
    assert h.splitlines()[1].decode().strip().split(",") == list(COLUMNS)


def test_flush_writes_the_rows_and_drops_them_from_memory(tmp_path: Path) -> None:
    log = FlightLog()
    log.rows.extend(fake_rows(3))
    path = log.open_stream(tmp_path)
    assert path == tmp_path / STREAM_FILE
    assert read_stream(path).shape == (0, len(COLUMNS))  # header only until the first flush
    log.flush()
    assert log.rows == [] and log.rows_flushed == 3
    assert path.stat().st_size == len(stream_header()) + 3 * ROW_BYTES
    log.rows.extend(fake_rows(2, start=3))
    assert log.n_rows == 5
    # as_array joins the file and the rows in memory, in order, exactly
    np.testing.assert_array_equal(log.as_array(), np.asarray(fake_rows(5)))
    log.flush()
    log.flush()  # idle: nothing more
    np.testing.assert_array_equal(read_stream(path), np.asarray(fake_rows(5)))
    assert log.column("e_m").tolist() == [i * 100 + 2.1 for i in range(5)]
    log.close_stream()


def test_a_file_cut_in_the_middle_of_a_row_reads_the_rows_before(tmp_path: Path) -> None:
    log = FlightLog()
    path = log.open_stream(tmp_path)
    log.rows.extend(fake_rows(4))
    log.close_stream()
    size = path.stat().st_size
    with path.open("r+b") as f:  # a crash in the middle of the 4th row's write
        f.truncate(size - ROW_BYTES // 2)
    got = load_flight_log(str(path))  # a str as well as a Path (the user guide's example)
    assert got["time_s"].tolist() == [0.1, 100.1, 200.1]
    np.testing.assert_array_equal(got["wind_e_m_s"], [39.1, 139.1, 239.1])


def test_a_file_that_is_not_a_flight_log_is_refused(tmp_path: Path) -> None:
    p = tmp_path / STREAM_FILE
    p.write_bytes(b"PAR1 not ours\n")
    with pytest.raises(ValueError, match="not a streamed hexsitl flight log"):
        read_stream(p)


def test_without_a_stream_retain_rows_bounds_the_memory() -> None:
    log = FlightLog()
    log.retain_rows = 10
    log.rows.extend(fake_rows(25))
    log.events.extend((i, 6, f"text {i}") for i in range(300))
    log.flush()
    assert [r[0] for r in log.rows] == [i * 100 + 0.1 for i in range(15, 25)]  # the last 10
    assert len(log.events) == 256 and log.events[0][2] == "text 44"  # 300 - 256 = 44


def test_streamed_and_in_memory_flights_are_identical(tmp_path: Path) -> None:
    """Streaming changes where rows live, never what they are: same seed, same rows."""
    a = Vehicle(VehicleConfig(links=0, seed=3))
    b = Vehicle(VehicleConfig(links=0, seed=3))
    stream = RunLogStream(b, tmp_path, None)
    for i in range(6):
        a.run_for(0.5)
        b.run_for(0.5)
        if i % 2 == 0:
            stream.flush()
    assert len(b.log.rows) < b.log.n_rows == a.log.n_rows == 3 * OUTER_HZ + 1
    np.testing.assert_array_equal(a.log.as_array(), b.log.as_array())
    stream.close()
    save_run_logs(b, tmp_path)
    with np.load(tmp_path / "flight_log.npz") as z:
        np.testing.assert_array_equal(z["data"], a.log.as_array())


def test_run_logs_are_readable_before_the_end_of_the_run(tmp_path: Path) -> None:
    v = Vehicle(VehicleConfig(links=1))
    stream = RunLogStream(v, tmp_path, None)
    info = json.loads((tmp_path / "run.json").read_text())
    assert (info["status"], info["sim_time_s"]) == ("running", 0.0)  # written at start
    v.run_for(2.0)
    v.broadcast_statustext(4, "Failsafe: test event")
    stream.flush()
    info = json.loads((tmp_path / "run.json").read_text())
    assert (info["status"], info["sim_time_s"]) == ("running", 2.0)
    with (tmp_path / "events.csv").open() as f:
        events = list(csv.DictReader(f))
    assert events[-1] == {"time_s": "2.000000", "severity": "4", "text": "Failsafe: test event"}
    assert v.log.events == []  # on disk, not in memory
    assert read_stream(tmp_path / STREAM_FILE)[-1, 0] == 2.0
    for name in ("detections.csv", "geofence.csv", "collisions.csv"):
        assert (tmp_path / name).read_text().count("\n") == 1  # header, nothing happened
    stream.close()
    save_run_logs(v, tmp_path)
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "finished"
    with (tmp_path / "events.csv").open() as f:
        assert [r["text"] for r in csv.DictReader(f)][-1] == "Failsafe: test event"


def test_the_report_reads_a_log_dir_cut_short(tmp_path: Path) -> None:
    v = Vehicle(VehicleConfig(links=0))
    stream = RunLogStream(v, tmp_path, None)
    v.run_for(3.0)
    stream.flush()  # ... and then a kill -9: no npz, run.json still 'running'
    stream.close()  # (closing only releases the files: no end-of-run summary)
    assert not (tmp_path / "flight_log.npz").exists()
    inputs = load_inputs(tmp_path)
    assert inputs.log["time_s"][-1] == 3.0
    assert inputs.run is not None and not inputs.run.finished
    assert any("cut short" in n for n in inputs.notes)


def test_a_dir_without_any_flight_log_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"no flight_log\.npz or flight_log\.bin"):
        load_inputs(tmp_path)
