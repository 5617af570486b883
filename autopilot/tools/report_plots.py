"""The flight report's still figures, one function per PNG.

Each function takes the report's inputs and a path, draws on a bare
:class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot: no global figure state,
no display) and writes the PNG. Time series share one x axis in sim seconds; stretches
flown inside a GPS-degraded area are shaded magenta so that the GNSS, tracking and
detection figures can be read against each other.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from autopilot.tools.report_inputs import BURNED, BURNING, ReportInputs
from autopilot.tools.report_map import (
    BURNED_RGB,
    BURNING_RGB,
    airborne_agl_m,
    draw_features,
    draw_fire_fronts,
    draw_fire_state,
    draw_fuel_outline,
    draw_hdop_underlay,
    feature_handles,
    fit_aspect,
    front_times,
    map_bounds,
    mid_flight_s,
)
from autopilot.tools.report_summary import (
    FIX_3D,
    NO_FIX_EPH_M,
    detections_in_degraded,
    in_degraded_area,
    mode_label,
)

DPI = 100
TRUTH, EST, SP = "tab:blue", "tab:orange", "black"
MAP_ASPECT = 0.85
"""Height / width of the track map's axes (what its figure leaves for them)."""
DEGRADED_RGBA = (1.0, 0.0, 1.0, 0.10)


def new_figure(width_in: float, height_in: float, dpi: int = DPI) -> Figure:
    fig = Figure(figsize=(width_in, height_in), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: Path) -> Path:
    fig.savefig(str(path), dpi=DPI)
    return path


def _shade_degraded(ax: Axes, inputs: ReportInputs) -> None:
    """Shade the times the vehicle was inside a GPS-degraded area."""
    lg = inputs.log
    deg = in_degraded_area(inputs.scenario, lg["n_m"], lg["e_m"])
    if not np.any(deg):
        return
    t = lg["time_s"]
    edges = np.flatnonzero(np.diff(np.concatenate(([0], deg.astype(np.int8), [0]))))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(float(t[a]), float(t[b - 1]), color=DEGRADED_RGBA, lw=0)


def _mode_marks(ax: Axes, inputs: ReportInputs) -> None:
    """Thin vertical lines where the flight mode changes, labelled with the new mode."""
    lg = inputs.log
    m = lg["custom_mode"]
    t = lg["time_s"]
    change = np.flatnonzero(np.diff(m) != 0) + 1
    for i in change:
        ax.axvline(t[i], color="0.5", lw=0.6, ls="--")
        ax.text(
            t[i],
            1.01,
            mode_label(m[i]),
            transform=ax.get_xaxis_transform(),
            fontsize=7,
            rotation=30,
            ha="left",
            va="bottom",
            color="0.3",
        )


def _time_figure(
    rows: int, title: str, height_per_row_in: float = 2.1
) -> tuple[Figure, list[Axes]]:
    fig = new_figure(11.0, 0.9 + height_per_row_in * rows)
    axes = list(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])
    axes[-1].set_xlabel("sim time (s)")
    fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return fig, axes


# --- the map -------------------------------------------------------------------------------


def plot_track_map(inputs: ReportInputs, path: Path, *, hdop: bool = True) -> Path:
    """Track (truth and estimate) over obstacles, zones, the HDOP map, the fire's front at
    four times and the detections (true vs reported, joined by their error)."""
    lg = inputs.log
    world = inputs.world
    bounds = fit_aspect(map_bounds(inputs), MAP_ASPECT)
    fig = new_figure(11.0, 9.5)
    ax = fig.add_subplot(1, 1, 1)
    handles: list[Line2D] = []
    if hdop:
        agl = airborne_agl_m(inputs)
        im = draw_hdop_underlay(ax, world, bounds, agl, mid_flight_s(inputs))
        fig.colorbar(
            im, ax=ax, shrink=0.7, label=f"predicted HDOP at {agl:.0f} m AGL (grey: no fix)"
        )
    fire = inputs.fire
    if fire is not None:
        draw_fire_state(ax, fire, len(fire.times_s) - 1, fuel_alpha=0.0, burned_alpha=0.45)
        outline = draw_fuel_outline(ax, fire)
        handles += [outline] if outline is not None else []
        handles += draw_fire_fronts(ax, fire, front_times(fire, float(lg["time_s"][-1])))
        handles += [
            Line2D([], [], color=BURNING_RGB, marker="s", ls="none", label="burning (end)"),
            Line2D(
                [], [], color=BURNED_RGB, alpha=0.45, marker="s", ls="none", label="burned (end)"
            ),
        ]
    draw_features(ax, world)
    armed = lg["armed"] > 0.5
    sel = armed if np.any(armed) else np.ones_like(armed)
    ax.plot(lg["est_e_m"][sel], lg["est_n_m"][sel], color=EST, lw=0.9, ls="--", zorder=4)
    ax.plot(lg["e_m"][sel], lg["n_m"][sel], color=TRUTH, lw=1.6, zorder=4)
    ax.plot([0.0], [0.0], marker="P", color="red", ms=10, ls="none", zorder=6)
    ax.plot(
        lg["e_m"][-1:],
        lg["n_m"][-1:],
        marker="v",
        color=TRUTH,
        mec="black",
        ms=9,
        ls="none",
        zorder=6,
    )
    handles += [
        Line2D([], [], color=TRUTH, lw=1.6, label="track (truth)"),
        Line2D([], [], color=EST, lw=0.9, ls="--", label="track (estimate)"),
        Line2D([], [], color="red", marker="P", ls="none", label="home"),
        Line2D([], [], color=TRUTH, marker="v", mec="black", ls="none", label="end of log"),
    ]
    handles += _draw_detections_on_map(ax, inputs)
    handles += feature_handles()
    ax.set_xlim(bounds[0], bounds[1])
    ax.set_ylim(bounds[2], bounds[3])
    ax.set_aspect("equal")
    ax.set_xlabel("east of home (m)")
    ax.set_ylabel("north of home (m)")
    ax.set_title(f"Track over scenario '{inputs.scenario.name}'")
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0.0, 0.1, 1.0, 1.0))
    return save(fig, path)


