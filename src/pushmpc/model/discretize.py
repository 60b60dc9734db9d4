"""Exact zero-order-hold discretization (paper eqs. for A[k], B_u[k], B_v[k])."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

__all__ = ["discretize"]


def discretize(
    A: ArrayLike, B: ArrayLike, Ts: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Zero-order-hold discretization ``A_d = e^{A Ts}``, ``B_d = ∫₀^{Ts} e^{Aτ} dτ B``.

    Computed exactly with Van Loan's block exponential
    ``expm([[A, B], [0, 0]] Ts) = [[A_d, B_d], [0, I]]`` (Franklin, Powell & Workman), batched
    over any leading dimensions: ``A`` is ``(..., n, n)``, ``B`` is ``(..., n, m)``.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if Ts <= 0.0:
        raise ValueError(f"Ts must be > 0 (got {Ts})")
    n, m = A.shape[-1], B.shape[-1]
    lead = np.broadcast_shapes(A.shape[:-2], B.shape[:-2])
    M = np.zeros((*lead, n + m, n + m))
    M[..., :n, :n] = A * Ts
    M[..., :n, n:] = B * Ts
    E = expm(M)
    return E[..., :n, :n].copy(), E[..., :n, n:].copy()
