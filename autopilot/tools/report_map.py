"""The flight report's map layers, shared by the track plot and the animation.

Axes are x = east, y = north (metres about home), equal aspect, like
:mod:`autopilot.tools.gnss_figures`, whose HDOP grid (:func:`sim.gnss_receiver.hdop_map`) and
feature outlines (obstacles, no-fly zones, GPS-degraded areas) are reused here. The fire
is drawn from ``fire.npz``: cell states as an image, and the front at chosen times as
contours of the arrival time (the front at time t is the level set arrival = t).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from autopilot.tools.gnss_figures import draw_world
from autopilot.tools.report_inputs import FireHistory, ReportInputs
from sim.gnss_receiver import hdop_map
from sim.world import World

Bounds = tuple[float, float, float, float]
"""(west, east, south, north) metres about home."""

HDOP_CELLS = 100
"""Grid cells across the HDOP underlay's square (~45 us per cell: ~0.5 s)."""
DEFAULT_AGL_M = 15.0
ARM_ANGLES_RAD = tuple(math.radians(a) for a in (30.0, 90.0, 150.0, 210.0, 270.0, 330.0))
"""Hexa X: arms at +-30, +-90, +-150 degrees from the nose (PX4's airframe)."""
FRONT_ARMS = (0, 5)
"""The two arms either side of the nose (drawn red, as on a real airframe)."""


def map_bounds(
    inputs: ReportInputs, margin_frac: float = 0.12, min_margin_m: float = 20.0
) -> Bounds:
    """A box around home, the flown track, the detections and the cells that burn."""
    lg = inputs.log
    armed = lg["armed"] > 0.5
    sel = armed if np.any(armed) else np.ones_like(armed)
    es = [lg["e_m"][sel], lg["est_e_m"][sel], np.zeros(1)]
    ns = [lg["n_m"][sel], lg["est_n_m"][sel], np.zeros(1)]
    if inputs.detections is not None and len(inputs.detections):
        d = inputs.detections
        es += [d["reported_e_m"], d["true_e_m"]]
        ns += [d["reported_n_m"], d["true_n_m"]]
    fire = inputs.fire
    if fire is not None:
        burns = np.isfinite(fire.arrival_s)
        if np.any(burns):
            cn, ce = fire.centres_m()
            rows, cols = np.nonzero(burns)
            es += [ce[cols] - fire.cell_m, ce[cols] + fire.cell_m]
            ns += [cn[rows] - fire.cell_m, cn[rows] + fire.cell_m]
    e = np.concatenate(es)
    n = np.concatenate(ns)
    e, n = e[np.isfinite(e)], n[np.isfinite(n)]
    w, ea, s, no = float(e.min()), float(e.max()), float(n.min()), float(n.max())
    pad = max(min_margin_m, margin_frac * max(ea - w, no - s))
    return (w - pad, ea + pad, s - pad, no + pad)


def fit_aspect(bounds: Bounds, height_over_width: float) -> Bounds:
    """Grow the narrower side of ``bounds`` (about its centre) to the given aspect, so that
    an equal-aspect map fills its axes."""
    w, e, s, n = bounds
    width, height = e - w, n - s
    if height < height_over_width * width:
        grow = 0.5 * (height_over_width * width - height)
        return (w, e, s - grow, n + grow)
    grow = 0.5 * (height / height_over_width - width)
    return (w - grow, e + grow, s, n)


def airborne_agl_m(inputs: ReportInputs) -> float:
    """Median height of the airborne part of the flight (the HDOP map's antenna height)."""
    lg = inputs.log
    air = (lg["on_ground"] < 0.5) & (lg["armed"] > 0.5)
    if not np.any(air):
        return DEFAULT_AGL_M
    return max(2.0, float(np.median(-lg["d_m"][air])))


def mid_flight_s(inputs: ReportInputs) -> float:
    t = inputs.log["time_s"]
    armed = inputs.log["armed"] > 0.5
    ta = t[armed] if np.any(armed) else t
    return float(0.5 * (ta[0] + ta[-1]))


def draw_hdop_underlay(
    ax: Axes, world: World, bounds: Bounds, height_agl_m: float, t_s: float, alpha: float = 0.6
) -> AxesImage:
    """Predicted HDOP over the map (grey where fewer than 4 satellites are seen)."""
    reach = max(abs(b) for b in bounds)
    step = max(2.0, math.ceil(2.0 * reach / HDOP_CELLS))
    extent = step * math.ceil(reach / step)
    hd, _ = hdop_map(world, t_s, extent, step, height_agl_m=height_agl_m)
    k = (hd.shape[0] - 1) // 2
    half = (k + 0.5) * step  # cell centres at -k step .. k step
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.75")
    return ax.imshow(
        np.ma.masked_invalid(hd),
        origin="lower",
        extent=(-half, half, -half, half),
        cmap=cmap,
        vmin=0.8,
        vmax=4.0,
        alpha=alpha,
        interpolation="nearest",
        zorder=0,
    )