def _draw_detections_on_map(ax: Axes, inputs: ReportInputs) -> list[Line2D]:
    d = inputs.detections
    if d is None or len(d) == 0:
        return []
    fa = d.false_alarm
    real = ~fa & np.isfinite(d["true_n_m"])
    te, tn, re_, rn = d["true_e_m"], d["true_n_m"], d["reported_e_m"], d["reported_n_m"]
    for i in np.flatnonzero(real):
        ax.plot([te[i], re_[i]], [tn[i], rn[i]], color="0.15", lw=0.7, zorder=5)
    ax.plot(te[real], tn[real], "x", color="black", ms=6, zorder=5)
    ax.plot(re_[real], rn[real], "o", color="cyan", mec="black", ms=5, zorder=5)
    ax.plot(re_[fa], rn[fa], "^", color="yellow", mec="black", ms=6, zorder=5)
    return [
        Line2D([], [], color="black", marker="x", ls="none", label="fire seen (true)"),
        Line2D(
            [],
            [],
            color="cyan",
            marker="o",
            mec="black",
            ls="-",
            lw=0.7,
            label="reported (line: error)",
        ),
        Line2D([], [], color="yellow", marker="^", mec="black", ls="none", label="false alarm"),
    ]


def plot_track_3d(inputs: ReportInputs, path: Path) -> Path:
    lg = inputs.log
    fig = new_figure(9.0, 8.0)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    armed = lg["armed"] > 0.5
    sel = armed if np.any(armed) else np.ones_like(armed)
    e, n, up = lg["e_m"][sel], lg["n_m"][sel], -lg["d_m"][sel]
    ax.plot(e, n, up, color=TRUTH, lw=1.4, label="truth")
    ax.plot(
        lg["est_e_m"][sel],
        lg["est_n_m"][sel],
        -lg["est_d_m"][sel],
        color=EST,
        lw=0.8,
        ls="--",
        label="estimate",
    )
    ax.plot(
        lg["sp_e_m"][sel],
        lg["sp_n_m"][sel],
        -lg["sp_d_m"][sel],
        color=SP,
        lw=0.6,
        ls=":",
        label="setpoint",
    )
    ax.plot(e, n, np.zeros_like(e), color="0.6", lw=0.8, label="ground projection")
    ax.scatter([0.0], [0.0], [0.0], marker="P", color="red", s=60, label="home")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("height above home (m)")
    dx = float(np.ptp(e)) or 1.0
    dy = float(np.ptp(n)) or 1.0
    dz = float(np.ptp(up)) or 1.0
    shown = max(dz, 0.25 * max(dx, dy))
    ax.set_box_aspect((dx, dy, shown))
    stretch = shown / dz
    ax.set_title("3-D track" + (f" (height stretched {stretch:.0f}x)" if stretch > 1.5 else ""))
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return save(fig, path)


# --- time series ---------------------------------------------------------------------------


