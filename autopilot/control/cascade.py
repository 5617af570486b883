"""The whole control cascade behind one object: outer loops at 50 Hz, inner loops at 250 Hz.

``update_outer`` turns the commander's :class:`Setpoint` into an attitude target and a
collective thrust (or takes them straight from ATTITUDE/RATES setpoints); ``update_inner``
closes attitude and body-rate loops and mixes to six ESC duties at the measured battery
voltage. IDLE gives all-zero duties while disarmed and MOT_SPIN_ARM while armed.
Gains are re-read whenever a parameter changes.

The build compiles this module and the controllers with mypyc (setup.py): one source,
the same bits compiled and interpreted (tests/unit/test_compiled_equivalence.py).
"""

from __future__ import annotations

import math
from typing import Final

from autopilot.control import airframe_params
from autopilot.control.airframe_params import drag_per_mass_1_s, geometry_from_store
from autopilot.control.attitude_control import AttitudeController
from autopilot.control.gains import PARAMS as GAIN_PARAMS
from autopilot.control.gains import Gains
from autopilot.control.mixer import Duties6, Mixer
from autopilot.control.position_control import PositionController
from autopilot.control.rate_control import RateController
from autopilot.msg.estimate import AttitudeRates, Estimate
from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.params.registry import ParamStore

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]
_ZERO6: Duties6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
_IDLE: Final = ControlMode.IDLE
_RATES: Final = ControlMode.RATES
_GAIN_NAMES = frozenset(p.name for p in GAIN_PARAMS) | {"MPC_THR_HOVER"}


