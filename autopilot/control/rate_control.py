"""Body-rate loop: rate error -> normalised torques (roll, pitch, yaw), thesis U2..U4.

Per axis the law is that of :class:`autopilot.control.pid.PID` (P on error, clamped
integrator, derivative of the measured rate through a first-order low-pass), written out for
three axes in one method because it runs at the inner-loop rate and a Python call per axis
costs more than the arithmetic. When the mixer could not deliver an axis (``rp_limited`` /
``yaw_limited``) its integrator may only shrink, so it does not wind up against saturated
motors. Output is normalised torque in [-1, 1] (see ``MixerGeometry.torque_ref_nm``).
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]


class RateController:
    """``update(rates, rates_sp, dt)`` -> (τ_roll, τ_pitch, τ_yaw), each in [-1, 1]."""

    __slots__ = (
        "_d_tau_s",
        "_dp",
        "_dq",
        "_dr",
        "_have_prev",
        "_ip",
        "_iq",
        "_ir",
        "_kd",
        "_ki",
        "_kp",
        "_lim",
        "_pp",
        "_pq",
        "_pr",
    )

    def __init__(
        self,
        p: Vec3 = (0.15, 0.15, 0.2),
        i: Vec3 = (0.2, 0.2, 0.1),
        d: Vec3 = (0.003, 0.003, 0.0),
        int_lim: Vec3 = (0.3, 0.3, 0.3),
        d_cutoff_hz: float = 30.0,
    ) -> None:
        self._kp = p
        self._ki = i
        self._kd = d
        self._lim = int_lim
        self._d_tau_s = 0.0
        self.set_gains(p, i, d, int_lim, d_cutoff_hz)
        self._ip = self._iq = self._ir = 0.0
        self._dp = self._dq = self._dr = 0.0
        self._pp = self._pq = self._pr = 0.0
        self._have_prev = False

    def set_gains(self, p: Vec3, i: Vec3, d: Vec3, int_lim: Vec3, d_cutoff_hz: float) -> None:
        self._kp = (p[0], p[1], p[2])
        self._ki = (i[0], i[1], i[2])
        self._kd = (d[0], d[1], d[2])
        self._lim = (int_lim[0], int_lim[1], int_lim[2])
        self._d_tau_s = 1.0 / (2.0 * math.pi * d_cutoff_hz) if d_cutoff_hz > 0.0 else 0.0

    def reset(self) -> None:
        self._ip = self._iq = self._ir = 0.0
        self._dp = self._dq = self._dr = 0.0
        self._have_prev = False

    @property
    def integrals(self) -> Vec3:
        return (self._ip, self._iq, self._ir)

    def update(
        self,
        rates: Vec3,
        rates_sp: Vec3,
        dt_s: float,
        rp_limited: bool = False,
        yaw_limited: bool = False,
    ) -> Vec3:
        p, q, r = rates
        ep = rates_sp[0] - p
        eq = rates_sp[1] - q
        er = rates_sp[2] - r
        kp, ki, kd, lim = self._kp, self._ki, self._kd, self._lim
        # derivative of the measured rates, low-passed
        if self._have_prev and dt_s > 0.0:
            a = dt_s / (self._d_tau_s + dt_s)
            inv = 1.0 / dt_s
            self._dp += ((p - self._pp) * inv - self._dp) * a
            self._dq += ((q - self._pq) * inv - self._dq) * a
            self._dr += ((r - self._pr) * inv - self._dr) * a
        self._pp, self._pq, self._pr = p, q, r
        self._have_prev = True
        # integrators: clamped; under mixer saturation they may only shrink
        if dt_s > 0.0:
            ip = self._ip + ki[0] * ep * dt_s
            iq = self._iq + ki[1] * eq * dt_s
            ir = self._ir + ki[2] * er * dt_s
            if rp_limited:
                if abs(ip) > abs(self._ip):
                    ip = self._ip
                if abs(iq) > abs(self._iq):
                    iq = self._iq
            if yaw_limited and abs(ir) > abs(self._ir):
                ir = self._ir
            lp, lq, lr = lim
            self._ip = lp if ip > lp else (-lp if ip < -lp else ip)
            self._iq = lq if iq > lq else (-lq if iq < -lq else iq)
            self._ir = lr if ir > lr else (-lr if ir < -lr else ir)
        tp = kp[0] * ep + self._ip - kd[0] * self._dp
        tq = kp[1] * eq + self._iq - kd[1] * self._dq
        tr = kp[2] * er + self._ir - kd[2] * self._dr
        tp = 1.0 if tp > 1.0 else (-1.0 if tp < -1.0 else tp)
        tq = 1.0 if tq > 1.0 else (-1.0 if tq < -1.0 else tq)
        tr = 1.0 if tr > 1.0 else (-1.0 if tr < -1.0 else tr)
        return (tp, tq, tr)
