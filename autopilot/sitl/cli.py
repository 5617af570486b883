"""``hexsitl`` command line: run the vehicle, fly the demo, print parameters, benchmark.

A bad argument or config stops start-up with one line naming the field (exit code 2).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from autopilot.lib.config_error import ConfigError
from autopilot.lib.geodesy import GeoOrigin

if TYPE_CHECKING:
    from autopilot.sitl.sim_events import SimEvent

__all__ = ["ConfigError", "build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr (exit 2), like every other bad
    input; ``--help`` still prints the usage."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"{self.prog}: error: {_one_line(message)}\n")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _file_error(flag: str, path: Path, exc: Exception) -> ConfigError:
    """``--flag: FILE: field: problem`` from a loader's error, naming the file once."""
    msg = _one_line(str(exc))
    return ConfigError(f"{flag}: {msg}" if str(path) in msg else f"{flag}: {path}: {msg}")


def check_log_dir(path: Path, flag: str = "--log-dir") -> None:
    """Create ``path`` and prove a file can be written in it, before the vehicle starts:
    a log directory that fails only at the end would lose the whole flight."""
    import tempfile

    if path.exists() and not path.is_dir():
        raise ConfigError(f"{flag}: {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise ConfigError(f"{flag}: {path}: cannot write there: {exc.strerror or exc}") from None


def _parse_home(text: str) -> GeoOrigin:
    parts = text.split(",")
    if len(parts) != 3:
        raise ConfigError(f"--home: expected LAT,LON,ALT_M, got {text!r}")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise ConfigError(f"--home: {text!r} is not three numbers") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and -500.0 <= alt <= 9000.0):
        raise ConfigError(f"--home: {text!r} out of range (lat ±90, lon ±180, alt -500..9000 m)")
    return GeoOrigin(lat, lon, alt)


def _parse_speedup(text: str) -> float | None:
    if text == "max":
        return None
    try:
        v = float(text)
    except ValueError:
        raise ConfigError(f"--speedup: {text!r} is neither a number nor 'max'") from None
    if not 0.01 <= v <= 10000:
        raise ConfigError(f"--speedup: {v:g} out of range 0.01..10000 (or 'max')")
    return v


