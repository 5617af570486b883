"""``hexsitl bench fire``: the demo's fire survey flown headless, with and without GNSS trouble.

Each run is a :class:`~autopilot.sitl.vehicle.Vehicle` in-process (as ``hexsitl run --speedup max
--auto-start --mission`` would fly it, with no client): the demo's lawnmower
(gcs_scripts/missions/fire_survey_demo.plan, 200 m x 200 m at 40 m and 8 m/s) over the fire
scenario (sim/scenarios/fire_survey.toml, ignition at (200, -300) at t = 0), in two
variants with the same seeds:

* ``degraded``: the scenario as shipped, whose GPS-degraded strip (n 100..450, e -350..-220,
  2.5 m extra receiver error) contains the ignition;
* ``open``: the same scenario with no degraded area (``degraded_areas=()``).

The receiver's error is a 30 s Gauss-Markov process whose *unit* draws do not depend on
the area (sim/gnss_receiver.py): the same seed gives the same error shape, only scaled up
inside the strip, so the two variants are a paired comparison.

Per run: time to the first fire detection and to the first confirmed fire track (after
take-off and after ignition), counts, the detection position error against the true cell
(mean, median, p95, max), the estimate's own eph and its true horizontal error at each
detection, the geolocation residual |(reported - true cell) - (estimate - truth)| (what is
left once the position error is taken out: heading and height error), camera coverage of
the survey polygon achieved (autopilot/tools/coverage.py) vs planned, sim and wall time. Each run's
log directory and flight report go under ``--out``. Docs: docs/fire_detection.md.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Polygon

from autopilot.lib.config_error import ConfigError
from autopilot.tools.bench_fire_flight import (
    DEMO_POLYGON_NE_M,
    MAX_SIM_S,
    Flight,
    demo_plan_path,
    demo_scenario_path,
    fly,
    open_variant,
    strip_degraded_tables,
)
from autopilot.tools.bench_fire_metrics import (
    ErrorStats,
    FloatArray,
    error_stats,
    final_id,
    first_confirmed_fire_s,
    first_detection_s,
    join_detections,
    takeoff_time_s,
    track_counts,
)
from autopilot.tools.bench_fire_scoring import (
    RunResult,
    VariantSummary,
    format_table,
    score_flight,
    summarize_variant,
)
from autopilot.tools.coverage import planned_coverage, survey_lines
from sim.world import load_scenario

__all__ = [
    "DEMO_POLYGON_NE_M",
    "MAX_SIM_S",
    "VARIANTS",
    "BenchResult",
    "ErrorStats",
    "Flight",
    "RunResult",
    "VariantSummary",
    "add_arguments",
    "demo_plan_path",
    "demo_scenario_path",
    "error_stats",
    "final_id",
    "first_confirmed_fire_s",
    "first_detection_s",
    "fly",
    "format_table",
    "join_detections",
    "open_variant",
    "parse_polygon",
    "run",
    "run_bench",
    "score_flight",
    "strip_degraded_tables",
    "summarize_variant",
    "takeoff_time_s",
    "track_counts",
]
"""The bench's names: this module runs the variants and seeds and is the command; the
metrics (bench_fire_metrics), the flights (bench_fire_flight) and the scores
(bench_fire_scoring) are re-exported here."""

VARIANTS = ("degraded", "open")


@dataclass(frozen=True)
class BenchResult:
    runs: tuple[RunResult, ...]
    summaries: tuple[VariantSummary, ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "summaries": [s.to_json() for s in self.summaries],
            "runs": [r.to_json() for r in self.runs],
        }


def run_bench(
    seeds: Sequence[int],
    out_dir: Path | None,
    *,
    scenario_path: Path | None = None,
    plan: Path | None = None,
    area: Polygon | None = None,
    variants: Sequence[str] = VARIANTS,
    report: bool = True,
    max_sim_s: float = MAX_SIM_S,
    say: Callable[[str], None] = lambda line: None,
) -> BenchResult:
    """Fly every (variant, seed); logs and reports under ``out_dir`` (None: none, and the
    open variant's scenario file goes to a temporary directory)."""
    import tempfile

    from autopilot.sitl.qgc_plan import PlanError, load_plan

    sc_path = scenario_path if scenario_path is not None else demo_scenario_path()
    plan_path = plan if plan is not None else demo_plan_path()
    shipped = load_scenario(sc_path)
    poly = area if area is not None else Polygon(DEMO_POLYGON_NE_M)
    # the demo plan's waypoints pair into lines (the lawnmower's own coverage figure);
    # another plan may hold detours around no-fly zones, so all its legs are counted
    lines = survey_lines(load_plan(plan_path).get(0, ()), shipped.home, legs=plan is not None)
    planned = planned_coverage(lines.lines_ne_m, lines.swath_width_m(), poly)
    degraded = [Polygon(a.polygon_ne_m) for a in shipped.degraded_areas]
    runs: list[RunResult] = []
    summaries: list[VariantSummary] = []
    with tempfile.TemporaryDirectory() as tmp:
        base = out_dir if out_dir is not None else Path(tmp)
        for variant in variants:
            if variant == "degraded":
                sc, path = shipped, sc_path
            else:
                sc, path = open_variant(shipped, sc_path, base)
            v_runs: list[RunResult] = []
            errs: list[FloatArray] = []
            resid: list[FloatArray] = []
            for seed in seeds:
                log_dir = out_dir / variant / f"seed{seed}" if out_dir is not None else None
                try:
                    flight = fly(sc, path, plan_path, seed, log_dir=log_dir, max_sim_s=max_sim_s)
                except PlanError as exc:
                    raise ConfigError(f"--plan: the vehicle refuses it: {exc}") from None
                res = score_flight(variant, seed, flight, poly, planned, degraded)
                g = join_detections(flight.records, flight.log, flight.est_eph_m)
                errs.append(g.error_m)
                resid.append(g.residual_m)
                page = None
                if log_dir is not None:
                    np.savez_compressed(
                        log_dir / "estimate_eph.npz",
                        time_s=flight.log["time_s"],
                        eph_m=flight.est_eph_m,
                    )
                    if report:
                        from autopilot.tools.report import write_report

                        page = write_report(log_dir)
                    res = replace(res, log_dir=str(log_dir), report=str(page) if page else None)
                    (log_dir / "bench_fire_run.json").write_text(
                        json.dumps(res.to_json(), indent=2) + "\n"
                    )
                say(
                    f"{variant} seed {seed}: {res.detections} detections, error mean "
                    f"{res.error.mean_m:.2f} m, {res.sim_s:.0f} s sim in {res.wall_s:.1f} s wall"
                )
                v_runs.append(res)
            runs += v_runs
            e = np.concatenate(errs) if errs else np.zeros(0)
            r = np.concatenate(resid) if resid else np.zeros(0)
            summaries.append(summarize_variant(variant, v_runs, e, r))
    result = BenchResult(tuple(runs), tuple(summaries))
    if out_dir is not None:
        (out_dir / "bench_fire.json").write_text(json.dumps(result.to_json(), indent=2) + "\n")
    return result


# ----------------------------------------------------------------------------------- CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Fly the demo fire survey headless on the fire scenario as shipped (fire inside the "
        "GPS-degraded strip) and without the strip, over several seeds, and compare time to "
        "detection, detection error and coverage."
    )
    parser.add_argument("--runs", type=int, default=3, help="seeds 0..N-1 (default 3)")
    parser.add_argument(
        "--seeds", type=int, nargs="+", default=None, help="these seeds instead of --runs"
    )
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("hexsitl-bench-fire"),
        help="log directories and reports: OUT/VARIANT/seedN (default hexsitl-bench-fire)",
    )
    parser.add_argument(
        "--variants",
        default=",".join(VARIANTS),
        help="comma-separated: degraded (as shipped), open (no degraded area)",
    )
    parser.add_argument(
        "--plan",
        type=Path,
        default=None,
        help="a lawnmower .plan from 'hexsitl plan survey' (default: the demo's)",
    )
    parser.add_argument(
        "--polygon",
        default=None,
        help="N,E;N,E;... the plan's survey area for coverage (default: the demo's)",
    )
    parser.add_argument("--no-report", action="store_true", help="logs only, no flight reports")
    parser.add_argument(
        "--max-sim-s", type=float, default=MAX_SIM_S, help="stop a flight after this sim time"
    )


