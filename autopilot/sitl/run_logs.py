"""The files a run leaves in its log directory: streamed while it flies, completed at exit.

While the run goes on (:class:`RunLogStream`, flushed by the runner every 0.5 wall s):
flight_log.bin (the flight log, see autopilot/sitl/flight_log.py), detections.csv (what
the stack detected, no truth; track ids as at detection time), events.csv (every
STATUSTEXT the vehicle sent: failsafes, commander events, fires, collisions),
geofence.csv (the breaches the stack's monitor saw), collisions.csv, and run.json (written
at start with ``"status": "running"``, its ``sim_time_s`` updated at each flush). Each CSV
is appended and flushed whole lines at a time, so after a kill -9 every file holds
everything up to the last flush and the flight report can be drawn from it.

At a clean exit (:func:`save_run_logs`): flight_log.npz/.csv, detections.csv rewritten
with the final track ids (merges), detections_truth.csv (the simulator's),
fire.npz (the fire's state every FIRE_LOG_PERIOD_S), and run.json with ``"status":
"finished"``.
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from autopilot.lib.clock import US_PER_S
from autopilot.payload.fire_detection import CSV_COLUMNS, DetectionRecord, save_detections_csv
from autopilot.sitl.flight_log import COLLISION_COLUMNS, collision_row
from autopilot.sitl.vehicle_config import FIRE_LOG_PERIOD_S

if TYPE_CHECKING:
    from autopilot.navigation.geofence import GeofenceBreach
    from autopilot.sitl.vehicle import Vehicle

RUN_INFO = "run.json"
EVENTS = "events.csv"
EVENT_COLUMNS = "time_s,severity,text"
GEOFENCE_COLUMNS = "time_s,zone,reason,kind,n_m,e_m,d_m"
STATUS_RUNNING = "running"
"""run.json's status until the end-of-run summary is written: a run cut short keeps it."""
STATUS_FINISHED = "finished"


def _detection_cells(rec: DetectionRecord) -> list[str]:
    """detections.csv cells as save_detections_csv writes them (floats at full precision)."""
    out: list[str] = []
    for f in fields(DetectionRecord):
        v = getattr(rec, f.name)
        out.append(str(v) if isinstance(v, int) else ("nan" if v != v else repr(float(v))))
    return out


def _breach_row(b: GeofenceBreach) -> str:
    n, e, d = b.pos_ned_m
    return (f"{b.time_us / US_PER_S:.3f},{b.zone},{b.reason},{b.kind},"
            f"{n:.2f},{e:.2f},{d:.2f}\n")  # fmt: skip


def run_meta(vehicle: Vehicle, speedup: float | None, status: str) -> dict[str, Any]:
    """run.json's content: what the flight report needs to draw the same map."""
    cfg = vehicle.config
    home = cfg.home
    path = cfg.scenario_path
    return {
        "scenario_path": str(path.resolve()) if path is not None else None,
        "scenario_name": cfg.scenario.name,
        "home": [home.lat_deg, home.lon_deg, home.alt_m],
        "seed": cfg.seed,
        "speedup": speedup,
        "sim_time_s": vehicle.now_us / US_PER_S,
        "status": status,
    }


