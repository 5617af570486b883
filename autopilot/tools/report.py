"""``hexsitl report LOG_DIR``: plots, an animation and a one-page HTML summary of a flight.

Reads what a run left in its log directory (autopilot/tools/report_inputs.py), computes the
summary (autopilot/tools/report_summary.py), draws the figures (report_plots.py), the
animation (report_animation.py) and writes ``report.html`` (report_html.py) into
``LOG_DIR/report/`` or ``--out``. Prints the page's path. ``hexsitl demo`` calls
:func:`write_report` after its flight. Docs: docs/flight_report.md.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from autopilot.lib.config_error import ConfigError

REPORT_DIR = "report"
PAGE = "report.html"
ANIMATION_FORMATS = ("gif", "mp4", "none")
MAX_FRAMES = 150
"""Animation frames at most: 15 s at 10 frames/s, a few seconds to render, < 1 MB."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "log_dir",
        type=Path,
        metavar="LOG_DIR",
        help="a run's log directory (flight_log.npz, run.json, ...)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="write the report here (default LOG_DIR/report)"
    )
    parser.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="scenario to draw: a shipped scenario's name (open_field, urban, fire_survey) "
        "or a TOML file (default: the one run.json names)",
    )
    parser.add_argument(
        "--animation",
        choices=ANIMATION_FORMATS,
        default="gif",
        help="animation format (mp4 needs ffmpeg; default gif)",
    )
    parser.add_argument(
        "--max-frames",
        type=int,
        default=MAX_FRAMES,
        help=f"animation frames at most (default {MAX_FRAMES})",
    )
    parser.add_argument(
        "--no-hdop",
        action="store_true",
        help="leave the predicted-HDOP underlay out of the map (faster)",
    )


def run(args: argparse.Namespace) -> int:
    page = write_report(
        args.log_dir,
        args.out,
        scenario=args.scenario,
        animation=args.animation,
        max_frames=args.max_frames,
        hdop=not args.no_hdop,
    )
    print(page)
    return 0


def write_report(
    log_dir: Path,
    out_dir: Path | None = None,
    *,
    scenario: Path | None = None,
    animation: str = "gif",
    max_frames: int = MAX_FRAMES,
    hdop: bool = True,
) -> Path:
    """Write every figure, the animation and report.html; returns the page's path.

    matplotlib and the report's modules are imported here, not at module level: ``hexsitl``
    imports every sub-command's module to build its parser."""
    from autopilot.tools import report_animation as anim_mod
    from autopilot.tools import report_plots as rp
    from autopilot.tools.report_html import write_html
    from autopilot.tools.report_inputs import ReportInputs, load_inputs
    from autopilot.tools.report_summary import summarize
    from sim.world import ScenarioError, resolve_scenario

    if animation not in ANIMATION_FORMATS:
        raise ConfigError(
            f"--animation: {animation!r} is not one of {', '.join(ANIMATION_FORMATS)}"
        )
    if animation == "mp4" and not anim_mod.mp4_available():
        raise ConfigError("--animation: mp4 needs ffmpeg, which is not installed (use gif)")
    if max_frames < 2:
        raise ConfigError(f"--max-frames: {max_frames} must be >= 2")
    if scenario is not None:
        try:
            scenario = resolve_scenario(scenario)  # a shipped name or a file
        except ScenarioError as exc:
            raise ConfigError(f"--scenario: {exc}") from None
        if not scenario.is_file():
            raise ConfigError(f"--scenario: no such file {scenario}")
    inputs = load_inputs(log_dir, scenario)
    out = out_dir if out_dir is not None else log_dir / REPORT_DIR
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out: cannot create {out}: {exc.strerror or exc}") from None
    figures: list[tuple[str, Path]] = [
        ("Track over the map", rp.plot_track_map(inputs, out / "track_map.png", hdop=hdop))
    ]
    plots: list[tuple[str, str, Callable[[ReportInputs, Path], Path]]] = [
        ("3-D track", "track_3d.png", rp.plot_track_3d),
        ("Position: setpoint, truth, estimate", "position.png", rp.plot_position),
        ("Velocity: setpoint, truth, estimate", "velocity.png", rp.plot_velocity),
        ("Attitude", "attitude.png", rp.plot_attitude),
        ("Rotor speeds", "rotors.png", rp.plot_rotors),
        ("Battery", "battery.png", rp.plot_battery),
        ("GNSS: satellites, eph, HDOP", "gnss.png", rp.plot_gnss),
    ]
    if inputs.detections is not None and len(inputs.detections):
        plots.append(("Detection error", "detection_error.png", rp.plot_detection_error))
    if inputs.fire is not None:
        plots.append(("Fire area", "fire_area.png", rp.plot_fire_area))
    figures += [(caption, fn(inputs, out / name)) for caption, name, fn in plots]
    anim = None
    if animation != "none":
        anim = anim_mod.write_animation(inputs, out / f"flight.{animation}", max_frames=max_frames)
    return write_html(out / PAGE, inputs, summarize(inputs), figures, anim)
