"""``hexsitl campaign``'s output: the Parquet table (one row per run, fixed schema) and the
HTML summary (distributions as PNGs beside it, the worst runs linked to their flight
reports).

The worst runs, worst first: crashed, then not successful, then by the largest max
cross-track error, landing error and sim time (a ranking a reader can redo from the table).
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from autopilot.lib.config_error import ConfigError

Row = dict[str, Any]
TABLE = "runs.parquet"
SUMMARY = "summary.html"
AXES = ("scenario", "mission", "params", "wind", "gnss", "failure")
COLUMNS: tuple[tuple[str, str], ...] = (
    ("run_id", "string"),
    ("index", "int64"),
    *((a, "string") for a in AXES),
    ("seed_index", "int64"),
    ("vehicle_seed", "int64"),
    ("status", "string"),
    ("mission_success", "bool_"),
    ("items_reached", "int64"),
    ("items_total", "int64"),
    ("max_cross_track_m", "float64"),
    ("landing_error_m", "float64"),
    ("battery_used_mah", "float64"),
    ("battery_used_frac", "float64"),
    ("failsafes", "int64"),
    ("failsafe_texts", "string"),
    ("first_detection_s", "float64"),
    ("detection_error_m", "float64"),
    ("detections", "int64"),
    ("false_reports", "int64"),
    ("sim_s", "float64"),
    ("wall_s", "float64"),
    ("error", "string"),
    ("log_dir", "string"),
    ("report", "string"),
)
"""The table's columns and Arrow types, in order (docs/campaigns.md says what each means)."""
PLOTTED = (
    ("max_cross_track_m", "max cross-track error, m"),
    ("landing_error_m", "landing error, m"),
    ("battery_used_mah", "battery used, mAh"),
    ("first_detection_s", "time to first detection after take-off, s"),
    ("detection_error_m", "mean detection error, m"),
    ("sim_s", "sim time, s"),
)


def import_pyarrow() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ConfigError(
            "campaign: needs the 'pyarrow' package, which is not installed "
            "(pip install 'hexsitl[campaign]')"
        ) from None
    return pa, pq


def _cell(value: Any, kind: str) -> Any:
    if value is None:
        return None
    if kind == "float64":
        return float(value)
    if kind == "int64":
        return int(value)
    if kind == "bool_":
        return bool(value)
    return str(value)


def write_table(rows: Sequence[Row], path: Path) -> Path:
    """The rows as a Parquet file with the fixed schema of :data:`COLUMNS`."""
    pa, pq = import_pyarrow()
    schema = pa.schema([(name, getattr(pa, kind)()) for name, kind in COLUMNS])
    data = {name: [_cell(r.get(name), kind) for r in rows] for name, kind in COLUMNS}
    table = pa.Table.from_pydict(data, schema=schema)
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)
    return path


def read_table(path: Path) -> list[Row]:
    """The table's rows as dicts (tests and readers of a finished campaign)."""
    _, pq = import_pyarrow()
    rows: list[Row] = pq.read_table(path).to_pylist()
    return rows


def _finite(x: Any) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


def badness(row: Row) -> tuple[float, ...]:
    """Sort key, larger is worse: crashed, unsuccessful, then the errors and the duration."""

    def val(name: str) -> float:
        x = row.get(name)
        return float(x) if isinstance(x, int | float) and math.isfinite(x) else -1.0

    return (
        float(row.get("status") != "ok"),
        float(not row.get("mission_success")),
        val("max_cross_track_m"),
        val("landing_error_m"),
        val("sim_s"),
    )


def worst_rows(rows: Sequence[Row], k: int) -> list[Row]:
    return sorted(rows, key=badness, reverse=True)[:k]


