"""6-DOF rigid body of the thesis (eq. 2.37) and its fixed-step RK4 integration.

State: NED position and *earth-frame* velocity, attitude quaternion body->earth, body rates.
The thesis writes the translational equations in the body frame (eq. 2.37a–c,
u' = r v - q w - g s(theta) - aT u / m, ...). Rotated to the earth frame the Coriolis terms
vanish and, because the drag matrix A_T = aT I is isotropic, R (-aT V_air,body) =
-aT (v - v_wind) in earth axes, so the same physics reads

    v' = (0, 0, g) - (F_w / m) R e_z - (aT / m) (v - v_wind)

with R e_z the body z axis in earth axes. This is cheaper and has no Euler singularity.
(The body-frame gravity of eq. 2.17 is m g (-s theta, s phi c theta, c phi c theta); the
x term's sign is verified by the pitched-hover test.) Rotation, eq. 2.37d–f unchanged:

    p' = (Jyy - Jzz)/Jxx q r + M_p/Jxx + (J_P/Jxx) q W_G - (aR/Jxx) p
    q' = (Jzz - Jxx)/Jyy r p + M_q/Jyy - (J_P/Jyy) p W_G - (aR/Jyy) q
    r' = (Jxx - Jyy)/Jzz p q + M_r/Jzz                   - (aR/Jzz) r

and the attitude follows q' = q (x) (0, p, q, r) / 2.

:func:`body_derivative` is the readable statement of these equations; :func:`rk4_step` is
the same arithmetic unrolled over the four RK4 stages (a loop costs ~25 % more in CPython,
and this runs 250 times per simulated second). A unit test holds the two together.
"""

from __future__ import annotations

from autopilot.lib.rotation import Quat, Vec3
from sim.vehicle_params import GRAVITY_M_S2, VehicleParams

RotorInputs = tuple[float, float, float, float, float]
"""(F_w, M_p, M_q, M_r, W_G) as returned by :func:`sim.rotors.rotor_forces`."""

BodyState = tuple[
    float, float, float, float, float, float, float, float, float, float, float, float, float
]
"""(n, e, d, vn, ve, vd, qw, qx, qy, qz, p, q, r)."""

BodyConstants = tuple[
    float, float, float, float, float, float, float, float, float, float, float, float, float, float
]
"""(1/m, aT/m, g, (Jyy-Jzz)/Jxx, 1/Jxx, J_P/Jxx, aR/Jxx, (Jzz-Jxx)/Jyy, 1/Jyy, J_P/Jyy,
aR/Jyy, (Jxx-Jyy)/Jzz, 1/Jzz, aR/Jzz)."""


def body_constants(p: VehicleParams) -> BodyConstants:
    """Precomputed coefficients of eq. 2.37 (computed once per parameter set)."""
    jxx, jyy, jzz, jp = p.jxx_kg_m2, p.jyy_kg_m2, p.jzz_kg_m2, p.rotor_inertia_kg_m2
    return (
        1.0 / p.mass_kg,
        p.drag_lin_n_s_m / p.mass_kg,
        GRAVITY_M_S2,
        (jyy - jzz) / jxx,
        1.0 / jxx,
        jp / jxx,
        p.drag_rot_nm_s / jxx,
        (jzz - jxx) / jyy,
        1.0 / jyy,
        jp / jyy,
        p.drag_rot_nm_s / jyy,
        (jxx - jyy) / jzz,
        1.0 / jzz,
        p.drag_rot_nm_s / jzz,
    )


def body_derivative(
    x: BodyState, u: RotorInputs, k: BodyConstants, wind_ned_m_s: tuple[float, float, float]
) -> BodyState:
    """d/dt of the body state for rotor inputs ``u`` (the equations in the module doc)."""
    inv_m, cv, g, cp1, ijxx, jpx, arx, cq1, ijyy, jpy, ary, cr1, ijzz, arz = k
    _, _, _, vn, ve, vd, qw, qx, qy, qz, p, q, r = x
    fw, mp, mq, mr, wg = u
    a_thrust = fw * inv_m
    # body z axis in earth axes: third column of R(q)
    zn = 2.0 * (qx * qz + qw * qy)
    ze = 2.0 * (qy * qz - qw * qx)
    zd = 1.0 - 2.0 * (qx * qx + qy * qy)
    return (
        vn,
        ve,
        vd,
        -a_thrust * zn - cv * (vn - wind_ned_m_s[0]),
        -a_thrust * ze - cv * (ve - wind_ned_m_s[1]),
        g - a_thrust * zd - cv * (vd - wind_ned_m_s[2]),
        0.5 * (-qx * p - qy * q - qz * r),
        0.5 * (qw * p + qy * r - qz * q),
        0.5 * (qw * q - qx * r + qz * p),
        0.5 * (qw * r + qx * q - qy * p),
        cp1 * q * r + mp * ijxx + jpx * q * wg - arx * p,
        cq1 * r * p + mq * ijyy - jpy * p * wg - ary * q,
        cr1 * p * q + mr * ijzz - arz * r,
    )


