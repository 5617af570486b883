"""ESC telemetry: rotor speed in rev/min with noise in eRPM/100 steps, the ESC's input
current from the motor model, 0 rpm for a stopped rotor, nothing drawn by a failed motor,
and the same frames for the same seed."""

from __future__ import annotations

import math
import statistics
from dataclasses import replace

import numpy as np
import pytest

from sim.esc_telemetry import RAD_S_TO_RPM, EscTelemetry, EscTelemetryParams
from sim.plant import PlantState, initial_state
from sim.vehicle_params import DEFAULT_VEHICLE

EP = EscTelemetryParams()
HOVER_RAD_S = 620.0  # ~sqrt(m g / (6 kT)) = sqrt(2.02 x 9.81 / (6 x 8.54858e-6)) = 621.6
DUTY = (0.6,) * 6
QUIET = replace(EP, rpm_noise=0.0, current_noise_a=0.0)


def spinning(rotors: tuple[float, ...] = (HOVER_RAD_S,) * 6, volts: float = 15.9) -> PlantState:
    return replace(initial_state(DEFAULT_VEHICLE), rotor_rad_s=rotors, battery_voltage_v=volts)


def esc(seed: int = 1, params: EscTelemetryParams = EP) -> EscTelemetry:
    return EscTelemetry(params, DEFAULT_VEHICLE, np.random.default_rng(seed))


def test_speed_noise_is_unbiased_with_the_configured_sigma() -> None:
    e = esc()
    s = spinning()
    frames = [e.sample(s, DUTY, 0, 20_000 * k) for k in range(2000)]
    rpm = [f.rpm[k] for f in frames for k in range(6)]
    # 620 rad/s x 60 / (2 pi) = 5920.6 rev/min; 12000 samples: mean sigma 20 / 110 = 0.18
    # rev/min; rounding to 14.29 rev/min adds 14.29^2 / 12 = 17 to the variance 400
    true_rpm = HOVER_RAD_S * RAD_S_TO_RPM
    assert true_rpm == pytest.approx(5920.6, abs=0.1)
    assert statistics.fmean(rpm) == pytest.approx(true_rpm, abs=1.0)
    assert statistics.stdev(rpm) == pytest.approx(math.sqrt(400.0 + 14.29**2 / 12), rel=0.05)


def test_speed_is_reported_in_erpm_over_100_steps() -> None:
    # 100 eRPM / 7 pole pairs = 14.2857 rev/min per step
    e = esc()
    f = e.sample(spinning(), DUTY, 0, 0)
    assert EP.rpm_lsb == pytest.approx(14.2857, abs=1e-4)
    for r in f.rpm:
        assert r / EP.rpm_lsb == pytest.approx(round(r / EP.rpm_lsb), abs=1e-9)


def test_current_is_the_escs_input_current_from_the_motor_model() -> None:
    # I = d (d V - Kv w) / R_m = 0.6 x (0.6 x 15.9 - 0.0086 x 620) / 0.6 = 9.54 - 5.332
    # = 4.208 A (10 mA steps: 4.21); the speed 5920.6 rpm -> step 414 x 14.2857 = 5914.3
    f = esc(params=QUIET).sample(spinning(), DUTY, 0, 0)
    assert f.current_a == pytest.approx((4.21,) * 6, abs=1e-9)
    assert f.rpm == pytest.approx((414 * 100.0 / 7.0,) * 6, abs=1e-9)


def test_a_stopped_rotor_reads_exactly_0_rpm_and_a_failed_motor_draws_nothing() -> None:
    rotors = (HOVER_RAD_S, HOVER_RAD_S, 0.0, HOVER_RAD_S, 15.0, HOVER_RAD_S)
    e = esc()
    for k in range(200):
        f = e.sample(spinning(rotors), DUTY, 0b000100, 20_000 * k)  # motor 3 failed
        assert f.rpm[2] == 0.0  # stopped
        assert f.rpm[4] == 0.0  # 15 rad/s = 143 rev/min, below min_rpm: no commutation seen
        assert f.current_a[2] == 0.0  # no power
        assert f.current_a[4] > 0.0  # powered and stalled: it draws d^2 V / R_m
        assert min(f.rpm[k] for k in (0, 1, 3, 5)) > 5000.0


