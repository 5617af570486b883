"""Multicopter land detector: ground contact from the estimate, the thrust and the intent.

As PX4's: the vehicle is landed when it is asked to go down (or to idle) but does not move,
with the thrust well below hover, continuously for LNDMC_TRIG_TIME. It is in the air again
once it has risen clear of where it stood with real thrust. No terrain model: the ground is
wherever the vehicle stopped.
"""

from __future__ import annotations

import math
from typing import Final

from autopilot.msg.estimate import Estimate
from autopilot.params.registry import ParamStore

LIFTOFF_RISE_M: Final = 0.3  # rise above the resting altitude that counts as airborne
LOW_THRUST_FRACTION: Final = 0.8  # of hover thrust: below it the vehicle is not holding itself up
DISARMED_REST_SPEED_M_S: Final = 1.0  # disarmed and slower than this: resting on the ground
DEFAULT_HOVER_THRUST: Final = 0.5


class LandDetector:
    """Tracks ``landed``; the commander calls :meth:`update` once per tick."""

    __slots__ = ("_contact_s", "_params", "_rest_z_m", "at_rest", "landed")

    def __init__(self, params: ParamStore) -> None:
        self._params = params
        self.landed = True
        self.at_rest = True
        """Landed and not pushing (disarmed, or thrust below half hover): PX4's
        ``at_rest``, handed to the estimator for its zero-velocity fusion."""
        self._contact_s = 0.0
        self._rest_z_m = math.nan

    def _hover(self) -> float:
        p = self._params
        return p.get("MPC_THR_HOVER") if "MPC_THR_HOVER" in p else DEFAULT_HOVER_THRUST

    def update(
        self, est: Estimate, dt_s: float, thrust_norm: float, armed: bool, wants_down: bool
    ) -> bool:
        """Advance by ``dt_s``; return ``landed``. ``wants_down``: descent or idle commanded."""
        vn, ve, vd = est.vel_ned_m_s
        z = est.pos_ned_m[2]
        # without a position fix the dead-reckoned horizontal velocity drifts even at rest:
        # judge contact on the vertical axis and the thrust only (as PX4 does in Descend)
        speed_xy = math.hypot(vn, ve) if est.local_position_valid else 0.0
        if not armed:
            if speed_xy < DISARMED_REST_SPEED_M_S and abs(vd) < DISARMED_REST_SPEED_M_S:
                self.landed = True
                self._rest_z_m = z
            else:
                self.landed = False
            self._contact_s = 0.0
            self.at_rest = self.landed
            return self.landed
        hover = self._hover()
        self.at_rest = False
        if self.landed:
            if math.isnan(self._rest_z_m):
                self._rest_z_m = z
            if self._rest_z_m - z > LIFTOFF_RISE_M and thrust_norm > 0.5 * hover:
                self.landed = False
                self._contact_s = 0.0
            self.at_rest = self.landed and thrust_norm < 0.5 * hover
            return self.landed
        p = self._params
        contact = (
            wants_down
            and abs(vd) < p.get("LNDMC_Z_VEL_MAX")
            and speed_xy < p.get("LNDMC_XY_VEL_MAX")
            and thrust_norm < LOW_THRUST_FRACTION * hover
        )
        self._contact_s = self._contact_s + dt_s if contact else 0.0
        if self._contact_s >= p.get("LNDMC_TRIG_TIME"):
            self.landed = True
            self._rest_z_m = z
            self._contact_s = 0.0
        return self.landed
