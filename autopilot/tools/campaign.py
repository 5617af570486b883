"""``hexsitl campaign SPEC.toml``: fly a matrix of headless in-process runs (scenarios x
seeds x parameter, wind, GNSS and failure variations x missions) and write one row per run.

The spec is validated and expanded first (campaign_spec.py: a bad field stops with one
line naming it, exit 2, before any run); runs already finished under ``--out`` are skipped
(their rows are keyed by a run id hashed from the spec entry); the rest fly on a local
process pool, as Ray tasks (``--ray [ADDRESS]``) or in this process (``--workers 0``)
(campaign_exec.py), each scored by campaign_run.py. Output (campaign_output.py):
OUT/runs.parquet, OUT/summary.html with its plots, OUT/runs/<id>/log (every run's flight
log) and the flight reports of the worst runs. Docs: docs/campaigns.md.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from autopilot.lib.config_error import ConfigError
from autopilot.tools.campaign_exec import (
    LOCAL_RAY,
    Progress,
    execute,
    import_ray,
    ordered_rows,
    split_done,
)
from autopilot.tools.campaign_output import (
    TABLE,
    import_pyarrow,
    write_summary,
    write_table,
    write_worst_reports,
)
from autopilot.tools.campaign_spec import load_spec

Row = dict[str, Any]


@dataclass(frozen=True)
class CampaignResult:
    rows: tuple[Row, ...]
    """Every run of the spec, in matrix order."""
    flown: int
    skipped: int
    table: Path
    summary: Path


def run_campaign(
    spec_path: Path,
    out_dir: Path,
    *,
    workers: int = 2,
    ray_address: str | None = None,
    worst: int | None = None,
    reports: bool = True,
    progress: bool = True,
) -> CampaignResult:
    """Validate the spec, fly the runs not yet done, write the table and the summary."""
    if workers < 0:
        raise ConfigError(f"--workers: {workers} must be >= 0 (0: in this process)")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out: cannot create {out_dir}: {exc.strerror or exc}") from None
    spec = load_spec(spec_path, out_dir.resolve())
    import_pyarrow()  # a missing package is said before any run, not after the last
    if ray_address is not None:
        import_ray()
    k = spec.worst if worst is None else worst
    if k < 0:
        raise ConfigError(f"--worst: {k} must be >= 0")
    done, todo = split_done(spec.runs)
    bar = Progress(len(spec.runs), len(done)) if progress else None
    rows = dict(done)
    rows.update(execute(todo, workers=workers, ray_address=ray_address, progress=bar))
    if bar is not None:
        bar.close()
    table_rows = ordered_rows(spec.runs, rows)
    if reports and k:
        say = (lambda line: print(line, file=sys.stderr)) if progress else (lambda line: None)
        pages = write_worst_reports(table_rows, out_dir, k, say)
        table_rows = [{**r, "report": pages.get(str(r["run_id"]))} for r in table_rows]
    table = write_table(table_rows, out_dir / TABLE)
    summary = write_summary(table_rows, out_dir, spec.name, k)
    return CampaignResult(tuple(table_rows), len(todo), len(done), table, summary)


# ----------------------------------------------------------------------------------- CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Fly a campaign spec's matrix of headless runs and write one row per run "
        "(Parquet) and an HTML summary; finished runs are skipped on a rerun."
    )
    parser.add_argument("spec", type=Path, nargs="?", help="the campaign spec (TOML)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output directory (default: hexsitl-campaign-<spec name> here)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="local worker processes, or Ray CPUs of a local Ray (default: all cores; "
        "0: every run in this process)",
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const=LOCAL_RAY,
        default=None,
        metavar="ADDRESS",
        help="run as Ray tasks on the cluster at ADDRESS (no address: a local Ray instance)",
    )
    parser.add_argument(
        "--worst", type=int, default=None, help="flight reports for the K worst runs (spec's)"
    )
    parser.add_argument("--no-reports", action="store_true", help="no flight reports")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


def run(args: argparse.Namespace) -> int:
    spec, ray_address = args.spec, args.ray
    if spec is None and ray_address not in (None, LOCAL_RAY) and Path(ray_address).is_file():
        spec, ray_address = Path(ray_address), LOCAL_RAY  # `--ray SPEC.toml`
    if spec is None:
        raise ConfigError("SPEC: missing (hexsitl campaign SPEC.toml)")
    if not spec.is_file():
        raise ConfigError(f"SPEC: no such file {spec}")
    out = args.out if args.out is not None else Path(f"hexsitl-campaign-{spec.stem}")
    res = run_campaign(
        spec,
        out,
        workers=args.workers,
        ray_address=ray_address,
        worst=args.worst,
        reports=not args.no_reports,
        progress=not args.quiet,
    )
    ok = sum(1 for r in res.rows if r.get("mission_success"))
    failed = sum(1 for r in res.rows if r.get("status") != "ok")
    print(
        f"hexsitl campaign: {len(res.rows)} runs ({res.flown} flown, {res.skipped} skipped), "
        f"{ok} successful, {failed} failed; table {res.table}, summary {res.summary}"
    )
    return 0
