"""hexsitl's public API for automated SITL tests: start vehicles, connect, wait, inject, stop.

Everything a user may import is named here; the modules behind it may change. Semver: a
name in ``__all__`` keeps its meaning within a major version; new keyword arguments get
defaults that keep the old behaviour.

    from autopilot.harness import VehicleSpec, start_process, failure

    with start_process(VehicleSpec(scenario="open_field", seed=3, speedup=10)) as v:
        mavsdk_url = v.urls.mavsdk       # "udpin://0.0.0.0:<port>"
        ...                              # fly it with any client
    print(v.artifacts.tlog)

The pytest plugin (:mod:`autopilot.harness.pytest_plugin`, entry point ``hexsitl``) wraps
this in fixtures. See docs/harness.md.
"""

from autopilot.harness.artifacts import Artifacts
from autopilot.harness.events_file import failure, gnss_outage, wind, write_events
from autopilot.harness.fleet import start_fleet
from autopilot.harness.inprocess import InProcessVehicle, build_vehicle, start_in_process
from autopilot.harness.monitor import READY_SENSOR_BITS, Health, TelemetryMonitor
from autopilot.harness.ports import PortReservation, claim_udp_port, reserve_udp_port
from autopilot.harness.process import READY_RE, ProcessVehicle, VehicleError, start_process
from autopilot.harness.spec import MAX_SPEED, VehicleSpec
from autopilot.harness.urls import ConnectionUrls
from autopilot.sitl.sim_events import (
    EventError,
    FailureEvent,
    GnssOutageEvent,
    SimEvent,
    WindEvent,
    load_events,
)

__all__ = [
    "MAX_SPEED",
    "READY_RE",
    "READY_SENSOR_BITS",
    "Artifacts",
    "ConnectionUrls",
    "EventError",
    "FailureEvent",
    "GnssOutageEvent",
    "Health",
    "InProcessVehicle",
    "PortReservation",
    "ProcessVehicle",
    "SimEvent",
    "TelemetryMonitor",
    "VehicleError",
    "VehicleSpec",
    "WindEvent",
    "build_vehicle",
    "claim_udp_port",
    "failure",
    "gnss_outage",
    "load_events",
    "reserve_udp_port",
    "start_fleet",
    "start_in_process",
    "start_process",
    "wind",
    "write_events",
]
