"""Acceptance: a plant that differs from the stack's airframe parameters flies like a
mis-configured real vehicle, and still flies the mission, because the hover-thrust estimator
learns the real hover thrust and the velocity loop uses it (MPC_USE_HTE = 1).

The standard benchmark mission, shortened (take-off to 20 m, two 60 m legs 30 m apart, RTL at
20 m: ~84 s of sim time), flown in-process with the default parameters (MPC_THR_HOVER 0.4987,
CA_ROTORn_CT 6.62 N) over a plant 20 % heavier, and over one whose rotors give 10 % less
thrust. Measured (seed 0): the estimate is within 0.3 % (heavier) and 1.2 % (weaker rotors)
of the truth from 10 s after lift-off to touchdown.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.bench import standard_mission
from sim.vehicle_params import DEFAULT_VEHICLE as P
from sim.vehicle_params import GRAVITY_M_S2, VehicleParams
from tests.unit.inproc_gcs import Gcs

ITEMS = 6  # take-off, four waypoints, RTL
SETTLE_S = 10.0  # after lift-off, before the estimate is judged
HEAVY = replace(P, mass_kg=1.2 * P.mass_kg)
WEAK_ROTORS = replace(P, kt_n_s2=0.9 * P.kt_n_s2)


def fly_short_mission(plant: VehicleParams, tmp_path: Path) -> tuple[Vehicle, list[int], float]:
    """Fly to touchdown; returns the vehicle, the MISSION_ITEM_REACHED seqs and the worst
    hover-thrust estimate seen (the farthest from ``truth``) while settled in the air."""
    plan = standard_mission(tmp_path / "short.plan", legs=2, leg_m=60.0)
    v = Vehicle(VehicleConfig(vehicle=plant, links=1, auto_start=True))
    v.params.set("RTL_RETURN_ALT", 20.0)  # return at mission height (default 60 m climbs)
    v.preload_plan(plan)
    gcs = Gcs(v)
    # hover thrust of this plant under the default parameters: the mixer turns normalised
    # thrust t into u = Ω²/Ωmax² = t per rotor and its (matching) motor model gives that Ω,
    # so the plant lifts 6 kT Ωmax² t newtons and hovers at t = m g / (6 kT Ωmax²)
    truth = plant.mass_kg * GRAVITY_M_S2 / (6 * plant.kt_n_s2 * plant.max_rotor_rad_s**2)
    reached: list[int] = []
    lift_off_us = -1
    worst = truth
    while v.now_us < 200_000_000 and not v.landed_and_disarmed:
        for m in gcs.step():
            if m.get_type() == "MISSION_ITEM_REACHED":
                reached.append(m.seq)
        flying = v.commander.armed and not v.commander.landed
        if flying and lift_off_us < 0:
            lift_off_us = v.now_us
        if flying and v.now_us - lift_off_us > SETTLE_S * 1e6:
            h = v.hover_thrust_estimator.hover_thrust
            if abs(h - truth) > abs(worst - truth):
                worst = h
    return v, reached, worst


@pytest.mark.parametrize(
    ("plant", "truth"),
    [
        # 1.2 * 2.02 * 9.80665 / (6 * 8.54858e-6 * 880²) = 23.7713 / 39.7201 = 0.59847
        (HEAVY, 0.59847),
        # 2.02 * 9.80665 / (6 * 0.9 * 8.54858e-6 * 880²) = 19.8094 / 35.7481 = 0.55414
        (WEAK_ROTORS, 0.55414),
    ],
    ids=["mass+20%", "kT-10%"],
)
def test_mission_completes_on_a_mismatched_plant_and_the_hover_thrust_is_learnt(
    plant: VehicleParams, truth: float, tmp_path: Path
) -> None:
    v, reached, worst = fly_short_mission(plant, tmp_path)
    assert sorted(set(reached)) == list(range(ITEMS)), reached  # every item reached
    assert v.landed_and_disarmed
    # the parameter is far off (0.4987 vs 0.598 / 0.554: 17 % / 10 % low) ...
    assert v.params.get("MPC_THR_HOVER") < 0.91 * truth
    # ... the velocity loop flew with the estimate, and it stayed within 5 % of the truth
    assert v.cascade.hover_thrust_estimated
    assert abs(worst - truth) < 0.05 * truth, (worst, truth)
    assert abs(v.cascade.hover_thrust - truth) < 0.05 * truth
