"""``hexsitl demo``: start the vehicle and fly the survey plan with the MAVSDK script.

The vehicle runs as a child process (``python -m autopilot.sitl.cli run``) on free loopback
ports, and the ground side is ``gcs_scripts.fly_plan`` exactly as a user would run it, so
the demo exercises the real wire protocol end to end. The child is always stopped (SIGTERM,
which makes it write its logs) when anything fails or the user presses Ctrl-C.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import socket
import sys
from collections.abc import Callable
from importlib import resources
from pathlib import Path

READY_MARK = "ready:"
READY_TIMEOUT_S = 60.0  # first start may compile numba kernels
EXIT_AFTER_LANDING_S = 60.0
STOP_GRACE_S = 10.0
SCRIPT_GRACE_S = 10.0  # > MAVSDK's 3 s heartbeat timeout plus one poll
DEMO_PLAN = "fire_survey_demo.plan"
"""A lawnmower over 200 m x 200 m around the fire scenario's ignition at 40 m and 8 m/s
(made with ``hexsitl plan survey``; ~6 min of flight, ~40 s at 10x)."""
DEMO_SCENARIO = "fire_survey.toml"

Say = Callable[[str], None]


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port that was free a moment ago (bind to port 0 and let the OS choose)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        port: int = s.getsockname()[1]
        return port


def vehicle_command(
    speedup: float | None, log_dir: Path, api_port: int, scenario: Path, seed: int = 0
) -> list[str]:
    """The child's command line: API link to ``api_port``, no GCS link, stop once landed."""
    return [
        sys.executable,
        "-m",
        "autopilot.sitl.cli",
        "run",
        "--speedup",
        "max" if speedup is None else f"{speedup:g}",
        "--log-dir",
        str(log_dir),
        "--exit-on-land",
        "--api-port",
        str(api_port),
        "--api-local-port",
        "0",
        "--no-gcs-link",
        "--scenario",
        str(scenario),
        "--seed",
        str(seed),
    ]


def _child_env() -> dict[str, str]:
    """The environment with this checkout first on PYTHONPATH (works uninstalled too)."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    return env


async def _relay(stream: asyncio.StreamReader, ready: asyncio.Event, say: Say) -> None:
    while line := await stream.readline():
        text = line.decode(errors="replace").rstrip()
        say(f"[vehicle] {text}")
        if READY_MARK in text:
            ready.set()


async def _stop(proc: asyncio.subprocess.Process) -> None:
    if proc.returncode is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        proc.terminate()
    try:
        await asyncio.wait_for(proc.wait(), STOP_GRACE_S)
    except TimeoutError:
        with contextlib.suppress(ProcessLookupError):
            proc.kill()
        await proc.wait()


async def _wait_ready(proc: asyncio.subprocess.Process, ready: asyncio.Event) -> str | None:
    """None once the vehicle says it is ready, else why not."""
    ready_task = asyncio.create_task(ready.wait())
    exit_task = asyncio.create_task(proc.wait())
    done, _ = await asyncio.wait(
        {ready_task, exit_task}, timeout=READY_TIMEOUT_S, return_when=asyncio.FIRST_COMPLETED
    )
    ready_task.cancel()
    exit_task.cancel()
    if ready.is_set():
        return None
    if exit_task in done:
        return f"the vehicle exited with code {proc.returncode} before it was ready"
    return f"the vehicle was not ready within {READY_TIMEOUT_S:g} s"


async def _fly(proc: asyncio.subprocess.Process, plan: Path, port: int, say: Say) -> str | None:
    """None when the mission was flown and the vehicle exited cleanly, else why not."""
    from gcs_scripts import fly_plan

    opts = fly_plan.FlyOptions(plan=plan, url=f"udpin://127.0.0.1:{port}", timeout_s=30.0)
    fly_plan.quiet_mavsdk_log()
    fly_task = asyncio.create_task(fly_plan.run(opts, say=lambda line: say(f"[gcs] {line}")))
    exit_task = asyncio.create_task(proc.wait())
    try:
        await asyncio.wait({fly_task, exit_task}, return_when=asyncio.FIRST_COMPLETED)
        if not fly_task.done() and proc.returncode == 0:
            # --exit-on-land: the vehicle may stop before the script has seen the disarm.
            await asyncio.wait({fly_task}, timeout=SCRIPT_GRACE_S)
        if not fly_task.done():
            return f"the vehicle exited with code {proc.returncode} during the flight"
        if fly_task.result() != 0:
            return "the mission script failed (see the [gcs] lines above)"
        try:
            code = await asyncio.wait_for(asyncio.shield(exit_task), EXIT_AFTER_LANDING_S)
        except TimeoutError:
            return f"the vehicle did not exit within {EXIT_AFTER_LANDING_S:g} s of landing"
        if code != 0:
            return f"the vehicle exited with code {code}"
        return None
    finally:
        fly_plan.log_unsubscribe()
        for t in (fly_task, exit_task):
            if not t.done():
                t.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await t


async def demo(speedup: float | None, log_dir: Path, say: Say = print, seed: int = 0) -> int:
    """Start the vehicle, fly the survey plan, report where the logs are; 0 on success."""
    log_dir = log_dir.resolve()
    port = free_udp_port()
    scenario_ref = resources.files("sim.scenarios") / DEMO_SCENARIO
    with resources.as_file(scenario_ref) as scenario:
        return await _demo(speedup, log_dir, port, scenario, say, seed)


async def _demo(
    speedup: float | None, log_dir: Path, port: int, scenario: Path, say: Say, seed: int = 0
) -> int:
    cmd = vehicle_command(speedup, log_dir, port, scenario, seed)
    say(f"demo: starting the vehicle ({'max' if speedup is None else f'{speedup:g}x'} speed)")
    proc = await asyncio.create_subprocess_exec(
        *cmd,
        stdin=asyncio.subprocess.DEVNULL,
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.STDOUT,
        env=_child_env(),
    )
    ready = asyncio.Event()
    assert proc.stdout is not None
    relay = asyncio.create_task(_relay(proc.stdout, ready, say))
    failure: str | None
    try:
        failure = await _wait_ready(proc, ready)
        if failure is None:
            plan_ref = resources.files("gcs_scripts.missions") / DEMO_PLAN
            with resources.as_file(plan_ref) as plan:
                say(f"demo: flying {plan.name}")
                failure = await _fly(proc, plan, port, say)
    finally:
        await _stop(proc)
        with contextlib.suppress(asyncio.CancelledError, TimeoutError):
            await asyncio.wait_for(relay, 5.0)
    if failure is not None:
        say(f"demo: failed: {failure}")
        return 1
    say("demo: mission flown, vehicle landed and stopped")
    for name in ("flight.tlog", "flight_log.npz", "detections.csv"):
        path = log_dir / name
        if path.exists():
            say(f"demo: log {path}")
    from autopilot.tools.report import write_report

    say("demo: writing the flight report")
    report = write_report(log_dir)
    say(f"demo: report {report}")
    return 0


def run_demo(speedup: float | None, log_dir: Path, seed: int = 0) -> int:
    """Entry point of ``hexsitl demo`` (``seed``: the vehicle's ``--seed``); 130 when
    interrupted."""

    def say(line: str) -> None:
        print(line, flush=True)

    try:
        return asyncio.run(demo(speedup, log_dir, say, seed))
    except KeyboardInterrupt:
        print("demo: interrupted", file=sys.stderr)
        return 130
