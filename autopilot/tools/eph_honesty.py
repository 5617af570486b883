"""Is the estimate's reported eph honest? Its true horizontal error over a flight against it.

An honest 1-sigma radial accuracy (eph = sqrt(sigma_n^2 + sigma_e^2)) of a Gaussian error
puts the median error at ~0.83 eph and the 95th percentile at ~1.73 eph; the issue's bar is
a median ratio between 0.5 and 2 and the error below 2 eph 95 % of the time. Offline only:
the truth comes from the flight log, which the stack never reads.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class EphHonesty:
    median_error_over_eph: float
    """Median over the airborne log rows of |estimate - truth|_horizontal / eph."""
    within_2eph_fraction: float
    """Fraction of those rows whose error is below 2 eph."""
    rows: int


def eph_honesty(log: Mapping[str, FloatArray], est_eph_m: FloatArray) -> EphHonesty:
    """The two ratios over the rows flown (armed, off the ground, finite eph)."""
    err = np.hypot(log["est_n_m"] - log["n_m"], log["est_e_m"] - log["e_m"])
    use = (log["armed"] > 0.5) & (log["on_ground"] < 0.5) & np.isfinite(est_eph_m)
    use &= est_eph_m > 0.0
    if not np.any(use):
        return EphHonesty(float("nan"), float("nan"), 0)
    ratio = err[use] / est_eph_m[use]
    return EphHonesty(float(np.median(ratio)), float(np.mean(ratio < 2.0)), int(use.sum()))
