"""The flight log: truth, estimate, setpoint and actuators at the outer-loop rate.

One row per outer tick, appended as a plain tuple (cheap on the hot path). Tests and the
benchmarks read the columns after an in-process run; with the same seed and no peer the
log is identical bit for bit.

**Streaming.** A run with a log directory calls :meth:`FlightLog.open_stream`; from then on
each :meth:`FlightLog.flush` (the runner calls it every 0.5 s of wall time) appends the rows since
the last flush to ``flight_log.bin`` and drops them from memory. The format is the
simplest one a crash cannot break: a text header (magic line, then the column names
comma-separated, padded with spaces to a multiple of 8 bytes) followed by the rows as
little-endian float64, row after row, no footer. After a kill -9 the file holds every row
up to the last flush (a partial last row, if any, is ignored by :func:`read_stream`);
``numpy.fromfile(path, "<f8", offset=header)`` reads it. Why not Parquet or Arrow: a
Parquet file is unreadable until its footer is written, and pyarrow (Arrow IPC streams
would do) costs ~55 MB of RSS and ~0.4 s of start-up in every run; CSV would need 17
digits a value to stay bit-exact and ~20x the CPU per flush. At a clean exit :meth:`save`
also writes ``flight_log.npz``/``.csv`` from it, as before.

Without a stream the rows stay in memory (in-process tests and benches read them all),
unless :attr:`FlightLog.retain_rows` bounds them (``hexsitl run`` without ``--log-dir``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np

from autopilot.commander.px4_modes import FlightMode
from autopilot.lib.rotation import euler_from_quat

if TYPE_CHECKING:
    from typing import BinaryIO

    from autopilot.sitl.vehicle import Vehicle
    from sim.collision import Collision

RETAINED_EVENTS: Final = 256
"""Events kept in memory when :attr:`FlightLog.retain_rows` bounds the log (no stream)."""

STREAM_FILE: Final = "flight_log.bin"
"""The streamed flight log: :data:`STREAM_MAGIC`, a header, float64 rows (see above)."""
STREAM_MAGIC = b"HEXSITL-FLIGHT-LOG 1\n"

COLLISION_COLUMNS: Final = "time_s,obstacle,kind,contact,n_m,e_m,d_m,speed_m_s"
"""collisions.csv, written beside the log: one row per contact with an obstacle."""

COLUMNS: tuple[str, ...] = (
    "time_s",
    "n_m",
    "e_m",
    "d_m",
    "vn_m_s",
    "ve_m_s",
    "vd_m_s",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "est_n_m",
    "est_e_m",
    "est_d_m",
    "sp_n_m",
    "sp_e_m",
    "sp_d_m",
    "rotor1_rad_s",
    "rotor2_rad_s",
    "rotor3_rad_s",
    "rotor4_rad_s",
    "rotor5_rad_s",
    "rotor6_rad_s",
    "battery_v",
    "battery_a",
    "custom_mode",
    "armed",
    "mission_seq",
    "on_ground",
    "est_vn_m_s",
    "est_ve_m_s",
    "est_vd_m_s",
    "sp_vn_m_s",
    "sp_ve_m_s",
    "sp_vd_m_s",
    "gnss_fix_type",
    "gnss_satellites",
    "gnss_eph_m",
    "gnss_hdop",
    "wind_n_m_s",
    "wind_e_m_s",
)


def collision_row(c: Collision) -> str:
    """One collisions.csv line (with its newline)."""
    n, e, d = c.pos_ned_m
    return (f"{c.time_us * 1e-6:.3f},{c.obstacle},{c.kind},{c.contact},"
            f"{n:.2f},{e:.2f},{d:.2f},{c.speed_m_s:.2f}\n")  # fmt: skip


class FlightLog:
    """Append-only rows of the columns above, in memory or streamed to disk."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, ...]] = []
        """The rows in memory: all of them without a stream, those since the last flush
        with one (at most :attr:`retain_rows` after a flush when that is set)."""
        self.collisions: list[Collision] = []
        """Contacts with obstacles, in order (the vehicle appends them as they happen;
        a few per flight at most, the run's log streams them to collisions.csv)."""
        self.events: list[tuple[int, int, str]] = []
        """(time µs, severity, text) of every STATUSTEXT the vehicle sent, in order. The
        run's log streams them to events.csv and drops the flushed ones."""
        self.retain_rows: int | None = None
        """Without a stream: rows kept in memory after a flush (None: all; when set, the
        last :data:`RETAINED_EVENTS` events are kept too)."""
        self.rows_flushed = 0
        """Rows already written to the stream (not in :attr:`rows`)."""
        self._stream_path: Path | None = None
        self._sink: BinaryIO | None = None
        self._mode: FlightMode | None = None
        """The commander's mode at the last row, and its custom_mode (a float, as logged)."""
        self._custom_mode = 0.0

    @property
    def n_rows(self) -> int:
        """Rows logged so far (flushed and in memory)."""
        return self.rows_flushed + len(self.rows)

    @property
    def stream_path(self) -> Path | None:
        return self._stream_path

    def append(self, now_us: int, v: Vehicle) -> None:
        """One row (at the outer rate, 50 Hz). Written as one flat tuple display with every
        vector unpacked by name: compiled, that is one tuple of boxed floats, where starred
        parts build a temporary list and tuples (~3x the cost)."""
        s = v.plant
        est = v.estimate
        setpoint = v.setpoint
        roll, pitch, yaw = euler_from_quat(s.quat_wxyz)
        c = v.commander
        mode = c.mode
        if mode is not self._mode:  # custom_mode depends on the mode only (an Enum lookup)
            self._mode = mode
            self._custom_mode = float(c.custom_mode)
        fix = v.gnss
        n, e, d = s.pos_ned_m
        vn, ve, vd = s.vel_ned_m_s
        en, ee, ed = est.pos_ned_m
        evn, eve, evd = est.vel_ned_m_s
        spn, spe, spd = setpoint.pos_ned_m
        svn, sve, svd = setpoint.vel_ned_m_s
        r1, r2, r3, r4, r5, r6 = s.rotor_rad_s
        wind = v.wind_ned_m_s
        self.rows.append(
            (
                now_us * 1e-6,
                n, e, d,
                vn, ve, vd,
                roll, pitch, yaw,
                en, ee, ed,
                spn, spe, spd,
                r1, r2, r3, r4, r5, r6,
                s.battery_voltage_v,
                s.battery_current_a,
                self._custom_mode,
                1.0 if c.armed else 0.0,
                float(c.mission_seq_current),
                1.0 if s.on_ground else 0.0,
                evn, eve, evd,
                svn, sve, svd,
                float(fix.fix_type) if fix is not None else 0.0,
                float(fix.satellites) if fix is not None else 0.0,
                fix.eph_m if fix is not None else math.nan,
                fix.hdop if fix is not None else math.nan,
                wind[0],
                wind[1],
            )
        )  # fmt: skip

    # ------------------------------------------------------------------ streaming
    def open_stream(self, directory: Path) -> Path:
        """Stream to ``directory/flight_log.bin`` from now on (rows in memory go first,
        at the next flush). Returns the file's path."""
        if self._sink is not None:
            raise ValueError(f"flight log already streams to {self._stream_path}")
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / STREAM_FILE
        self._sink = path.open("wb", buffering=0)  # unbuffered: a row written is in the file
        self._sink.write(stream_header())
        self._stream_path = path
        return path

    def flush(self) -> None:
        """Write the rows since the last flush to the stream and drop them from memory
        (without a stream: trim the memory to :attr:`retain_rows`). Cheap when idle."""
        rows = self.rows
        if self._sink is None:
            keep = self.retain_rows
            if keep is not None:
                if len(rows) > keep:
                    del rows[: len(rows) - keep]
                if len(self.events) > RETAINED_EVENTS:
                    del self.events[: len(self.events) - RETAINED_EVENTS]
            return
        if not rows:
            return
        self._sink.write(np.asarray(rows, dtype="<f8").tobytes())  # one write per flush
        self.rows_flushed += len(rows)
        self.rows = []

    def close_stream(self) -> None:
        """Flush and close the stream; rows stay readable from the file through
        :meth:`as_array`."""
        if self._sink is None:
            return
        self.flush()
        self._sink.close()
        self._sink = None

    # ------------------------------------------------------------------ reading
    def as_array(self) -> np.ndarray:
        """(rows, len(COLUMNS)) of every row logged: the stream's and those in memory."""
        parts: list[np.ndarray] = []
        if self._stream_path is not None and self.rows_flushed:
            parts.append(read_stream(self._stream_path))
        if self.rows:
            parts.append(np.asarray(self.rows, dtype=float))
        if not parts:
            return np.zeros((0, len(COLUMNS)))
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def column(self, name: str) -> np.ndarray:
        return self.as_array()[:, COLUMNS.index(name)]

    def save(self, directory: Path) -> Path:
        """Write flight_log.npz/.csv and collisions.csv into ``directory`` (the stream, if
        any, is closed first: this is the end of the run)."""
        self.close_stream()
        directory.mkdir(parents=True, exist_ok=True)
        arr = self.as_array()
        path = directory / "flight_log.npz"
        np.savez_compressed(path, data=arr, columns=np.array(COLUMNS))
        header = ",".join(COLUMNS)
        np.savetxt(
            directory / "flight_log.csv", arr, delimiter=",", header=header, comments="", fmt="%.6g"
        )
        with (directory / "collisions.csv").open("w") as f:
            f.write(COLLISION_COLUMNS + "\n")
            for c in self.collisions:
                f.write(collision_row(c))
        return path


