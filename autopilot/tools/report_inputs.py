"""What a log directory holds, read and checked once for the flight report.

``hexsitl report`` draws from five files written by different parts of the program: the
flight log (always), ``run.json`` (which scenario and home the run used), ``fire.npz``
(the fire's state over time), ``detections.csv`` (what the vehicle made of the thermal
camera's hot spots) and ``detections_truth.csv`` (what the simulator knows each hot spot
really was, joined to the detections by frame time and hot-spot index).
Each optional file that is absent just leaves its plots out; a file that is present but
malformed raises :class:`ConfigError` naming the file and the field, because a report that
silently drops half of its content is worse than a clear message.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from autopilot.lib.config_error import ConfigError
from autopilot.lib.geodesy import GeoOrigin
from autopilot.payload.fire_detection import CSV_COLUMNS
from autopilot.sitl.flight_log import COLUMNS, STREAM_FILE, load_flight_log
from autopilot.tools.detection_truth import TRUTH_FILE
from sim.world import Scenario, ScenarioError, World, default_scenario, load_scenario

FLIGHT_LOG = "flight_log.npz"
"""Written at a clean exit; a run cut short (kill -9) leaves only the streamed
:data:`STREAM_FILE`, which the report reads instead."""
RUN_INFO = "run.json"
FIRE = "fire.npz"
DETECTIONS = "detections.csv"

NON_FUEL, UNBURNED, BURNING, BURNED = 0, 1, 2, 3
"""fire.npz cell states."""

DETECTION_COLUMNS: tuple[str, ...] = CSV_COLUMNS
"""detections.csv as autopilot/payload/fire_detection.py writes it."""
TRUTH_COLUMNS: tuple[str, ...] = ("false_alarm", "true_n_m", "true_e_m")
"""Joined from detections_truth.csv (sim/thermal_camera.py): NaN when it is absent."""


@dataclass(frozen=True, slots=True)
class RunInfo:
    """run.json: how the run was started."""

    scenario_path: str | None
    """None: the shipped default scenario."""
    scenario_name: str
    home: GeoOrigin
    seed: int
    speedup: float | None
    vehicle: str
    finished: bool = True
    """False: run.json still says 'running' (the run was cut short before its end)."""
    sim_time_s: float | None = None
    """Sim time reached (at the end, or at the last flush of a run cut short)."""


@dataclass(frozen=True, slots=True)
class FireHistory:
    """fire.npz: snapshots of the cell states; row index = north, column = east."""

    times_s: np.ndarray
    """(k,) increasing."""
    state: np.ndarray
    """(k, rows, cols) int8 in {NON_FUEL, UNBURNED, BURNING, BURNED}."""
    origin_ne_m: tuple[float, float]
    """South-west corner (north, east) of cell (0, 0)."""
    cell_m: float
    arrival_s: np.ndarray
    """(rows, cols) time the fire reached the cell (inf: never)."""

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.state.shape[1]), int(self.state.shape[2])

    @property
    def extent_en_m(self) -> tuple[float, float, float, float]:
        """(west, east, south, north): the ``extent`` matplotlib's imshow takes."""
        rows, cols = self.shape
        n0, e0 = self.origin_ne_m
        return (e0, e0 + cols * self.cell_m, n0, n0 + rows * self.cell_m)

    def centres_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(north, east) of the cell centres along the rows and the columns."""
        rows, cols = self.shape
        n0, e0 = self.origin_ne_m
        return (
            n0 + (np.arange(rows) + 0.5) * self.cell_m,
            e0 + (np.arange(cols) + 0.5) * self.cell_m,
        )

    def index_at(self, t_s: float) -> int:
        """The newest snapshot at or before ``t_s`` (the first one before it starts)."""
        return max(0, int(np.searchsorted(self.times_s, t_s, side="right")) - 1)

    def area_m2(self, state_value: int) -> np.ndarray:
        """(k,) area of the cells in ``state_value`` per snapshot."""
        counts = np.count_nonzero(self.state == state_value, axis=(1, 2))
        return counts * self.cell_m * self.cell_m


@dataclass(frozen=True, slots=True)
class Detections:
    """detections.csv joined with its truth, as arrays of equal length, sorted by time."""

    columns: dict[str, np.ndarray]
    """:data:`DETECTION_COLUMNS` and :data:`TRUTH_COLUMNS`."""
    has_truth: bool = True
    """False: no detections_truth.csv (no error, no false alarms known)."""

    def __len__(self) -> int:
        return int(self.columns["time_s"].size)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def false_alarm(self) -> np.ndarray:
        return self.columns["false_alarm"] > 0.5

    @property
    def error_m(self) -> np.ndarray:
        """Horizontal |reported - true| (NaN for a false alarm or an unknown truth)."""
        c = self.columns
        err = np.hypot(c["reported_n_m"] - c["true_n_m"], c["reported_e_m"] - c["true_e_m"])
        return np.where(self.false_alarm, np.nan, err)


@dataclass(frozen=True, slots=True)
class ReportInputs:
    log_dir: Path
    log: dict[str, np.ndarray]
    run: RunInfo | None
    scenario: Scenario
    """As flown: laid about the run's home."""
    fire: FireHistory | None
    detections: Detections | None
    notes: tuple[str, ...] = field(default=())
    """Things the reader should know (a missing run.json, an empty file)."""

    @property
    def world(self) -> World:
        return World(self.scenario)


