"""``hexsitl tune``: propose rate and attitude gains for a target loop bandwidth from the
hover linear model, and check the proposal in simulation.

Loop shaping on the sampled model of autopilot.tools.loop_analysis (what the thesis did for its
inner PIDs, chapter 3). The target is the open-loop crossover frequency ω_c (the
loop-shaping meaning of "bandwidth"; the closed-loop -3 dB bandwidth is printed beside it):

* rate loop, per axis: the integrator zero sits at a fixed fraction of the crossover
  (Ki = Kp ω_c × I_FRACTION); for each derivative time Td = Kd/Kp on a grid, Kp is the
  gain that puts |L(jω_c)| = 1, and the smallest Td giving PM ≥ PM_GOAL_DEG (and GM ≥
  GM_MIN_DB) wins: as much D as the phase needs, no more (D amplifies gyro noise).
  Without such a Td the one with the best phase margin is taken and flagged if < 45°.
* attitude loop: MC_*_P puts the crossover of K_att C_e P_θ / (1 + L_rate) at its target
  (by default 1/ATT_SEPARATION of the rate crossover, about the default loops' ratio).

Proposals are clamped to the parameters' ranges (then the achieved crossover is reported).
``--verify`` flies a headless Vehicle (truth estimate) in offboard: a roll-rate step and a
roll-angle step with the current and with the proposed gains, and prints the measured rise
time and overshoot beside the linear model's prediction of the same step.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mav

from autopilot.control.cascade import ControlCascade
from autopilot.lib.config_error import ConfigError
from autopilot.lib.rotation import euler_from_quat, quat_from_euler
from autopilot.msg.setpoint import ControlMode
from autopilot.params.registry import ParamError, ParamStore, default_store
from autopilot.sitl.airframe import configure_airframe
from autopilot.tools.linear_model import AXES, LOOP_DT_S, AxisPlant, axis_plants
from autopilot.tools.loop_analysis import (
    AxisGains,
    AxisLoop,
    LoopReport,
    analyse_axis,
    format_reports,
    gains_from_store,
    margins,
)
from sim.vehicle_params import (
    DEFAULT_VEHICLE,
    VehicleParams,
    VehicleParamsError,
    load_vehicle_params,
)

I_FRACTION = 0.1
"""Integrator zero Ki/Kp as a fraction of the crossover (a decade below: ~6° of phase)."""
PM_GOAL_DEG = 60.0
PM_MIN_DEG = 45.0
GM_MIN_DB = 6.0
ATT_SEPARATION = 5.0
"""Rate crossover / attitude crossover when only one is given (the defaults: 7.7 / 1.5)."""
TD_GRID_S = np.concatenate(([0.0], np.geomspace(1e-4, 0.05, 60)))

RATE_NAMES = {
    "roll": ("MC_ROLLRATE_P", "MC_ROLLRATE_I", "MC_ROLLRATE_D", "MC_ROLL_P"),
    "pitch": ("MC_PITCHRATE_P", "MC_PITCHRATE_I", "MC_PITCHRATE_D", "MC_PITCH_P"),
    "yaw": ("MC_YAWRATE_P", "MC_YAWRATE_I", "MC_YAWRATE_D", "MC_YAW_P"),
}


@dataclass(frozen=True, slots=True)
class Proposal:
    """One axis's proposed gains and what the model says about them."""

    axis: str
    gains: AxisGains
    report: LoopReport
    notes: tuple[str, ...] = ()


def _bounds(ps: ParamStore, name: str) -> tuple[float, float]:
    d = ps.definition(name)
    return d.min, d.max


def _clamp(ps: ParamStore, name: str, v: float, notes: list[str]) -> float:
    lo, hi = _bounds(ps, name)
    if v < lo or v > hi:
        c = min(hi, max(lo, v))
        notes.append(f"{name} {v:.4g} clamped to its range [{lo:g}, {hi:g}] -> {c:.4g}")
        return c
    return v


