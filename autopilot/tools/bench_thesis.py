"""``hexsitl bench thesis``: the five trajectories of the thesis's chapter 4, flown and scored.

Each case (autopilot.navigation.trajectory.THESIS_CASES) is flown by a headless
:class:`~autopilot.sitl.vehicle.Vehicle` in the shipped open-field scenario (calm air): arm, take
off to ``HOVER_ALT_M``, hover ``SETTLE_S``, then ``Commander.follow_trajectory``. With a
run-up (``RUN_UP_S``, :class:`~autopilot.navigation.trajectory.RunUp`) the vehicle leaves the hover
point at rest and joins the reference at its t = 0 with the reference's velocity and
acceleration; with ``run_up_s = 0`` the reference starts at the hover point with its own
t = 0 velocity, a step from rest (the thesis's start, "error cancelled in the first
seconds"). Truth position and attitude are read from the flight log (one row per 50 Hz
outer tick); t is the reference's (negative during the run-up).

Scores per axis, for t >= ``transient_s`` (3 s): max and RMS of truth - reference in metres
and in % of the axis amplitude (ThesisCase.amplitude_m), and the max from t = 0; max |roll|
and |pitch| over everything flown, run-up included (the thesis's 25 deg is its start
transient). Three columns:

* ``ideal`` (as the thesis's Simulink model): the controllers fly on ground truth
  (SYS_EST_TRUTH = 1: truth position, velocity and attitude) and the IMU, baro and mag
  have no noise and no bias (:data:`IDEAL_SENSORS`), so the inner loop's gyro is exact
  too; the GNSS error does not reach the controllers at all in truth mode;
* ``realistic``: the EKF on the default sensor suite and the scenario's GNSS receiver;
* ``standing``: ideal, but without the run-up (the thesis's own start).

``--param NAME=VALUE`` flies other parameters (e.g. MPC_ACC_HOR_MAX=15) and ``--ff-lead-s``
overrides the feedforward lead ``follow_trajectory`` derives from the gains (0: none);
neither changes the defaults the table is made with.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.lib.config_error import ConfigError
from autopilot.navigation.trajectory import (
    THESIS_DURATION_S,
    RunUp,
    ThesisCase,
    Trajectory,
    Vec3,
    thesis_cases,
)
from autopilot.params.registry import ParamError, ParamStore, default_store
from autopilot.sitl.flight_log import COLUMNS
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.sensors import SensorParams
from sim.world import Scenario, load_scenario

HOVER_ALT_M = 20.0
"""Start of every trajectory, above home (the climb then ends ~30 m up)."""
SETTLE_S = 3.0
"""Hover after the take-off has ended (LOITER) before the trajectory starts."""
TRANSIENT_S = 3.0
RUN_UP_S = 4.0
"""Run-up before the reference's t = 0 (peak 1.9 m/s^2 per axis for the 5 m/s ramps)."""
TARGET_PCT = 1.0
TILT_LIMIT_DEG = 45.0
COLUMN_NAMES = ("ideal", "realistic", "standing")
"""ideal and realistic fly the run-up; standing is ideal from rest at t = 0 (the thesis's
start, a velocity step)."""
AXES = ("x", "y", "z")
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_NAV_TAKEOFF = 22
_NAN = math.nan

IDEAL_SENSORS = SensorParams(
    accel_noise_density_m_s2_rt_hz=0.0,
    gyro_noise_density_rad_s_rt_hz=0.0,
    accel_turn_on_bias_sigma_m_s2=0.0,
    gyro_turn_on_bias_sigma_rad_s=0.0,
    accel_bias_wander_sigma_m_s2=0.0,
    gyro_bias_wander_sigma_rad_s=0.0,
    baro_noise_pa=0.0,
    baro_drift_sigma_pa=0.0,
    mag_noise_gauss=0.0,
)
"""Noise- and bias-free IMU, baro and magnetometer (the thesis's model has no sensors)."""

_COL = {name: COLUMNS.index(name) for name in ("time_s", "n_m", "roll_rad", "est_n_m")}


def open_field_scenario() -> Scenario:
    path = Path(str(resources.files("sim.scenarios").joinpath("open_field.toml")))
    return load_scenario(path)


# ------------------------------------------------------------------------------- metrics


@dataclass(frozen=True, slots=True)
class AxisError:
    max_m: float
    rms_m: float
    max_pct: float
    rms_pct: float


