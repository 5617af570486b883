"""The EKF's C covariance kernels agree with the numpy reference (and refuse bad input)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.estimation.ekf_kernels import N, NumpyKernels, compiled_kernels

C = compiled_kernels()
needs_c = pytest.mark.skipif(C is None, reason="C extension not built (no compiler)")


def random_covariance(rng: np.random.Generator) -> np.ndarray:
    a = rng.normal(size=(N, N))
    return a @ a.T + np.eye(N) * 0.1  # symmetric positive definite


def rotation(rng: np.random.Generator) -> tuple[float, ...]:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return tuple(q.reshape(-1).tolist())


def test_the_extension_is_built_where_a_compiler_exists() -> None:
    # CI and the README install build it (setup.py, optional=True only for machines
    # without a compiler); a missing build would silently cost ~20 us per tick
    assert C is not None


@needs_c
@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.001, 0.05))
def test_predict_matches_numpy(seed: int, dt: float) -> None:
    rng = np.random.default_rng(seed)
    P = random_covariance(rng)
    r = rotation(rng)
    dvn = tuple(rng.normal(size=3).tolist())
    q = np.abs(rng.normal(size=N)) * 1e-4
    p_np, p_c = P.copy(), P.copy()
    d_np = NumpyKernels().predict(p_np, r, dvn, dt, q)  # type: ignore[arg-type]
    d_c = C.predict(p_c, r, dvn, dt, q)  # type: ignore[union-attr]
    np.testing.assert_allclose(p_c, p_np, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(d_c, d_np, rtol=1e-12, atol=1e-12)
    assert np.array_equal(p_c, p_c.T)  # symmetrised exactly


@needs_c
@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 3))
def test_fuse_matches_numpy(seed: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    P = random_covariance(rng)
    idx = tuple(int(i) for i in rng.choice(N, size=k, replace=False))
    coef = tuple(rng.normal(size=k).tolist())
    dx = rng.normal(size=N) * 0.01
    nu, r = float(rng.normal()), 0.5
    p_np, p_c, dx_np, dx_c = P.copy(), P.copy(), dx.copy(), dx.copy()
    NumpyKernels.fuse(p_np, dx_np, idx, coef, nu, r)
    C.fuse(p_c, dx_c, idx, coef, nu, r)  # type: ignore[union-attr]
    np.testing.assert_allclose(p_c, p_np, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dx_c, dx_np, rtol=1e-10, atol=1e-14)
    assert C.diag(p_c) == p_c.diagonal().tolist()  # type: ignore[union-attr]


@needs_c
def test_predict_keeps_variances_positive() -> None:
    P = np.eye(N) * 1e-15
    d = C.predict(P, (1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0), (0.0, 0.0, 0.0), 0.01, np.zeros(N))  # type: ignore[union-attr]
    assert min(d) == 1e-12


@needs_c
def test_bad_arrays_raise_instead_of_corrupting_memory() -> None:
    ident = (1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0)
    with pytest.raises(ValueError, match="float64"):
        C.predict(np.eye(4), ident, (0.0, 0.0, 0.0), 0.01, np.zeros(N))  # type: ignore[union-attr]
    with pytest.raises(ValueError, match="float64"):
        C.predict(np.eye(N, dtype=np.float32), ident, (0, 0, 0), 0.01, np.zeros(N))  # type: ignore[union-attr]
    with pytest.raises(ValueError, match="r: expected 9"):
        C.predict(np.eye(N), (1.0,), (0.0, 0.0, 0.0), 0.01, np.zeros(N))  # type: ignore[union-attr]
    with pytest.raises(IndexError):
        C.fuse(np.eye(N), np.zeros(N), (16,), (1.0,), 0.0, 1.0)  # type: ignore[union-attr]
    with pytest.raises(ValueError):
        C.fuse(np.eye(N), np.zeros(N), (0, 1), (1.0,), 0.0, 1.0)  # type: ignore[union-attr]