def design_rate(
    plant: AxisPlant,
    target_rad_s: float,
    base: AxisGains,
    dt_s: float = LOOP_DT_S,
    i_fraction: float = I_FRACTION,
    max_p: float = math.inf,
    max_d: float = math.inf,
) -> tuple[AxisGains, list[str]]:
    """Rate P/I/D for a crossover at ``target_rad_s`` (module doc). Candidates whose Kp or
    Kd exceed ``max_p``/``max_d`` (the parameter ranges) are skipped, so the crossover stays
    on target whenever the range allows it; Ki is left unclamped (the caller clamps it)."""
    best: tuple[float, AxisGains] | None = None
    w = np.array([target_rad_s])
    wmax = math.pi / dt_s
    for td in TD_GRID_S:
        unit = replace(base, rate_p=1.0, rate_i=i_fraction * target_rad_s, rate_d=float(td))
        kp = 1.0 / float(abs(AxisLoop(plant, unit, dt_s).rate_open(w)[0]))
        if kp > max_p or kp * td > max_d:
            continue
        g = replace(unit, rate_p=kp, rate_i=kp * unit.rate_i, rate_d=kp * unit.rate_d)
        m = margins(AxisLoop(plant, g, dt_s).rate_open, w_max=wmax, n=1500)
        if not abs(m.crossover_rad_s - target_rad_s) < 0.02 * target_rad_s:
            continue  # another crossover below the target: not the loop asked for
        if m.gain_margin_db >= GM_MIN_DB and m.phase_margin_deg >= PM_GOAL_DEG:
            return g, []
        score = min(m.phase_margin_deg, PM_GOAL_DEG) + min(m.gain_margin_db - GM_MIN_DB, 0.0)
        if best is None or score > best[0]:
            best = (score, g)
    if best is None:
        if math.isfinite(max_p) or math.isfinite(max_d):  # out of range: best unconstrained
            g, notes = design_rate(plant, target_rad_s, base, dt_s, i_fraction)
            return g, [*notes, f"{plant.axis}: the target needs gains outside their ranges"]
        raise ConfigError(f"--rate-bw-hz: no P/I/D gives a {plant.axis} crossover there")
    return best[1], [f"{plant.axis}: PM {PM_GOAL_DEG:g} deg not reached at this bandwidth"]


def design_att(
    plant: AxisPlant, gains: AxisGains, target_rad_s: float, dt_s: float = LOOP_DT_S
) -> AxisGains:
    """MC_*_P putting the attitude crossover at ``target_rad_s`` around the closed rate loop."""
    unit = replace(gains, att_p=1.0)
    mag = float(abs(AxisLoop(plant, unit, dt_s).att_open(np.array([target_rad_s]))[0]))
    return replace(gains, att_p=1.0 / mag)


def propose(
    plants: dict[str, AxisPlant],
    current: dict[str, AxisGains],
    ps: ParamStore,
    rate_hz: float | None,
    att_hz: float | None,
    yaw_rate_hz: float | None = None,
    dt_s: float = LOOP_DT_S,
) -> dict[str, Proposal]:
    """Proposed gains per axis (roll and pitch from ``rate_hz``/``att_hz``, yaw from
    ``yaw_rate_hz``; an axis or loop without a target keeps its current gains)."""
    out: dict[str, Proposal] = {}
    for ax in AXES:
        g = current[ax]
        notes: list[str] = []
        r_hz = yaw_rate_hz if ax == "yaw" else rate_hz
        a_hz = att_hz if ax != "yaw" else (yaw_rate_hz / ATT_SEPARATION if yaw_rate_hz else None)
        names = RATE_NAMES[ax]
        if r_hz is not None:
            g, n = design_rate(
                plants[ax],
                2.0 * math.pi * r_hz,
                g,
                dt_s,
                max_p=_bounds(ps, names[0])[1],
                max_d=_bounds(ps, names[2])[1],
            )
            notes += n
            g = replace(
                g,
                rate_p=_clamp(ps, names[0], g.rate_p, notes),
                rate_i=_clamp(ps, names[1], g.rate_i, notes),
                rate_d=_clamp(ps, names[2], g.rate_d, notes),
            )
            if a_hz is None:
                a_hz = r_hz / ATT_SEPARATION
        if a_hz is not None:
            g = design_att(plants[ax], g, 2.0 * math.pi * a_hz, dt_s)
            g = replace(g, att_p=_clamp(ps, names[3], g.att_p, notes))
        rep = analyse_axis(plants[ax], g, dt_s)
        for loop, m in (("rate", rep.rate), ("attitude", rep.att)):
            if m.phase_margin_deg < PM_MIN_DEG:
                notes.append(f"{ax} {loop} loop: PM {m.phase_margin_deg:.0f} deg < 45")
        out[ax] = Proposal(ax, g, rep, tuple(notes))
    return out


