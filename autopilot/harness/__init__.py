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

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

# name -> module: imported on first use, so that loading the pytest plugin (in every
# pytest run of an install) does not import the vehicle
_WHERE: dict[str, str] = {
    "Artifacts": "autopilot.harness.artifacts",
    "ConnectionUrls": "autopilot.harness.urls",
    "Health": "autopilot.harness.monitor",
    "InProcessVehicle": "autopilot.harness.inprocess",
    "MAX_SPEED": "autopilot.harness.spec",
    "PortReservation": "autopilot.harness.ports",
    "ProcessVehicle": "autopilot.harness.process",
    "READY_RE": "autopilot.harness.process",
    "READY_SENSOR_BITS": "autopilot.harness.monitor",
    "TelemetryMonitor": "autopilot.harness.monitor",
    "VehicleError": "autopilot.harness.process",
    "VehicleSpec": "autopilot.harness.spec",
    "build_vehicle": "autopilot.harness.inprocess",
    "claim_udp_port": "autopilot.harness.ports",
    "failure": "autopilot.harness.events_file",
    "gnss_outage": "autopilot.harness.events_file",
    "reserve_udp_port": "autopilot.harness.ports",
    "start_fleet": "autopilot.harness.fleet",
    "start_in_process": "autopilot.harness.inprocess",
    "start_process": "autopilot.harness.process",
    "wind": "autopilot.harness.events_file",
    "EventError": "autopilot.sitl.sim_events",
    "FailureEvent": "autopilot.sitl.sim_events",
    "GnssOutageEvent": "autopilot.sitl.sim_events",
    "SimEvent": "autopilot.sitl.sim_events",
    "WindEvent": "autopilot.sitl.sim_events",
    "load_events": "autopilot.sitl.sim_events",
    "write_events": "autopilot.harness.events_file",
}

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


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_WHERE[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