def write_worst_reports(
    rows: Sequence[Row], out_dir: Path, k: int, say: Callable[[str], None]
) -> dict[str, str]:
    """``hexsitl report`` of the ``k`` worst runs that left a log: {run_id: page, relative
    to ``out_dir``}. A report that fails is said and skipped (the table is the result)."""
    from autopilot.tools.report import PAGE, REPORT_DIR, write_report

    pages: dict[str, str] = {}
    for row in worst_rows(rows, k):
        log_dir = out_dir / str(row["log_dir"])
        if not (log_dir / "run.json").is_file():
            continue
        done = log_dir / REPORT_DIR / PAGE
        if done.is_file():  # a resumed campaign: the run and its report are unchanged
            pages[str(row["run_id"])] = str(done.relative_to(out_dir))
            continue
        try:
            page = write_report(log_dir, animation="none")
        except (ConfigError, OSError, ValueError) as exc:
            say(f"campaign: no report for run {row['run_id']}: {exc}")
            continue
        pages[str(row["run_id"])] = str(page.relative_to(out_dir))
    return pages


def _hist(rows: Sequence[Row], column: str, label: str, path: Path) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    values = [float(r[column]) for r in rows if _finite(r.get(column))]
    if not values:
        return False
    fig, ax = plt.subplots(figsize=(5.0, 3.2), dpi=90)
    ax.hist(values, bins=min(30, max(5, len(values) // 2)), color="#4a7bb7", edgecolor="white")
    ax.set_xlabel(label)
    ax.set_ylabel("runs")
    ax.set_title(f"{label} ({len(values)} runs)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def _rate(rows: Sequence[Row]) -> str:
    ok = sum(1 for r in rows if r.get("mission_success"))
    return f"{ok}/{len(rows)} ({100.0 * ok / len(rows):.0f} %)" if rows else "-"


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.2f}" if math.isfinite(x) else "-"
    return html.escape("-" if x is None else str(x))


def write_summary(rows: Sequence[Row], out_dir: Path, name: str, k: int) -> Path:
    """summary.html: totals, success by axis value, distributions, the worst ``k`` runs."""
    plots_dir = out_dir / "plots"
    plots_dir.mkdir(parents=True, exist_ok=True)
    figs = [
        (label, f"plots/{col}.png")
        for col, label in PLOTTED
        if _hist(rows, col, label, plots_dir / f"{col}.png")
    ]
    failed = [r for r in rows if r.get("status") != "ok"]
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(name)}"
        "</title><style>body{font-family:sans-serif;margin:2em}table{border-collapse:"
        "collapse}td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}"
        "img{margin:4px}</style></head><body>",
        f"<h1>Campaign {html.escape(name)}</h1>",
        f"<p>{len(rows)} runs, mission success {_rate(rows)}, {len(failed)} crashed; "
        f"table: <a href='{TABLE}'>{TABLE}</a></p>",
        "<h2>Success by variation</h2><table><tr><th>axis</th><th>value</th><th>success</th></tr>",
    ]
    for axis in AXES:
        values = sorted({str(r.get(axis)) for r in rows})
        for v in values:
            sub = [r for r in rows if str(r.get(axis)) == v]
            parts.append(f"<tr><td>{axis}</td><td>{html.escape(v)}</td><td>{_rate(sub)}</td></tr>")
    parts.append("</table><h2>Distributions</h2>")
    parts += [f"<img src='{src}' alt='{html.escape(lb)}'>" for lb, src in figs]
    shown = ("run_id", *AXES, "seed_index", "status", "mission_success", "max_cross_track_m",
             "landing_error_m", "failsafes", "sim_s", "error")  # fmt: skip
    parts.append(f"<h2>Worst {k} runs</h2><table><tr>")
    parts += [f"<th>{c}</th>" for c in shown] + ["<th>report</th></tr>"]
    for r in worst_rows(rows, k):
        rep = r.get("report")
        link = f"<a href='{html.escape(rep)}'>report</a>" if rep else "-"
        parts.append("<tr>" + "".join(f"<td>{_fmt(r.get(c))}</td>" for c in shown))
        parts.append(f"<td>{link}</td></tr>")
    parts.append("</table></body></html>\n")
    path = out_dir / SUMMARY
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