def gain_params(gains: dict[str, AxisGains]) -> dict[str, float]:
    """The parameter names and values of a gain set (rounded as PX4 shows them)."""
    out: dict[str, float] = {}
    for ax in AXES:
        g = gains[ax]
        p, i, d, a = RATE_NAMES[ax]
        out[p] = round(g.rate_p, 4)
        out[i] = round(g.rate_i, 4)
        out[d] = round(g.rate_d, 5)
        out[a] = round(g.att_p, 3)
    return out


def write_params(path: Path, values: dict[str, float], header: str) -> None:
    """A file ``hexsitl run --params`` loads: TOML ``NAME = value`` for *.toml, else
    MAVProxy ``NAME value`` lines (autopilot.params.registry.ParamStore.load_file)."""
    sep = " = " if path.suffix == ".toml" else " "
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"{k}{sep}{v:g}" for k, v in values.items()]
    path.write_text("\n".join(lines) + "\n")


# ------------------------------------------------------------------ verification


@dataclass(frozen=True, slots=True)
class StepMetrics:
    rise_s: float
    """10 % -> 90 % of the step."""
    overshoot_pct: float
    final: float
    """Mean of the last 10 % of the window, as a fraction of the step."""


def step_metrics(t_s: np.ndarray, y: np.ndarray, step: float) -> StepMetrics:
    """Rise time and overshoot of a response y(t) to a step of size ``step`` at t = 0."""
    yn = np.asarray(y) / step
    i10 = np.argmax(yn >= 0.1) if np.any(yn >= 0.1) else -1
    i90 = np.argmax(yn >= 0.9) if np.any(yn >= 0.9) else -1
    rise = float(t_s[i90] - t_s[i10]) if i10 >= 0 and i90 >= 0 else math.nan
    tail = yn[-max(1, len(yn) // 10) :]
    return StepMetrics(rise, max(0.0, float(yn.max()) - 1.0) * 100.0, float(tail.mean()))


@dataclass(frozen=True, slots=True)
class StepResult:
    label: str
    kind: str
    """"roll rate" or "roll angle"."""
    step: float
    sim: StepMetrics
    model: StepMetrics
    t_s: np.ndarray
    y_sim: np.ndarray
    y_model: np.ndarray


RATE_STEP_RAD_S = 1.0
RATE_WINDOW_S = 0.3
ANGLE_STEP_RAD = math.radians(8.0)
ANGLE_WINDOW_S = 1.2


class _Offboard:
    """Drives a headless Vehicle through MAVLink as a ground station would."""

    def __init__(self, params: ParamStore, vehicle: VehicleParams) -> None:
        from autopilot.sitl.vehicle import Vehicle, VehicleConfig

        self.v = Vehicle(VehicleConfig(vehicle=vehicle, links=1), params)
        self._gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        self._sp: mav.MAVLink_message | None = None

    def send(self, msg: mav.MAVLink_message) -> None:
        v = self.v
        v.receive(0, bytes(msg.pack(self._gcs)), wall_us=v.now_us)
        v.outgoing(0, v.now_us)

    def command(self, cmd: int, *p: float) -> None:
        args = (list(p) + [math.nan] * 7)[:7]
        self.send(mav.MAVLink_command_long_message(1, 1, cmd, 0, *args))

    def attitude(self, roll_rad: float, yaw_rad: float, thrust: float) -> None:
        q = quat_from_euler(roll_rad, 0.0, yaw_rad)
        self._sp = mav.MAVLink_set_attitude_target_message(0, 1, 1, 0b0000_0111, q, 0, 0, 0, thrust)
        self.send(self._sp)

    def rates(self, p_rad_s: float, thrust: float) -> None:
        q = (1.0, 0.0, 0.0, 0.0)
        self._sp = mav.MAVLink_set_attitude_target_message(
            0, 1, 1, 0b1000_0000, q, p_rad_s, 0.0, 0.0, thrust
        )
        self.send(self._sp)

    def run(self, seconds: float) -> None:
        """Advance, re-sending the current setpoint at 50 Hz (offboard keeps it fresh)."""
        v = self.v
        for k in range(round(seconds / LOOP_DT_S)):
            if self._sp is not None and k % 5 == 0:
                self.send(self._sp)
            v.tick()

    def record_step(
        self, seconds: float, taken: Callable[[ControlCascade], bool]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Tick until the cascade has taken the new setpoint (``taken``: at the next outer
        tick), then record (roll angle, roll rate) for ``seconds`` from that tick on."""
        v = self.v
        for _ in range(20):
            v.tick()
            if taken(v.cascade):
                break
        n = round(seconds / LOOP_DT_S)
        rows = np.zeros((n + 1, 3))
        for k in range(n + 1):
            if k:
                if self._sp is not None and k % 5 == 0:
                    self.send(self._sp)
                v.tick()
            s = v.plant
            rows[k] = (k * LOOP_DT_S, euler_from_quat(s.quat_wxyz)[0], s.rates_body_rad_s[0])
        return rows[:, 0], rows[:, 1:]


def _attitude_target_is(q: tuple[float, ...]) -> Callable[[ControlCascade], bool]:
    return lambda c: max(abs(a - b) for a, b in zip(c.attitude_target_quat, q, strict=True)) < 1e-6


def verify(
    vehicle: VehicleParams,
    base: ParamStore,
    gain_sets: dict[str, dict[str, AxisGains]],
) -> list[StepResult]:
    """Fly the roll-rate and roll-angle steps with each gain set (module doc)."""
    ps = default_store()
    for name in base.names():
        if name in ps:
            ps.set(name, base.get(name))
    ps.set("SYS_EST_TRUTH", 1)
    configure_airframe(ps, vehicle)  # the stack configured for the plant being tuned
    ob = _Offboard(ps, vehicle)
    v = ob.v
    v.run_for(0.5)
    ob.command(400, 1.0)  # arm
    ob.command(22, *([math.nan] * 6), v.config.home.alt_m + 10.0)  # takeoff to 10 m
    for _ in range(80):
        v.run_for(0.25)
        if v.commander.mode.name == "LOITER" and abs(v.plant.vel_ned_m_s[2]) < 0.05:
            break
    plants = axis_plants(vehicle)
    results: list[StepResult] = []
    for label, gains in gain_sets.items():
        for name, value in gain_params(gains).items():
            ps.set(name, value)
        ob.command(176, 1.0, 4.0, 3.0)  # back to LOITER between sets
        ob._sp = None
        v.run_for(1.5)
        thrust = v.cascade.thrust_target
        yaw = euler_from_quat(v.plant.quat_wxyz)[2]
        ob.attitude(0.0, yaw, thrust)
        ob.command(176, 1.0, 6.0)  # OFFBOARD
        ob.run(0.6)
        loop = AxisLoop(plants["roll"], gains["roll"])
        # roll-rate step
        p0 = v.plant.rates_body_rad_s[0]
        ob.rates(RATE_STEP_RAD_S, thrust)
        t, y = ob.record_step(RATE_WINDOW_S, lambda c: c.mode is ControlMode.RATES)
        model = loop.simulate(len(t) - 1, rate_sp=RATE_STEP_RAD_S)
        ysim = y[:, 1] - p0
        results.append(
            StepResult(
                label, "roll rate", RATE_STEP_RAD_S,
                step_metrics(t, ysim, RATE_STEP_RAD_S),
                step_metrics(t, model[:, 2], RATE_STEP_RAD_S),
                t, ysim, model[:, 2],
            )
        )  # fmt: skip
        ob.attitude(0.0, yaw, thrust)
        ob.run(1.5)
        # roll-angle step
        r0 = euler_from_quat(v.plant.quat_wxyz)[0]
        ob.attitude(ANGLE_STEP_RAD, yaw, thrust)
        q_step = quat_from_euler(ANGLE_STEP_RAD, 0.0, yaw)
        t, y = ob.record_step(ANGLE_WINDOW_S, _attitude_target_is(q_step))
        model = loop.simulate(len(t) - 1, angle_sp=ANGLE_STEP_RAD)
        ysim = y[:, 0] - r0
        results.append(
            StepResult(
                label, "roll angle", ANGLE_STEP_RAD,
                step_metrics(t, ysim, ANGLE_STEP_RAD),
                step_metrics(t, model[:, 1], ANGLE_STEP_RAD),
                t, ysim, model[:, 1],
            )
        )  # fmt: skip
        ob.attitude(0.0, yaw, thrust)
        ob.run(1.0)
    return results


def format_steps(results: list[StepResult]) -> str:
    lines = [
        f"{'gains':<10}{'step':<12}{'rise ms sim':>12}{'model':>8}"
        f"{'overshoot % sim':>17}{'model':>8}{'final sim':>11}"
    ]
    for r in results:
        lines.append(
            f"{r.label:<10}{r.kind:<12}{r.sim.rise_s * 1e3:>12.0f}{r.model.rise_s * 1e3:>8.0f}"
            f"{r.sim.overshoot_pct:>17.1f}{r.model.overshoot_pct:>8.1f}{r.sim.final:>11.3f}"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------ plots


def plot_bode(
    path: Path,
    plants: dict[str, AxisPlant],
    current: dict[str, AxisGains],
    proposed: dict[str, AxisGains],
    axes: tuple[str, ...] = ("roll", "pitch"),
) -> None:
    """Open-loop Bode diagrams (rate and attitude loops), current dashed, proposed solid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.logspace(-1, math.log10(math.pi / LOOP_DT_S), 800)
    f_hz = w / (2.0 * math.pi)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    colours = {"roll": "tab:blue", "pitch": "tab:orange", "yaw": "tab:green"}
    for col, loop_name in enumerate(("rate", "attitude")):
        for a in axes:
            for label, gs, style in (("current", current, "--"), ("proposed", proposed, "-")):
                lp = AxisLoop(plants[a], gs[a])
                resp = lp.rate_open(w) if loop_name == "rate" else lp.att_open(w)
                m = margins(lp.rate_open if loop_name == "rate" else lp.att_open, w_max=w[-1])
                txt = f"{a} {label}: fc {m.crossover_hz:.1f} Hz, PM {m.phase_margin_deg:.0f}°"
                ax[0, col].semilogx(f_hz, 20 * np.log10(np.abs(resp)), style, c=colours[a],
                                    label=txt)  # fmt: skip
                ph = np.degrees(np.unwrap(np.angle(resp)))
                ax[1, col].semilogx(f_hz, ph, style, c=colours[a])
        ax[0, col].axhline(0.0, c="k", lw=0.6)
        ax[1, col].axhline(-180.0, c="k", lw=0.6)
        ax[0, col].set_title(f"{loop_name} loop, open loop L(jω) (250 Hz sampled model)")
        ax[0, col].set_ylabel("magnitude (dB)")
        ax[1, col].set_ylabel("phase (deg)")
        ax[1, col].set_xlabel("frequency (Hz)")
        ax[0, col].set_ylim(-60, 60)
        ax[1, col].set_ylim(-360, 0)
        ax[0, col].legend(fontsize=8, loc="lower left")
        for r in (0, 1):
            ax[r, col].grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_steps(path: Path, results: list[StepResult]) -> None:
    """Simulated vs linear-model step responses (rate and angle), per gain set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    colours = {"current": "tab:gray", "proposed": "tab:blue"}
    for r in results:
        i = 0 if r.kind == "roll rate" else 1
        c = colours.get(r.label, "tab:red")
        scale = 1.0 if i == 0 else math.degrees(1.0)
        ax[i].plot(r.t_s * 1e3, r.y_sim * scale, c=c, label=f"{r.label}: simulation")
        ax[i].plot(r.t_s * 1e3, r.y_model * scale, "--", c=c, label=f"{r.label}: linear model")
    ax[0].set_title(f"roll-rate step {RATE_STEP_RAD_S:g} rad/s (offboard RATES)")
    ax[0].set_ylabel("roll rate (rad/s)")
    ax[1].set_title(f"roll-angle step {math.degrees(ANGLE_STEP_RAD):g}° (offboard ATTITUDE)")
    ax[1].set_ylabel("roll (deg)")
    for a in ax:
        a.set_xlabel("time since step (ms)")
        a.grid(True, lw=0.3)
        a.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add = parser.add_argument
    add(
        "--rate-bw-hz",
        type=float,
        default=None,
        metavar="F",
        help="target roll/pitch rate-loop crossover (Hz)",
    )
    add(
        "--att-bw-hz",
        type=float,
        default=None,
        metavar="F",
        help=f"target roll/pitch attitude-loop crossover (Hz; default rate / {ATT_SEPARATION:g})",
    )
    add(
        "--yaw-rate-bw-hz",
        type=float,
        default=None,
        metavar="F",
        help="target yaw rate-loop crossover (Hz; yaw unchanged if not given)",
    )
    add(
        "--params",
        type=Path,
        default=None,
        help="parameter file with the current gains (default: built-in)",
    )
    add("--vehicle", type=Path, default=None, help="vehicle parameter TOML")
    add(
        "--write-params",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the proposed gains (loadable by hexsitl run --params)",
    )
    add(
        "--plot",
        type=Path,
        default=None,
        metavar="OUT.png",
        help="Bode plot of the open loops, current vs proposed (with --verify also OUT_step.png)",
    )
    add(
        "--verify",
        action="store_true",
        help="fly roll-rate and roll-angle steps in simulation with both gain sets",
    )


def _check_hz(name: str, v: float | None) -> None:
    if v is None:
        return
    if not (math.isfinite(v) and 0.05 <= v <= 40.0):
        raise ConfigError(f"--{name}: {v:g} Hz outside 0.05..40 Hz (the loop runs at 250 Hz)")


def run(args: argparse.Namespace) -> int:
    for name in ("rate_bw_hz", "att_bw_hz", "yaw_rate_bw_hz"):
        _check_hz(name.replace("_", "-"), getattr(args, name))
    vp = DEFAULT_VEHICLE
    if args.vehicle is not None:
        try:
            vp = load_vehicle_params(args.vehicle)
        except VehicleParamsError as exc:
            raise ConfigError(f"--vehicle: {exc}") from None
    ps = default_store()
    if args.params is not None:
        if not args.params.is_file():
            raise ConfigError(f"--params: no such file {args.params}")
        try:
            ps.load_file(args.params)
        except (ParamError, KeyError) as exc:
            raise ConfigError(f"--params: {exc}") from None
    plants = axis_plants(vp)
    current = gains_from_store(ps)
    cur_reports = [analyse_axis(plants[a], current[a]) for a in AXES]
    print("Current gains (hover linear model, 250 Hz sampled):")
    print(format_reports(cur_reports))
    if args.rate_bw_hz is None and args.att_bw_hz is None and args.yaw_rate_bw_hz is None:
        print("(no target given: --rate-bw-hz / --att-bw-hz / --yaw-rate-bw-hz to propose)")
        return 0
    props = propose(plants, current, ps, args.rate_bw_hz, args.att_bw_hz, args.yaw_rate_bw_hz)
    proposed = {a: props[a].gains for a in AXES}
    print("\nProposed gains:")
    print(format_reports([props[a].report for a in AXES]))
    for a in AXES:
        for n in props[a].notes:
            print(f"note: {n}")
    values = gain_params(proposed)
    print("\n" + "  ".join(f"{k} {v:g}" for k, v in values.items()))
    if args.write_params is not None:
        targets = [
            f"{flag} {val:g}"
            for flag, val in (
                ("--rate-bw-hz", args.rate_bw_hz),
                ("--att-bw-hz", args.att_bw_hz),
                ("--yaw-rate-bw-hz", args.yaw_rate_bw_hz),
            )
            if val is not None
        ]
        header = "hexsitl tune " + " ".join(targets) + ": proposed inner-loop gains"
        try:
            write_params(args.write_params, values, header)
        except OSError as exc:
            raise ConfigError(f"--write-params: {exc}") from None
        print(f"wrote {args.write_params}")
    if args.plot is not None:
        if not args.plot.parent.is_dir():
            raise ConfigError(f"--plot: no such directory {args.plot.parent}")
        plot_bode(args.plot, plants, current, proposed)
        print(f"wrote {args.plot}")
    if args.verify:
        results = verify(vp, ps, {"current": current, "proposed": proposed})
        print("\nVerification (headless vehicle, truth estimate, offboard steps):")
        print(format_steps(results))
        if args.plot is not None:
            step_path = args.plot.with_name(args.plot.stem + "_step.png")
            plot_steps(step_path, results)
            print(f"wrote {step_path}")
        bad = [r for r in results if not (abs(r.sim.final - 1.0) < 0.2)]
        if bad:
            print("verification FAILED: " + ", ".join(f"{r.label} {r.kind}" for r in bad))
            return 1
    return 0