def draw_features(ax: Axes, world: World) -> None:
    draw_world(ax, world, Polygon, Circle)


def feature_handles() -> list[Line2D]:
    """Legend entries for :func:`draw_features` (the colours of autopilot.tools.gnss_figures)."""
    return [
        Line2D([], [], color="black", lw=1.5, label="building / ridge"),
        Line2D([], [], color="darkgreen", lw=1.5, ls="--", label="tree canopy"),
        Line2D([], [], color="magenta", lw=1.5, ls=":", label="GPS-degraded area"),
        Line2D([], [], color="red", lw=1.5, label="no-fly zone"),
    ]


BURNING_RGB = (1.0, 0.27, 0.0)
BURNED_RGB = (0.2, 0.2, 0.2)
FUEL_RGB = (0.55, 0.75, 0.35)


def fire_cmap(fuel_alpha: float, burned_alpha: float) -> ListedColormap:
    """Cell state 0..3: non-fuel clear, unburned fuel green, burning orange-red, burned
    charcoal."""
    return ListedColormap(
        [(0, 0, 0, 0), (*FUEL_RGB, fuel_alpha), (*BURNING_RGB, 0.95), (*BURNED_RGB, burned_alpha)]
    )


def draw_fire_state(
    ax: Axes, fire: FireHistory, index: int, fuel_alpha: float, burned_alpha: float = 0.75
) -> AxesImage:
    cmap = fire_cmap(fuel_alpha, burned_alpha)
    return ax.imshow(
        fire.state[index],
        origin="lower",
        extent=fire.extent_en_m,
        cmap=cmap,
        vmin=-0.5,
        vmax=3.5,
        interpolation="nearest",
        zorder=1,
    )


def front_times(fire: FireHistory, end_s: float, count: int = 4) -> list[float]:
    """``count`` times from just after ignition to ``end_s`` (or the last snapshot)."""
    arr = fire.arrival_s[np.isfinite(fire.arrival_s)]
    if arr.size == 0:
        return []
    t0 = float(arr.min())
    t1 = min(float(fire.times_s[-1]), end_s) if end_s > t0 else float(fire.times_s[-1])
    if t1 <= t0:
        return []
    return [float(x) for x in np.linspace(t0, t1, count + 1)[1:]]


def draw_fire_fronts(ax: Axes, fire: FireHistory, times_s: Sequence[float]) -> list[Line2D]:
    """The front at each time as a contour of the arrival time; legend handles back."""
    if not times_s or min(fire.shape) < 2:
        return []
    cn, ce = fire.centres_m()
    arr = np.where(np.isfinite(fire.arrival_s), fire.arrival_s, 10.0 * max(times_s) + 1e6)
    cmap = matplotlib.colormaps["YlOrBr"]
    colors = [cmap(0.35 + 0.65 * i / max(1, len(times_s) - 1)) for i in range(len(times_s))]
    ax.contour(ce, cn, arr, levels=sorted(times_s), colors=colors, linewidths=1.6, zorder=3)
    return [
        Line2D([], [], color=c, lw=1.6, label=f"fire front t = {t:.0f} s")
        for t, c in zip(sorted(times_s), colors, strict=True)
    ]


def draw_fuel_outline(ax: Axes, fire: FireHistory) -> Line2D | None:
    """The edge of the fuel (state != 0 in the first snapshot)."""
    if min(fire.shape) < 2:
        return None
    cn, ce = fire.centres_m()
    fuel = (fire.state[0] != 0).astype(float)
    if fuel.min() == fuel.max():
        return None
    ax.contour(ce, cn, fuel, levels=[0.5], colors=["olivedrab"], linewidths=0.8, zorder=2)
    return Line2D([], [], color="olivedrab", lw=0.8, label="fuel edge")


def hexacopter_segments(
    e_m: float, n_m: float, yaw_rad: float, arm_m: float
) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The six arms as (centre, tip) segments in (east, north), rotated by the heading
    (yaw clockwise from north: the nose points at (sin yaw, cos yaw))."""
    out = []
    for a in ARM_ANGLES_RAD:
        h = yaw_rad + a
        out.append(((e_m, n_m), (e_m + arm_m * math.sin(h), n_m + arm_m * math.cos(h))))
    return out