@dataclass(frozen=True, slots=True)
class ColumnMetrics:
    """One case flown in one column (ideal / realistic)."""

    axes: tuple[AxisError, AxisError, AxisError]
    max_roll_deg: float
    max_pitch_deg: float
    from_t0_max_pct: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    """Max |error| per axis in % over every t >= 0 (no transient excluded)."""
    est_max_pct: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    """Max |estimate - reference| per axis in % after the transient: the tracking the
    controller sees (the rest of the error is the estimator's)."""

    @property
    def max_error_pct(self) -> float:
        return max(a.max_pct for a in self.axes)

    @property
    def meets_target(self) -> bool:
        tilt = max(self.max_roll_deg, self.max_pitch_deg)
        return bool(self.max_error_pct <= TARGET_PCT and tilt <= TILT_LIMIT_DEG)

    def to_json(self) -> dict[str, Any]:
        return {
            "axes": {
                n: {"max_m": a.max_m, "rms_m": a.rms_m, "max_pct": a.max_pct, "rms_pct": a.rms_pct}
                for n, a in zip(AXES, self.axes, strict=True)
            },
            "max_roll_deg": self.max_roll_deg,
            "max_pitch_deg": self.max_pitch_deg,
            "max_error_pct": self.max_error_pct,
            "from_t0_max_pct": dict(zip(AXES, self.from_t0_max_pct, strict=True)),
            "est_max_pct": dict(zip(AXES, self.est_max_pct, strict=True)),
            "meets_target": self.meets_target,
        }


def tracking_metrics(
    t_s: np.ndarray,
    truth_m: np.ndarray,
    ref_m: np.ndarray,
    roll_rad: np.ndarray,
    pitch_rad: np.ndarray,
    amplitude_m: Vec3,
    transient_s: float = TRANSIENT_S,
    tilt_from_s: float = 0.0,
    est_m: np.ndarray | None = None,
) -> ColumnMetrics:
    """Errors truth - reference ((N, 3) arrays) for t >= transient_s (and, as
    ``from_t0_max_pct``, for t >= 0; estimate - reference as ``est_max_pct``); tilt over
    all t >= tilt_from_s."""
    window = t_s >= transient_s
    if not np.any(window):
        raise ValueError(f"no samples after the {transient_s} s transient")
    err = truth_m[window] - ref_m[window]
    mx = np.max(np.abs(err), axis=0)
    rms = np.sqrt(np.mean(err * err, axis=0))
    axes = tuple(
        AxisError(
            float(mx[i]), float(rms[i]), float(100.0 * mx[i] / amp), float(100.0 * rms[i] / amp)
        )
        for i, amp in enumerate(amplitude_m)
    )
    e0 = np.abs(truth_m[t_s >= 0.0] - ref_m[t_s >= 0.0])
    mx0 = np.max(e0, axis=0)
    from_t0 = tuple(float(100.0 * mx0[i] / amp) for i, amp in enumerate(amplitude_m))
    est = truth_m if est_m is None else est_m
    mxe = np.max(np.abs(est[window] - ref_m[window]), axis=0)
    est_pct = tuple(float(100.0 * mxe[i] / amp) for i, amp in enumerate(amplitude_m))
    flown = t_s >= tilt_from_s
    return ColumnMetrics(
        axes,  # type: ignore[arg-type]
        float(np.degrees(np.max(np.abs(roll_rad[flown])))),
        float(np.degrees(np.max(np.abs(pitch_rad[flown])))),
        from_t0,  # type: ignore[arg-type]
        est_pct,  # type: ignore[arg-type]
    )


# ------------------------------------------------------------------------------ flights


@dataclass(frozen=True, slots=True)
class Flight:
    """One trajectory flown: rows at 50 Hz, positions about the reference's origin, t from
    the reference's t = 0 (the run-up, if any, at -run_up_s <= t < 0)."""

    t_s: np.ndarray
    truth_m: np.ndarray
    ref_m: np.ndarray
    att_rad: np.ndarray
    """(N, 3): roll, pitch, yaw."""
    est_m: np.ndarray
    """(N, 3): the estimated position (the controllers' view; truth in the ideal column)."""
    run_up_s: float = 0.0


def _store(ideal: bool, overrides: Sequence[tuple[str, float]]) -> ParamStore:
    ps = default_store()
    ps.set("SYS_EST_TRUTH", 1 if ideal else 0)
    for name, value in overrides:
        ps.set(name, value)
    return ps


