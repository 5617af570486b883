"""Position and velocity loops: setpoint -> velocity -> acceleration -> thrust vector ->
attitude target + collective thrust (thesis eq. 3.2–3.15, in PX4's thrust-vector form).

* position -> velocity: P on the position error plus the setpoint's velocity feedforward;
  an axis with a NaN position is velocity-controlled (NaN velocity too: hold still);
  horizontal speed ≤ min(MPC_XY_VEL_MAX, setpoint max_speed), climb/descent clamped.
* velocity -> acceleration: PID per axis (derivative on the measured velocity) plus the
  acceleration feedforward and the drag of the configured airframe at the wanted velocity
  (that velocity taken one attitude lag ahead, ``attitude_lag_s``). As PX4's
  PositionControl::_velocityControl, acc = feedforward + P e + I − D v̇; hexsitl bounds
  the horizontal feedback (P, D) by MPC_ACC_HOR_MAX, while the feedforward, the drag
  compensation and the integrator's trim pass, bounded only by the tilt limit (PX4 limits
  a trajectory's acceleration in the generator, upstream, not here).
* acceleration -> thrust: normalised thrust vector t = (a − g e_z)·T_h/g, T_h = MPC_THR_HOVER
  or, once valid, the hover-thrust estimate (MPC_USE_HTE, hover_thrust_estimator). The vertical
  part is clamped to [THR_MIN, THR_MAX] first; the horizontal part then gets what is left
  within the tilt limit MPC_TILTMAX_AIR (|t_xy| ≤ t_up tan θmax) and within THR_MAX, so a
  tilt-limited vehicle keeps its altitude rather than its lateral acceleration.
* thrust vector + heading -> attitude quaternion (body z opposite the thrust).

Integrators stop on an axis while the limiters above cut that axis in the direction the
error pushes (conditional integration), and while the velocity error exceeds MPC_VEL_I_ZONE
(integrator separation: steps are flown by P/D, trims are learnt near the setpoint).
"""

from __future__ import annotations

import math
from typing import Final

from autopilot.control.gains import Gains
from autopilot.control.pid import PID
from autopilot.msg.setpoint import Setpoint

GRAVITY_M_S2: Final = 9.80665
Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]
_TWO_PI: Final = 2.0 * math.pi
OUTER_DT_S: Final = 0.02
"""Period of the position loops (the vehicle's 50 Hz outer tick)."""


def attitude_lag_s(roll_p_1_s: float, pitch_p_1_s: float, outer_dt_s: float = OUTER_DT_S) -> float:
    """Time from a horizontal thrust-vector setpoint to the tilt that realises it.

    The attitude loop (rate setpoint = P × angle error, the rate loop much faster) is a
    first-order lag of time constant 1 / P; the outer loop's zero-order hold adds half its
    period. At MC_ROLL_P = MC_PITCH_P = 10 /s: 0.1 + 0.01 = 0.11 s (measured on the helix:
    the realised acceleration 5.6° behind at 0.9 rad/s, tan 5.6° / 0.9 = 0.109 s)."""
    k = 0.5 * (roll_p_1_s + pitch_p_1_s)
    return (1.0 / k if k > 0.0 else 0.0) + 0.5 * outer_dt_s


def feedforward_lead_s(
    lag_s: float, vel_d: float, veld_lp_hz: float, outer_dt_s: float = OUTER_DT_S
) -> float:
    """How far ahead a trajectory's horizontal acceleration feedforward is taken so that
    the realised acceleration is the reference's at t, given the attitude lag ``lag_s``.

    The controller flies (1 + D) a_ff - D a_meas: with a_ff = a(t + τ) and a_meas the
    measured acceleration, a(t) seen through the D term's derivative (half a period) and
    low-pass (1 / 2π f), the commanded acceleration leads by τ + D (τ + T_d); it should
    lead by the lag L, so τ = (L - D T_d) / (1 + D). Defaults: T_d = 0.01 + 1 / (2π 5) =
    0.0418 s, τ = (0.11 - 0.2 × 0.0418) / 1.2 = 0.0847 s (a sweep on the helices has its
    best at 0.085 s)."""
    t_d = 0.5 * outer_dt_s + (1.0 / (2.0 * math.pi * veld_lp_hz) if veld_lp_hz > 0.0 else 0.0)
    return max((lag_s - vel_d * t_d) / (1.0 + vel_d), 0.0)


