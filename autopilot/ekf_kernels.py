"""The EKF's covariance arithmetic: prediction P <- F P F^T + Q and one scalar update.

numpy: a 16 x 16 matmul pair and vector ops. On these machines every numpy call costs
1-3 us of overhead, so a prediction is ~9 us and a scalar update ~10 us. A compiled kernel
(numba was tried: ~1 us per call, but +0.9 s of start-up for its import and cache) is the
next step once the EKF is wired in and the benchmark asks for it.

F = I + G, where G is nonzero only in dp/dv (I dt), dv/dtheta (-[dv_n]x), dv/dba (-R dt)
and dtheta/dbg (-R dt); the kernels take R, dv_n and dt instead of F.
"""

from __future__ import annotations

import numpy as np

N = 16


def _f_index() -> np.ndarray:
    def flat(r0: int, c0: int) -> list[int]:
        return [(r0 + i) * N + c0 + j for i in range(3) for j in range(3)]

    return np.array([i * N + 3 + i for i in range(3)] + flat(3, 6) + flat(3, 12) + flat(6, 9))


_F_IDX = _f_index()


class NumpyKernels:
    """Vectorised numpy kernels (the fallback)."""

    def __init__(self) -> None:
        self._F = np.eye(N)
        self._F_flat = self._F.reshape(-1)  # a view: writes land in F
        self._q_of: np.ndarray | None = None
        self._q_mat = np.zeros((N, N))

    def predict(self, P: np.ndarray, r: tuple[float, ...], dvn: tuple[float, float, float],
                dt: float, q_diag: np.ndarray) -> np.ndarray:  # fmt: skip
        """F P F^T + diag(q) (a new array); r is R row-major, dvn the NED velocity step."""
        nx, ny, nz = dvn
        m = tuple(-x * dt for x in r)
        self._F_flat[_F_IDX] = (dt, dt, dt, 0.0, nz, -ny, -nz, 0.0, nx, ny, -nx, 0.0, *m, *m)
        if q_diag is not self._q_of:  # adding a 16 x 16 array beats a fancy-index add
            self._q_mat = np.diag(q_diag)
            self._q_of = q_diag
        F = self._F
        out = F @ P @ F.T
        out += self._q_mat
        return out

    @staticmethod
    def fuse(P: np.ndarray, dx: np.ndarray, idx: tuple[int, ...], coef: tuple[float, ...],
             nu: float, r: float) -> None:  # fmt: skip
        """Scalar update with H = sum coef_k e_idx_k, in place on P and on the summed
        correction dx (the innovation is first corrected for what dx already holds)."""
        ph = P[:, idx[0]] * coef[0]
        for i, c in zip(idx[1:], coef[1:], strict=True):
            ph += P[:, i] * c
        s = r
        for i, c in zip(idx, coef, strict=True):
            s += c * ph.item(i)
            nu -= c * dx.item(i)
        k = ph * (1.0 / s)
        P -= np.multiply.outer(k, ph)
        dx += k * nu
