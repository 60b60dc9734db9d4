"""The error dynamics broadcast the disturbance's leading dimensions like the error's and the
input's (the RK4 prediction and the Jacobians evaluate whole horizons at once)."""

from __future__ import annotations

import numpy as np

from pushmpc.model import error_dynamics


def test_error_dynamics_broadcasts_the_disturbance_leading_dimensions() -> None:
    e = np.array([0.01, -0.02, 0.05, 0.01, -0.03])
    u = np.array([0.1, -0.2])
    v = np.array([[0.15, 0.1, 0.0, 0.0], [0.2, -0.3, 0.05, -0.1], [0.0, 0.0, 0.0, 0.0]])
    f = error_dynamics(e, u, v)
    assert f.shape == (3, 5)
    for i in range(3):
        np.testing.assert_array_equal(f[i], error_dynamics(e, u, v[i]))


def test_error_jacobians_broadcast_the_disturbance_leading_dimensions() -> None:
    from pushmpc.model import error_jacobians

    e = np.array([0.01, -0.02, 0.05, 0.01, -0.03])
    v = np.array([[0.15, 0.1, 0.0, 0.0], [0.2, -0.3, 0.05, -0.1], [0.0, 0.0, 0.0, 0.0]])
    A, Bv = error_jacobians(e, v)
    assert A.shape == (3, 5, 5) and Bv.shape == (3, 5, 4)
    for i in range(3):
        Ai, Bi = error_jacobians(e, v[i])
        np.testing.assert_array_equal(A[i], Ai)
        np.testing.assert_array_equal(Bv[i], Bi)
