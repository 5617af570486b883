"""The C inner loop (autopilot/control/_fastinner.c) is the Python controllers, bit for bit.

The Python attitude / rate controllers and mixer are the reference; the accelerator is a
line-by-line transcription built with no fused multiply-add that reads and writes the same
controller state. Every check here compares the bits (``float.hex``) of the duties, the
torques, the rate setpoints and the whole controller state after C and after Python ran from
the same state. Skipped where the extension was not built: then Python runs anyway.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import autopilot.control.cascade as cascade_mod
from autopilot.control.cascade import ControlCascade
from autopilot.control.gains import control_store
from autopilot.estimation.estimator import inner_view
from autopilot.lib.rotation import quat_from_euler
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.bench import standard_mission

pytestmark = pytest.mark.skipif(not cascade_mod.ACCELERATED, reason="C accelerator not built")

DT = 0.004
_RATE_SLOTS = ("_ip", "_iq", "_ir", "_dp", "_dq", "_dr", "_pp", "_pq", "_pr", "_have_prev")
_MIXER_SLOTS = ("rp_scale", "yaw_scale", "thrust_shift")
_CASCADE_FIELDS = ("_rates_sp", "_torque", "_duties")


def _snapshot(c: ControlCascade) -> dict[str, Any]:
    snap: dict[str, Any] = {f"r{n}": getattr(c.rate, n) for n in _RATE_SLOTS}
    snap.update({f"m{n}": getattr(c.mixer, n) for n in _MIXER_SLOTS})
    snap.update({n: getattr(c, n) for n in _CASCADE_FIELDS})
    return snap


def _restore(c: ControlCascade, snap: dict[str, Any]) -> None:
    for n in _RATE_SLOTS:
        setattr(c.rate, n, snap[f"r{n}"])
    for n in _MIXER_SLOTS:
        setattr(c.mixer, n, snap[f"m{n}"])
    for n in _CASCADE_FIELDS:
        setattr(c, n, snap[n])


def _bits(snap: dict[str, Any]) -> list[str]:
    out: list[str] = []
    for k in sorted(snap):
        v = snap[k]
        for x in v if isinstance(v, tuple) else (v,):
            out.append(repr(x) if isinstance(x, bool) else float(x).hex())
    return out


def _both(c: ControlCascade, est: Estimate, battery_v: float, dt_s: float) -> tuple[float, ...]:
    """update_inner in C, then in Python from the same state: the same bits, or fail."""
    update = ControlCascade.update_inner
    before = _snapshot(c)
    c.accelerated = True
    d_c = update(c, est, battery_v, dt_s)
    after_c = _snapshot(c)
    _restore(c, before)
    c.accelerated = False
    d_py = update(c, est, battery_v, dt_s)
    after_py = _snapshot(c)
    c.accelerated = True
    assert [x.hex() for x in d_c] == [x.hex() for x in d_py]
    assert _bits(after_c) == _bits(after_py)
    return d_c


def test_the_accelerator_is_the_default_and_can_be_switched_off() -> None:
    assert ControlCascade(control_store()).accelerated
    c = ControlCascade(control_store(), accelerated=False)
    assert not c.accelerated
    c.accelerated = True
    assert c.accelerated


def test_a_whole_flight_with_a_gain_change_and_a_failed_motor_is_the_same(
    tmp_path: Path,
) -> None:
    # the standard bench mission: take-off and climb (saturation at lift-off), 30 s in a
    # roll-rate gain and the rate D cut-off change, at 45 s rotor 3 is declared failed (the
    # five-rotor allocation); every 250 Hz inner step, from the same state, C == Python
    v = Vehicle(VehicleConfig(auto_start=True, links=1))
    v.preload_plan(standard_mission(tmp_path / "m.plan"))
    c = v.cascade
    calls = 0
    saturated = 0

    def checked(est: Estimate, battery_v: float, dt_s: float) -> tuple[float, ...]:
        nonlocal calls, saturated
        calls += 1
        d = _both(c, est, battery_v, dt_s)
        saturated += c.mixer.rp_scale < 1.0 or c.mixer.yaw_scale < 1.0
        return d

    c.update_inner = checked  # type: ignore[method-assign, assignment]
    v.run_for(30.0)
    assert v.ever_airborne
    v.params.set("MC_ROLLRATE_P", 0.25)
    v.params.set("IMU_DGYRO_CUTOFF", 20.0)
    assert c.rate._kp[0] == 0.25  # the Python controller (which C reads) has the new gain
    v.run_for(15.0)
    c.failed_motor_mask = 0b000100
    v.run_for(15.0)
    assert calls == 60 * 250
    assert saturated > 0  # the mixer's saturation branches were exercised too
    assert -v.plant.pos_ned_m[2] > 5.0  # still flying on five rotors


def test_flight_logs_are_identical_with_and_without_the_accelerator(tmp_path: Path) -> None:
    # 20 s closed loop from arming to the first leg: the same log, bit for bit
    plan = standard_mission(tmp_path / "m.plan")
    logs = []
    for accelerated in (True, False):
        v = Vehicle(VehicleConfig(auto_start=True, links=1))
        v.preload_plan(plan)
        v.cascade.accelerated = accelerated
        v.run_for(20.0)
        assert v.ever_airborne
        logs.append(v.log.as_array())
    assert logs[0].shape == logs[1].shape
    assert logs[0].tobytes() == logs[1].tobytes()


_unit = st.floats(-1.0, 1.0)
_rates = st.tuples(*[st.floats(-8.0, 8.0)] * 3)


@settings(max_examples=300, deadline=None)
@given(
    rpy=st.tuples(_unit, _unit, st.floats(-3.2, 3.2)),
    rpy_sp=st.tuples(st.floats(-3.2, 3.2), _unit, st.floats(-3.2, 3.2)),
    rates=_rates,
    rates_sp=_rates | st.just((math.nan, 0.0, 0.0)),
    yaw_rate=st.floats(-3.0, 3.0) | st.just(0.0),
    thrust=st.floats(-0.2, 1.2),
    battery_v=st.floats(0.0, 30.0) | st.just(math.nan),
    mask=st.integers(0, 63),
    mode=st.sampled_from([ControlMode.ATTITUDE, ControlMode.RATES]),
    dt=st.sampled_from([DT, 0.0, 0.02]),
    steps=st.integers(1, 4),
)
def test_random_inputs_agree(
    rpy: tuple[float, float, float],
    rpy_sp: tuple[float, float, float],
    rates: tuple[float, float, float],
    rates_sp: tuple[float, float, float],
    yaw_rate: float,
    thrust: float,
    battery_v: float,
    mask: int,
    mode: ControlMode,
    dt: float,
    steps: int,
) -> None:
    # any attitude error (incl. a flipped thrust axis), rates, thrust beyond [0, 1] (collective
    # shift, roll/pitch scaling, yaw fit), any battery reading (NaN -> nominal), any set of
    # failed motors (incl. all six), integrators wound against the limits
    c = ControlCascade(control_store())
    est0 = inner_view(quat_from_euler(*rpy), rates)
    q_sp = quat_from_euler(*rpy_sp)
    sp = Setpoint(mode, quat_wxyz=q_sp, yaw_rate_rad_s=yaw_rate, rates_body_rad_s=rates_sp)
    c.update_outer(est0, sp, 0.02)
    c._thrust = thrust  # beyond the outer loop's clamp: the mixer must cope anyway
    c.failed_motor_mask = mask
    c.rate._ip, c.rate._iq, c.rate._ir = 0.29, -0.31, 0.3
    for k in range(steps):
        est = inner_view(quat_from_euler(*rpy), (rates[0] * k, rates[1], rates[2] - k))
        _both(c, est, battery_v, dt)


def _attitude_cascade(q_sp: tuple[float, float, float, float], thrust: float) -> ControlCascade:
    c = ControlCascade(control_store())
    level = inner_view((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    c.update_outer(level, Setpoint(ControlMode.ATTITUDE, quat_wxyz=q_sp, thrust=thrust), 0.02)
    return c


def test_every_saturation_branch_of_the_mixer_agrees() -> None:
    level = inner_view((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    # a pure 90° heading error at mid thrust: the rate loop asks for a big yaw torque and
    # only yaw gives way (the fit keeps thrust and roll/pitch whole)
    yaw = _attitude_cascade(quat_from_euler(0.0, 0.0, math.pi / 2.0), 0.5)
    for _ in range(5):
        _both(yaw, level, 16.0, DT)
    assert yaw.mixer.yaw_scale < 1.0 and yaw.mixer.rp_scale == 1.0
    # full thrust, a 57° roll error and rolling away at 3 rad/s: roll torque 1 cannot be
    # had at any collective, so the collective is shifted down and roll/pitch scaled
    roll = _attitude_cascade(quat_from_euler(1.0, 0.0, 0.0), 1.0)
    away = inner_view((1.0, 0.0, 0.0, 0.0), (-3.0, 0.0, 0.0))
    for _ in range(5):
        _both(roll, away, 16.0, DT)
    assert roll.mixer.rp_scale < 1.0 and roll.mixer.thrust_shift < 0.0
    # low thrust and a roll error: the collective is shifted up, nothing is scaled
    low = _attitude_cascade(quat_from_euler(0.3, 0.0, 0.0), 0.02)
    _both(low, level, 16.0, DT)
    assert low.mixer.thrust_shift > 0.0
    # all six rotors failed: nothing to allocate to, all duties 0
    dead = _attitude_cascade(quat_from_euler(0.3, 0.0, 0.0), 0.5)
    dead.failed_motor_mask = 0b111111
    assert _both(dead, level, 16.0, DT) == (0.0,) * 6


def test_c_sees_gain_changes_and_reset_at_once() -> None:
    # a held 0.2 rad roll error: C and Python agree before and after MC_ROLL_P, MC_YAW_WEIGHT
    # and MC_ROLLRATE_P change, the change shows in the output, and reset() clears the state
    # the C path wrote (the next step equals a fresh cascade's first step)
    q_sp = quat_from_euler(0.2, 0.0, 0.0)
    est = inner_view((1.0, 0.0, 0.0, 0.0), (0.1, 0.0, 0.0))
    store = control_store()
    c = ControlCascade(store)
    level = inner_view((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    c.update_outer(level, Setpoint(ControlMode.ATTITUDE, quat_wxyz=q_sp, thrust=0.5), 0.02)
    for _ in range(3):
        _both(c, est, 16.0, DT)
    before = c.rates_target
    store.set("MC_ROLL_P", 5.0)
    store.set("MC_YAW_WEIGHT", 0.8)
    store.set("MC_ROLLRATE_P", 0.3)
    _both(c, est, 16.0, DT)
    # pure tilt error of 0.2 rad about x: error quaternion x = sin(0.1), roll rate setpoint
    # 2 · sin(0.1) · MC_ROLL_P = 2 · 0.0998 · 10 = 1.997 rad/s before, 0.998 rad/s at 5
    assert before[0] == pytest.approx(2.0 * math.sin(0.1) * 10.0, rel=1e-12)
    assert c.rates_target[0] == pytest.approx(2.0 * math.sin(0.1) * 5.0, rel=1e-12)
    c.reset()
    after_reset = _both(c, est, 16.0, DT)
    fresh = ControlCascade(store)
    fresh.update_outer(level, Setpoint(ControlMode.ATTITUDE, quat_wxyz=q_sp, thrust=0.5), 0.02)
    fresh.mixer.rp_scale, fresh.mixer.yaw_scale = c.mixer.rp_scale, c.mixer.yaw_scale
    assert [x.hex() for x in after_reset] == [x.hex() for x in _both(fresh, est, 16.0, DT)]


def test_the_c_path_refuses_what_the_python_path_refuses() -> None:
    for accelerated in (True, False):
        c = _attitude_cascade((1.0, 0.0, 0.0, 0.0), 0.5)
        c.accelerated = accelerated
        with pytest.raises(ValueError):
            c.update_inner(inner_view((1.0, 0.0, 0.0), (0.0, 0.0, 0.0)), 16.0, DT)  # type: ignore[arg-type]
        with pytest.raises(ValueError):
            c.update_inner(inner_view((1.0, 0.0, 0.0, 0.0), (0.0, 0.0)), 16.0, DT)  # type: ignore[arg-type]