def _arm_and_hover(v: Vehicle, alt_m: float) -> None:
    """Arm as soon as the checks pass, take off to ``alt_m`` and hover ``SETTLE_S``."""
    c = v.commander
    for _ in range(600):  # 60 s for the estimator to converge
        if c.arming_refusal(v.estimate, v.now_us) is None:
            break
        v.run_for(0.1)
    v._command_self(MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 0.0), v.estimate, v.now_us)
    if not c.armed:
        raise RuntimeError(f"arming refused: {c.arming_refusal(v.estimate, v.now_us)}")
    top = v.config.home.alt_m + alt_m
    v._command_self(
        MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, _NAN, _NAN, _NAN, top), v.estimate, v.now_us
    )
    for _ in range(1200):
        if c.mode.name == "LOITER":
            break
        v.run_for(0.1)
    else:
        raise RuntimeError("take-off did not end in 120 s")
    v.run_for(SETTLE_S)


def fly_case(
    case: ThesisCase,
    ideal: bool,
    overrides: Sequence[tuple[str, float]] = (),
    seed: int = 0,
    run_up_s: float = RUN_UP_S,
    ff_lead_s: float | None = None,
) -> Flight:
    """Fly one case in one column and return what the log recorded (``ff_lead_s``: as
    ``Commander.follow_trajectory``, None = derived from the gains)."""
    ps = _store(ideal, overrides)
    cfg = VehicleConfig(
        scenario=open_field_scenario(),
        sensors=IDEAL_SENSORS if ideal else SensorParams(),
        seed=seed,
        links=0,
    )
    v = Vehicle(cfg, params=ps)
    _arm_and_hover(v, HOVER_ALT_M)
    traj: Trajectory = case.trajectory
    hover = v.setpoint.pos_ned_m
    start = (0.0, 0.0, 0.0)
    if run_up_s > 0.0:
        traj = RunUp(case.trajectory, run_up_s)
        start = traj.start_ned_m
    # the reference's origin, placed so that the flight starts at the hover point
    origin = (hover[0] - start[0], hover[1] - start[1], hover[2] - start[2])
    start_us = v.now_us
    first_row = len(v.log.rows)
    refusal = v.commander.follow_trajectory(traj, start_us, origin, 0.0, ff_lead_s)
    if refusal is not None:
        raise RuntimeError(refusal)
    duration = traj.duration_s
    v.run_for(duration + 0.01)  # the row at the end included
    rows = np.asarray(v.log.rows[first_row:], dtype=float)
    t = rows[:, _COL["time_s"]] - start_us * 1e-6
    n0 = _COL["n_m"]
    truth = rows[:, n0 : n0 + 3] - np.asarray(origin)
    ref = np.array([traj.sample(min(max(tt, 0.0), duration))[0] for tt in t])
    r0 = _COL["roll_rad"]
    e0 = _COL["est_n_m"]
    est = rows[:, e0 : e0 + 3] - np.asarray(origin)
    return Flight(t - run_up_s, truth, ref, rows[:, r0 : r0 + 3], est, run_up_s)


@dataclass(frozen=True, slots=True)
class CaseResult:
    case: ThesisCase
    columns: dict[str, ColumnMetrics]
    flights: dict[str, Flight]


def run_cases(
    cases: Sequence[ThesisCase],
    columns: Sequence[str] = COLUMN_NAMES,
    overrides: Sequence[tuple[str, float]] = (),
    transient_s: float = TRANSIENT_S,
    seed: int = 0,
    run_up_s: float = RUN_UP_S,
    ff_lead_s: float | None = None,
) -> list[CaseResult]:
    out = []
    for case in cases:
        metrics: dict[str, ColumnMetrics] = {}
        flights: dict[str, Flight] = {}
        for col in columns:
            ru = 0.0 if col == "standing" else run_up_s
            f = fly_case(case, col != "realistic", overrides, seed, ru, ff_lead_s)
            flights[col] = f
            metrics[col] = tracking_metrics(
                f.t_s, f.truth_m, f.ref_m, f.att_rad[:, 0], f.att_rad[:, 1],
                case.amplitude_m, transient_s, -ru, f.est_m,
            )  # fmt: skip
        out.append(CaseResult(case, metrics, flights))
    return out


# ------------------------------------------------------------------------------ reports


