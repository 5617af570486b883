"""The EKF's covariance arithmetic: prediction P <- F P F^T + Q and one scalar update.

Two implementations with one interface (both update P and dx in place):

* ``autopilot.estimation._ekfkernels`` (C, built by setup.py when a compiler is there): uses the
  sparsity of F; ~0.6 us per prediction and ~0.4 us per scalar update.
* :class:`NumpyKernels`, the fallback and reference: a 16 x 16 matmul pair and vector ops;
  on these machines every numpy call costs 1-3 us of overhead, so a prediction is ~12 us
  and a scalar update ~10 us. (numba was tried: ~1 us per call, but +0.9 s of start-up.)

Both keep P's variances >= 1e-12 and P symmetric (C after every prediction, numpy every
16th, where it costs ~15 us); they agree to rounding (tests/unit/test_ekf_kernels.py).

F = I + G, where G is nonzero only in dp/dv (I dt), dv/dtheta (-[dv_n]x), dv/dba (-R dt)
and dtheta/dbg (-R dt); the kernels take R, dv_n and dt instead of F.
"""

from __future__ import annotations

from typing import Final, Protocol

import numpy as np

from autopilot.lib.accelerators import unavailable

N: Final = 16


def _f_index() -> np.ndarray:
    def flat(r0: int, c0: int) -> list[int]:
        return [(r0 + i) * N + c0 + j for i in range(3) for j in range(3)]

    return np.array([i * N + 3 + i for i in range(3)] + flat(3, 6) + flat(3, 12) + flat(6, 9))


_F_IDX = _f_index()
_DIAG = np.arange(N) * (N + 1)
MIN_VARIANCE: Final = 1e-12


class Kernels(Protocol):
    def predict(self, P: np.ndarray, r: tuple[float, ...], dvn: tuple[float, float, float],
                dt: float, q_diag: np.ndarray) -> list[float]: ...  # fmt: skip

    def fuse(self, P: np.ndarray, dx: np.ndarray, idx: tuple[int, ...],
             coef: tuple[float, ...], nu: float, r: float) -> None: ...  # fmt: skip

    def diag(self, P: np.ndarray) -> list[float]: ...


class NumpyKernels:
    """Vectorised numpy kernels (the fallback)."""

    def __init__(self) -> None:
        self._F = np.eye(N)
        self._F_flat = self._F.reshape(-1)  # a view: writes land in F
        self._q_of: np.ndarray | None = None
        self._q_mat = np.zeros((N, N))
        self._n = 0

    def predict(self, P: np.ndarray, r: tuple[float, ...], dvn: tuple[float, float, float],
                dt: float, q_diag: np.ndarray) -> list[float]:  # fmt: skip
        """P <- F P F^T + diag(q), symmetrised; r is R row-major, dvn the NED velocity step.
        Returns the variances (the diagonal) as floats."""
        nx, ny, nz = dvn
        m = tuple(-x * dt for x in r)
        self._F_flat[_F_IDX] = (dt, dt, dt, 0.0, nz, -ny, -nz, 0.0, nx, ny, -nx, 0.0, *m, *m)
        if q_diag is not self._q_of:  # adding a 16 x 16 array beats a fancy-index add
            self._q_mat = np.diag(q_diag)
            self._q_of = q_diag
        F = self._F
        out = F @ P @ F.T
        out += self._q_mat
        self._n += 1
        if self._n % 16 == 0:  # symmetrising costs ~15 us here: every 16th prediction
            out += out.T
            out *= 0.5
        flat = out.reshape(-1)
        d = flat[_DIAG]
        if d.min() < MIN_VARIANCE:
            flat[_DIAG] = np.maximum(d, MIN_VARIANCE)
        P[...] = out
        return flat[_DIAG].tolist()

    @staticmethod
    def diag(P: np.ndarray) -> list[float]:
        return P.reshape(-1)[_DIAG].tolist()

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


def compiled_kernels() -> Kernels | None:
    """The C kernels when the extension is built, else None (an error when required)."""
    try:
        from autopilot.estimation import _ekfkernels  # type: ignore[attr-defined]
    except ImportError as exc:
        unavailable("autopilot.estimation._ekfkernels", f"not built: {exc}")
        return None
    if _ekfkernels.N != N:  # a stale build: never trust its layout
        unavailable("autopilot.estimation._ekfkernels", f"state size {_ekfkernels.N} != {N}")
        return None
    return _ekfkernels


def default_kernels() -> Kernels:
    """C when available (the ``HEXSITL_EKF_NUMPY=1`` environment variable forces numpy)."""
    import os

    if os.environ.get("HEXSITL_EKF_NUMPY") != "1":
        c = compiled_kernels()
        if c is not None:
            return c
    return NumpyKernels()
