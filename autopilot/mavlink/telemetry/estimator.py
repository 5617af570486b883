"""The estimator's own account: ESTIMATOR_STATUS (validity flags, innovation test
ratios, accuracy) and WIND_COV (the drag-based wind estimate)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.telemetry.view import TelemetryView

_LOCAL_FLAGS = (
    mav.ESTIMATOR_VELOCITY_HORIZ
    | mav.ESTIMATOR_VELOCITY_VERT
    | mav.ESTIMATOR_POS_HORIZ_REL
    | mav.ESTIMATOR_POS_VERT_ABS
)
_GLOBAL_FLAGS = mav.ESTIMATOR_POS_HORIZ_ABS | mav.ESTIMATOR_PRED_POS_HORIZ_ABS


class EstimatorTelemetry:
    """Builders of the estimator messages over one view."""

    __slots__ = ("_est", "_home_alt_m", "v")

    def __init__(self, view: TelemetryView) -> None:
        self.v = view
        self._est = view.estimate
        self._home_alt_m = view.origin.alt_m

    def estimator_status(self, sim_us: int) -> mav.MAVLink_message:
        est = self._est()
        flags = 0
        if est.attitude_valid:
            flags |= mav.ESTIMATOR_ATTITUDE
        if est.local_position_valid:
            flags |= _LOCAL_FLAGS
        if est.global_position_valid:
            flags |= _GLOBAL_FLAGS
        st = self.v.estimator.status()
        if st is None:  # truth mode: nothing is rejected
            ratios = (0.0, 0.0, 0.0, 0.0)
        else:
            ratios = (st.vel_ratio, st.pos_horiz_ratio, st.pos_vert_ratio, st.mag_ratio)
            if st.pos_horiz_ratio > 1.0:
                flags |= mav.ESTIMATOR_GPS_GLITCH
            if not st.gnss_aiding:
                flags |= mav.ESTIMATOR_CONST_POS_MODE
        return mav.MAVLink_estimator_status_message(
            sim_us, flags, *ratios, 0.0, 0.0, est.eph_m, est.epv_m
        )

    def wind_cov(self, sim_us: int) -> mav.MAVLink_message:
        """The drag-based wind estimate (autopilot.estimation.estimator.DragWindEstimator): NaN
        (unknown, as MAVLink asks) until it has settled in flight; vertical wind is not
        estimated (NaN)."""
        w = self.v.wind
        alt = self._home_alt_m - self._est().pos_ned_m[2]
        nan = math.nan
        if not w.valid:
            return mav.MAVLink_wind_cov_message(sim_us, nan, nan, nan, nan, nan, alt, nan, nan)
        wn, we, _ = w.wind_ned_m_s
        var = self.v.estimator.variances()
        evh = math.sqrt(var[3] + var[4]) if var is not None else 0.0
        return mav.MAVLink_wind_cov_message(
            sim_us, wn, we, nan, w.variability_m_s**2, nan, alt, w.accuracy_m_s(evh), nan
        )
