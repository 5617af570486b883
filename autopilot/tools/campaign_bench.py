"""``hexsitl bench campaign``: campaign throughput, runs per hour, on a local process pool and
on a local Ray instance with the same number of workers.

Each repeat flies the same spec twice into fresh output directories, pool then Ray
(interleaved, so that a change in the machine's load hits both): ``--runs`` seeds of the
hop (take-off to 10 m, 20 m north and back, RTL: ~90 s of sim time), no flight reports.
The figure is runs over the campaign's whole wall time (spec validation, worker or Ray
start-up, the runs, the table and the summary), as a user would wait for it; medians over
``--repeats``. Figures: docs/performance.md, "Campaigns".
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from autopilot.lib.config_error import ConfigError
from autopilot.tools.bench import standard_mission
from autopilot.tools.campaign import run_campaign
from autopilot.tools.campaign_exec import LOCAL_RAY

SPEC = """[campaign]
name = "bench"
seed = 1
seeds = {runs}
max_sim_s = 300
worst = 0

[[missions]]
name = "hop"
plan = "hop.plan"
"""


def write_bench_spec(directory: Path, runs: int) -> Path:
    """The bench's spec and its hop plan in ``directory``."""
    standard_mission(directory / "hop.plan", legs=1, leg_m=20.0, spacing_m=0.0, alt_m=10.0)
    path = directory / "bench.toml"
    path.write_text(SPEC.format(runs=runs))
    return path


def runs_per_hour(spec: Path, out: Path, workers: int, ray_address: str | None) -> float:
    t0 = time.perf_counter()
    res = run_campaign(
        spec, out, workers=workers, ray_address=ray_address, reports=False, progress=False
    )
    wall = time.perf_counter() - t0
    failed = [r for r in res.rows if r.get("status") != "ok"]
    if failed:
        raise ConfigError(f"bench campaign: a run failed: {failed[0].get('error')}")
    return len(res.rows) / wall * 3600.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Campaign throughput (runs per hour) of the hop mission on a local process pool and "
        "on a local Ray instance, medians of interleaved repeats."
    )
    parser.add_argument("--runs", type=int, default=8, help="runs per campaign (default 8)")
    parser.add_argument("--workers", type=int, default=2, help="pool processes / Ray CPUs")
    parser.add_argument("--repeats", type=int, default=3, help="repeats (default 3)")
    parser.add_argument("--no-ray", action="store_true", help="the pool only")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.runs <= 1000:
        raise ConfigError(f"--runs: {args.runs} must be within 1..1000")
    if not 1 <= args.workers <= 256:
        raise ConfigError(f"--workers: {args.workers} must be within 1..256")
    if not 1 <= args.repeats <= 20:
        raise ConfigError(f"--repeats: {args.repeats} must be within 1..20")
    kinds = {"pool": None} if args.no_ray else {"pool": None, "ray": LOCAL_RAY}
    figures: dict[str, list[float]] = {k: [] for k in kinds}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        spec = write_bench_spec(base, args.runs)
        for i in range(args.repeats):
            for kind, address in kinds.items():
                out = base / f"{kind}{i}"
                figures[kind].append(runs_per_hour(spec, out, args.workers, address))
    medians = {k: statistics.median(v) for k, v in figures.items()}
    if args.json:
        print(json.dumps({"runs": args.runs, "workers": args.workers, "median": medians,
                          "all": figures}, indent=2))  # fmt: skip
        return 0
    print(
        f"hexsitl bench campaign: {args.runs} hop runs (~90 s sim each) on {args.workers} "
        f"workers, median of {args.repeats}"
    )
    for kind, value in medians.items():
        each = ", ".join(f"{x:.0f}" for x in figures[kind])
        print(f"  {kind:<5} {value:8.0f} runs/hour  ({each})")
    return 0