def rk4_step(
    pos: Vec3,
    vel: Vec3,
    quat: Quat,
    rates: Vec3,
    u0: RotorInputs,
    u_half: RotorInputs,
    u1: RotorInputs,
    k: BodyConstants,
    wind_ned_m_s: Vec3,
    h: float,
) -> BodyState:
    """One classical RK4 step of length ``h`` with the rotor inputs at t, t + h/2, t + h.

    Stages 2 and 3 both use the mid-step inputs; the rotor speeds come from the exact motor
    solution, so this is RK4 of the coupled system with an exactly solved sub-model. The
    quaternion slopes below are 2 q' (the 1/2 is folded into the step sizes) and the
    quaternion is returned unnormalised (the caller renormalises once per step). Returns
    the new (n, e, d, vn, ve, vd, qw, qx, qy, qz, p, q, r)."""
    inv_m, cv, g, cp1, ijxx, jpx, arx, cq1, ijyy, jpy, ary, cr1, ijzz, arz = k
    inv_m2 = 2.0 * inv_m
    wn, we, wd = wind_ned_m_s
    n0, e0, d0 = pos
    vn0, ve0, vd0 = vel
    qw0, qx0, qy0, qz0 = quat
    p0, q0, r0 = rates
    fw0, mp0, mq0, mr0, wg0 = u0
    fwh, mph, mqh, mrh, wgh = u_half
    fw1, mp1, mq1, mr1, wg1 = u1
    hh = 0.5 * h
    hq = 0.25 * h
    # stage 1: slopes at t
    tw = inv_m2 * fw0
    dvn1 = cv * (wn - vn0) - tw * (qx0 * qz0 + qw0 * qy0)
    dve1 = cv * (we - ve0) - tw * (qy0 * qz0 - qw0 * qx0)
    dvd1 = g + cv * (wd - vd0) - tw * (0.5 - qx0 * qx0 - qy0 * qy0)
    dqw1 = -qx0 * p0 - qy0 * q0 - qz0 * r0
    dqx1 = qw0 * p0 + qy0 * r0 - qz0 * q0
    dqy1 = qw0 * q0 - qx0 * r0 + qz0 * p0
    dqz1 = qw0 * r0 + qx0 * q0 - qy0 * p0
    dp1 = cp1 * q0 * r0 + ijxx * mp0 + jpx * q0 * wg0 - arx * p0
    dq1 = cq1 * r0 * p0 + ijyy * mq0 - jpy * p0 * wg0 - ary * q0
    dr1 = cr1 * p0 * q0 + ijzz * mr0 - arz * r0
    vna = vn0 + hh * dvn1
    vea = ve0 + hh * dve1
    vda = vd0 + hh * dvd1
    qwa = qw0 + hq * dqw1
    qxa = qx0 + hq * dqx1
    qya = qy0 + hq * dqy1
    qza = qz0 + hq * dqz1
    pa = p0 + hh * dp1
    qa = q0 + hh * dq1
    ra = r0 + hh * dr1
    # stage 2: slopes at t + h/2
    tw = inv_m2 * fwh
    dvn2 = cv * (wn - vna) - tw * (qxa * qza + qwa * qya)
    dve2 = cv * (we - vea) - tw * (qya * qza - qwa * qxa)
    dvd2 = g + cv * (wd - vda) - tw * (0.5 - qxa * qxa - qya * qya)
    dqw2 = -qxa * pa - qya * qa - qza * ra
    dqx2 = qwa * pa + qya * ra - qza * qa
    dqy2 = qwa * qa - qxa * ra + qza * pa
    dqz2 = qwa * ra + qxa * qa - qya * pa
    dp2 = cp1 * qa * ra + ijxx * mph + jpx * qa * wgh - arx * pa
    dq2 = cq1 * ra * pa + ijyy * mqh - jpy * pa * wgh - ary * qa
    dr2 = cr1 * pa * qa + ijzz * mrh - arz * ra
    vnb = vn0 + hh * dvn2
    veb = ve0 + hh * dve2
    vdb = vd0 + hh * dvd2
    qwb = qw0 + hq * dqw2
    qxb = qx0 + hq * dqx2
    qyb = qy0 + hq * dqy2
    qzb = qz0 + hq * dqz2
    pb = p0 + hh * dp2
    qb = q0 + hh * dq2
    rb = r0 + hh * dr2
    # stage 3: slopes at t + h/2 (again)
    tw = inv_m2 * fwh
    dvn3 = cv * (wn - vnb) - tw * (qxb * qzb + qwb * qyb)
    dve3 = cv * (we - veb) - tw * (qyb * qzb - qwb * qxb)
    dvd3 = g + cv * (wd - vdb) - tw * (0.5 - qxb * qxb - qyb * qyb)
    dqw3 = -qxb * pb - qyb * qb - qzb * rb
    dqx3 = qwb * pb + qyb * rb - qzb * qb
    dqy3 = qwb * qb - qxb * rb + qzb * pb
    dqz3 = qwb * rb + qxb * qb - qyb * pb
    dp3 = cp1 * qb * rb + ijxx * mph + jpx * qb * wgh - arx * pb
    dq3 = cq1 * rb * pb + ijyy * mqh - jpy * pb * wgh - ary * qb
    dr3 = cr1 * pb * qb + ijzz * mrh - arz * rb
    vnc = vn0 + h * dvn3
    vec = ve0 + h * dve3
    vdc = vd0 + h * dvd3
    qwc = qw0 + hh * dqw3
    qxc = qx0 + hh * dqx3
    qyc = qy0 + hh * dqy3
    qzc = qz0 + hh * dqz3
    pc = p0 + h * dp3
    qc = q0 + h * dq3
    rc = r0 + h * dr3
    # stage 4: slopes at t + h
    tw = inv_m2 * fw1
    dvn4 = cv * (wn - vnc) - tw * (qxc * qzc + qwc * qyc)
    dve4 = cv * (we - vec) - tw * (qyc * qzc - qwc * qxc)
    dvd4 = g + cv * (wd - vdc) - tw * (0.5 - qxc * qxc - qyc * qyc)
    dqw4 = -qxc * pc - qyc * qc - qzc * rc
    dqx4 = qwc * pc + qyc * rc - qzc * qc
    dqy4 = qwc * qc - qxc * rc + qzc * pc
    dqz4 = qwc * rc + qxc * qc - qyc * pc
    dp4 = cp1 * qc * rc + ijxx * mp1 + jpx * qc * wg1 - arx * pc
    dq4 = cq1 * rc * pc + ijyy * mq1 - jpy * pc * wg1 - ary * qc
    dr4 = cr1 * pc * qc + ijzz * mr1 - arz * rc

    h6 = h / 6.0
    h12 = h / 12.0
    return (
        n0 + h6 * (vn0 + 2.0 * (vna + vnb) + vnc),
        e0 + h6 * (ve0 + 2.0 * (vea + veb) + vec),
        d0 + h6 * (vd0 + 2.0 * (vda + vdb) + vdc),
        vn0 + h6 * (dvn1 + 2.0 * (dvn2 + dvn3) + dvn4),
        ve0 + h6 * (dve1 + 2.0 * (dve2 + dve3) + dve4),
        vd0 + h6 * (dvd1 + 2.0 * (dvd2 + dvd3) + dvd4),
        qw0 + h12 * (dqw1 + 2.0 * (dqw2 + dqw3) + dqw4),
        qx0 + h12 * (dqx1 + 2.0 * (dqx2 + dqx3) + dqx4),
        qy0 + h12 * (dqy1 + 2.0 * (dqy2 + dqy3) + dqy4),
        qz0 + h12 * (dqz1 + 2.0 * (dqz2 + dqz3) + dqz4),
        p0 + h6 * (dp1 + 2.0 * (dp2 + dp3) + dp4),
        q0 + h6 * (dq1 + 2.0 * (dq2 + dq3) + dq4),
        r0 + h6 * (dr1 + 2.0 * (dr2 + dr3) + dr4),
    )
