"""Parameters of the control cascade (PX4 names and meanings) and their SI snapshot.

Defaults are PX4's except where the default vehicle (sim.vehicle_params.DEFAULT_VEHICLE, a
2.02 kg Typhoon-H480-class hexacopter, thrust-to-weight 2, linear drag 1 N s/m) flies
better with others; tuned in closed loop with the plant (tests/unit/test_control_closed_loop):
MPC_XY_P 1.2 (PX4 0.95), MPC_XY_VEL_P_ACC 3.5 (1.8), MPC_XY_VEL_I_ACC 2.0 (0.4: too slow
against wind), MPC_Z_P 1.5 (1.0), MC_ROLL_P/MC_PITCH_P 10 (6.5), MC_PITCHRATE_P 0.2 (0.15:
pitch has 0.64x roll's authority per unit torque over inertia), MC_YAWRATE_P 0.4 (0.2).
MPC_VEL_I_ZONE is hexsitl's own. ``MPC_THR_HOVER`` (read here into ``Gains.thr_hover``) is
an airframe parameter, declared with the CA_* ones in ``autopilot.control.airframe_params``.

Normalised torque 1 (the rate loop's output unit) is the moment with the rotors on one side
of the axis at full thrust and the others stopped (see ``MixerGeometry.torque_ref_nm``), so
MC_*RATE_* gains are dimensionless per rad/s like PX4's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control import airframe_params, hover_thrust_estimator
from autopilot.params.registry import ParamDef, ParamStore

PARAMS: tuple[ParamDef, ...] = (
    # --- position / velocity (mc_pos_control) -------------------------------------------
    ParamDef(
        "MPC_XY_P",
        1.2,
        0.0,
        5.0,
        "1/s",
        "Horizontal position gain: corrective velocity in m/s per m of position error",
    ),
    ParamDef(
        "MPC_XY_VEL_P_ACC",
        3.5,
        0.1,
        20.0,
        "1/s",
        "Horizontal velocity P: acceleration in m/s^2 per m/s of velocity error",
    ),
    ParamDef(
        "MPC_XY_VEL_I_ACC",
        2.0,
        0.0,
        60.0,
        "1/s^2",
        "Horizontal velocity I: acceleration per m of integrated velocity error",
    ),
    ParamDef(
        "MPC_XY_VEL_D_ACC",
        0.2,
        0.0,
        2.0,
        "",
        "Horizontal velocity D: acceleration per m/s^2 of measured acceleration",
    ),
    ParamDef(
        "MPC_Z_P",
        1.5,
        0.1,
        5.0,
        "1/s",
        "Vertical position gain: corrective climb rate in m/s per m of altitude error",
    ),
    ParamDef(
        "MPC_Z_VEL_P_ACC",
        4.0,
        0.5,
        15.0,
        "1/s",
        "Vertical velocity P: acceleration in m/s^2 per m/s of climb-rate error",
    ),
    ParamDef(
        "MPC_Z_VEL_I_ACC",
        2.0,
        0.0,
        10.0,
        "1/s^2",
        "Vertical velocity I: acceleration per m of integrated climb-rate error",
    ),
    ParamDef(
        "MPC_Z_VEL_D_ACC",
        0.0,
        0.0,
        2.0,
        "",
        "Vertical velocity D: acceleration per m/s^2 of measured vertical acceleration",
    ),
    ParamDef(
        "MPC_VEL_I_ZONE",
        1.0,
        0.1,
        20.0,
        "m/s",
        "Velocity error above which the velocity integrators hold (integrator separation)",
    ),
    ParamDef(
        "MPC_VELD_LP",
        5.0,
        0.0,
        10.0,
        "Hz",
        "Low-pass cut-off of the velocity derivative used by the D terms (0: none)",
    ),
    ParamDef(
        "MPC_XY_VEL_MAX",
        12.0,
        0.0,
        20.0,
        "m/s",
        "Maximum horizontal velocity the position controller commands",
    ),
    ParamDef(
        "MPC_XY_CRUISE",
        5.0,
        0.5,
        20.0,
        "m/s",
        "Default horizontal speed in missions (when the mission sets none)",
    ),
    ParamDef("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "m/s", "Maximum climb rate"),
    ParamDef("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "m/s", "Maximum descent rate"),
    ParamDef(
        "MPC_TILTMAX_AIR",
        45.0,
        20.0,
        89.0,
        "deg",
        "Maximum tilt in the air (thesis limit 45 deg); vertical thrust is kept first",
    ),
    ParamDef(
        "MPC_THR_MIN",
        0.12,
        0.05,
        0.5,
        "norm",
        "Minimum collective thrust in position/velocity control",
    ),
    ParamDef(
        "MPC_THR_MAX",
        1.0,
        0.0,
        1.0,
        "norm",
        "Maximum collective thrust in position/velocity control",
    ),
    ParamDef(
        "MPC_THR_XY_MARG",
        0.3,
        0.0,
        0.5,
        "norm",
        "Thrust kept for horizontal control when the vertical thrust saturates",
    ),
    ParamDef(
        "MPC_ACC_HOR_MAX",
        5.0,
        2.0,
        15.0,
        "m/s^2",
        "Maximum horizontal acceleration the position controller commands",
    ),
    ParamDef("MPC_LAND_SPEED", 0.7, 0.2, 2.0, "m/s", "Descent rate in the last phase of landing"),
    ParamDef("MPC_TKO_SPEED", 1.5, 0.5, 5.0, "m/s", "Climb rate during takeoff"),
    ParamDef(
        "MPC_YAWRAUTO_MAX",
        45.0,
        5.0,
        360.0,
        "deg/s",
        "Maximum yaw rate of the heading setpoint in auto modes",
    ),
    # --- attitude (mc_att_control) ------------------------------------------------------
    ParamDef("MC_ROLL_P", 10.0, 0.0, 12.0, "1/s", "Roll angle gain: roll rate per rad of error"),
    ParamDef("MC_PITCH_P", 10.0, 0.0, 12.0, "1/s", "Pitch angle gain: pitch rate per rad of error"),
    ParamDef("MC_YAW_P", 2.8, 0.0, 5.0, "1/s", "Yaw angle gain: yaw rate per rad of error"),
    ParamDef(
        "MC_YAW_WEIGHT",
        0.4,
        0.0,
        1.0,
        "",
        "Share of the yaw error corrected together with tilt (tilt is prioritised)",
    ),
    ParamDef("MC_ROLLRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "Maximum roll rate setpoint"),
    ParamDef("MC_PITCHRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "Maximum pitch rate setpoint"),
    ParamDef("MC_YAWRATE_MAX", 200.0, 0.0, 1800.0, "deg/s", "Maximum yaw rate setpoint"),
    # --- body rates (mc_rate_control) ---------------------------------------------------
    ParamDef("MC_ROLLRATE_P", 0.15, 0.01, 0.5, "s/rad", "Roll rate P: torque per rad/s"),
    ParamDef("MC_ROLLRATE_I", 0.2, 0.0, 1.0, "1/rad", "Roll rate I: torque per rad"),
    ParamDef("MC_ROLLRATE_D", 0.003, 0.0, 0.01, "s^2/rad", "Roll rate D: torque per rad/s^2"),
    ParamDef("MC_RR_INT_LIM", 0.3, 0.0, 1.0, "norm", "Roll rate integrator limit"),
    ParamDef("MC_PITCHRATE_P", 0.2, 0.01, 0.6, "s/rad", "Pitch rate P: torque per rad/s"),
    ParamDef("MC_PITCHRATE_I", 0.2, 0.0, 1.0, "1/rad", "Pitch rate I: torque per rad"),
    ParamDef("MC_PITCHRATE_D", 0.003, 0.0, 0.01, "s^2/rad", "Pitch rate D: torque per rad/s^2"),
    ParamDef("MC_PR_INT_LIM", 0.3, 0.0, 1.0, "norm", "Pitch rate integrator limit"),
    ParamDef("MC_YAWRATE_P", 0.4, 0.0, 2.0, "s/rad", "Yaw rate P: torque per rad/s"),
    ParamDef("MC_YAWRATE_I", 0.1, 0.0, 2.0, "1/rad", "Yaw rate I: torque per rad"),
    ParamDef("MC_YAWRATE_D", 0.0, 0.0, 0.1, "s^2/rad", "Yaw rate D: torque per rad/s^2"),
    ParamDef("MC_YR_INT_LIM", 0.3, 0.0, 1.0, "norm", "Yaw rate integrator limit"),
    ParamDef(
        "IMU_DGYRO_CUTOFF",
        30.0,
        0.0,
        125.0,
        "Hz",
        "Low-pass cut-off of the rate derivative used by the D terms (0: none)",
    ),
    # --- motors -------------------------------------------------------------------------
    ParamDef(
        "MOT_SPIN_ARM",
        0.12,
        0.0,
        0.3,
        "duty",
        "ESC duty of every motor while armed on the ground (well below lift-off)",
    ),
)


@dataclass(frozen=True, slots=True)
class Gains:
    """A snapshot of the parameters above in SI units (rad, rad/s), read once per change."""

    xy_p: float
    xy_vel_p: float
    xy_vel_i: float
    xy_vel_d: float
    z_p: float
    z_vel_p: float
    z_vel_i: float
    z_vel_d: float
    veld_lp_hz: float
    vel_i_zone_m_s: float
    xy_vel_max_m_s: float
    xy_cruise_m_s: float
    z_vel_max_up_m_s: float
    z_vel_max_dn_m_s: float
    tilt_max_rad: float
    thr_hover: float
    thr_min: float
    thr_max: float
    thr_xy_marg: float
    acc_hor_max_m_s2: float
    land_speed_m_s: float
    tko_speed_m_s: float
    yaw_rate_auto_max_rad_s: float
    att_p: tuple[float, float, float]
    yaw_weight: float
    rate_max_rad_s: tuple[float, float, float]
    rate_p: tuple[float, float, float]
    rate_i: tuple[float, float, float]
    rate_d: tuple[float, float, float]
    rate_int_lim: tuple[float, float, float]
    rate_d_cutoff_hz: float
    spin_arm_duty: float

    @classmethod
    def from_store(cls, ps: ParamStore) -> Gains:
        g = ps.get
        rad = math.radians
        return cls(
            xy_p=g("MPC_XY_P"),
            xy_vel_p=g("MPC_XY_VEL_P_ACC"),
            xy_vel_i=g("MPC_XY_VEL_I_ACC"),
            xy_vel_d=g("MPC_XY_VEL_D_ACC"),
            z_p=g("MPC_Z_P"),
            z_vel_p=g("MPC_Z_VEL_P_ACC"),
            z_vel_i=g("MPC_Z_VEL_I_ACC"),
            z_vel_d=g("MPC_Z_VEL_D_ACC"),
            veld_lp_hz=g("MPC_VELD_LP"),
            vel_i_zone_m_s=g("MPC_VEL_I_ZONE"),
            xy_vel_max_m_s=g("MPC_XY_VEL_MAX"),
            xy_cruise_m_s=g("MPC_XY_CRUISE"),
            z_vel_max_up_m_s=g("MPC_Z_VEL_MAX_UP"),
            z_vel_max_dn_m_s=g("MPC_Z_VEL_MAX_DN"),
            tilt_max_rad=rad(g("MPC_TILTMAX_AIR")),
            thr_hover=g("MPC_THR_HOVER"),
            thr_min=g("MPC_THR_MIN"),
            thr_max=g("MPC_THR_MAX"),
            thr_xy_marg=g("MPC_THR_XY_MARG"),
            acc_hor_max_m_s2=g("MPC_ACC_HOR_MAX"),
            land_speed_m_s=g("MPC_LAND_SPEED"),
            tko_speed_m_s=g("MPC_TKO_SPEED"),
            yaw_rate_auto_max_rad_s=rad(g("MPC_YAWRAUTO_MAX")),
            att_p=(g("MC_ROLL_P"), g("MC_PITCH_P"), g("MC_YAW_P")),
            yaw_weight=g("MC_YAW_WEIGHT"),
            rate_max_rad_s=(
                rad(g("MC_ROLLRATE_MAX")),
                rad(g("MC_PITCHRATE_MAX")),
                rad(g("MC_YAWRATE_MAX")),
            ),
            rate_p=(g("MC_ROLLRATE_P"), g("MC_PITCHRATE_P"), g("MC_YAWRATE_P")),
            rate_i=(g("MC_ROLLRATE_I"), g("MC_PITCHRATE_I"), g("MC_YAWRATE_I")),
            rate_d=(g("MC_ROLLRATE_D"), g("MC_PITCHRATE_D"), g("MC_YAWRATE_D")),
            rate_int_lim=(g("MC_RR_INT_LIM"), g("MC_PR_INT_LIM"), g("MC_YR_INT_LIM")),
            rate_d_cutoff_hz=g("IMU_DGYRO_CUTOFF"),
            spin_arm_duty=g("MOT_SPIN_ARM"),
        )


def control_store() -> ParamStore:
    """A store holding only the control parameters: gains, airframe and hover-thrust
    estimator (tests and tools that need no more)."""
    return ParamStore(PARAMS + airframe_params.PARAMS + hover_thrust_estimator.PARAMS)
