"""N vehicles in one process over one world: PX4's multi-vehicle SITL numbering.

Vehicle ``k`` of a fleet started at instance ``i0`` is PX4 SITL instance ``i = i0 + k``:
MAV_SYS_ID ``i + 1``, API link local 14580+i -> remote 14540+i (14549 above instance 9),
GCS link local 18570+i -> remote 14550 (PX4's ROMFS ``px4-rc.mavlink``;
:meth:`RunOptions.ports_for_instance`). The
vehicles stand :data:`SPAWN_SPACING_M` apart along a line to the north of home, as PX4's
Gazebo ``sitl_multiple_run.sh`` spawns instance N at y = 3 N m (y is north in Gazebo's ENU
world). They share one fire and one wind (autopilot/sitl/shared_world.py): the wind is
sampled once per fast tick, then every vehicle ticks on the same sim time. Each vehicle
keeps its own links, tlog and log folder ``vehicle<k+1>/`` (one :class:`Runner` each);
:class:`FleetRunner` paces them all on one clock.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from autopilot.lib.clock import US_PER_S
from autopilot.lib.polygon import point_in_polygon
from autopilot.params.registry import ParamStore
from autopilot.sitl.runner import (
    MAX_CATCH_UP_TICKS,
    MAX_MODE_TICKS_PER_YIELD,
    Runner,
    RunOptions,
    RunResult,
    run_until_stopped,
)
from autopilot.sitl.shared_world import SharedWorld
from autopilot.sitl.vehicle import Vehicle
from autopilot.sitl.vehicle_config import FAST_DT_S, FAST_DT_US, VehicleConfig

SPAWN_SPACING_M = 3.0
"""Metres between neighbours on the spawn line (PX4 Gazebo classic's 3 m)."""
MAX_VEHICLES = 50


def spawn_ned_m(k: int) -> tuple[float, float]:
    """Where vehicle ``k`` of a fleet starts: ``3 k`` m north of home, on the line."""
    return (SPAWN_SPACING_M * k, 0.0)


def fleet_configs(base: VehicleConfig, n: int) -> list[VehicleConfig]:
    """The configs of an ``n``-vehicle fleet: ``base`` for vehicle 0, then one instance,
    one spawn point and one set of seed streams more per vehicle."""
    if not 1 <= n <= MAX_VEHICLES:
        raise ValueError(f"a fleet has 1..{MAX_VEHICLES} vehicles, not {n}")
    return [
        replace(base, instance=base.instance + k, spawn_ned_m=spawn_ned_m(k), fleet_index=k)
        for k in range(n)
    ]


def check_spawn(config: VehicleConfig) -> None:
    """A vehicle must not start inside an obstacle's footprint (ValueError naming both)."""
    n, e = config.spawn_ned_m
    for ob in config.run_scenario.obstacles:
        if point_in_polygon(n, e, ob.polygon_ne_m):
            raise ValueError(
                f"vehicle {config.fleet_index + 1}'s spawn point ({n:g}, {e:g}) m is inside "
                f"obstacle '{ob.name}'"
            )


def vehicle_log_dir(log_dir: Path | None, k: int) -> Path | None:
    """Vehicle ``k``'s log folder inside the run's: ``vehicle1/``, ``vehicle2/``..."""
    return None if log_dir is None else log_dir / f"vehicle{k + 1}"


class Fleet:
    """The vehicles and their shared world, stepped together (no I/O)."""

    def __init__(self, world: SharedWorld, vehicles: Sequence[Vehicle]) -> None:
        if not vehicles:
            raise ValueError("a fleet needs at least one vehicle")
        self.world = world
        self.vehicles = list(vehicles)
        self._wind_varies = world.wind_varies

    @classmethod
    def build(cls, base: VehicleConfig, params: Sequence[ParamStore]) -> Fleet:
        """One vehicle per parameter store (each vehicle owns its store: MAV_SYS_ID)."""
        if len({id(p) for p in params}) != len(params):
            raise ValueError("each vehicle of a fleet needs its own ParamStore")
        configs = fleet_configs(base, len(params))
        for c in configs:
            check_spawn(c)
        world = SharedWorld.from_config(configs[0])
        vehicles = [Vehicle(c, p, world=world) for c, p in zip(configs, params, strict=True)]
        return cls(world, vehicles)

    @property
    def now_us(self) -> int:
        return self.vehicles[0].now_us

    def tick(self) -> None:
        """One fast step of the world: the wind once (at the lead vehicle, as a lone
        vehicle samples it), then every vehicle."""
        vehicles = self.vehicles
        if self._wind_varies:
            lead = vehicles[0]
            s = lead.plant
            w = self.world.step_wind(
                s.pos_ned_m, s.vel_ned_m_s, lead.clock.now_us + FAST_DT_US, FAST_DT_S
            )
            for v in vehicles:
                v.wind_ned_m_s = w
        for v in vehicles:
            v.tick()

    def run_for(self, seconds: float) -> None:
        """Advance ``seconds`` of sim time (headless: tests and benchmarks)."""
        end = self.now_us + round(seconds * US_PER_S)
        while self.now_us < end:
            self.tick()


def fleet_options(options: RunOptions, instance0: int, n: int) -> list[RunOptions]:
    """Each vehicle's run options: PX4's ports for its instance, its own log folder. The
    ports in ``options`` are those of vehicle 0; the others follow the numbering."""
    base = RunOptions.ports_for_instance(instance0)
    out = []
    for k in range(n):
        ports = RunOptions.ports_for_instance(instance0 + k)

        def shift(key: str, ports: dict[str, int] = ports) -> int:
            """A user's port override moves with the block; 0 (any free port) stays 0."""
            given: int = getattr(options, key)
            return given + ports[key] - base[key] if given else 0

        out.append(
            replace(
                options,
                log_dir=vehicle_log_dir(options.log_dir, k),
                instance=instance0 + k,
                api_remote_port=shift("api_remote_port"),
                api_local_port=shift("api_local_port"),
                gcs_remote_port=shift("gcs_remote_port"),
                gcs_local_port=shift("gcs_local_port"),
            )
        )
    return out


class FleetRunner:
    """Paces a fleet on one clock and serves every vehicle's links (one Runner each)."""

    def __init__(self, fleet: Fleet, options: RunOptions) -> None:
        self.fleet = fleet
        self.options = options
        per = fleet_options(options, fleet.vehicles[0].config.instance, len(fleet.vehicles))
        self.runners = [
            Runner(v, replace(o, quiet=True)) for v, o in zip(fleet.vehicles, per, strict=True)
        ]
        self._stop_reason: str | None = None

    def stop(self, reason: str) -> None:
        self._stop_reason = reason

    def _ended(self) -> str | None:
        reasons = [r._ended() for r in self.runners]  # each marks its flight and linger
        if self._stop_reason is not None:
            return self._stop_reason
        o = self.options
        if o.exit_after_s is not None and self.fleet.now_us >= o.exit_after_s * US_PER_S:
            return f"exit after {o.exit_after_s:g} s"
        if o.exit_on_land and all(r is not None for r in reasons):
            return "all landed and disarmed"
        return None

    async def run(self) -> list[RunResult]:
        for r in self.runners:
            await r.open_links()
            if not self.options.quiet:
                r.print_ready()
        fleet = self.fleet
        runners = self.runners
        speed = self.options.speedup
        wall0 = time.monotonic()
        sim0_us = fleet.now_us
        for r in runners:
            r._service_links()
        reason: str | None = None
        while reason is None:
            if speed is None:
                for _ in range(MAX_MODE_TICKS_PER_YIELD):
                    fleet.tick()
                    for r in runners:
                        r._send_due()
            else:
                target_us = sim0_us + (time.monotonic() - wall0) * speed * US_PER_S
                n = 0
                while fleet.now_us + FAST_DT_US <= target_us and n < MAX_CATCH_UP_TICKS:
                    fleet.tick()
                    for r in runners:
                        r._send_due()
                    n += 1
                if n == MAX_CATCH_UP_TICKS:  # fell behind: re-anchor instead of bursting
                    wall0 = time.monotonic()
                    sim0_us = fleet.now_us
            for r in runners:
                r._service_links()
            if speed is None:
                await asyncio.sleep(0)
            else:
                next_wall = wall0 + (fleet.now_us + FAST_DT_US - sim0_us) / (speed * US_PER_S)
                await asyncio.sleep(max(0.0, next_wall - time.monotonic()))
            reason = self._ended()
        wall_s = time.monotonic() - wall0
        results = []
        for r in runners:
            r._service_links()
            results.append(r._finish(reason, wall_s))
        if not self.options.quiet:
            sim_s = fleet.now_us / US_PER_S
            print(
                f"hexsitl: fleet of {len(runners)} stopped ({reason}) after {sim_s:.1f} s sim "
                f"in {wall_s:.1f} s wall ({results[0].realtime_factor:.1f}x)",
                flush=True,
            )
        return results


def run_fleet_blocking(fleet: Fleet, options: RunOptions) -> list[RunResult]:
    """Run until an end condition or SIGINT/SIGTERM, then write every vehicle's logs."""
    last = options.instance + len(fleet.vehicles) - 1
    return run_until_stopped(
        FleetRunner(fleet, options), f"a vehicle of instances {options.instance}..{last}"
    )
