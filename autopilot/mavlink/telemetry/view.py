"""What telemetry may read: the flight stack's own state, as read-only interfaces.

Telemetry reports what the autopilot knows, never simulator truth. These protocols list
everything the builders read: the estimate, the sensor messages the stack received, the
commander's state, the controller's outputs and setpoints, the estimator's diagnostics,
the stack's own checks (vibration, motor-failure mask) and the battery. The composition
root (``autopilot.sitl.telemetry_adapter``) implements :class:`TelemetryView` over the
running stack; tests implement it with plain objects, with no vehicle and no ``sim``.
"""

from __future__ import annotations

from typing import Protocol

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.estimate import Estimate, Quat, Vec3
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample
from autopilot.msg.setpoint import Setpoint


class CommanderView(Protocol):
    """The commander's state (mode, arming, home, mission progress) and its arming checks."""

    @property
    def armed(self) -> bool: ...
    @property
    def base_mode(self) -> int: ...
    @property
    def custom_mode(self) -> int: ...
    @property
    def main_mode(self) -> int: ...
    @property
    def sub_mode(self) -> int: ...
    @property
    def system_status(self) -> int: ...
    @property
    def landed_state(self) -> int: ...
    @property
    def home_valid(self) -> bool: ...
    @property
    def home_ned_m(self) -> Vec3: ...
    @property
    def home_lat_deg(self) -> float: ...
    @property
    def home_lon_deg(self) -> float: ...
    @property
    def home_alt_m(self) -> float: ...
    @property
    def mission_seq_current(self) -> int: ...
    @property
    def mission_total(self) -> int: ...
    @property
    def mission_state(self) -> int: ...

    def arming_refusal(self, est: Estimate, now_us: int) -> str | None:
        """Why arming is refused now, None when it would be accepted (PREARM_CHECK)."""
        ...


class ControllerView(Protocol):
    """The control cascade's outputs and targets, and the motors it allocates around."""

    @property
    def attitude_target_quat(self) -> Quat: ...
    @property
    def rates_target(self) -> Vec3: ...
    @property
    def thrust_target(self) -> float:
        """Normalised collective thrust 0..1."""
        ...

    @property
    def failed_motor_mask(self) -> int:
        """Motors the motor-failure detector declared failed (bit i = motor i + 1)."""
        ...


class EkfStatusView(Protocol):
    """Innovation test ratios (> 1: rejected) and the GNSS aiding state."""

    @property
    def pos_horiz_ratio(self) -> float: ...
    @property
    def pos_vert_ratio(self) -> float: ...
    @property
    def vel_ratio(self) -> float: ...
    @property
    def mag_ratio(self) -> float: ...
    @property
    def gnss_aiding(self) -> bool: ...


class EstimatorView(Protocol):
    """The estimator's diagnostics (None from both in truth mode: no filter runs)."""

    def status(self) -> EkfStatusView | None: ...

    def variances(self) -> tuple[float, ...] | None:
        """Error-state variances: position NED (m^2), velocity NED (m^2/s^2), attitude
        error about N, E, D (rad^2), then the biases."""
        ...


class WindView(Protocol):
    """The stack's horizontal wind estimate."""

    @property
    def valid(self) -> bool: ...
    @property
    def wind_ned_m_s(self) -> Vec3: ...
    @property
    def variability_m_s(self) -> float: ...

    def accuracy_m_s(self, evh_m_s: float) -> float: ...


class VibrationView(Protocol):
    """Vibration levels from the accelerometer samples the stack received."""

    @property
    def vibration_m_s2(self) -> Vec3:
        """Per-axis RMS of the high-passed specific force (m/s^2)."""
        ...

    @property
    def clipping(self) -> int:
        """Accelerometer samples at the sensor's full scale so far."""
        ...


class BatteryView(Protocol):
    """The battery as the stack reports it (a battery monitor/estimator plugs in here)."""

    @property
    def voltage_v(self) -> float: ...
    @property
    def current_a(self) -> float: ...
    @property
    def consumed_mah(self) -> float: ...
    @property
    def cells(self) -> int: ...

    def remaining_frac(self) -> float:
        """State of charge 0..1."""
        ...


class TelemetryView(Protocol):
    """Everything :class:`~autopilot.mavlink.telemetry.VehicleTelemetry` reads."""

    @property
    def sysid(self) -> int: ...
    @property
    def origin(self) -> GeoOrigin:
        """Where NED (0, 0, 0) is: the a-priori origin of the estimate."""
        ...

    @property
    def now_us(self) -> int: ...
    def estimate(self) -> Estimate:
        """The newest estimate (a call, not a property: the hot streams' one lookup)."""
        ...

    @property
    def imu(self) -> ImuSample:
        """The newest IMU sample the stack received."""
        ...

    @property
    def baro(self) -> BaroSample: ...
    @property
    def mag(self) -> MagSample: ...
    @property
    def gnss(self) -> GnssFix | None:
        """The newest fix the receiver delivered (None before the first)."""
        ...

    @property
    def setpoint(self) -> Setpoint: ...
    @property
    def actuator_duty(self) -> tuple[float, ...]:
        """The mixer's normalised motor commands 0..1, as sent to the ESCs."""
        ...

    @property
    def commander(self) -> CommanderView: ...
    @property
    def controller(self) -> ControllerView: ...
    @property
    def estimator(self) -> EstimatorView: ...
    @property
    def wind(self) -> WindView: ...
    @property
    def vibration(self) -> VibrationView: ...
    @property
    def battery(self) -> BatteryView: ...

    def param(self, name: str) -> float:
        """A parameter's current value (battery thresholds)."""
        ...