def test_a_failed_motor_spinning_down_reports_its_falling_speed() -> None:
    f = esc(params=QUIET).sample(spinning((300.0,) * 6), DUTY, 0b111111, 0)
    # 300 rad/s = 2864.8 rev/min -> 200.5 steps -> 200 x 14.2857 = 2857.1 (or 201: 2871.4)
    assert all(2850.0 < r < 2875.0 for r in f.rpm)
    assert f.current_a == (0.0,) * 6


def test_an_idle_esc_reports_no_current() -> None:
    f = esc().sample(spinning((0.0,) * 6, 16.8), (0.0,) * 6, 0, 0)
    assert f.current_a == (0.0,) * 6 and f.rpm == (0.0,) * 6


def test_same_seed_same_frames() -> None:
    def run(seed: int) -> list[tuple[float, ...]]:
        e = esc(seed)
        return [e.sample(spinning(), DUTY, 0, 20_000 * k).rpm for k in range(20)]

    assert run(4) == run(4)
    assert run(4) != run(5)


def test_the_failure_detector_names_a_failed_motor_from_esc_frames() -> None:
    # the flight stack's detector on the simulator's ESC frames at 50 Hz: motor 5 stopped,
    # the others at the speed their duty gives; FD_ACT_MOT_TOUT 80 ms -> declared on the
    # frame at 80 ms after the first lagging one (frames 0, 20, ..., 80 ms)
    from autopilot.commander.motor_failure_detector import MotorFailureDetector
    from autopilot.control.cascade import ControlCascade
    from autopilot.params.registry import default_store

    fd = MotorFailureDetector(ControlCascade(default_store()).geometry)
    w = fd.expected_speed_rad_s(0.6, 15.9)
    assert 500.0 < w < 800.0
    e = esc()
    healthy = spinning((w,) * 6)
    failed = spinning((w, w, w, w, 0.0, w))
    for k in range(50):  # a second of healthy frames: nothing
        assert fd.on_esc_status(e.sample(healthy, DUTY, 0, 20_000 * k), DUTY, 15.9, True) == 0
    t0 = 1_000_000
    masks = [
        fd.on_esc_status(e.sample(failed, DUTY, 0b010000, t0 + 20_000 * k), DUTY, 15.9, True)
        for k in range(6)
    ]
    assert masks == [0, 0, 0, 0, 0b010000, 0b010000]
    assert fd.detected_at_us == t0 + 80_000 and fd.land_requested


def test_the_frame_check_in_rpm_agrees_with_the_speed_check_in_rad_s() -> None:
    # on_esc_status is update() inlined in rev/min: same frames, same decisions
    from autopilot.commander.motor_failure_detector import MotorFailureDetector
    from autopilot.control.cascade import ControlCascade
    from autopilot.msg.power import EscStatus
    from autopilot.params.registry import default_store

    geom = ControlCascade(default_store()).geometry
    a, b = MotorFailureDetector(geom), MotorFailureDetector(geom)
    rng = np.random.default_rng(8)
    declared = 0
    for k in range(400):
        duty = tuple(rng.uniform(0.0, 0.8, 6).tolist())
        w = [a.expected_speed_rad_s(d, 15.5) * rng.uniform(0.25, 0.45) for d in duty]
        rpm = tuple(x * RAD_S_TO_RPM for x in w)
        t = 20_000 * k
        if k % 7 == 3:  # now and then every motor healthy: the frame check's short cut
            rpm = tuple(a.expected_speed_rad_s(d, 15.5) * RAD_S_TO_RPM for d in duty)
        m1 = a.on_esc_status(EscStatus(t, rpm, (0.0,) * 6), duty, 15.5, True)  # type: ignore[arg-type]
        m2 = b.update(t, [r / RAD_S_TO_RPM for r in rpm], duty, 15.5, True)
        assert m1 == m2 and a.detected_at_us == b.detected_at_us, k
        declared |= m1
        if k % 100 == 99:  # disarm: both forget
            assert a.on_esc_status(EscStatus(t, rpm, (0.0,) * 6), duty, 15.5, False) == 0  # type: ignore[arg-type]
            assert b.update(t, rpm, duty, 15.5, False) == 0
    assert declared != 0  # speeds of 25-45 % of the expected (35 %): some were declared