def stream_header(columns: tuple[str, ...] = COLUMNS) -> bytes:
    """The magic line and the column names, padded so that the rows start 8-byte aligned."""
    names = ",".join(columns).encode()
    n = len(STREAM_MAGIC) + len(names) + 1
    return STREAM_MAGIC + names + b" " * (-n % 8) + b"\n"


def read_stream(path: Path) -> np.ndarray:
    """(rows, columns) of every complete row of a streamed flight log: a file cut short by
    a crash yields the rows before the cut."""
    with path.open("rb") as f:
        magic = f.readline()
        names = f.readline()
        offset = f.tell()
    if magic != STREAM_MAGIC or not names.endswith(b"\n"):
        raise ValueError(f"{path} is not a streamed hexsitl flight log")
    cols = tuple(names.decode().strip().split(","))
    if cols != COLUMNS:
        raise ValueError(f"{path}: columns {cols} are not the flight log's")
    data = np.fromfile(path, dtype="<f8", offset=offset)
    n = data.size // len(COLUMNS)
    return data[: n * len(COLUMNS)].reshape(n, len(COLUMNS)).astype(float)


def load_flight_log(path: Path | str) -> dict[str, np.ndarray]:
    """{column: values} from a saved ``flight_log.npz`` or a streamed ``flight_log.bin``
    (every complete row of a run cut short)."""
    path = Path(path)
    if path.suffix == ".bin":
        data = read_stream(path)
        return {c: data[:, i] for i, c in enumerate(COLUMNS)}
    with np.load(path) as z:
        data = z["data"]
        cols = [str(c) for c in z["columns"]]
    return {c: data[:, i] for i, c in enumerate(cols)}


def nan_to_none(x: float) -> float | None:
    return None if math.isnan(x) else x