def load_inputs(log_dir: Path, scenario_override: Path | None = None) -> ReportInputs:
    """Everything the report needs from ``log_dir`` (ConfigError when it cannot be read)."""
    if not log_dir.is_dir():
        raise ConfigError(f"LOG_DIR: {log_dir} is not a directory")
    path = log_dir / FLIGHT_LOG
    notes: list[str] = []
    if not path.is_file():
        if not (log_dir / STREAM_FILE).is_file():
            raise ConfigError(
                f"LOG_DIR: {log_dir} has no {FLIGHT_LOG} or {STREAM_FILE} "
                "(not a hexsitl log directory?)"
            )
        path = log_dir / STREAM_FILE
    log = _flight_log(path)
    run = _run_info(log_dir / RUN_INFO) if (log_dir / RUN_INFO).is_file() else None
    if run is None:
        notes.append(f"no {RUN_INFO}: the default scenario and its home are assumed")
    if path.name == STREAM_FILE or (run is not None and not run.finished):
        t_end = float(log["time_s"][-1])
        notes.append(
            f"the run was cut short (no end-of-run summary): drawn from what was flushed, "
            f"up to {t_end:.1f} s of sim time; detections keep their track ids as first seen"
        )
    scenario = _scenario(log_dir, run, scenario_override)
    fire = _fire(log_dir / FIRE) if (log_dir / FIRE).is_file() else None
    dets = _detections(log_dir / DETECTIONS) if (log_dir / DETECTIONS).is_file() else None
    if dets is not None and len(dets) == 0:
        notes.append(f"{DETECTIONS} is empty: nothing was detected")
    if dets is not None:
        if (log_dir / TRUTH_FILE).is_file():
            dets = _join_truth(dets, log_dir / TRUTH_FILE)
        else:
            dets = _no_truth(dets)
            notes.append(f"no {TRUTH_FILE}: detection errors and false alarms are unknown")
    return ReportInputs(log_dir, log, run, scenario, fire, dets, tuple(notes))


def _flight_log(path: Path) -> dict[str, np.ndarray]:
    try:
        log = load_flight_log(path)
    except (OSError, KeyError, ValueError, IndexError) as exc:
        raise ConfigError(f"LOG_DIR: {path} cannot be read as a flight log: {exc}") from None
    missing = [c for c in COLUMNS if c not in log]
    if missing:
        raise ConfigError(f"LOG_DIR: {path} lacks columns {', '.join(missing)}")
    if log["time_s"].size < 2:
        raise ConfigError(f"LOG_DIR: {path} has fewer than 2 rows")
    return log


def _run_info(path: Path) -> RunInfo:
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        home = [float(x) for x in d["home"]]
        if len(home) != 3:
            raise ValueError("home must be [lat, lon, alt_m]")
        sp = d.get("speedup")
        info = RunInfo(
            scenario_path=None if d.get("scenario_path") is None else str(d["scenario_path"]),
            scenario_name=str(d.get("scenario_name", "")),
            home=GeoOrigin(home[0], home[1], home[2]),
            seed=int(d.get("seed", 0)),
            speedup=None if sp is None else float(sp),
            vehicle=str(d.get("vehicle", "")),
            finished=d.get("status", "finished") != "running",  # older logs: no status
            sim_time_s=None if d.get("sim_time_s") is None else float(d["sim_time_s"]),
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"LOG_DIR: {path}: {exc!r}") from None
    return info