def thesis_ratio(case: ThesisCase, m: ColumnMetrics) -> float | None:
    """Worst ours / thesis over the axes the thesis gives a % bound for (None: none)."""
    ratios = [
        a.max_pct / bound
        for a, bound in zip(m.axes, case.thesis_error_pct, strict=True)
        if bound is not None
    ]
    return max(ratios) if ratios else None


def results_json(
    results: Sequence[CaseResult],
    transient_s: float,
    overrides: Sequence[tuple[str, float]],
    run_up_s: float = RUN_UP_S,
) -> dict[str, Any]:
    cases = []
    for r in results:
        c = r.case
        cases.append(
            {
                "case": c.case_id,
                "title": c.title,
                "formula": c.formula,
                "duration_s": c.trajectory.duration_s,
                "amplitude_m": list(c.amplitude_m),
                "thesis": {
                    "result": c.thesis_result,
                    "error_pct": list(c.thesis_error_pct),
                    "max_tilt_deg": c.thesis_max_tilt_deg,
                },
                "columns": {
                    name: {**m.to_json(), "ratio_to_thesis": thesis_ratio(c, m)}
                    for name, m in r.columns.items()
                },
            }
        )
    ideal = [r.columns["ideal"] for r in results if "ideal" in r.columns]
    return {
        "transient_s": transient_s,
        "run_up_s": run_up_s,
        "hover_alt_m": HOVER_ALT_M,
        "params": {name: value for name, value in overrides},
        "target": {"ideal_max_error_pct": TARGET_PCT, "tilt_limit_deg": TILT_LIMIT_DEG},
        "ideal_meets_target": bool(ideal) and all(m.meets_target for m in ideal),
        "cases": cases,
    }


def _fmt_pct(v: float | None) -> str:
    return "-" if v is None else f"{v:g}"


def format_table(
    results: Sequence[CaseResult], transient_s: float, run_up_s: float = RUN_UP_S
) -> str:
    """The human table: per case and column, max / RMS error per axis and the tilt."""
    start = (
        f"a {run_up_s:g} s run-up from rest before t = 0 (standing: from rest at t = 0)"
        if run_up_s > 0.0
        else "from rest at t = 0 (no run-up)"
    )
    lines = [
        f"Thesis chapter 4 benchmark, {start}: errors for t >= {transient_s:g} s, % of axis"
        " amplitude (worst axis from t = 0 too, and of estimate - reference); tilt over"
        " everything flown",
    ]
    head = (
        f"{'':10}{'x max':>18}{'y max':>18}{'z max':>18}"
        f"{'x rms':>9}{'y rms':>9}{'z rms':>9}{'|roll|':>8}{'|pitch|':>8}{'ratio':>7}"
        f"{'t>=0':>9}{'est':>9}"
    )
    for r in results:
        c = r.case
        amp = " / ".join(f"{a:g}" for a in c.amplitude_m)
        lines += [
            "",
            f"{c.case_id} {c.title}: {c.formula} ({c.trajectory.duration_s:g} s)",
            f"   amplitude x / y / z {amp} m; thesis: {c.thesis_result}",
            head,
        ]
        for name, m in r.columns.items():
            mx = "".join(f"{a.max_m:8.3f} m {a.max_pct:6.2f} %" for a in m.axes)
            rms = "".join(f"{a.rms_pct:7.2f} %" for a in m.axes)
            ratio = thesis_ratio(c, m)
            ratio_s = "-" if ratio is None else f"{ratio:.2f}"
            t0 = max(m.from_t0_max_pct)
            lines.append(
                f"{name:10}{mx}{rms}{m.max_roll_deg:7.1f}°{m.max_pitch_deg:7.1f}°{ratio_s:>7}"
                f"{t0:7.2f} %{max(m.est_max_pct):7.2f} %"
            )
        bounds = " / ".join(_fmt_pct(b) for b in c.thesis_error_pct)
        tilt = _fmt_pct(c.thesis_max_tilt_deg)
        lines.append(f"{'thesis':10}max error x / y / z {bounds} %, max tilt {tilt}°")
    ideal = [r.columns["ideal"] for r in results if "ideal" in r.columns]
    if ideal:
        ok = all(m.meets_target for m in ideal)
        lines += [
            "",
            f"target (ideal): every axis <= {TARGET_PCT:g} %, tilt <= {TILT_LIMIT_DEG:g}°: "
            + ("met" if ok else "NOT met"),
        ]
    return "\n".join(lines)