class ControlCascade:
    """Position -> velocity -> attitude -> rate -> mixer, with PX4 parameters.

    Everything it knows of the airframe comes from ``params`` (CA_* rotors, HX_* motor model
    and drag, MPC_THR_HOVER; see ``autopilot.control.airframe_params``), never the plant."""

    def __init__(self, params: ParamStore) -> None:
        self._params = params
        self._gains = Gains.from_store(params)
        g = self._gains
        self.position = PositionController(g)
        self._hover_estimated = False
        self._use_hte = "MPC_USE_HTE" in params and params.get_int("MPC_USE_HTE") == 1
        self._set_airframe()
        self.attitude = AttitudeController(g.att_p, g.yaw_weight, g.rate_max_rad_s)
        self.rate = RateController(g.rate_p, g.rate_i, g.rate_d, g.rate_int_lim, g.rate_d_cutoff_hz)
        self.armed = False
        """Set by the commander: IDLE spins the motors at MOT_SPIN_ARM only when armed."""
        self.failed_motor_mask = 0
        """Rotors the allocation must do without (bit i = rotor i+1), e.g. from a failure
        detector or a test; 0 = all six healthy."""
        self._mode = _IDLE
        self._q_sp: Quat = (1.0, 0.0, 0.0, 0.0)
        self._thrust = 0.0
        self._yaw_rate_ff = 0.0
        self._rates_sp: Vec3 = (0.0, 0.0, 0.0)
        self._torque: Vec3 = (0.0, 0.0, 0.0)
        self._duties: Duties6 = _ZERO6
        params.on_change(self._on_param)

    # --- parameters ---------------------------------------------------------------------
    def _set_airframe(self) -> None:
        """(Re)build the mixer and the drag feedforward from the airframe parameters."""
        self.geometry = geometry_from_store(self._params)
        self.mixer = Mixer(self.geometry)
        self._thrust_max_n = self.geometry.thrust_max_n
        self._tref = self.geometry.torque_ref_nm
        self._drag_n_s_m = self._params.get("HX_DRAG_LIN")
        self._update_drag()

    def _update_drag(self) -> None:
        hover = self.position.hover_thrust
        self.position.drag_per_mass_1_s = drag_per_mass_1_s(
            self._drag_n_s_m, hover, self._thrust_max_n
        )

    def _on_param(self, name: str, value: float) -> None:
        del value
        if name == "MPC_USE_HTE":
            self._use_hte = self._params.get_int("MPC_USE_HTE") == 1
            if not self._use_hte:
                self._hover_estimated = False
                self.set_hover_thrust(self._params.get("MPC_THR_HOVER"))
            return
        if name in airframe_params.NAMES and name != "MPC_THR_HOVER":
            self._set_airframe()
            return
        if name not in _GAIN_NAMES:
            return
        if name == "MPC_THR_HOVER":  # PX4: the parameter replaces the estimate until the
            self._hover_estimated = False  # estimator (restarted from it) is valid again
        self._gains = g = Gains.from_store(self._params)
        self.position.set_gains(g)
        self.attitude.set_gains(g.att_p, g.yaw_weight, g.rate_max_rad_s)
        self.rate.set_gains(g.rate_p, g.rate_i, g.rate_d, g.rate_int_lim, g.rate_d_cutoff_hz)
        self._update_drag()

    def set_hover_thrust(self, hover_thrust: float) -> None:
        """Fly with ``hover_thrust`` (normalised) as the velocity loop's hover feedforward,
        the vertical integrator re-scaled so that the thrust does not jump (PX4's
        PositionControl::updateHoverThrust); the drag feedforward's mass follows it."""
        self.position.set_hover_thrust(hover_thrust)
        self._update_drag()

    def on_hover_thrust_estimate(self, hover_thrust: float, valid: bool) -> None:
        """The hover-thrust estimator's output, each outer tick: a valid estimate replaces
        MPC_THR_HOVER while MPC_USE_HTE = 1 (the last valid one stays in use meanwhile)."""
        if valid and self._use_hte:
            self._hover_estimated = True
            if hover_thrust != self.position.hover_thrust:
                self.set_hover_thrust(hover_thrust)

    @property
    def hover_thrust(self) -> float:
        """The hover thrust the velocity loop flies with (MPC_THR_HOVER or the estimate)."""
        return self.position.hover_thrust

    @property
    def hover_thrust_estimated(self) -> bool:
        """True once a valid hover-thrust estimate has replaced MPC_THR_HOVER."""
        return self._hover_estimated

    @property
    def gains(self) -> Gains:
        return self._gains

    # --- loops --------------------------------------------------------------------------
    def reset(self) -> None:
        """Clear every integrator and filter (on arming and at takeoff)."""
        self.position.reset()
        self.rate.reset()

    def update_outer(self, est: Estimate, sp: Setpoint, dt_s: float) -> None:
        """Position/velocity loops (or pass-through of attitude/rate setpoints), ~50 Hz."""
        mode = sp.mode
        prev = self._mode
        self._mode = mode
        if mode is ControlMode.POSITION or mode is ControlMode.VELOCITY:
            pc = self.position
            if prev is not ControlMode.POSITION and prev is not ControlMode.VELOCITY:
                pc.reset(est.yaw_rad)
                if prev is _IDLE:
                    self.rate.reset()
            pc.update(est.pos_ned_m, est.vel_ned_m_s, est.yaw_rad, sp, dt_s)
            self._q_sp = pc.quat_sp
            self._thrust = pc.thrust
            self._yaw_rate_ff = pc.yaw_rate_ff
        elif mode is ControlMode.ATTITUDE:
            q = sp.quat_wxyz
            n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            if n > 1e-6 and n == n:
                self._q_sp = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
            yr = sp.yaw_rate_rad_s
            self._yaw_rate_ff = yr if yr == yr else 0.0
            self._thrust = _clamp01(sp.thrust)
        elif mode is _RATES:
            r = sp.rates_body_rad_s
            self._rates_sp = (
                (r[0], r[1], r[2])
                if r[0] == r[0] and r[1] == r[1] and r[2] == r[2]
                else (0.0, 0.0, 0.0)
            )
            self._thrust = _clamp01(sp.thrust)
        else:  # IDLE
            self._thrust = 0.0
            self._q_sp = est.quat_wxyz
            self._yaw_rate_ff = 0.0
            self._rates_sp = (0.0, 0.0, 0.0)

    def update_inner(
        self, est: Estimate | AttitudeRates, battery_voltage_v: float, dt_s: float
    ) -> Duties6:
        """Attitude + rate loops and the mixer, ~250 Hz -> six duties in [0, 1]."""
        mode = self._mode
        if mode is _IDLE:
            self.rate.reset()
            self._torque = (0.0, 0.0, 0.0)
            if self.armed:
                d = self._gains.spin_arm_duty
                self._duties = (d, d, d, d, d, d)
            else:
                self._duties = _ZERO6
            return self._duties
        if mode is not _RATES:
            self._rates_sp = self.attitude.update(est.quat_wxyz, self._q_sp, self._yaw_rate_ff)
        mixer = self.mixer
        tp, tq, tr = self.rate.update(
            est.rates_body_rad_s,
            self._rates_sp,
            dt_s,
            mixer.rp_scale < 1.0,
            mixer.yaw_scale < 1.0,
        )
        self._torque = (tp, tq, tr)
        ref = self._tref
        self._duties = mixer.mix(
            self._thrust * self._thrust_max_n,
            tp * ref[0],
            tq * ref[1],
            tr * ref[2],
            battery_voltage_v,
            self.failed_motor_mask,
        )
        return self._duties

    # --- read-only views (ATTITUDE_TARGET, LOCAL_POSITION_TARGET, logs) ------------------
    @property
    def mode(self) -> ControlMode:
        return self._mode

    @property
    def attitude_target_quat(self) -> Quat:
        return self._q_sp

    @property
    def thrust_target(self) -> float:
        """Normalised collective thrust 0..1 (1 = all rotors at max speed)."""
        return self._thrust

    @property
    def rates_target(self) -> Vec3:
        return self._rates_sp

    @property
    def torque_target(self) -> Vec3:
        """Normalised (roll, pitch, yaw) torques of the last inner step."""
        return self._torque

    @property
    def velocity_target(self) -> Vec3:
        return self.position.vel_sp

    @property
    def acceleration_target(self) -> Vec3:
        return self.position.acc_sp

    @property
    def yaw_target(self) -> float:
        return self.position.yaw_sp

    @property
    def duties(self) -> Duties6:
        return self._duties

    @property
    def idle_duty(self) -> float:
        """Duty of every motor when armed on the ground (MOT_SPIN_ARM)."""
        return self._gains.spin_arm_duty


def _clamp01(v: float) -> float:
    return 0.0 if not v > 0.0 else (1.0 if v > 1.0 else v)
