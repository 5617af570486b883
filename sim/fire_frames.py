"""fire.npz: a fire's states at chosen times, written for the flight report and read back."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from sim.fire import FireModel


@dataclass(frozen=True, slots=True)
class FireFrames:
    """The contents of a fire.npz: fire states at chosen times."""

    times_s: NDArray[np.float64]
    state: NDArray[np.int8]
    """(k, rows, cols): NON_FUEL_STATE, UNBURNED, BURNING, BURNED."""
    origin_ne_m: NDArray[np.float64]
    """South-west corner of cell (0, 0)."""
    cell_m: float
    arrival_s: NDArray[np.float64]


def save_fire_npz(
    path: Path | str, model: FireModel, times_s: list[float] | NDArray[np.float64]
) -> Path:
    """Write the fire's states at ``times_s`` (keys: times_s, state, origin_ne_m, cell_m,
    arrival_s) for the flight report; returns the path written."""
    times = np.asarray(times_s, dtype=np.float64).reshape(-1)
    state = (
        np.stack([model.state_at(float(t)) for t in times])
        if times.size
        else np.zeros((0, model.n_rows, model.n_cols), dtype=np.int8)
    )
    p = Path(path)
    with p.open("wb") as f:
        np.savez_compressed(
            f,
            times_s=times,
            state=state.astype(np.int8),
            origin_ne_m=np.asarray(model.origin_ne_m, dtype=np.float64),
            cell_m=np.float64(model.cell_m),
            arrival_s=model.arrival_s,
        )
    return p


def load_fire_npz(path: Path | str) -> FireFrames:
    with np.load(Path(path)) as z:
        return FireFrames(
            times_s=z["times_s"],
            state=z["state"],
            origin_ne_m=z["origin_ne_m"],
            cell_m=float(z["cell_m"]),
            arrival_s=z["arrival_s"],
        )
