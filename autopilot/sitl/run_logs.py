"""The files a run leaves in its log directory, written from the vehicle at the end.

flight_log.npz/.csv (the vehicle's log), run.json (what the flight report needs to draw
the same map), detections.csv (what the stack detected, no truth) beside the simulator's
detections_truth.csv, fire.npz (the fire's state every FIRE_LOG_PERIOD_S) and
geofence.csv (the breaches the stack's monitor saw).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from autopilot.lib.clock import US_PER_S
from autopilot.payload.fire_detection import save_detections_csv
from autopilot.sitl.vehicle_config import FIRE_LOG_PERIOD_S

if TYPE_CHECKING:
    from autopilot.sitl.vehicle import Vehicle


def save_run_logs(vehicle: Vehicle, log_dir: Path, speedup: float | None = None) -> None:
    """Write every log file of ``vehicle``'s run into ``log_dir`` (created if needed)."""
    log_dir.mkdir(parents=True, exist_ok=True)
    vehicle.log.save(log_dir)
    cfg = vehicle.config
    home = cfg.home
    path = cfg.scenario_path
    meta = {
        "scenario_path": str(path.resolve()) if path is not None else None,
        "scenario_name": cfg.scenario.name,
        "home": [home.lat_deg, home.lon_deg, home.alt_m],
        "seed": cfg.seed,
        "speedup": speedup,
        "sim_time_s": vehicle.now_us / US_PER_S,
    }
    (log_dir / "run.json").write_text(json.dumps(meta, indent=2) + "\n")
    save_detections_csv(log_dir / "detections.csv", vehicle.payload.tracker.records)
    vehicle.payload_sim.save_truth(log_dir)
    fire = vehicle.payload_sim.fire
    from sim.fire import FireModel, save_fire_npz  # here: scipy.sparse only when a fire flew

    if isinstance(fire, FireModel):
        end_s = vehicle.now_us / US_PER_S
        times = np.arange(0.0, end_s + 1e-9, FIRE_LOG_PERIOD_S)
        save_fire_npz(log_dir / "fire.npz", fire, times)
    with (log_dir / "geofence.csv").open("w") as f:
        f.write("time_s,zone,reason,kind,n_m,e_m,d_m\n")
        for b in vehicle.geofence.breach_log:
            n, e, d = b.pos_ned_m
            f.write(f"{b.time_us / US_PER_S:.3f},{b.zone},{b.reason},{b.kind},"
                    f"{n:.2f},{e:.2f},{d:.2f}\n")  # fmt: skip
