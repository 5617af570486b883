"""Loop analysis and ``hexsitl tune``: margins on textbook loops, the modelled controller
against the real one, proposals on target, and a proposal flown in simulation."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.rate_control import RateController
from autopilot.lib.config_error import ConfigError
from autopilot.params.registry import default_store
from autopilot.tools.linear_model import AXES, LOOP_DT_S, axis_plants
from autopilot.tools.loop_analysis import (
    AxisGains,
    AxisLoop,
    analyse,
    bandwidth_rad_s,
    gains_from_store,
    margins,
)
from autopilot.tools.tune import (
    add_arguments,
    gain_params,
    propose,
    run,
    step_metrics,
    verify,
    write_params,
)
from sim.vehicle_params import DEFAULT_VEHICLE as P

PLANTS = axis_plants(P)
DEFAULTS = gains_from_store(default_store())


def _s(w: np.ndarray) -> np.ndarray:
    return 1j * np.asarray(w)


def test_margins_of_k_over_s_s_plus_1() -> None:
    # L = 1/(s(s+1)): |L| = 1 at ω²(1 + ω²) = 1 -> ω² = (√5 - 1)/2 = 0.6180, ω = 0.78615;
    # PM = 180 - 90 - atan(0.78615) = 90 - 38.17 = 51.83°; the phase never reaches -180°
    m = margins(lambda w: 1.0 / (_s(w) * (_s(w) + 1.0)))
    assert m.crossover_rad_s == pytest.approx(0.78615, rel=1e-4)
    assert m.phase_margin_deg == pytest.approx(51.83, abs=0.01)
    assert math.isinf(m.gain_margin_db)


def test_gain_margin_of_a_third_order_loop() -> None:
    # L = 2/(s(s+1)(s+2)): -180° where atan ω + atan(ω/2) = 90°, i.e. ω² = 2, ω = 1.4142;
    # there |L| = 2/(√2 √3 √6) = 2/6 = 1/3, so GM = 20 log10 3 = 9.542 dB
    m = margins(lambda w: 2.0 / (_s(w) * (_s(w) + 1.0) * (_s(w) + 2.0)))
    assert m.phase_crossover_rad_s == pytest.approx(math.sqrt(2.0), rel=1e-6)
    assert m.gain_margin_db == pytest.approx(9.542, abs=0.001)


def test_bandwidth_of_a_first_order_lag() -> None:
    # T = 1/(s/5 + 1) is 3 dB down at ω = 5 rad/s
    assert bandwidth_rad_s(lambda w: 1.0 / (_s(w) / 5.0 + 1.0)) == pytest.approx(5.0, rel=1e-6)


def test_linear_simulation_is_the_real_rate_controller() -> None:
    g = DEFAULTS["roll"]
    loop = AxisLoop(PLANTS["roll"], g)
    model = loop.simulate(200, rate_sp=0.5)
    rc = RateController((g.rate_p,) * 3, (g.rate_i,) * 3, (g.rate_d,) * 3, (1.0,) * 3,
                        g.d_cutoff_hz)  # fmt: skip
    phi, gam = PLANTS["roll"].discrete()
    x = np.zeros(3)
    rc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), LOOP_DT_S)  # derivative history at rest
    real = []
    for _ in range(201):
        real.append(x[1])
        u = rc.update((float(x[1]), 0.0, 0.0), (0.5, 0.0, 0.0), LOOP_DT_S)[0]
        x = phi @ x + gam * u
    np.testing.assert_allclose(model[:, 2], real, rtol=1e-9, atol=1e-12)


def test_frequency_response_is_the_transform_of_the_simulated_step() -> None:
    # the impulse response h_k = s_k - s_{k-1} of the time-domain loop, summed as
    # Σ h_k z^-k on the unit circle, must be the closed-loop T(z) the margins use
    loop = AxisLoop(PLANTS["pitch"], DEFAULTS["pitch"])
    n = 6000  # 24 s: the integrator's slow mode (~1 s) has died out
    st = loop.simulate(n, angle_sp=1.0)[:, 1]
    h = np.diff(np.concatenate(([0.0], st)))
    w = np.array([1.0, 10.0, 60.0])
    k = np.arange(n + 1)
    dft = np.array([np.sum(h * np.exp(-1j * wi * LOOP_DT_S * k)) for wi in w])
    np.testing.assert_allclose(dft, loop.att_closed(w), rtol=1e-6, atol=1e-9)


def test_default_loops_are_stable_with_margins() -> None:
    for r in analyse(PLANTS, DEFAULTS):
        for m in (r.rate, r.att):
            assert m.phase_margin_deg >= 45.0, r
            assert m.gain_margin_db >= 6.0, r
        # the attitude loop is nested well inside the rate loop
        assert r.att.crossover_rad_s < r.rate.crossover_rad_s / 2.5, r
    roll = analyse(PLANTS, DEFAULTS)[0]
    # the roll rate loop (P 0.15, I 0.2, D 0.003): ~7.7 Hz crossover, see docs/tuning.md
    assert roll.rate.crossover_hz == pytest.approx(7.68, abs=0.05)


@pytest.mark.parametrize("rate_hz", [4.0, 10.0])
def test_proposal_crosses_over_on_target_with_margin(rate_hz: float) -> None:
    props = propose(PLANTS, DEFAULTS, default_store(), rate_hz, None, rate_hz / 4.0)
    for ax in AXES:
        target = rate_hz / 4.0 if ax == "yaw" else rate_hz
        rep = props[ax].report
        assert rep.rate.crossover_hz == pytest.approx(target, rel=0.10), rep
        assert rep.rate.phase_margin_deg >= 45.0, rep
        assert rep.att.phase_margin_deg >= 45.0, rep
    # the attitude target defaults to 1/5 of the rate crossover (when MC_*_P allows it)
    assert props["roll"].report.att.crossover_hz == pytest.approx(rate_hz / 5.0, rel=0.10)


def test_params_file_round_trips_through_the_param_store(tmp_path: Path) -> None:
    props = propose(PLANTS, DEFAULTS, default_store(), 8.0, None)
    values = gain_params({a: props[a].gains for a in AXES})
    for name in ("tuned.params", "tuned.toml"):
        path = tmp_path / name
        write_params(path, values, "test\nheader")
        ps = default_store()
        ps.load_file(path)
        for k, v in values.items():
            assert ps.get(k) == pytest.approx(v, rel=1e-9), (name, k)


def test_step_metrics_of_a_first_order_response() -> None:
    # y = 1 - exp(-t/τ): 10 % at τ ln(10/9), 90 % at τ ln 10 -> rise = τ ln 9 = 2.197 τ
    t = np.arange(0.0, 1.0, 1e-4)
    m = step_metrics(t, 2.0 * (1.0 - np.exp(-t / 0.05)), 2.0)
    assert m.rise_s == pytest.approx(0.05 * math.log(9.0), abs=2e-4)
    assert m.overshoot_pct == 0.0
    assert m.final == pytest.approx(1.0, abs=1e-6)


def test_a_proposal_flies_as_the_model_predicts() -> None:
    props = propose(PLANTS, DEFAULTS, default_store(), 9.0, None)
    proposed = {a: props[a].gains for a in AXES}
    results = verify(P, default_store(), {"proposed": proposed})
    assert [r.kind for r in results] == ["roll rate", "roll angle"]
    for r in results:
        assert abs(r.sim.final - 1.0) < 0.06, r.sim  # settled on the setpoint: stable
        assert r.sim.rise_s == pytest.approx(r.model.rise_s, rel=0.15), (r.sim, r.model)
        assert r.sim.overshoot_pct < r.model.overshoot_pct + 5.0, (r.sim, r.model)


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p.parse_args(list(argv))


def test_command_writes_a_loadable_params_file_and_a_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "tuned.params"
    png = tmp_path / "bode.png"
    assert run(_args("--rate-bw-hz", "8", "--write-params", str(out), "--plot", str(png))) == 0
    text = capsys.readouterr().out
    assert "Current gains" in text and "Proposed gains" in text
    ps = default_store()
    ps.load_file(out)
    assert ps.get("MC_ROLLRATE_P") != DEFAULTS["roll"].rate_p
    assert png.stat().st_size > 20_000


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (("--rate-bw-hz", "0"), "--rate-bw-hz"),
        (("--att-bw-hz", "nan"), "--att-bw-hz"),
        (("--rate-bw-hz", "5", "--params", "/nonexistent.params"), "--params"),
    ],
)
def test_bad_input_names_the_flag(argv: tuple[str, ...], flag: str) -> None:
    with pytest.raises(ConfigError, match=flag):
        run(_args(*argv))


def test_gains_of_the_current_store_are_read() -> None:
    ps = default_store()
    ps.set("MC_PITCHRATE_D", 0.004)
    assert gains_from_store(ps)["pitch"] == AxisGains(0.2, 0.2, 0.004, 10.0, 30.0)
