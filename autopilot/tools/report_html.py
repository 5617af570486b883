"""The flight report's one-page HTML: the summary table, the animation and the figures.

Plain HTML with a few lines of inline CSS and no scripts, so that it opens from disk in
any browser and survives being mailed or zipped. Every link is relative to the page
(the figures sit beside it; the log files are reached from wherever ``--out`` put it).
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import quote

import numpy as np

from autopilot.tools.report_inputs import DETECTIONS, FIRE, FLIGHT_LOG, RUN_INFO, ReportInputs
from autopilot.tools.report_summary import Summary

LOG_FILES = (
    FLIGHT_LOG,
    "flight_log.csv",
    "flight_log.bin",
    "flight.tlog",
    RUN_INFO,
    FIRE,
    DETECTIONS,
    "events.csv",
)

CSS = """
body { font-family: sans-serif; max-width: 1100px; margin: 1em auto; padding: 0 1em;
       color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1em 0; }
td, th { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; }
td.v { text-align: right; font-variant-numeric: tabular-nums; }
img { max-width: 100%; border: 1px solid #ddd; }
.note { color: #a60; }
"""


def _f(x: float, unit: str = "", nd: int = 1) -> str:
    return "–" if not math.isfinite(x) else f"{x:.{nd}f}{unit}"


def _href(target: Path, page: Path) -> str:
    return quote(Path(os.path.relpath(target.resolve(), page.parent.resolve())).as_posix())


def summary_rows(s: Summary) -> list[tuple[str, str]]:
    """(quantity, value) rows of the summary table."""
    rows = [
        ("log length", _f(s.log_s, " s")),
        ("flight time (armed)", _f(s.flight_s, " s")),
        ("distance flown (horizontal)", _f(s.distance_m, " m")),
        ("highest point above home", _f(s.max_alt_m, " m")),
        (
            "tracking error vs setpoint, mean / max (horizontal)",
            f"{_f(s.track_err_mean_m, ' m', 2)} / {_f(s.track_err_max_m, ' m', 2)}",
        ),
        ("altitude error vs setpoint, max", _f(s.alt_err_max_m, " m", 2)),
        (
            "estimate error vs truth, mean / max (horizontal)",
            f"{_f(s.est_err_mean_m, ' m', 2)} / {_f(s.est_err_max_m, ' m', 2)}",
        ),
        ("end of log: distance from home", _f(s.landing_from_home_m, " m", 2)),
        ("satellites, minimum airborne", str(s.sats_min)),
        ("eph, maximum with a 3D fix", _f(s.eph_max_m, " m", 2)),
        ("time airborne without a 3D fix", _f(s.no_fix_s, " s")),
        ("time airborne in a GPS-degraded area", _f(s.degraded_s, " s")),
        ("flight modes", " → ".join(s.modes) or "–"),
    ]
    d = s.detections
    if d is not None:
        rows += [
            ("detections (false alarms)", f"{d.count} ({d.false_alarms})"),
            ("first detection", _f(d.first_s, " s")),
            (
                "detection error, mean / max",
                f"{_f(d.error_mean_m, ' m', 2)} / {_f(d.error_max_m, ' m', 2)}",
            ),
            (
                "detection error, mean in open sky / in a GPS-degraded area "
                f"({d.count_degraded} there)",
                f"{_f(d.error_mean_open_m, ' m', 2)} / {_f(d.error_mean_degraded_m, ' m', 2)}",
            ),
            ("tracks", str(d.tracks)),
        ]
    if math.isfinite(s.fire_start_s):
        rows += [
            ("fire: first ignition", _f(s.fire_start_s, " s")),
            ("fire: burning + burned at the end", _f(s.fire_burned_m2 / 1e4, " ha", 2)),
        ]
    return rows


def _track_rows(inputs: ReportInputs) -> list[tuple[str, str, str, str]]:
    """(track id, detections, first time, mean error) per track."""
    d = inputs.detections
    if d is None or len(d) == 0:
        return []
    ids = d["track_id"]
    err = d.error_m
    out = []
    for k in np.unique(ids[np.isfinite(ids) & (ids >= 0)]):
        sel = ids == k
        e = err[sel]
        e = e[np.isfinite(e)]
        out.append(
            (
                f"{k:.0f}",
                str(int(np.count_nonzero(sel))),
                _f(float(d["time_s"][sel][0]), " s"),
                _f(float(np.mean(e)) if e.size else math.nan, " m", 2),
            )
        )
    return out


def write_html(
    path: Path,
    inputs: ReportInputs,
    summary: Summary,
    figures: Sequence[tuple[str, Path]],
    animation: Path | None,
) -> Path:
    """Write the page; ``figures`` are (caption, PNG path) in display order."""
    esc = html.escape
    title = f"hexsitl flight report — {inputs.scenario.name}"
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{esc(title)}</title><style>{CSS}</style></head><body>",
        f"<h1>{esc(title)}</h1>",
    ]
    r = inputs.run
    who = f"log directory <code>{esc(str(inputs.log_dir))}</code>"
    if r is not None:
        speed = "max" if r.speedup is None else f"{r.speedup:g}x"
        who += (
            f"; seed {r.seed}, vehicle {esc(r.vehicle or 'default')}, speed-up {speed}, "
            f"home {r.home.lat_deg:.6f}, {r.home.lon_deg:.6f}, {r.home.alt_m:.1f} m"
        )
    parts.append(f"<p>{who}</p>")
    parts += [f'<p class="note">{esc(n)}</p>' for n in inputs.notes]
    parts.append("<h2>Summary</h2><table>")
    parts += [
        f'<tr><td>{esc(k)}</td><td class="v">{esc(v)}</td></tr>' for k, v in summary_rows(summary)
    ]
    parts.append("</table>")
    tracks = _track_rows(inputs)
    if tracks:
        parts.append(
            "<h3>Tracks</h3><table><tr><th>track</th><th>detections</th>"
            "<th>first</th><th>mean error</th></tr>"
        )
        parts += [
            "<tr>" + "".join(f'<td class="v">{esc(c)}</td>' for c in row) + "</tr>"
            for row in tracks
        ]
        parts.append("</table>")
    if animation is not None:
        src = _href(animation, path)
        parts.append("<h2>Animation</h2>")
        if animation.suffix == ".mp4":
            parts.append(f'<video src="{src}" controls loop muted width="640"></video>')
        else:
            parts.append(f'<a href="{src}"><img src="{src}" alt="animation of the flight"></a>')
    for caption, fig in figures:
        src = _href(fig, path)
        parts.append(f"<h2>{esc(caption)}</h2>")
        parts.append(f'<a href="{src}"><img src="{src}" alt="{esc(caption)}"></a>')
    links = [
        f'<a href="{_href(inputs.log_dir / n, path)}">{esc(n)}</a>'
        for n in LOG_FILES
        if (inputs.log_dir / n).is_file()
    ]
    parts.append(f"<h2>Log files</h2><p>{' · '.join(links)}</p>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return path
