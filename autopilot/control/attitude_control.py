"""Attitude loop: quaternion error -> body-rate setpoints (thesis eq. 3.16–3.21, P part).

Tilt is corrected before heading, as in PX4's reduced-attitude controller: the target is
split into the shortest rotation that aligns the thrust axis (body z) with the wanted one,
and a rotation about that axis; only a ``yaw_weight`` share of the heading error is mixed in
with the tilt, and the yaw gain is divided by that share so heading still converges at
MC_YAW_P. A multirotor's yaw authority is small, so a big heading error never costs tilt.
All quaternions are body->earth (w, x, y, z), math in plain floats.
"""

from __future__ import annotations

import math

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


class AttitudeController:
    """``update(q, q_sp, yaw_rate_ff)`` -> body rates (rad/s), each within ±rate_max."""

    __slots__ = ("_kp", "_kq", "_kr", "_max_p", "_max_q", "_max_r", "_yaw_w")

    def __init__(
        self,
        gains_rpy: Vec3 = (6.5, 6.5, 2.8),
        yaw_weight: float = 0.4,
        rate_max_rad_s: Vec3 = (3.84, 3.84, 3.49),
    ) -> None:
        self._kp = self._kq = self._kr = self._yaw_w = 0.0
        self._max_p = self._max_q = self._max_r = 0.0
        self.set_gains(gains_rpy, yaw_weight, rate_max_rad_s)

    def set_gains(self, gains_rpy: Vec3, yaw_weight: float, rate_max_rad_s: Vec3) -> None:
        self._yaw_w = min(max(yaw_weight, 0.0), 1.0)
        self._kp, self._kq = gains_rpy[0], gains_rpy[1]
        # the weighted target carries only yaw_w of the heading error: compensate in the gain
        self._kr = gains_rpy[2] / self._yaw_w if self._yaw_w > 1e-4 else 0.0
        self._max_p, self._max_q, self._max_r = rate_max_rad_s

    def update(self, q: Quat, q_sp: Quat, yaw_rate_ff_rad_s: float = 0.0) -> Vec3:
        w, x, y, z = q
        dw, dx, dy, dz = q_sp
        # thrust axes (body z in earth) of the current and the wanted attitude
        ezx = 2.0 * (x * z + w * y)
        ezy = 2.0 * (y * z - w * x)
        ezz = 1.0 - 2.0 * (x * x + y * y)
        edx = 2.0 * (dx * dz + dw * dy)
        edy = 2.0 * (dy * dz - dw * dx)
        edz = 1.0 - 2.0 * (dx * dx + dy * dy)
        # shortest rotation (earth frame) taking ez to ed: (1 + ez·ed, ez × ed), normalised
        rw = 1.0 + ezx * edx + ezy * edy + ezz * edz
        rx = ezy * edz - ezz * edy
        ry = ezz * edx - ezx * edz
        rz = ezx * edy - ezy * edx
        n2 = rw * rw + rx * rx + ry * ry + rz * rz
        if rw > 1e-5 and n2 > 1e-12:
            inv = 1.0 / math.sqrt(n2)
            rw *= inv
            rx *= inv
            ry *= inv
            rz *= inv
            # reduced target: current attitude, tilted onto the wanted thrust axis
            tw = rw * w - rx * x - ry * y - rz * z
            tx = rw * x + rx * w + ry * z - rz * y
            ty = rw * y - rx * z + ry * w + rz * x
            tz = rw * z + rx * y - ry * x + rz * w
            # the rest of the target is a rotation about body z: conj(t) * q_sp = (mw,0,0,mz)
            mw = tw * dw + tx * dx + ty * dy + tz * dz
            mz = tw * dz - tx * dy + ty * dx - tz * dw
            if mw < 0.0:
                mw = -mw
                mz = -mz
            half = math.atan2(mz, mw) * self._yaw_w
            cw = math.cos(half)
            cz = math.sin(half)
            # weighted target: t * (cw, 0, 0, cz)
            aw = tw * cw - tz * cz
            ax = tx * cw + ty * cz
            ay = ty * cw - tx * cz
            az = tz * cw + tw * cz
        else:  # thrust axis to be flipped by ~180°: no meaningful split, go straight
            aw, ax, ay, az = dw, dx, dy, dz
        # error quaternion conj(q) * target, in the body frame
        ew = w * aw + x * ax + y * ay + z * az
        ex = w * ax - x * aw - y * az + z * ay
        ey = w * ay + x * az - y * aw - z * ax
        ez = w * az - x * ay + y * ax - z * aw
        k = 2.0 if ew >= 0.0 else -2.0
        p = k * ex * self._kp
        qr = k * ey * self._kq
        r = k * ez * self._kr
        if yaw_rate_ff_rad_s != 0.0:  # earth-z yaw rate seen in the body frame
            p += 2.0 * (x * z - w * y) * yaw_rate_ff_rad_s
            qr += 2.0 * (y * z + w * x) * yaw_rate_ff_rad_s
            r += ezz * yaw_rate_ff_rad_s
        mp, mq, mr = self._max_p, self._max_q, self._max_r
        p = mp if p > mp else (-mp if p < -mp else p)
        qr = mq if qr > mq else (-mq if qr < -mq else qr)
        r = mr if r > mr else (-mr if r < -mr else r)
        return (p, qr, r)