def write_run_json(path: Path, meta: dict[str, Any]) -> None:
    """Replace run.json atomically (a crash leaves the old or the new one, never half)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(meta, indent=2) + "\n")
    os.replace(tmp, path)


class RunLogStream:
    """Streams a running vehicle's logs into ``log_dir``; :meth:`flush` writes what is new
    since the last call and drops from memory what only the log needed (flight log rows,
    events). Files are opened at start, so a run cut short still leaves them all."""

    def __init__(self, vehicle: Vehicle, log_dir: Path, speedup: float | None) -> None:
        log_dir.mkdir(parents=True, exist_ok=True)
        self.vehicle = vehicle
        self.log_dir = log_dir
        self.speedup = speedup
        self._meta = run_meta(vehicle, speedup, STATUS_RUNNING)
        write_run_json(log_dir / RUN_INFO, self._meta)
        vehicle.log.open_stream(log_dir)
        self._det_f: TextIO = (log_dir / "detections.csv").open("w", newline="", encoding="utf-8")
        self._det = csv.writer(self._det_f)
        self._det.writerow(CSV_COLUMNS)
        self._events_f = self._text(EVENTS, EVENT_COLUMNS)
        self._fence_f = self._text("geofence.csv", GEOFENCE_COLUMNS)
        self._coll_f = self._text("collisions.csv", COLLISION_COLUMNS)
        self._n_det = 0
        self._n_fence = 0
        self._n_coll = 0
        self._closed = False
        self.flush()

    def _text(self, name: str, header: str) -> TextIO:
        f = (self.log_dir / name).open("w", newline="", encoding="utf-8")
        f.write(header + "\n")
        return f

    def flush(self) -> None:
        """Write everything new to the files and flush them to the OS (a kill -9 after this
        loses nothing written so far)."""
        if self._closed:
            return
        v = self.vehicle
        log = v.log
        log.flush()
        records = v.payload.tracker.records
        if len(records) > self._n_det:
            self._det.writerows(_detection_cells(r) for r in records[self._n_det :])
            self._n_det = len(records)
        if log.events:
            w = csv.writer(self._events_f)
            w.writerows((f"{t / US_PER_S:.6f}", sev, text) for t, sev, text in log.events)
            log.events.clear()  # on disk now: memory stays flat over a long run
        breaches = v.geofence.breach_log
        if len(breaches) > self._n_fence:
            self._fence_f.writelines(_breach_row(b) for b in breaches[self._n_fence :])
            self._n_fence = len(breaches)
        if len(log.collisions) > self._n_coll:
            self._coll_f.writelines(collision_row(c) for c in log.collisions[self._n_coll :])
            self._n_coll = len(log.collisions)
        for f in (self._det_f, self._events_f, self._fence_f, self._coll_f):
            f.flush()
        self._meta["sim_time_s"] = v.now_us / US_PER_S
        write_run_json(self.log_dir / RUN_INFO, self._meta)

    def close(self) -> None:
        """Flush and close the streams (run.json stays 'running' until save_run_logs)."""
        if self._closed:
            return
        self.flush()
        self.vehicle.log.close_stream()
        for f in (self._det_f, self._events_f, self._fence_f, self._coll_f):
            f.close()
        self._closed = True


def save_run_logs(vehicle: Vehicle, log_dir: Path, speedup: float | None = None) -> None:
    """Write every log file of ``vehicle``'s run into ``log_dir`` (created if needed): the
    end-of-run files, after a :class:`RunLogStream` or without one (in-process runs)."""
    log_dir.mkdir(parents=True, exist_ok=True)
    streamed = vehicle.log.stream_path is not None and vehicle.log.stream_path.parent == log_dir
    vehicle.log.save(log_dir)  # closes the flight log's stream; writes collisions.csv whole
    save_detections_csv(log_dir / "detections.csv", vehicle.payload.tracker.records)
    vehicle.payload_sim.save_truth(log_dir)
    fire = vehicle.payload_sim.fire
    from sim.fire import FireModel, save_fire_npz  # here: scipy.sparse only when a fire flew

    if isinstance(fire, FireModel):
        end_s = vehicle.now_us / US_PER_S
        times = np.arange(0.0, end_s + 1e-9, FIRE_LOG_PERIOD_S)
        save_fire_npz(log_dir / "fire.npz", fire, times)
    with (log_dir / "geofence.csv").open("w") as f:
        f.write(GEOFENCE_COLUMNS + "\n")
        f.writelines(_breach_row(b) for b in vehicle.geofence.breach_log)
    if not streamed:  # in-process: the events are all still in memory
        with (log_dir / EVENTS).open("w", newline="", encoding="utf-8") as f:
            f.write(EVENT_COLUMNS + "\n")
            csv.writer(f).writerows(
                (f"{t / US_PER_S:.6f}", sev, text) for t, sev, text in vehicle.log.events
            )
    write_run_json(log_dir / RUN_INFO, run_meta(vehicle, speedup, STATUS_FINISHED))
