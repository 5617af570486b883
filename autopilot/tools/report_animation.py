"""The flight report's animation: the hexacopter flying over the burning map.

One figure is drawn once (scenario features, the whole track faint, the fire image) and
then updated in place per frame: the fire state of the newest snapshot, a six-arm
symbol rotated with the yaw (front arms red; not to scale), the last 30 s of trail and the
detections reported so far. Frames are taken every ``stride`` log rows so that any flight
gives at most ``max_frames`` frames: a 10-minute flight renders in seconds and the GIF
stays a few megabytes. GIF through matplotlib's PillowWriter (Pillow ships with
matplotlib); MP4 only when ffmpeg is installed.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.animation import AbstractMovieWriter, FFMpegWriter, PillowWriter, writers
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from PIL import Image

from autopilot.tools.report import MAX_FRAMES
from autopilot.tools.report_inputs import ReportInputs
from autopilot.tools.report_map import (
    BURNED_RGB,
    BURNING_RGB,
    FRONT_ARMS,
    FUEL_RGB,
    draw_features,
    draw_fire_state,
    feature_handles,
    fit_aspect,
    hexacopter_segments,
    map_bounds,
)
from autopilot.tools.report_plots import new_figure
from autopilot.tools.report_summary import FIX_3D, NO_FIX_EPH_M, mode_label

FPS = 10
DPI = 80
FIGSIZE_IN = (6.4, 6.6)
TRAIL_S = 30.0
PAD_S = 2.0
"""Log time kept before arming and after disarming."""
GIF_COLORS = 128
ARM_FRAC = 0.035
"""Symbol arm length as a share of the map's larger side."""


def mp4_available() -> bool:
    return bool(writers.is_available("ffmpeg"))


