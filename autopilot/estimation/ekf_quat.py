"""Quaternion helpers of the navigation EKF, in plain floats (numpy is slower at this size)."""

from __future__ import annotations

import math

from autopilot.msg.estimate import Quat


def quat_to_rot(
    w: float, x: float, y: float, z: float
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Row-major body->earth rotation matrix of a unit quaternion."""
    return (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )


def quat_times_exp(q: Quat, ax: float, ay: float, az: float) -> Quat:
    """q (x) Exp(a): rotate by the body-frame rotation vector a, renormalised."""
    w, x, y, z = q
    ang = math.sqrt(ax * ax + ay * ay + az * az)
    if ang < 1e-9:
        c, s = 1.0, 0.5
    else:
        c, s = math.cos(0.5 * ang), math.sin(0.5 * ang) / ang
    bx, by, bz = s * ax, s * ay, s * az
    rw = w * c - x * bx - y * by - z * bz
    rx = w * bx + x * c + y * bz - z * by
    ry = w * by - x * bz + y * c + z * bx
    rz = w * bz + x * by - y * bx + z * c
    n = 1.0 / math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    return rw * n, rx * n, ry * n, rz * n


def exp_times_quat(ax: float, ay: float, az: float, q: Quat) -> Quat:
    """Exp(a) (x) q: rotate by the earth-frame rotation vector a, renormalised."""
    w, x, y, z = q
    ang = math.sqrt(ax * ax + ay * ay + az * az)
    if ang < 1e-9:
        c, s = 1.0, 0.5
    else:
        c, s = math.cos(0.5 * ang), math.sin(0.5 * ang) / ang
    bx, by, bz = s * ax, s * ay, s * az
    rw = c * w - bx * x - by * y - bz * z
    rx = c * x + bx * w + by * z - bz * y
    ry = c * y - bx * z + by * w + bz * x
    rz = c * z + bx * y - by * x + bz * w
    n = 1.0 / math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    return rw * n, rx * n, ry * n, rz * n