def _scenario(log_dir: Path, run: RunInfo | None, override: Path | None) -> Scenario:
    """The scenario file named in run.json (relative paths: to the log directory first,
    then to the working directory), or ``override``, laid about the run's home."""
    where = override
    if where is None and run is not None and run.scenario_path is not None:
        p = Path(run.scenario_path)
        candidates = (p,) if p.is_absolute() else (log_dir / p, p)
        where = next((c for c in candidates if c.is_file()), None)
        if where is None:
            raise ConfigError(
                f"LOG_DIR: {RUN_INFO} names scenario {run.scenario_path}, which is not a file "
                "(give --scenario)"
            )
    try:
        sc = default_scenario() if where is None else load_scenario(where)
    except ScenarioError as exc:
        raise ConfigError(f"--scenario: {exc}") from None
    if run is not None and sc.home != run.home:
        sc = replace(sc, home=run.home)  # as the vehicle did (VehicleConfig.run_scenario)
    return sc


def _fire(path: Path) -> FireHistory:
    try:
        with np.load(path) as z:
            times = np.asarray(z["times_s"], dtype=float).reshape(-1)
            state = np.asarray(z["state"]).astype(np.int8)
            origin = np.asarray(z["origin_ne_m"], dtype=float).reshape(-1)
            cell = float(np.asarray(z["cell_m"]).reshape(-1)[0])
            arrival = np.asarray(z["arrival_s"], dtype=float)
    except (OSError, KeyError, ValueError, IndexError) as exc:
        raise ConfigError(f"LOG_DIR: {path}: {exc}") from None
    if state.ndim != 3 or state.shape[0] != times.size or times.size == 0:
        raise ConfigError(
            f"LOG_DIR: {path}: state must be (len(times_s), rows, cols), got {state.shape}"
        )
    if arrival.shape != state.shape[1:]:
        raise ConfigError(f"LOG_DIR: {path}: arrival_s {arrival.shape} != {state.shape[1:]}")
    if origin.size != 2 or not (math.isfinite(cell) and cell > 0.0):
        raise ConfigError(f"LOG_DIR: {path}: origin_ne_m must be (2,) and cell_m > 0")
    if np.any(np.diff(times) < 0.0):
        raise ConfigError(f"LOG_DIR: {path}: times_s must be increasing")
    return FireHistory(times, state, (float(origin[0]), float(origin[1])), cell, arrival)


def _detections(path: Path) -> Detections:
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames or []
            missing = [c for c in DETECTION_COLUMNS if c not in header]
            if missing:
                raise ValueError(f"missing columns {', '.join(missing)}")
            rows = [[_number(r[c]) for c in DETECTION_COLUMNS] for r in reader]
    except (OSError, ValueError) as exc:
        raise ConfigError(f"LOG_DIR: {path}: {exc}") from None
    a = np.asarray(rows, dtype=float).reshape(-1, len(DETECTION_COLUMNS))
    a = a[np.argsort(a[:, 0], kind="stable")]
    return Detections({c: a[:, i] for i, c in enumerate(DETECTION_COLUMNS)}, has_truth=False)


def _no_truth(dets: Detections) -> Detections:
    nan = np.full(len(dets), np.nan)
    cols = dict(dets.columns, false_alarm=np.zeros(len(dets)), true_n_m=nan, true_e_m=nan.copy())
    return Detections(cols, has_truth=False)


def _join_truth(dets: Detections, path: Path) -> Detections:
    """The truth columns of each detection, matched on (frame time in us, hot-spot index)."""
    try:
        with path.open(newline="", encoding="utf-8") as f:
            truth = {
                (round(float(r["time_s"]) * 1e6), int(r["hot_spot"])): (
                    1.0 if r["false_alarm"] == "1" else 0.0,
                    _number(r["true_n_m"]),
                    _number(r["true_e_m"]),
                )
                for r in csv.DictReader(f)
            }
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"LOG_DIR: {path}: {exc!r}") from None
    c = dets.columns
    rows = []
    for t, k in zip(c["time_s"].tolist(), c["hot_spot"].tolist(), strict=True):
        row = truth.get((round(t * 1e6), int(k)))
        if row is None:
            raise ConfigError(
                f"LOG_DIR: {path}: no row for the detection at {t!r} s, hot spot {int(k)}"
            )
        rows.append(row)
    a = np.asarray(rows, dtype=float).reshape(-1, len(TRUTH_COLUMNS))
    cols = dict(c)
    cols.update({name: a[:, i] for i, name in enumerate(TRUTH_COLUMNS)})
    return Detections(cols, has_truth=True)


def _number(text: str | None) -> float:
    """A CSV cell: empty (or 'nan') is NaN, anything else must be a number."""
    if text is None or text.strip() == "":
        return math.nan
    return float(text)