def _add_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--home",
        default=None,
        help="LAT,LON,ALT_M (default: the scenario's home); the scenario's map moves with it",
    )
    p.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="world: a shipped scenario's name (open_field, urban, fire_survey) or a TOML "
        "file of obstacles, GPS-degraded areas, wind, seed, receiver (default: open_field, an "
        "open field with a four-constellation receiver; fields in docs/gnss_model.md)",
    )
    p.add_argument("--speedup", default="1", help="1 (real time), N, or max (lockstep)")
    p.add_argument("--instance", type=int, default=0, help="instance i: sysid 1+i, ports +i")
    p.add_argument(
        "--vehicles",
        type=int,
        default=1,
        metavar="N",
        help="fly N vehicles in one world (instances i..i+N-1, spawned 3 m apart northward, "
        "logs in LOG_DIR/vehicle1..N)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="run seed; every random process spawns from SeedSequence([seed, scenario seed])",
    )
    p.add_argument("--params", type=Path, default=None, help="parameter file (TOML or NAME VALUE)")
    p.add_argument(
        "--vehicle",
        type=Path,
        default=None,
        help="plant TOML file (keys of sim/default_vehicle.toml); an optional [params] table"
        " configures the stack for it, else the stack keeps its own airframe parameters",
    )
    p.add_argument("--mission", type=Path, default=None, help="QGC .plan to preload")
    p.add_argument(
        "--events", type=Path, default=None, help="TOML of failures/wind/GNSS outages at sim times"
    )
    p.add_argument("--log-dir", type=Path, default=None, help="write flight.tlog and flight log")
    p.add_argument("--exit-after", type=float, default=None, metavar="S", help="stop after S sim s")
    p.add_argument("--exit-on-land", action="store_true", help="stop once landed and disarmed")
    p.add_argument(
        "--auto-start",
        action="store_true",
        help="arm and start the stored mission once arming checks pass (headless runs)",
    )
    p.add_argument("--api-port", type=int, default=None, help="remote port of the API link")
    p.add_argument("--api-local-port", type=int, default=None, help="local port (0 = any)")
    p.add_argument("--gcs-port", type=int, default=None, help="remote port of the GCS link")
    p.add_argument("--gcs-local-port", type=int, default=None, help="local port (0 = any)")
    p.add_argument("--no-gcs-link", action="store_true", help="open only the API link")
    p.add_argument(
        "--bind",
        default="127.0.0.1",
        metavar="ADDR",
        help="local address of the links (default 127.0.0.1: this host only; 0.0.0.0 exposes "
        "the vehicle to the network, see docs/security.md)",
    )
    p.add_argument(
        "--signing-key",
        type=Path,
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key: 32 raw bytes or 64 hex digits (a missing FILE: no key "
        "yet, SETUP_SIGNING stores one there); MAV_SIGN_CFG=1 makes signing required",
    )


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The whole command line. With ``argv`` only the tool module the command names is
    imported (the others get a help-only entry): ``hexsitl run`` must not pay for the
    planner's and the tuner's scipy imports (~1 s)."""
    parser: argparse.ArgumentParser = _Parser(
        prog="hexsitl", description="MAVLink SITL hexacopter for fire-detection missions"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="start the simulated vehicle")
    _add_run_args(run)
    demo = sub.add_parser("demo", help="fly a short survey mission with a MAVSDK script")
    demo.add_argument("--speedup", default="10", help="vehicle speed-up for the demo")
    demo.add_argument("--log-dir", type=Path, default=Path("hexsitl-demo"), help="log directory")
    demo.add_argument("--seed", type=int, default=0, help="the vehicle's run seed (>= 0)")
    params = sub.add_parser("params", help="print the parameter reference (Markdown)")
    params.add_argument("--write", type=Path, default=None, help="also write it to this file")
    bench = sub.add_parser("bench", help="benchmarks")
    bench_sub = bench.add_subparsers(dest="bench_command", required=True)
    speed = bench_sub.add_parser("speed", help="real-time factor of a 5-minute mission")
    speed.add_argument("--runs", type=int, default=3)
    speed.add_argument("--json", action="store_true", help="print results as JSON")
    speed.add_argument("--no-client", action="store_true", help="only the headless case")
    words = list(argv) if argv is not None else None
    command = words[0] if words else None
    bench_name = words[1] if words and len(words) > 1 and command == "bench" else None
    for module_name, attr, help_text in BENCH_TOOLS:
        load = words is None or bench_name == attr
        _register(bench_sub, module_name, attr, help_text, load)
    for module_name, attr, help_text in TOOLS:
        _register(sub, module_name, attr, help_text, words is None or command == attr)
    return parser


TOOLS: tuple[tuple[str, str, str], ...] = (
    ("autopilot.tools.plan_tool", "plan", "offline planning: routes around no-fly zones, surveys"),
    ("autopilot.tools.report", "report", "plots, an animation and an HTML summary of a flight log"),
    (
        "autopilot.tools.campaign",
        "campaign",
        "fly a spec's matrix of headless runs (pool or Ray): a Parquet table, an HTML summary",
    ),
    (
        "autopilot.tools.tune",
        "tune",
        "propose rate/attitude gains for a target loop bandwidth from the hover linear model;"
        " --verify flies them",
    ),
)
"""Sub-commands living in their own modules: (module, name, help). Each module defines
``add_arguments(parser)`` and ``run(args) -> int`` (raising ConfigError for bad input)."""
BENCH_TOOLS: tuple[tuple[str, str, str], ...] = (
    (
        "autopilot.tools.bench_fire",
        "fire",
        "fly the fire survey with and without the GPS-degraded strip: time to detection,"
        " detection error, coverage",
    ),
    ("autopilot.tools.plan_tool", "plan", "offline planning: routes around no-fly zones, surveys"),
    ("autopilot.tools.report", "report", "plots, an animation and an HTML summary of a flight log"),
    (
        "autopilot.tools.campaign_bench",
        "campaign",
        "campaign throughput (runs per hour) on a local process pool and on local Ray",
    ),
    (
        "autopilot.tools.bench_thesis",
        "thesis",
        "fly the thesis's chapter-4 trajectories and score them beside its figures",
    ),
    (
        "autopilot.tools.bench_fleet",
        "fleet",
        "real-time factor of 10 vehicles with a pymavlink client each; time to full coverage"
        " of the 0.5 km^2 survey with 1, 2 and 4 vehicles",
    ),
    (
        "autopilot.tools.bench_soak",
        "soak",
        "memory over a long run: the vehicle's RSS every sim-minute with a client attached",
    ),
)
"""``hexsitl bench NAME`` benchmarks in their own modules, same contract as TOOLS."""


def _register(
    sub: argparse._SubParsersAction[argparse.ArgumentParser],
    module_name: str,
    name: str,
    help_text: str,
    load: bool = True,
) -> None:
    import importlib

    p = sub.add_parser(name, help=help_text)
    if load:
        importlib.import_module(module_name).add_arguments(p)
    p.set_defaults(tool_module=module_name)


def _build_vehicle(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from autopilot.sitl.vehicle import Vehicle

    signing_file = None
    signing_key: bytes | None = None
    signing_ts = 0
    if args.signing_key is not None:  # before the vehicle: a bad file fails at once
        from autopilot.sitl.signing_store import SigningKeyFile

        signing_file = SigningKeyFile(args.signing_key)
        signing_key, signing_ts = signing_file.load()
    cfg, store = _vehicle_config(args)
    vehicle = Vehicle(cfg, store)
    if signing_file is not None:
        from autopilot.sitl.signing_store import attach_key_file

        attach_key_file(vehicle.signing, signing_file, signing_key, signing_ts)
    _preload(args, vehicle)
    return vehicle


def _build_fleet(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """``--vehicles N``: N vehicles over one world, each with its own parameter store."""
    from autopilot.sitl.fleet import MAX_VEHICLES, Fleet

    if not 1 <= args.vehicles <= MAX_VEHICLES:
        raise ConfigError(f"--vehicles: {args.vehicles} out of range 1..{MAX_VEHICLES}")
    if args.instance + args.vehicles - 1 > 200:
        raise ConfigError(f"--vehicles: instances {args.instance}..+{args.vehicles} pass 200")
    if args.signing_key is not None:
        raise ConfigError("--signing-key: not supported with --vehicles > 1 (one key file each)")
    cfg, store = _vehicle_config(args)
    stores = [store] + [_vehicle_config(args)[1] for _ in range(args.vehicles - 1)]
    try:
        fleet = Fleet.build(cfg, stores)
    except ValueError as exc:  # a spawn point inside an obstacle of the scenario
        raise ConfigError(f"--vehicles: {exc}") from None
    for vehicle in fleet.vehicles:
        _preload(args, vehicle)
    return fleet


def _vehicle_config(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from autopilot.params.registry import ParamError, default_store
    from autopilot.sitl.airframe import load_vehicle_file
    from autopilot.sitl.vehicle import VehicleConfig
    from sim.vehicle_params import DEFAULT_VEHICLE
    from sim.world import ScenarioError, default_scenario, load_scenario, resolve_scenario

    scenario_path: Path | None = None
    if args.scenario is None:
        scenario = default_scenario()
    else:
        try:
            scenario_path = resolve_scenario(args.scenario)  # a shipped name or a file
            if not scenario_path.is_file():
                raise ConfigError(f"--scenario: no such file {args.scenario}")
            scenario = load_scenario(scenario_path)
        except ScenarioError as exc:
            raise _file_error("--scenario", scenario_path or args.scenario, exc) from None
    home = _parse_home(args.home) if args.home else scenario.home
    if args.seed < 0:
        raise ConfigError(f"--seed: {args.seed} must be >= 0")
    if not 0 <= args.instance <= 200:
        raise ConfigError(f"--instance: {args.instance} out of range 0..200")
    store = default_store()
    vp = DEFAULT_VEHICLE
    if args.vehicle is not None:  # the plant, and perhaps the airframe parameters for it
        if not args.vehicle.is_file():
            raise ConfigError(f"--vehicle: no such file {args.vehicle}")
        try:
            vp, vehicle_params = load_vehicle_file(args.vehicle)
            store.set_many(vehicle_params, f"{args.vehicle} [params]")
        except (ValueError, ParamError) as exc:
            raise _file_error("--vehicle", args.vehicle, exc) from None
    if args.params is not None:  # after the vehicle file's [params]: the user's word is last
        if not args.params.is_file():
            raise ConfigError(f"--params: no such file {args.params}")
        try:
            store.load_file(args.params)
        except ParamError as exc:
            raise _file_error("--params", args.params, exc) from None
    cfg = VehicleConfig(
        instance=args.instance,
        home=home,
        vehicle=vp,
        seed=args.seed,
        auto_start=args.auto_start,
        scenario=scenario,
        scenario_path=scenario_path,
    )
    return cfg, store


def _preload(args: argparse.Namespace, vehicle) -> None:  # type: ignore[no-untyped-def]
    if args.mission is not None:
        from autopilot.sitl.qgc_plan import PlanError

        if not args.mission.is_file():
            raise ConfigError(f"--mission: no such file {args.mission}")
        try:
            vehicle.preload_plan(args.mission)
        except PlanError as exc:
            raise _file_error("--mission", args.mission, exc) from None


def _load_events(path: Path | None) -> tuple[SimEvent, ...]:
    from autopilot.sitl.sim_events import EventError, load_events

    if path is None:
        return ()
    if not path.is_file():
        raise ConfigError(f"--events: no such file {path}")
    try:
        return load_events(path)
    except EventError as exc:
        raise ConfigError(f"--events: {exc}") from None


def _parse_bind(text: str) -> str:
    """An IPv4 address to bind the links to (the links are IPv4 UDP sockets)."""
    import ipaddress

    try:
        return str(ipaddress.IPv4Address(text))
    except ValueError:
        raise ConfigError(f"--bind: {text!r} is not an IPv4 address") from None


def cmd_run(args: argparse.Namespace) -> int:
    from autopilot.sitl.runner import RunOptions, run_blocking

    speed = _parse_speedup(args.speedup)
    for name in ("api_port", "api_local_port", "gcs_port", "gcs_local_port"):
        val = getattr(args, name)
        if val is not None and not 0 <= val <= 65535:
            raise ConfigError(f"--{name.replace('_', '-')}: {val} is not a UDP port")
    if args.exit_after is not None and not (args.exit_after > 0 and math.isfinite(args.exit_after)):
        raise ConfigError(f"--exit-after: {args.exit_after:g} must be finite and > 0")
    if args.log_dir is not None:
        check_log_dir(args.log_dir)
    events = _load_events(args.events)
    if args.vehicles != 1:
        fleet = _build_fleet(args)
    else:
        vehicle = _build_vehicle(args)
        if vehicle.signing.key is None and vehicle.params.get_int("MAV_SIGN_CFG") != 0:
            print(
                "hexsitl: warning: MAV_SIGN_CFG requires signing but no key is set: every "
                "frame is accepted until SETUP_SIGNING installs one (see --signing-key)",
                file=sys.stderr,
            )
    ports = RunOptions.ports_for_instance(args.instance)
    overrides = {
        "api_remote_port": args.api_port,
        "api_local_port": args.api_local_port,
        "gcs_remote_port": args.gcs_port,
        "gcs_local_port": args.gcs_local_port,
    }
    ports.update({k: v for k, v in overrides.items() if v is not None})
    opts = RunOptions(
        speedup=speed,
        exit_after_s=args.exit_after,
        exit_on_land=args.exit_on_land,
        log_dir=args.log_dir,
        api_remote_port=ports["api_remote_port"],
        api_local_port=ports["api_local_port"],
        gcs_remote_port=ports["gcs_remote_port"],
        gcs_local_port=ports["gcs_local_port"],
        gcs_link=not args.no_gcs_link,
        bind_host=_parse_bind(args.bind),
        instance=args.instance,
        events=events,
    )
    if args.vehicles != 1:
        from autopilot.sitl.fleet import run_fleet_blocking

        run_fleet_blocking(fleet, opts)
        return 0
    run_blocking(vehicle, opts)
    if args.signing_key is not None:
        from autopilot.sitl.signing_store import save_timestamp_at_exit

        save_timestamp_at_exit(vehicle.signing, args.signing_key)
    if vehicle.signing.key is not None:
        c = vehicle.signing.counters
        dropped = sum(link.signing_dropped for link in vehicle.links)
        print(
            f"hexsitl: signing: {c.good} frames verified; dropped {dropped} (unsigned "
            f"{c.unsigned_dropped}); bad signatures {c.bad_signature}, replays {c.replayed}, "
            f"unsigned accepted {c.unsigned_accepted}",
            flush=True,
        )
    return 0


def cmd_params(args: argparse.Namespace) -> int:
    from autopilot.params.registry import all_param_defs, markdown_reference

    text = markdown_reference(all_param_defs())
    sys.stdout.write(text)
    if args.write is not None:
        try:
            args.write.write_text(text)
        except OSError as exc:
            raise ConfigError(f"--write: {args.write}: {exc.strerror or exc}") from None
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from autopilot.tools.demo import run_demo

    if args.seed < 0:
        raise ConfigError(f"--seed: {args.seed} must be >= 0")
    check_log_dir(args.log_dir)
    return run_demo(_parse_speedup(args.speedup), args.log_dir, args.seed)


def cmd_bench(args: argparse.Namespace) -> int:
    if getattr(args, "tool_module", None):
        return _run_tool(args)
    from autopilot.tools.bench import bench_speed

    if args.runs < 1:
        raise ConfigError(f"--runs: {args.runs} must be >= 1")
    return bench_speed(runs=args.runs, as_json=args.json, with_client=not args.no_client)


def _run_tool(args: argparse.Namespace) -> int:
    import importlib

    result: int = importlib.import_module(args.tool_module).run(args)
    return result


_NEGATIVE_VALUE = re.compile(r"^-\d")


def join_negative_values(words: list[str]) -> list[str]:
    """``--start -150,150`` as ``--start=-150,150``: argparse takes a value that starts with
    a minus and is not a plain number for an option. A long option followed by such a word
    takes it as its value (no option of hexsitl is spelled ``-<digit>``)."""
    out: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        nxt = words[i + 1] if i + 1 < len(words) else None
        if w.startswith("--") and "=" not in w and nxt is not None and _NEGATIVE_VALUE.match(nxt):
            out.append(f"{w}={nxt}")
            i += 2
            continue
        out.append(w)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    words = join_negative_values(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser(words)
    args = parser.parse_args(words)
    try:
        if args.command == "run":
            return cmd_run(args)
        if args.command == "params":
            return cmd_params(args)
        if args.command == "demo":
            return cmd_demo(args)
        if args.command == "bench":
            return cmd_bench(args)
        if getattr(args, "tool_module", None):
            return _run_tool(args)
    except ConfigError as exc:
        print(f"hexsitl: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.filename is None:
            raise  # not a file named by the user (a socket, ...): a bug to see whole
        # a file or directory the user named that a tool could not read or write
        print(f"hexsitl: error: {exc.filename}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    parser.error(f"unknown command {args.command}")
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
