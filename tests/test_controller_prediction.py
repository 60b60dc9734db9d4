"""The RK4 prediction on an arc while the reference speeds up: ω̇_d ≠ 0 enters ė_ω."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from pushmpc.control.mpc import _rk4_rollout
from pushmpc.model import error_dynamics
from pushmpc.model.params import Segment
from pushmpc.reference import PathReference


def test_the_prediction_on_an_accelerating_arc_matches_a_fine_integration() -> None:
    ref = PathReference([Segment("arc", radius=1.0, angle_deg=-90.0)], 0.3, 3.0, (0, 0, 0), 0.4)
    Ts, p, t0 = 0.1, 10, 0.5
    _, V = ref.robot(t0 + 0.5 * Ts * np.arange(2 * p + 1))
    assert np.abs(V[:, 3]).min() > 0.01  # ω̇_d ≠ 0 all along
    U = np.tile([0.05, -0.3], (p, 1))
    e0 = np.array([0.02, -0.01, 0.05, 0.01, 0.02])
    E = _rk4_rollout(e0, U, V, Ts)

    def f(t, e):
        _, v = ref.robot(t0 + t)
        i = min(int(t / Ts), p - 1)
        return error_dynamics(e, U[i], v)

    x = e0
    for i in range(p):
        sol = solve_ivp(f, (i * Ts, (i + 1) * Ts), x, rtol=1e-11, atol=1e-13, method="DOP853")
        x = sol.y[:, -1]
        np.testing.assert_allclose(E[i + 1], x, atol=2e-7)