def wrap_pi(a: float) -> float:
    return (a + math.pi) % _TWO_PI - math.pi


def quat_from_body_z_yaw(zx: float, zy: float, zz: float, yaw_rad: float) -> Quat:
    """Body->earth quaternion whose body z axis is the unit vector (zx, zy, zz) (zz > 0) and
    whose body x axis points along the heading ``yaw_rad`` projected on the tilted plane."""
    ycx = -math.sin(yaw_rad)
    ycy = math.cos(yaw_rad)
    # x_B = y_C × z_B, normalised (non-zero since zz > 0)
    xx = ycy * zz
    xy = -ycx * zz
    xz = ycx * zy - ycy * zx
    n = 1.0 / math.sqrt(xx * xx + xy * xy + xz * xz)
    xx *= n
    xy *= n
    xz *= n
    # y_B = z_B × x_B
    yx = zy * xz - zz * xy
    yy = zz * xx - zx * xz
    yz = zx * xy - zy * xx
    # rotation matrix with columns x_B, y_B, z_B -> quaternion (Shepperd's branches)
    tr = xx + yy + zz
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return (0.25 * s, (yz - zy) / s, (zx - xz) / s, (xy - yx) / s)
    if xx > yy and xx > zz:
        s = 2.0 * math.sqrt(1.0 + xx - yy - zz)
        return ((yz - zy) / s, 0.25 * s, (yx + xy) / s, (zx + xz) / s)
    if yy > zz:
        s = 2.0 * math.sqrt(1.0 + yy - xx - zz)
        return ((zx - xz) / s, (yx + xy) / s, 0.25 * s, (zy + yz) / s)
    s = 2.0 * math.sqrt(1.0 + zz - xx - yy)
    return ((xy - yx) / s, (zx + xz) / s, (zy + yz) / s, 0.25 * s)