def frame_rows(log: dict[str, np.ndarray], max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Log row indices to draw: the armed span (PAD_S either side; the whole log if it
    never armed), every ``stride``-th row with stride = ceil(rows / max_frames), and the
    span's last row."""
    t = log["time_s"]
    armed = np.flatnonzero(log["armed"] > 0.5)
    if armed.size:
        first = int(np.searchsorted(t, t[armed[0]] - PAD_S))
        last = int(np.searchsorted(t, t[armed[-1]] + PAD_S, side="right")) - 1
    else:
        first, last = 0, t.size - 1
    count = last - first + 1
    stride = max(1, math.ceil(count / max(1, max_frames)))
    rows = np.arange(first, last + 1, stride)
    if rows[-1] != last and rows.size < max_frames:
        rows = np.append(rows, last)
    return rows


def write_animation(
    inputs: ReportInputs, path: Path, *, max_frames: int = MAX_FRAMES, fps: int = FPS
) -> Path:
    """Render the animation to ``path`` (``.gif`` or ``.mp4``, by its suffix)."""
    lg = inputs.log
    t = lg["time_s"]
    e, n, yaw = lg["e_m"], lg["n_m"], lg["yaw_rad"]
    bounds = fit_aspect(map_bounds(inputs), 1.0)
    arm_m = ARM_FRAC * max(bounds[1] - bounds[0], bounds[3] - bounds[2])
    fig = new_figure(*FIGSIZE_IN, dpi=DPI)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_facecolor("0.97")
    fire = inputs.fire
    fire_img = draw_fire_state(ax, fire, 0, fuel_alpha=0.35) if fire is not None else None
    draw_features(ax, inputs.world)
    rows = frame_rows(lg, max_frames)
    span = slice(int(rows[0]), int(rows[-1]) + 1)
    ax.plot(e[span], n[span], color="0.55", lw=0.6, zorder=3)
    ax.plot([0.0], [0.0], marker="P", color="red", ms=8, ls="none", zorder=6)
    (trail,) = ax.plot([], [], color="tab:blue", lw=1.8, zorder=4)
    colors = ["red" if k in FRONT_ARMS else "black" for k in range(6)]
    arms = LineCollection([], colors=colors, linewidths=2.2, zorder=7)
    ax.add_collection(arms)
    rotors = ax.scatter(
        [], [], s=26, facecolors="none", edgecolors=colors, linewidths=1.2, zorder=7
    )
    dets = inputs.detections
    seen = ax.scatter([], [], s=24, color="cyan", edgecolors="black", linewidths=0.6, zorder=6)
    info = ax.text(
        0.01,
        0.99,
        "",
        transform=ax.transAxes,
        ha="left",
        va="top",
        fontsize=8,
        family="monospace",
        zorder=8,
        bbox={"boxstyle": "round,pad=0.3", "fc": "white", "alpha": 0.9, "lw": 0},
    )
    ax.set_xlim(bounds[0], bounds[1])
    ax.set_ylim(bounds[2], bounds[3])
    ax.set_aspect("equal")
    ax.set_xlabel("east of home (m)")
    ax.set_ylabel("north of home (m)")
    ax.set_title(
        f"{inputs.scenario.name}: flight" + (" over the fire" if fire is not None else ""),
        fontsize=10,
    )
    handles = [
        Line2D([], [], color="tab:blue", lw=1.8, label=f"last {TRAIL_S:.0f} s"),
        Line2D([], [], color="cyan", marker="o", mec="black", ls="none", label="detection"),
    ]
    if fire is not None:
        handles += [
            Line2D([], [], color=BURNING_RGB, marker="s", ls="none", label="burning"),
            Line2D([], [], color=BURNED_RGB, marker="s", ls="none", label="burned"),
            Line2D([], [], color=FUEL_RGB, marker="s", ls="none", label="fuel"),
        ]
    fig.legend(
        handles=handles + feature_handles(), loc="lower center", ncol=4, fontsize=7, frameon=False
    )
    fig.tight_layout(rect=(0.0, 0.08, 1.0, 1.0))
    fixed = (lg["gnss_fix_type"] >= FIX_3D) & (lg["gnss_eph_m"] < NO_FIX_EPH_M)
    canvas = fig.canvas
    assert isinstance(canvas, FigureCanvasAgg)
    # blitting: axes, ticks, legend and labels are drawn once; per frame only the map's
    # layers are redrawn, in z order (the fire image must stay under the outlines)
    layers = [*ax.images, *ax.patches, *ax.lines, *ax.collections, info]
    for a in layers:
        a.set_animated(True)
    layers.sort(key=lambda a: a.get_zorder())
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    writer: AbstractMovieWriter = (
        _CanvasMp4(fps=fps) if path.suffix == ".mp4" else _CanvasGif(fps=fps)
    )
    with writer.saving(fig, str(path), DPI):
        for i in rows:
            now = float(t[i])
            if fire is not None and fire_img is not None:
                fire_img.set_data(fire.state[fire.index_at(now)])
            lo = int(np.searchsorted(t, now - TRAIL_S))
            trail.set_data(e[lo : i + 1], n[lo : i + 1])
            segs = hexacopter_segments(float(e[i]), float(n[i]), float(yaw[i]), arm_m)
            arms.set_segments(segs)
            rotors.set_offsets([tip for _, tip in segs])
            if dets is not None and len(dets):
                k = int(np.searchsorted(dets["time_s"], now, side="right"))
                seen.set_offsets(
                    np.column_stack([dets["reported_e_m"][:k], dets["reported_n_m"][:k]])
                )
            eph = f"{lg['gnss_eph_m'][i]:4.1f} m" if fixed[i] else "no fix"
            info.set_text(
                f"t {now:6.1f} s  alt {-lg['d_m'][i]:5.1f} m  {mode_label(lg['custom_mode'][i])}\n"
                f"sats {lg['gnss_satellites'][i]:2.0f}  eph {eph}"
            )
            canvas.restore_region(background)
            for a in layers:
                ax.draw_artist(a)
            writer.grab_frame()
    return path


def _canvas_rgba(fig: Figure) -> bytes:
    canvas = fig.canvas
    assert isinstance(canvas, FigureCanvasAgg)
    return bytes(canvas.buffer_rgba())


class _CanvasGif(PillowWriter):
    """matplotlib's GIF writer, taking each frame from the canvas as blitted instead of
    redrawing the whole figure (which is 15x slower), and keeping it as a paletted image
    (a third of the memory of RGB; Pillow would quantize it when saving anyway)."""

    def grab_frame(self, **savefig_kwargs: object) -> None:
        im = Image.frombuffer("RGBA", self.frame_size, _canvas_rgba(self.fig), "raw", "RGBA", 0, 1)
        self._frames.append(  # type: ignore[attr-defined]
            im.convert("RGB").quantize(colors=GIF_COLORS, method=Image.Quantize.FASTOCTREE)
        )


class _CanvasMp4(FFMpegWriter):
    """matplotlib's ffmpeg writer, fed the blitted canvas (raw RGBA) per frame."""

    def grab_frame(self, **savefig_kwargs: object) -> None:
        self._proc.stdin.write(_canvas_rgba(self.fig))  # type: ignore[attr-defined]
