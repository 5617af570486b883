"""``hexsitl plan survey --image``: the pattern drawn over its area, the camera swaths, the
fire and the no-fly zones with their margin (matplotlib, imported only when drawing)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from autopilot.lib.config_error import ConfigError
from autopilot.navigation.zones import union_of_exclusions
from autopilot.tools.survey_plan import SurveyPlan

_TITLES = {
    "lawnmower": "Lawnmower coverage",
    "expanding-square": "Expanding square search",
    "helix": "Helix",
    "expanding-helix": "Expanding helix",
    "perimeter": "Perimeter tracking",
}


def _patch(ax: Any, geom: BaseGeometry, **kw: Any) -> None:
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    for g in getattr(geom, "geoms", [geom]):
        if not isinstance(g, Polygon) or g.is_empty:
            continue
        verts: list[tuple[float, float]] = []
        codes: list[int] = []
        for ring in (g.exterior, *g.interiors):
            xy = [(e, n) for n, e in ring.coords]  # map view: x = east, y = north
            verts.extend(xy)
            mid = [int(MplPath.LINETO)] * (len(xy) - 2)
            codes.extend([int(MplPath.MOVETO), *mid, int(MplPath.CLOSEPOLY)])
        ax.add_patch(PathPatch(MplPath(verts, codes), **kw))


def write_pattern_png(plan: SurveyPlan, path: Path, *, dpi: int = 110) -> None:
    """The pattern over its area, the swaths shaded, the no-fly zones and their margin."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    three_d = any(len(p) > 2 for p in plan.mission_ne)
    fig = plt.figure(figsize=(12.0 if three_d else 7.5, 6.6), layout="constrained")
    ax = fig.add_subplot(1, 2, 1) if three_d else fig.add_subplot()
    route = [(0.0, 0.0), *[(p[0], p[1]) for p in plan.mission_ne], (0.0, 0.0)]
    swaths = plan.swaths
    if swaths is None and plan.pattern != "perimeter":
        swaths = LineString([(p[0], p[1]) for p in plan.pattern_ne]).buffer(
            0.5 * plan.swath_width_m, cap_style="flat"
        )
    handles: list[Any] = []
    if plan.requested_area is not None:
        _patch(ax, plan.requested_area, facecolor="none", edgecolor="k", lw=1.2, ls="--")
        handles.append(Line2D([], [], color="k", ls="--", label="requested area"))
    if plan.area is not None:
        _patch(ax, plan.area, facecolor="#e8e8e8", edgecolor="none")
        handles.append(Patch(facecolor="#e8e8e8", label="area covered"))
    if swaths is not None:
        _patch(ax, swaths, facecolor="tab:blue", alpha=0.18, edgecolor="none")
        handles.append(
            Patch(
                facecolor="tab:blue", alpha=0.18, label=f"camera swath ({plan.swath_width_m:.1f} m)"
            )
        )
    if plan.fire is not None:
        _patch(ax, plan.fire, facecolor="tab:orange", alpha=0.6, edgecolor="tab:red")
        handles.append(Patch(facecolor="tab:orange", alpha=0.6, label="fire"))
    excl = [z for z in plan.zones if not z.inclusion]
    bbox = shapely.box(*LineString(route).buffer(plan.swath_width_m + 20.0).bounds)
    near = [z for z in excl if z.geometry.buffer(plan.margin_m).intersects(bbox)]
    if near:
        _patch(
            ax,
            union_of_exclusions(near, plan.margin_m),
            facecolor="none",
            edgecolor="tab:red",
            ls=":",
            lw=1.0,
        )
        for z in near:
            _patch(ax, z.geometry, facecolor="tab:red", alpha=0.25, edgecolor="tab:red", hatch="//")
        handles.append(Patch(facecolor="tab:red", alpha=0.25, hatch="//", label="no-fly zone"))
        handles.append(
            Line2D([], [], color="tab:red", ls=":", label=f"+{plan.margin_m:g} m margin")
        )
    e = [p[1] for p in route]
    n = [p[0] for p in route]
    ax.plot(e[:2], n[:2], color="0.45", ls="--", lw=1.0)
    ax.plot(e[-2:], n[-2:], color="0.45", ls="--", lw=1.0)
    handles.append(Line2D([], [], color="0.45", ls="--", label="transit / RTL"))
    if three_d:
        alts = [p[2] for p in plan.mission_ne]
        ax.plot(e[1:-1], n[1:-1], color="0.3", lw=0.8, zorder=3)
        sc = ax.scatter(e[1:-1], n[1:-1], c=alts, cmap="viridis", s=18, zorder=4)
        ax3 = fig.add_subplot(1, 2, 2, projection="3d")
        ax3.plot(e[1:-1], n[1:-1], alts, color="0.3", lw=0.8)
        ax3.scatter(e[1:-1], n[1:-1], alts, c=alts, cmap="viridis", s=14)
        ax3.set_xlabel("east (m)")
        ax3.set_ylabel("north (m)")
        ax3.set_zlabel("altitude (m)")
        ax3.set_title("3-D view", fontsize=10)
        fig.colorbar(sc, ax=ax3, label="altitude above home (m)", shrink=0.6, pad=0.1)
    else:
        ax.plot(e[1:-1], n[1:-1], color="tab:blue", lw=1.4, marker=".", ms=4, zorder=3)
    handles.append(
        Line2D([], [], color="tab:blue" if not three_d else "0.3", lw=1.4, label="mission path")
    )
    step = max(1, (len(route) - 2) // 12)
    for i in range(1, len(route) - 2, step):
        (n0, e0), (n1, e1) = route[i], route[i + 1]
        if math.hypot(n1 - n0, e1 - e0) > 1e-6:
            ax.annotate(
                "",
                xy=(0.5 * (e0 + e1) + 0.05 * (e1 - e0), 0.5 * (n0 + n1) + 0.05 * (n1 - n0)),
                xytext=(0.5 * (e0 + e1), 0.5 * (n0 + n1)),
                arrowprops={"arrowstyle": "-|>", "color": "tab:blue", "lw": 1.2},
                zorder=5,
            )
    ax.plot(route[1][1], route[1][0], "^", color="tab:green", ms=9, zorder=6)
    ax.plot(route[-2][1], route[-2][0], "s", color="tab:red", ms=7, zorder=6)
    ax.plot(0.0, 0.0, "kP", ms=10, zorder=6)
    handles += [
        Line2D([], [], marker="^", color="tab:green", ls="", label="first waypoint"),
        Line2D([], [], marker="s", color="tab:red", ls="", label="last waypoint"),
        Line2D([], [], marker="P", color="k", ls="", label="home"),
    ]
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east of home (m)")
    ax.set_ylabel("north of home (m)")
    ax.grid(alpha=0.3)
    m, s = divmod(plan.flight_time_s, 60.0)
    cov = (
        f", coverage {100 * plan.coverage_fraction:.1f} %"
        if plan.coverage_fraction is not None
        else ""
    )
    ax.set_title(
        f"{_TITLES[plan.pattern]} at {plan.altitude_m:g} m: {len(plan.mission_ne)} "
        f"waypoints, {plan.path_length_m:.0f} m, ~{int(m)} min {s:02.0f} s{cov}",
        fontsize=10,
    )
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=4,
        fontsize=8,
        frameon=False,
    )
    try:
        fig.savefig(str(path), dpi=dpi)
    except OSError as exc:
        raise ConfigError(f"--image: {exc}") from None
    finally:
        plt.close(fig)