class PositionController:
    """Outer loops. ``update`` fills ``quat_sp``, ``thrust`` (normalised collective),
    ``thrust_ned`` (normalised vector), ``vel_sp``, ``acc_sp``, ``yaw_sp``, ``yaw_rate_ff``.

    ``drag_lead_s`` (set from the attitude gains) is how far ahead the drag compensation's
    velocity is taken along the acceleration feedforward. ``drag_per_mass_1_s`` is the
    configured airframe's linear drag over its mass; ``hover_thrust`` the thrust that holds
    it in hover (MPC_THR_HOVER until :meth:`set_hover_thrust` gives an estimate)."""

    def __init__(self, gains: Gains, drag_per_mass_1_s: float = 0.0) -> None:
        self._g = gains
        self.drag_per_mass_1_s = drag_per_mass_1_s
        self.hover_thrust = gains.thr_hover
        self._param_hover = gains.thr_hover
        self._pid_x = PID(0.0)
        self._pid_y = PID(0.0)
        self._pid_z = PID(0.0)
        self.set_gains(gains)
        self._lim_x = self._lim_y = self._lim_z = 0.0
        self.yaw_sp = math.nan
        self.yaw_rate_ff = 0.0
        self.vel_sp: Vec3 = (0.0, 0.0, 0.0)
        self.acc_sp: Vec3 = (0.0, 0.0, 0.0)
        self.thrust_ned: Vec3 = (0.0, 0.0, -gains.thr_hover)
        self.thrust = gains.thr_hover
        self.quat_sp: Quat = (1.0, 0.0, 0.0, 0.0)

    def set_gains(self, g: Gains) -> None:
        self._g = g
        if g.thr_hover != self._param_hover:  # MPC_THR_HOVER changed: it replaces the estimate
            self._param_hover = g.thr_hover
            self.set_hover_thrust(g.thr_hover)
        for pid, kp, ki, kd in (
            (self._pid_x, g.xy_vel_p, g.xy_vel_i, g.xy_vel_d),
            (self._pid_y, g.xy_vel_p, g.xy_vel_i, g.xy_vel_d),
            (self._pid_z, g.z_vel_p, g.z_vel_i, g.z_vel_d),
        ):
            pid.set_gains(kp, ki, kd)
            pid.set_d_cutoff(g.veld_lp_hz)
        # an integrator worth more than 1 g of acceleration is windup, never a trim
        self._pid_x.integral_limit = self._pid_y.integral_limit = GRAVITY_M_S2
        self._pid_z.integral_limit = GRAVITY_M_S2
        self.drag_lead_s = attitude_lag_s(g.att_p[0], g.att_p[1])

    def set_hover_thrust(self, hover_thrust: float) -> None:
        """Fly with a new hover thrust without a thrust step (PX4's updateHoverThrust).

        Vertical thrust is t_up = (g − a_z) T_h / g (NED, a_z down); keeping it while T_h
        becomes T_h' needs a_z' = (a_z − g) T_h / T_h' + g, so a_z' − a_z goes into the
        vertical integrator."""
        if not hover_thrust > 0.0:
            raise ValueError(f"hover thrust must be > 0, got {hover_thrust!r}")
        previous = self.hover_thrust
        self.hover_thrust = hover_thrust
        az = self.acc_sp[2]
        pid = self._pid_z
        lim = pid.integral_limit
        i = pid.integral + (az - GRAVITY_M_S2) * previous / hover_thrust + GRAVITY_M_S2 - az
        pid.integral = -lim if i < -lim else (lim if i > lim else i)

    def reset(self, yaw_rad: float = math.nan) -> None:
        """Clear integrators and history; hold ``yaw_rad`` (NaN: the next measured yaw)."""
        self._pid_x.reset()
        self._pid_y.reset()
        self._pid_z.reset()
        self._lim_x = self._lim_y = self._lim_z = 0.0
        self.yaw_sp = yaw_rad
        self.yaw_rate_ff = 0.0

    def update(self, pos: Vec3, vel: Vec3, yaw_rad: float, sp: Setpoint, dt_s: float) -> None:
        g = self._g
        # --- position -> velocity -------------------------------------------------------
        px, py, pz = sp.pos_ned_m
        fx, fy, fz = sp.vel_ned_m_s
        vx = fx if fx == fx else 0.0
        vy = fy if fy == fy else 0.0
        vz = fz if fz == fz else 0.0
        if px == px:
            vx += g.xy_p * (px - pos[0])
        if py == py:
            vy += g.xy_p * (py - pos[1])
        if pz == pz:
            vz += g.z_p * (pz - pos[2])
        vmax = g.xy_vel_max_m_s
        ms = sp.max_speed_m_s
        if ms == ms and 0.0 <= ms < vmax:
            vmax = ms
        v2 = vx * vx + vy * vy
        if v2 > vmax * vmax:
            k = vmax / math.sqrt(v2)
            vx *= k
            vy *= k
        up = sp.max_climb_m_s
        up = up if up == up else g.z_vel_max_up_m_s
        dn = sp.max_descent_m_s
        dn = dn if dn == dn else g.z_vel_max_dn_m_s
        if vz < -up:
            vz = -up
        elif vz > dn:
            vz = dn
        self.vel_sp = (vx, vy, vz)

        # --- velocity -> acceleration ---------------------------------------------------
        ffx, ffy, ffz = sp.acc_ned_m_s2
        # neither position nor velocity commanded horizontally but an acceleration is:
        # fly that acceleration open loop (level descent without a position fix, offboard
        # acceleration setpoints); the horizontal integrators are frozen meanwhile
        acc_only_xy = px != px and py != py and fx != fx and fy != fy and ffx == ffx and ffy == ffy
        ex = vx - vel[0]
        ey = vy - vel[1]
        ez = vz - vel[2]
        # integrators learn trims (wind, hover thrust) from small errors only: a large
        # error is a manoeuvre the P/D terms fly, and integrating it would overshoot
        zone = g.vel_i_zone_m_s
        if acc_only_xy:
            ax = ay = 0.0
            vx = vy = 0.0
        else:
            hold_xy = ex * ex + ey * ey > zone * zone
            ax = self._pid_x.update(ex, vel[0], dt_s, self._lim_x, hold_xy)
            ay = self._pid_y.update(ey, vel[1], dt_s, self._lim_y, hold_xy)
        az = self._pid_z.update(ez, vel[2], dt_s, self._lim_z, ez * ez > zone * zone)
        # air friction of the configured airframe (thesis eq. 2.29, F = -aT V) at the wanted
        # velocity: without it a curved path at speed lags by drag / (Kp Kv) metres
        c = self.drag_per_mass_1_s
        az += c * vz  # collective thrust: no attitude lag, no horizontal limit
        if acc_only_xy:
            fbx = fby = ix = iy = dffx = dffy = 0.0
        else:
            ix = self._pid_x.integral
            iy = self._pid_y.integral
            # feedback: P and D, and the drag of the velocity the position error adds
            fvx = fx if fx == fx else 0.0
            fvy = fy if fy == fy else 0.0
            fbx = ax - ix + c * (vx - fvx)
            fby = ay - iy + c * (vy - fvy)
            # feedforward: the drag at the reference's velocity, taken one attitude lag
            # ahead (v + lag a_ff, when the tilt commanded now is reached), or a circle's
            # drag compensation lags its centripetal force
            lead = self.drag_lead_s
            dffx = c * (fvx + lead * ffx if ffx == ffx else fvx)
            dffy = c * (fvy + lead * ffy if ffy == ffy else fvy)
        # As PX4's _velocityControl, acc = feedforward + P e + I - D v_dot. MPC_ACC_HOR_MAX
        # bounds the horizontal feedback only (what a position or velocity error asks for);
        # feedforward, its drag compensation and the integrator's trim pass, bounded by the
        # tilt limit below (PX4 limits a trajectory's acceleration where it is generated)
        lim_x = lim_y = 0.0
        amax = g.acc_hor_max_m_s2
        fb2 = fbx * fbx + fby * fby
        if fb2 > amax * amax:
            k = amax / math.sqrt(fb2)
            lim_x = 1.0 if fbx > 0.0 else -1.0
            lim_y = 1.0 if fby > 0.0 else -1.0
            fbx *= k
            fby *= k
        ax = fbx + ix + dffx
        ay = fby + iy + dffy
        # acceleration feedforward; scaled by (1 + D) because the D term acts on the
        # measured acceleration, and the wanted acceleration must not be damped away
        kxy = 1.0 if acc_only_xy else 1.0 + g.xy_vel_d
        if ffx == ffx:
            ax += kxy * ffx
        if ffy == ffy:
            ay += kxy * ffy
        if ffz == ffz:
            az += (1.0 + g.z_vel_d) * ffz
        self.acc_sp = (ax, ay, az)

        # --- acceleration -> thrust vector (vertical first) -----------------------------
        scale = self.hover_thrust / GRAVITY_M_S2
        tx = ax * scale
        ty = ay * scale
        t_up = (GRAVITY_M_S2 - az) * scale
        txy = math.sqrt(tx * tx + ty * ty)
        marg = txy if txy < g.thr_xy_marg else g.thr_xy_marg
        up_max = math.sqrt(max(g.thr_max * g.thr_max - marg * marg, 0.0))
        lim_z = 0.0
        if t_up > up_max:
            t_up = up_max
            lim_z = -1.0  # more climb (negative NED error) is not available
        if t_up < g.thr_min:
            t_up = g.thr_min
            lim_z = 1.0
        xy_max = t_up * math.tan(g.tilt_max_rad)
        rest = math.sqrt(max(g.thr_max * g.thr_max - t_up * t_up, 0.0))
        if rest < xy_max:
            xy_max = rest
        if txy > xy_max:
            k = xy_max / txy
            tx *= k
            ty *= k
            txy = xy_max
            lim_x = 1.0 if ax > 0.0 else -1.0
            lim_y = 1.0 if ay > 0.0 else -1.0
        self._lim_x, self._lim_y, self._lim_z = lim_x, lim_y, lim_z
        self.thrust_ned = (tx, ty, -t_up)
        n = math.sqrt(txy * txy + t_up * t_up)
        self.thrust = n

        # --- heading ----------------------------------------------------------------------
        ysp = self.yaw_sp
        if ysp != ysp:
            ysp = yaw_rad
        rate_ff = 0.0
        want = sp.yaw_rad
        if want == want:
            err = wrap_pi(want - ysp)
            step = g.yaw_rate_auto_max_rad_s * dt_s
            if err > step:
                ysp += step
                rate_ff = g.yaw_rate_auto_max_rad_s
            elif err < -step:
                ysp -= step
                rate_ff = -g.yaw_rate_auto_max_rad_s
            else:
                ysp = want
        else:
            yr = sp.yaw_rate_rad_s
            if yr == yr:
                ysp += yr * dt_s
                rate_ff = yr
        self.yaw_sp = wrap_pi(ysp)
        self.yaw_rate_ff = rate_ff
        inv = 1.0 / n
        self.quat_sp = quat_from_body_z_yaw(-tx * inv, -ty * inv, t_up * inv, self.yaw_sp)
