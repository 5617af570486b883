"""The flight log: truth, estimate, setpoint and actuators at the outer-loop rate.

One row per outer tick, kept as plain tuples (cheap to append) and written once at the
end as a compressed ``.npz`` (and a CSV for spreadsheets). Tests and the benchmark read it
to measure tracking error; with the same seed and no peer it is identical bit for bit.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from autopilot.lib.rotation import euler_from_quat

if TYPE_CHECKING:
    from autopilot.sitl.vehicle import Vehicle
    from sim.collision import Collision

COLLISION_COLUMNS = "time_s,obstacle,kind,contact,n_m,e_m,d_m,speed_m_s"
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


class FlightLog:
    """Append-only rows of the columns above."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, ...]] = []
        self.collisions: list[Collision] = []
        """Contacts with obstacles, in order (the vehicle appends them as they happen)."""

    def append(self, now_us: int, v: Vehicle) -> None:
        s = v.plant
        est = v.estimate
        sp = v.setpoint.pos_ned_m
        roll, pitch, yaw = euler_from_quat(s.quat_wxyz)
        c = v.commander
        fix = v.gnss
        self.rows.append(
            (
                now_us * 1e-6,
                *s.pos_ned_m,
                *s.vel_ned_m_s,
                roll,
                pitch,
                yaw,
                *est.pos_ned_m,
                *sp,
                *s.rotor_rad_s,
                s.battery_voltage_v,
                s.battery_current_a,
                float(c.custom_mode),
                1.0 if c.armed else 0.0,
                float(c.mission_seq_current),
                1.0 if s.on_ground else 0.0,
                *est.vel_ned_m_s,
                *v.setpoint.vel_ned_m_s,
                float(fix.fix_type) if fix is not None else 0.0,
                float(fix.satellites) if fix is not None else 0.0,
                fix.eph_m if fix is not None else math.nan,
                fix.hdop if fix is not None else math.nan,
                v.wind_ned_m_s[0],
                v.wind_ned_m_s[1],
            )
        )

    def as_array(self) -> np.ndarray:
        if not self.rows:
            return np.zeros((0, len(COLUMNS)))
        return np.asarray(self.rows, dtype=float)

    def column(self, name: str) -> np.ndarray:
        return self.as_array()[:, COLUMNS.index(name)]

    def save(self, directory: Path) -> Path:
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
                n, e, d = c.pos_ned_m
                f.write(f"{c.time_us * 1e-6:.3f},{c.obstacle},{c.kind},{c.contact},"
                        f"{n:.2f},{e:.2f},{d:.2f},{c.speed_m_s:.2f}\n")  # fmt: skip
        return path


def load_flight_log(path: Path) -> dict[str, np.ndarray]:
    """{column: values} from a saved ``flight_log.npz``."""
    with np.load(path) as z:
        data = z["data"]
        cols = [str(c) for c in z["columns"]]
    return {c: data[:, i] for i, c in enumerate(cols)}


def nan_to_none(x: float) -> float | None:
    return None if math.isnan(x) else x