def plot_position(inputs: ReportInputs, path: Path) -> Path:
    """North, east, height: setpoint vs truth vs estimate; then the errors."""
    lg = inputs.log
    t = lg["time_s"]
    fig, axes = _time_figure(4, "Position: reference (setpoint) vs actual (truth) and estimate")
    for ax, key, label, sign in zip(
        axes,
        ("n", "e", "d"),
        ("north (m)", "east (m)", "height above home (m)"),
        (1, 1, -1),
        strict=False,
    ):
        ax.plot(t, sign * lg[f"sp_{key}_m"], color=SP, lw=1.0, ls="--", label="setpoint")
        ax.plot(t, sign * lg[f"{key}_m"], color=TRUTH, lw=1.2, label="truth")
        ax.plot(t, sign * lg[f"est_{key}_m"], color=EST, lw=0.8, label="estimate")
        ax.set_ylabel(label)
        _shade_degraded(ax, inputs)
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    _mode_marks(axes[0], inputs)
    err = axes[3]
    h = np.hypot(lg["n_m"] - lg["sp_n_m"], lg["e_m"] - lg["sp_e_m"])
    err.plot(t, h, color=SP, lw=1.0, label="|truth - setpoint| horizontal")
    err.plot(
        t,
        np.abs(lg["d_m"] - lg["sp_d_m"]),
        color="tab:green",
        lw=0.8,
        label="|truth - setpoint| vertical",
    )
    err.plot(
        t,
        np.hypot(lg["est_n_m"] - lg["n_m"], lg["est_e_m"] - lg["e_m"]),
        color=EST,
        lw=0.8,
        label="|estimate - truth| horizontal",
    )
    err.set_ylabel("error (m)")
    err.legend(loc="upper left", fontsize=8, ncol=3)
    _shade_degraded(err, inputs)
    fig.tight_layout()
    return save(fig, path)


def plot_velocity(inputs: ReportInputs, path: Path) -> Path:
    lg = inputs.log
    t = lg["time_s"]
    fig, axes = _time_figure(3, "Velocity: reference (setpoint) vs actual (truth) and estimate")
    for ax, key, label in zip(
        axes, ("vn", "ve", "vd"), ("north (m/s)", "east (m/s)", "down (m/s)"), strict=True
    ):
        ax.plot(t, lg[f"sp_{key}_m_s"], color=SP, lw=1.0, ls="--", label="setpoint")
        ax.plot(t, lg[f"{key}_m_s"], color=TRUTH, lw=1.0, label="truth")
        ax.plot(t, lg[f"est_{key}_m_s"], color=EST, lw=0.8, label="estimate")
        ax.set_ylabel(label)
    axes[0].plot(t, lg["wind_n_m_s"], color="tab:cyan", lw=0.8, label="wind")
    axes[1].plot(t, lg["wind_e_m_s"], color="tab:cyan", lw=0.8, label="wind")
    axes[0].legend(loc="upper right", fontsize=8, ncol=4)
    fig.tight_layout()
    return save(fig, path)


def plot_attitude(inputs: ReportInputs, path: Path) -> Path:
    lg = inputs.log
    t = lg["time_s"]
    fig, axes = _time_figure(3, "Attitude (truth)")
    for ax, key, label in zip(
        axes, ("roll", "pitch", "yaw"), ("roll", "pitch", "yaw"), strict=True
    ):
        ax.plot(t, np.degrees(lg[f"{key}_rad"]), color=TRUTH, lw=1.0)
        ax.set_ylabel(f"{label} (deg)")
    axes[2].set_ylim(-185.0, 185.0)
    axes[2].set_yticks([-180, -90, 0, 90, 180])
    fig.tight_layout()
    return save(fig, path)


def plot_rotors(inputs: ReportInputs, path: Path) -> Path:
    lg = inputs.log
    t = lg["time_s"]
    fig, axes = _time_figure(1, "Rotor speeds", height_per_row_in=4.0)
    cmap = matplotlib.colormaps["tab10"]
    for i in range(6):
        axes[0].plot(t, lg[f"rotor{i + 1}_rad_s"], color=cmap(i), lw=0.8, label=f"rotor {i + 1}")
    axes[0].set_ylabel("rotor speed (rad/s)")
    axes[0].legend(loc="upper right", fontsize=8, ncol=6)
    fig.tight_layout()
    return save(fig, path)


def plot_battery(inputs: ReportInputs, path: Path) -> Path:
    lg = inputs.log
    t = lg["time_s"]
    fig, axes = _time_figure(2, "Battery")
    axes[0].plot(t, lg["battery_v"], color="tab:red", lw=1.0)
    axes[0].set_ylabel("voltage (V)")
    axes[1].plot(t, lg["battery_a"], color="tab:purple", lw=0.8)
    axes[1].set_ylabel("current (A)")
    fig.tight_layout()
    return save(fig, path)


