"""Exact zero-order-hold discretization (paper eqs. for A[k], B_u[k], B_v[k])."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["batched_expm", "discretize"]

_TAYLOR_ORDER = 14
_THETA = 0.5  # 1-norm target after scaling: truncation error ≤ θ^15/15! ≈ 2.3e-17 (relative)


def batched_expm(M: ArrayLike) -> NDArray[np.float64]:
    """Matrix exponential of a stack ``(..., n, n)`` by scaling and squaring with a Taylor core.

    Each matrix is scaled by 2^-s so that its 1-norm is ≤ 0.5, the exponential of the scaled
    matrix is a Taylor polynomial of degree ≤ 14 chosen from the norm (truncation error below
    double rounding), and the result is squared s times. For the small, well-scaled matrices of
    the MPC (‖A Ts‖ ≲ 0.3) no squaring is needed and the whole batch is a handful of batched
    matmuls instead of one ``scipy.linalg.expm`` call per stage; the tests check agreement with
    SciPy (tests/test_expm.py).
    """
    M = np.asarray(M, dtype=float)
    if M.ndim < 2 or M.shape[-1] != M.shape[-2]:
        raise ValueError(f"expected a stack of square matrices, got shape {M.shape}")
    n = M.shape[-1]
    norm = float(np.abs(M).sum(axis=-2).max(initial=0.0))
    if not math.isfinite(norm):
        raise ValueError("matrix exponential of a non-finite matrix")
    s = max(0, math.ceil(math.log2(norm / _THETA))) if norm > _THETA else 0
    X = M / (2.0**s) if s else M
    # Lowest Taylor degree whose truncation bound ‖X‖^(q+1)/(q+1)! is below 1e-17.
    xn, q, term = norm / 2.0**s, 1, norm / 2.0**s
    while q < _TAYLOR_ORDER and term * xn / (q + 1) > 1e-17:
        q += 1
        term *= xn / q
    eye = np.broadcast_to(np.eye(n), M.shape)
    # Horner: I + X(I + X/2(I + X/3(...)))
    E = eye + X / q
    for k in range(q - 1, 0, -1):
        E = eye + (X @ E) / k
    for _ in range(s):
        E = E @ E
    return E


def discretize(
    A: ArrayLike, B: ArrayLike, Ts: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Zero-order-hold discretization ``A_d = e^{A Ts}``, ``B_d = ∫₀^{Ts} e^{Aτ} dτ B``.

    Computed exactly with Van Loan's block exponential
    ``exp([[A, B], [0, 0]] Ts) = [[A_d, B_d], [0, I]]`` (Franklin, Powell & Workman, *Digital
    Control of Dynamic Systems*), batched over any leading dimensions: ``A`` is ``(..., n, n)``,
    ``B`` is ``(..., n, m)``; the exponential is :func:`batched_expm`.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if not Ts > 0.0:
        raise ValueError(f"Ts must be > 0 (got {Ts})")
    n, m = A.shape[-1], B.shape[-1]
    lead = np.broadcast_shapes(A.shape[:-2], B.shape[:-2])
    M = np.zeros((*lead, n + m, n + m))
    M[..., :n, :n] = A * Ts
    M[..., :n, n:] = B * Ts
    E = batched_expm(M)
    return E[..., :n, :n].copy(), E[..., :n, n:].copy()