def write_plots(
    results: Sequence[CaseResult], out_dir: Path, transient_s: float = TRANSIENT_S
) -> list[Path]:
    """One PNG per case as the thesis's figures: xy, 3-D, per axis, attitude; and the
    tracking error on a log scale (the centimetres the position plots cannot show)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    styles = {
        "ideal": ("tab:blue", "-"),
        "realistic": ("tab:orange", "-"),
        "standing": ("tab:green", "-"),
    }
    paths = []
    for r in results:
        c = r.case
        fig = plt.figure(figsize=(15, 12), constrained_layout=True)
        gs = fig.add_gridspec(4, 3)
        ax_xy = fig.add_subplot(gs[0:2, 0])
        ax_3d = fig.add_subplot(gs[0:2, 1], projection="3d")
        ax_axes = [fig.add_subplot(gs[i, 2]) for i in range(3)]
        ax_att = fig.add_subplot(gs[2, 0:2])
        ax_err = fig.add_subplot(gs[3, 0:3])
        # the reference of the longest flight (with its run-up, if any)
        any_f = min(r.flights.values(), key=lambda f: float(f.t_s[0]))
        ref = any_f.ref_m
        t_ref = any_f.t_s
        ax_xy.plot(ref[:, 1], ref[:, 0], "k--", lw=1.2, label="reference")
        ax_3d.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", lw=1.0, label="reference")
        for i in range(3):
            ax_axes[i].plot(t_ref, ref[:, i], "k--", lw=1.2, label="reference")
        for col, f in r.flights.items():
            color, ls = styles.get(col, ("tab:red", "-"))
            ax_xy.plot(f.truth_m[:, 1], f.truth_m[:, 0], color=color, ls=ls, lw=1.0, label=col)
            ax_3d.plot(f.truth_m[:, 0], f.truth_m[:, 1], f.truth_m[:, 2], color=color, lw=0.8)
            for i in range(3):
                ax_axes[i].plot(f.t_s, f.truth_m[:, i], color=color, lw=1.0, label=col)
            for j, (angle, lss) in enumerate(
                zip(("roll", "pitch", "yaw"), ("-", "--", ":"), strict=True)
            ):
                ax_att.plot(
                    f.t_s, np.degrees(f.att_rad[:, j]), color=color, ls=lss, lw=1.0,
                    label=f"{angle} ({col})",
                )  # fmt: skip
            e = f.truth_m - f.ref_m
            floor = 1e-4  # 0.1 mm: the log axis' bottom
            ax_err.semilogy(
                f.t_s, np.maximum(np.hypot(e[:, 0], e[:, 1]), floor), color=color, lw=1.0,
                label=f"horizontal ({col})",
            )  # fmt: skip
            ax_err.semilogy(
                f.t_s, np.maximum(np.abs(e[:, 2]), floor), color=color, lw=0.8, ls="--",
                label=f"vertical ({col})",
            )  # fmt: skip
        ax_xy.set_xlabel("y (east) [m]")
        ax_xy.set_ylabel("x (north) [m]")
        ax_xy.set_title("trajectory in the xy plane")
        ax_xy.set_aspect("equal", adjustable="datalim")
        ax_xy.grid(True, alpha=0.3)
        ax_xy.legend(loc="best", fontsize=8)
        ax_3d.set_xlabel("x (north) [m]")
        ax_3d.set_ylabel("y (east) [m]")
        ax_3d.set_zlabel("z (down) [m]")
        ax_3d.set_title("3-D trajectory")
        for i, name in enumerate(AXES):
            a = ax_axes[i]
            a.set_ylabel(f"{name} [m]")
            a.grid(True, alpha=0.3)
            a.axvline(transient_s, color="grey", lw=0.8, ls=":")
            if t_ref[0] < 0.0:
                a.axvline(0.0, color="grey", lw=0.8, ls="-.")
        ax_axes[0].set_title(
            "per axis (NED); -. t = 0, : end of the transient",
            fontsize=9,
        )
        ax_axes[0].legend(loc="best", fontsize=8)
        ax_axes[2].set_xlabel("t [s]")
        ax_att.set_xlabel("t [s]")
        ax_att.set_ylabel("angle [deg]")
        ax_att.set_title("roll, pitch, yaw")
        ax_att.grid(True, alpha=0.3)
        ax_att.legend(loc="upper right", fontsize=7, ncol=2)
        amp = min(c.amplitude_m[:2])
        ax_err.axhline(0.01 * amp, color="k", lw=0.8, ls=":", label=f"1 % of {amp:g} m")
        ax_err.axvline(transient_s, color="grey", lw=0.8, ls=":")
        ax_err.set_ylim(1e-4, 30.0)  # the decade above 1 m keeps the legend off the data
        ax_err.set_xlabel("t [s]")
        ax_err.set_ylabel("|truth - reference| [m]")
        ax_err.set_title("tracking error (log scale)")
        ax_err.grid(True, which="both", alpha=0.3)
        ax_err.legend(loc="upper right", fontsize=7, ncol=4)
        summary = ", ".join(f"{col}: max {m.max_error_pct:.2f} %" for col, m in r.columns.items())
        fig.suptitle(f"Case {c.case_id} ({c.title}): {c.formula}  —  {summary}", fontsize=11)
        path = out_dir / f"thesis_{c.case_id.replace('.', '_')}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths


# ---------------------------------------------------------------------------------- CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cases", default="", help="comma-separated case ids (default: all)")
    parser.add_argument(
        "--columns",
        default=",".join(COLUMN_NAMES),
        help="comma-separated columns: ideal (truth, noiseless sensors), realistic (EKF, GNSS),"
        " standing (ideal without the run-up)",
    )
    parser.add_argument("--json", action="store_true", help="print the table as JSON")
    parser.add_argument("--out", type=Path, default=None, help="write one PNG per case here")
    parser.add_argument(
        "--duration-s", type=float, default=THESIS_DURATION_S, help="trajectory length [s]"
    )
    parser.add_argument(
        "--transient-s", type=float, default=TRANSIENT_S, help="start of the scored window [s]"
    )
    parser.add_argument("--seed", type=int, default=0, help="run seed")
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="fly with this parameter value (repeatable; e.g. MPC_ACC_HOR_MAX=15)",
    )
    parser.add_argument(
        "--run-up-s",
        type=float,
        default=RUN_UP_S,
        help="run-up from rest before the reference's t = 0 (0: start from rest at t = 0)",
    )
    parser.add_argument(
        "--ff-lead-s",
        type=float,
        default=None,
        help="acceleration feedforward lead (default: derived from the gains; 0: none)",
    )


def _parse_list(text: str, allowed: Sequence[str], flag: str) -> list[str]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    for s in items:
        if s not in allowed:
            raise ConfigError(f"{flag}: unknown {s!r} (choose from {', '.join(allowed)})")
    return items


def _parse_params(items: Sequence[str]) -> list[tuple[str, float]]:
    probe = default_store()
    out = []
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip().upper()
        try:
            v = float(value)
        except ValueError:
            v = _NAN
        if not sep or not math.isfinite(v):
            raise ConfigError(f"--param: expected NAME=VALUE with a number, got {item!r}")
        try:
            probe.set(name, v)
        except (KeyError, ParamError) as e:
            raise ConfigError(f"--param: {e}") from None
        out.append((name, v))
    return out


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.duration_s) and args.duration_s > 0.0):
        raise ConfigError("--duration-s: must be > 0")
    if not (math.isfinite(args.transient_s) and 0.0 <= args.transient_s < args.duration_s):
        raise ConfigError("--transient-s: must be >= 0 and shorter than --duration-s")
    if not (math.isfinite(args.run_up_s) and 0.0 <= args.run_up_s <= 60.0):
        raise ConfigError("--run-up-s: must be within [0, 60] s")
    lead = args.ff_lead_s
    if lead is not None and not (math.isfinite(lead) and 0.0 <= lead <= 1.0):
        raise ConfigError("--ff-lead-s: must be within [0, 1] s")
    all_cases = thesis_cases(args.duration_s)
    ids = [c.case_id for c in all_cases]
    wanted = _parse_list(args.cases, ids, "--cases") or ids
    columns = _parse_list(args.columns, COLUMN_NAMES, "--columns")
    if not columns:
        raise ConfigError("--columns: name at least one column")
    overrides = _parse_params(args.param)
    cases = [c for c in all_cases if c.case_id in wanted]
    results = run_cases(cases, columns, overrides, args.transient_s, args.seed, args.run_up_s, lead)
    if args.json:
        doc = results_json(results, args.transient_s, overrides, args.run_up_s)
        doc["ff_lead_s"] = lead
        print(json.dumps(doc, indent=1))
    else:
        print(format_table(results, args.transient_s, args.run_up_s))
    if args.out is not None:
        for path in write_plots(results, args.out, args.transient_s):
            if not args.json:
                print(f"wrote {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hexsitl bench thesis", description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