def plot_gnss(inputs: ReportInputs, path: Path) -> Path:
    """Satellites, fix type, eph and HDOP; no-fix samples are left out of eph / HDOP."""
    lg = inputs.log
    t = lg["time_s"]
    fig, axes = _time_figure(3, "GNSS receiver (magenta: inside a GPS-degraded area)")
    axes[0].step(
        t, lg["gnss_satellites"], where="post", color="tab:blue", lw=1.0, label="satellites used"
    )
    axes[0].step(
        t, lg["gnss_fix_type"], where="post", color="tab:gray", lw=0.8, label="fix type (3 = 3D)"
    )
    axes[0].set_ylabel("count / fix type")
    axes[0].legend(loc="upper right", fontsize=8, ncol=2)
    fixed = (lg["gnss_fix_type"] >= FIX_3D) & (lg["gnss_eph_m"] < NO_FIX_EPH_M)
    axes[1].plot(t, np.where(fixed, lg["gnss_eph_m"], np.nan), color="tab:red", lw=1.0)
    axes[1].set_ylabel("eph (m)")
    axes[2].plot(t, np.where(fixed, lg["gnss_hdop"], np.nan), color="tab:green", lw=1.0)
    axes[2].set_ylabel("HDOP")
    no_fix = ~fixed
    for ax in axes:
        _shade_degraded(ax, inputs)
    if np.any(no_fix):
        axes[1].fill_between(
            t,
            0,
            1,
            where=no_fix,
            transform=axes[1].get_xaxis_transform(),
            color="0.5",
            alpha=0.25,
            lw=0,
            label="no 3D fix",
        )
        axes[1].legend(loc="upper left", fontsize=8)
    _mode_marks(axes[0], inputs)
    fig.tight_layout()
    return save(fig, path)


def plot_detection_error(inputs: ReportInputs, path: Path) -> Path:
    """Detection error over time (with the receiver's eph) and against eph, detections
    made inside a GPS-degraded area in magenta."""
    d = inputs.detections
    assert d is not None
    lg = inputs.log
    fig = new_figure(11.0, 4.8)
    ax_t, ax_e = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1.0]})
    t = d["time_s"]
    err = d.error_m
    deg = detections_in_degraded(inputs, d)
    fixed = (lg["gnss_fix_type"] >= FIX_3D) & (lg["gnss_eph_m"] < NO_FIX_EPH_M)
    eph_log = np.where(fixed, lg["gnss_eph_m"], np.nan)
    eph = np.interp(t, lg["time_s"], eph_log)
    twin = ax_t.twinx()
    twin.plot(lg["time_s"], eph_log, color="tab:red", lw=0.8, alpha=0.7)
    twin.set_ylabel("receiver eph (m)", color="tab:red")
    for ax, x in ((ax_t, t), (ax_e, eph)):
        ax.scatter(x[~deg], err[~deg], s=18, color="tab:blue", label="open sky")
        ax.scatter(x[deg], err[deg], s=18, color="magenta", label="in a GPS-degraded area")
        ax.set_ylabel("detection error (m)")
        ax.grid(True, alpha=0.3)
    _shade_degraded(ax_t, inputs)
    ax_t.set_xlabel("sim time (s)")
    ax_t.set_xlim(lg["time_s"][0], lg["time_s"][-1])
    ax_e.set_xlabel("receiver eph at the detection (m)")
    ax_e.legend(loc="upper left", fontsize=8)
    _diagonal(ax_e, eph, err)
    fig.suptitle("Detection error (|reported - true| horizontal) vs time and GNSS accuracy")
    fig.tight_layout()
    return save(fig, path)


def _diagonal(ax: Axes, x: np.ndarray, y: np.ndarray) -> None:
    """A grey y = x line for reference (error equal to the receiver's 1-sigma)."""
    ok = np.isfinite(x) & np.isfinite(y)
    if not np.any(ok):
        return
    top = float(max(np.max(x[ok]), np.max(y[ok])))
    if math.isfinite(top) and top > 0.0:
        ax.plot([0.0, top], [0.0, top], color="0.6", lw=0.8, ls="--", label="error = eph")
        ax.legend(loc="upper left", fontsize=8)


def plot_fire_area(inputs: ReportInputs, path: Path) -> Path:
    """Burning and burned area over time, with the detections' times."""
    fire = inputs.fire
    assert fire is not None
    fig, axes = _time_figure(1, "Fire", height_per_row_in=3.2)
    ax = axes[0]
    ax.plot(fire.times_s, fire.area_m2(BURNING) / 1e4, color=(1.0, 0.27, 0.0), label="burning")
    ax.plot(fire.times_s, fire.area_m2(BURNED) / 1e4, color="0.2", label="burned")
    ax.set_ylabel("area (ha)")
    d = inputs.detections
    if d is not None and len(d):
        ax.plot(
            d["time_s"],
            np.zeros(len(d)),
            "|",
            color="tab:blue",
            ms=14,
            mew=1.2,
            label="detections",
            clip_on=False,
        )
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return save(fig, path)
