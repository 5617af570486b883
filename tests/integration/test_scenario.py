"""``hexsitl run --scenario FILE|NAME``: a bad scenario stops start-up naming the field, a
bad name lists the shipped ones; the default scenario's GNSS receiver is what GPS_RAW_INT
reports."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.gnss_receiver import GnssReceiver, GnssReceiverParams
from sim.world import World, default_scenario, load_scenario, resolve_scenario
from tests.integration.mav_client import MavClient
from tests.integration.test_cli import hexsitl
from tests.integration.vehicle_process import free_udp_port, start_vehicle

pytestmark = pytest.mark.integration

GOOD_HOME = "[home]\nlat_deg = 47.0\nlon_deg = 8.0\nalt_m = 400.0\n"


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("body", "field"),
    [
        (GOOD_HOME + "[[obstacles]]\nheight_m = -3.0\n"
         "polygon_ne_m = [[0.0, 0.0], [0.0, 10.0], [10.0, 10.0]]\n", "obstacles[0].height_m"),
        (GOOD_HOME + "[wind]\nspeeed_m_s = 3.0\n", "wind.speeed_m_s"),
        ("[home]\nlat_deg = 95.0\nlon_deg = 8.0\nalt_m = 400.0\n", "home.lat_deg"),
    ],
)  # fmt: skip
def test_bad_scenario_field_exits_2_naming_it(tmp_path: Path, body: str, field: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(body)
    port = str(free_udp_port())
    r = hexsitl("run", "--no-gcs-link", "--api-port", port, "--exit-after", "1",
                "--scenario", str(path))  # fmt: skip
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert len(lines) == 1, r.stderr
    assert "--scenario" in lines[0] and field in lines[0], lines[0]
    assert "Traceback" not in r.stderr


@pytest.mark.timeout(60)
def test_missing_scenario_file_exits_2() -> None:
    r = hexsitl("run", "--no-gcs-link", "--api-port", str(free_udp_port()), "--exit-after",
                "1", "--scenario", "no-such-scenario.toml")  # fmt: skip
    assert r.returncode == 2 and "--scenario" in r.stderr, r.stderr


@pytest.mark.timeout(90)
def test_default_scenario_streams_the_receivers_satellites(tmp_path: Path) -> None:
    # the satellites a receiver at home sees depend only on the constellation at the fix's
    # time and on the world (the receiver's random errors do not change the count), so an
    # in-process receiver at the same place and time must count the same
    v = start_vehicle(tmp_path, speedup="5")
    try:
        with MavClient(v.client_port) as c:
            msgs = c.collect("GPS_RAW_INT", 3.0)
    finally:
        v.stop()
    fixes = [m for m in msgs if m.fix_type == 3]
    assert len(fixes) >= 5, [(m.fix_type, m.satellites_visible) for m in msgs]
    world = World(default_scenario())
    rx = GnssReceiver(GnssReceiverParams(), world, np.random.default_rng(0))
    for m in fixes:
        ref = rx.measure((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), m.time_usec)
        assert m.satellites_visible == ref.satellites
        assert m.eph == round(ref.hdop * 100)  # GPS_RAW_INT.eph is HDOP x 100
        assert m.h_acc == pytest.approx(ref.eph_m * 1000, rel=0.02)  # mm
    # an open field and the four-constellation receiver: ~8-10 GPS + 6-8 Galileo + 6-9
    # GLONASS + 6-8 BeiDou above the 10 degree mask (26..33 over three days from Zurich)
    assert 16 <= fixes[-1].satellites_visible <= 40


@pytest.mark.timeout(60)
def test_unknown_scenario_name_exits_2_with_one_line_listing_the_shipped_names() -> None:
    r = hexsitl("run", "--no-gcs-link", "--api-port", str(free_udp_port()), "--exit-after",
                "1", "--scenario", "suburb")  # fmt: skip
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert len(lines) == 1, r.stderr
    assert "--scenario" in lines[0] and "'suburb'" in lines[0], lines[0]
    assert "fire_survey, open_field, urban" in lines[0], lines[0]


@pytest.mark.timeout(90)
def test_scenario_by_name_flies_the_shipped_file_and_run_json_names_it(tmp_path: Path) -> None:
    import json

    v = start_vehicle(
        tmp_path,
        log_dir=tmp_path / "log",
        speedup="5",
        extra=("--scenario", "urban", "--exit-after", "4"),
    )
    with MavClient(v.client_port) as c:
        msgs = c.collect("GPS_RAW_INT", 2.0)
    assert v.wait_exit(timeout_s=30.0) == 0, v.console()
    meta = json.loads((tmp_path / "log" / "run.json").read_text())
    assert meta["scenario_name"] == load_scenario("urban").name == "zurich-urban"
    assert Path(meta["scenario_path"]) == resolve_scenario("urban")
    fixes = [m for m in msgs if m.fix_type == 3]
    assert fixes and all(m.satellites_visible <= 14 for m in fixes)  # GPS only, as before