def parse_polygon(text: str) -> Polygon:
    """``N,E;N,E;...`` (metres about home, at least three corners) as a valid polygon."""
    try:
        pts = [tuple(float(v) for v in p.split(",")) for p in text.split(";") if p.strip()]
    except ValueError:
        raise ConfigError(f"--polygon: {text!r} is not N,E;N,E;... numbers") from None
    if len(pts) < 3 or any(len(p) != 2 or not all(map(math.isfinite, p)) for p in pts):
        raise ConfigError(f"--polygon: {text!r} needs at least three N,E corners")
    poly = Polygon(pts)
    if not poly.is_valid or poly.area <= 0.0:
        raise ConfigError(f"--polygon: {text!r} is not a simple polygon with an area")
    return poly


def run(args: argparse.Namespace) -> int:
    if args.seeds is not None:
        seeds = list(args.seeds)
        if any(s < 0 for s in seeds):
            raise ConfigError("--seeds: seeds must be >= 0")
    else:
        if not 1 <= args.runs <= 100:
            raise ConfigError(f"--runs: {args.runs} must be within 1..100")
        seeds = list(range(args.runs))
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    bad = [v for v in variants if v not in VARIANTS]
    if bad or not variants:
        raise ConfigError(f"--variants: choose from {', '.join(VARIANTS)}, got {args.variants!r}")
    if not (math.isfinite(args.max_sim_s) and 60.0 <= args.max_sim_s <= 7200.0):
        raise ConfigError("--max-sim-s: must be within 60..7200 s")
    plan = args.plan
    if plan is not None and not plan.is_file():
        raise ConfigError(f"--plan: no such file {plan}")
    if (plan is None) != (args.polygon is None):
        raise ConfigError("--polygon: give it with --plan (the area the plan surveys)")
    area = parse_polygon(args.polygon) if args.polygon is not None else None
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out: cannot create {args.out}: {exc.strerror or exc}") from None
    say: Callable[[str], None] = (lambda line: None) if args.json else print
    result = run_bench(
        seeds,
        args.out,
        plan=plan,
        area=area,
        variants=variants,
        report=not args.no_report,
        max_sim_s=args.max_sim_s,
        say=say,
    )
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
        return 0
    print(f"hexsitl bench fire: seeds {', '.join(map(str, seeds))}; logs in {args.out}")
    print(format_table(result.summaries))
    return 0
