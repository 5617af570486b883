"""The C plant (sim/_fastplant.c) is the Python reference, step for step.

``step_python`` is the reference; the accelerator is a line-by-line transcription built
with no fused multiply-add, so over a whole flight the two agree far inside the 1e-9 this
file asks for (on gcc/x86-64 they are identical bit for bit). Skipped where the extension
was not built (no compiler): then ``step`` *is* the reference.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sim.plant as plant
from autopilot.lib.rotation import quat_from_euler
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.bench import standard_mission
from sim.plant import PlantState, initial_state, step_python, stepper
from sim.vehicle_params import DEFAULT_VEHICLE as P

pytestmark = pytest.mark.skipif(not plant.ACCELERATED, reason="C accelerator not built")

DT = 0.004
TOL = 1e-9
Vec3 = tuple[float, float, float]


def _flat(s: PlantState) -> list[float]:
    out: list[float] = []
    for f in fields(PlantState):
        v = getattr(s, f.name)
        out.extend(float(x) for x in v) if isinstance(v, tuple) else out.append(float(v))
    return out


def _agree(a: PlantState, b: PlantState) -> None:
    assert a.on_ground == b.on_ground
    for x, y in zip(_flat(a), _flat(b), strict=True):
        assert abs(x - y) <= TOL * max(1.0, abs(y)), (x, y)


def _both(
    s: PlantState, duty: tuple[float, ...], wind: Vec3 = (0.0, 0.0, 0.0), mask: int = 0
) -> PlantState:
    a = stepper(P)(s, duty, DT, wind, mask, 0.0)
    b = stepper(P, accelerated=False)(s, duty, DT, wind, mask, 0.0)
    _agree(a, b)
    return a


def test_a_whole_mission_flies_the_same_in_c_and_python(tmp_path: Path) -> None:
    # the standard bench mission for 120 s (take-off, climb, legs): every step, from the
    # same state and duties, both implementations give the same next state
    v = Vehicle(VehicleConfig(auto_start=True, links=1))
    v.preload_plan(standard_mission(tmp_path / "m.plan"))
    fast, ref = v._step, stepper(P, accelerated=False)
    worst = 0.0
    steps = 0

    def checked(
        s: PlantState, duty: tuple[float, ...], dt: float, wind: Vec3, mask: int, ground: float
    ) -> PlantState:
        nonlocal worst, steps
        a, b = fast(s, duty, dt, wind, mask, ground), ref(s, duty, dt, wind, mask, ground)
        assert a.on_ground == b.on_ground
        for x, y in zip(_flat(a), _flat(b), strict=True):
            worst = max(worst, abs(x - y) / max(1.0, abs(y)))
        steps += 1
        return a

    v._step = checked  # type: ignore[assignment]
    v.run_for(120.0)
    assert steps == 30_000
    assert v.ever_airborne and -v.plant.pos_ned_m[2] > 15.0  # it did take off and climb
    assert worst <= TOL


def test_flight_logs_match_between_c_and_python(tmp_path: Path) -> None:
    # 30 s of the closed loop (arm, take off, climb, start the first leg): the same flight
    # log whichever plant runs it
    plan = standard_mission(tmp_path / "m.plan")
    logs = []
    for accelerated in (True, False):
        v = Vehicle(VehicleConfig(auto_start=True, links=1))
        v.preload_plan(plan)
        v._step = stepper(P, accelerated=accelerated)
        v.run_for(30.0)
        assert v.ever_airborne
        logs.append(v.log.as_array())
    assert logs[0].shape == logs[1].shape
    assert np.allclose(logs[0], logs[1], rtol=TOL, atol=TOL, equal_nan=True)


@settings(max_examples=300, deadline=None)
@given(
    d=st.tuples(*[st.floats(-0.5, 1.5) | st.just(math.nan)] * 6),
    rotor=st.tuples(*[st.floats(0.0, 1200.0)] * 6),
    rpy=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-3.1, 3.1)),
    rates=st.tuples(*[st.floats(-5.0, 5.0)] * 3),
    vel=st.tuples(*[st.floats(-20.0, 20.0)] * 3),
    wind=st.tuples(*[st.floats(-10.0, 10.0)] * 3),
    mask=st.integers(0, 63),
    d_m=st.floats(-50.0, 0.0),
    on_ground=st.booleans(),
    charge=st.floats(0.0, 25000.0),
)
def test_random_states_agree(
    d: tuple[float, ...],
    rotor: tuple[float, ...],
    rpy: tuple[float, float, float],
    rates: tuple[float, float, float],
    vel: tuple[float, float, float],
    wind: tuple[float, float, float],
    mask: int,
    d_m: float,
    on_ground: bool,
    charge: float,
) -> None:
    # any duties (NaN, out of range), failed motors, wind, on and off the ground, any
    # charge (including past empty): touchdown, lift-off and resting all take their branch
    s = PlantState(
        (1.0, 2.0, d_m), vel, quat_from_euler(*rpy), rates, rotor, charge, on_ground,  # type: ignore[arg-type]
        (0.0, 0.0, 0.0), 16.0, 0.0,
    )  # fmt: skip
    _both(s, d, wind=wind, mask=mask)


def test_touchdown_and_rest_take_the_same_branches() -> None:
    # falling 2 mm above the ground at 1 m/s (4 mm per step): touches down, levels the body
    falling = PlantState(
        (0.0, 0.0, -0.002), (0.0, 0.0, 1.0), quat_from_euler(0.1, -0.05, 1.0), (0.2, 0.1, 0.0),
        (0.0,) * 6, 0.0, False, (0.0, 0.0, 0.0), 16.8, 0.0,
    )  # fmt: skip
    a = _both(falling, (0.0,) * 6)
    assert a.on_ground and a.vel_ned_m_s == (0.0, 0.0, 0.0) and a.quat_wxyz[1:3] == (0.0, 0.0)
    # resting with too little thrust: position, velocity and attitude objects are kept
    rest = initial_state(P)
    b = _both(rest, (0.1,) * 6)
    assert b.pos_ned_m is rest.pos_ned_m and b.quat_wxyz is rest.quat_wxyz


def test_the_c_step_refuses_what_the_python_step_refuses() -> None:
    s = initial_state(P)
    for dt in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="dt_s"):
            plant.step(s, (0.0,) * 6, P, dt)
        with pytest.raises(ValueError, match="dt_s"):
            step_python(s, (0.0,) * 6, P, dt)
    with pytest.raises(ValueError):
        plant.step(s, (0.0,) * 5, P, DT)  # five duties
    with pytest.raises(TypeError):
        stepper(P)("not a state", (0.0,) * 6, DT, (0.0, 0.0, 0.0), 0, 0.0)  # type: ignore[arg-type]


def test_the_c_step_builds_an_ordinary_plant_state() -> None:
    s = plant.step(initial_state(P), [0.9] * 6, P, DT)  # lists are fine, as in Python
    assert type(s) is PlantState
    assert replace(s) == s
    with pytest.raises(AttributeError):
        s.on_ground = False  # type: ignore[misc]


def test_step_uses_the_accelerator_for_other_parameter_sets_too() -> None:
    heavy = replace(P, mass_kg=3.0)
    s = initial_state(heavy)
    for _ in range(100):
        a = plant.step(s, (0.8,) * 6, heavy, DT)
        b = step_python(s, (0.8,) * 6, heavy, DT)
        _agree(a, b)
        s = a
