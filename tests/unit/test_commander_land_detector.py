"""Land detector: ground contact held for LNDMC_TRIG_TIME; liftoff needs rise and thrust."""

from __future__ import annotations

from autopilot.commander.land_detector import LandDetector
from autopilot.params.registry import default_store

try:
    from tests.unit.test_commander_sim import estimate_at
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import estimate_at  # type: ignore[no-redef]

DT = 0.02


def flying() -> LandDetector:
    det = LandDetector(default_store())
    det.update(estimate_at((0.0, 0.0, 0.0)), DT, 0.0, armed=True, wants_down=True)
    assert det.landed
    # risen 0.5 m with hover thrust: airborne
    assert not det.update(estimate_at((0.0, 0.0, -0.5)), DT, 0.5, armed=True, wants_down=False)
    return det


def test_landed_after_trigger_time_of_ground_contact() -> None:
    det = flying()
    ground = estimate_at((0.0, 0.0, 0.0))
    results = [det.update(ground, DT, 0.1, armed=True, wants_down=True) for _ in range(50)]
    # LNDMC_TRIG_TIME = 1 s = 50 ticks of 20 ms: landed exactly on the 50th
    assert results.index(True) == 49


def test_no_landing_while_thrust_holds_the_vehicle_up() -> None:
    det = flying()
    hover = estimate_at((0.0, 0.0, -5.0))
    # thrust 0.45 > 0.8 * MPC_THR_HOVER (0.5) = 0.4: hovering, not on the ground
    assert not any(det.update(hover, DT, 0.45, True, True) for _ in range(200))


def test_no_landing_when_not_asked_to_go_down() -> None:
    det = flying()
    assert not any(det.update(estimate_at(), DT, 0.1, True, False) for _ in range(200))


def test_descending_vehicle_is_not_landed() -> None:
    det = flying()
    sinking = estimate_at((0.0, 0.0, -3.0), vel=(0.0, 0.0, 0.7))  # 0.7 > LNDMC_Z_VEL_MAX
    assert not any(det.update(sinking, DT, 0.1, True, True) for _ in range(200))


def test_short_contact_resets() -> None:
    det = flying()
    ground = estimate_at()
    for _ in range(40):
        det.update(ground, DT, 0.1, True, True)
    det.update(estimate_at(vel=(0.0, 0.0, 0.5)), DT, 0.1, True, True)  # bounce
    results = [det.update(ground, DT, 0.1, True, True) for _ in range(50)]
    assert results.index(True) == 49


def test_liftoff_needs_thrust() -> None:
    det = LandDetector(default_store())
    det.update(estimate_at(), DT, 0.0, armed=True, wants_down=True)
    drifted = estimate_at((0.0, 0.0, -0.4))  # estimate drifts up with the motors at idle
    assert det.update(drifted, DT, 0.05, True, True)
    assert not det.update(drifted, DT, 0.5, True, False)


def test_disarmed_vehicle_is_landed_unless_moving() -> None:
    det = LandDetector(default_store())
    assert det.update(estimate_at(), DT, 0.0, armed=False, wants_down=True)
    falling = estimate_at((0.0, 0.0, -10.0), vel=(0.0, 0.0, 5.0))
    assert not det.update(falling, DT, 0.0, armed=False, wants_down=True)
