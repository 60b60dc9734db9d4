"""Numeric checks of the robot model (paper, Sections "Robot Model" and "LTV Model
Approximation"): tracking error, error dynamics, analytic Jacobians, ZOH discretization.

References used here are independent of the library: the paper's formulas written out by hand,
central finite differences, an RK4 integration of the unicycle, ``scipy.linalg.expm`` and
``scipy.integrate.solve_ivp``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pushmpc.model import (
    B_U,
    discretize,
    error_dynamics,
    error_jacobians,
    tracking_error,
    unicycle_dynamics,
    wrap_angle,
)


def _random_points(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Random errors, inputs and disturbances of a plausible size (angles up to ±π)."""
    e = rng.uniform(-1.0, 1.0, size=(n, 5)) * np.array([0.5, 0.5, np.pi, 0.5, 1.0])
    u = rng.uniform(-1.0, 1.0, size=(n, 2))
    v = rng.uniform(-1.0, 1.0, size=(n, 4)) * np.array([1.0, 1.5, 0.5, 0.5])
    return e, u, v


def _fd_jacobian(fun, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central finite-difference Jacobian of ``fun`` at the single point ``x``."""
    cols = []
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = h
        cols.append((fun(x + dx) - fun(x - dx)) / (2.0 * h))
    return np.stack(cols, axis=-1)


# --------------------------------------------------------------------------- basic functions


def test_wrap_angle_range_and_congruence() -> None:
    # (-π, π]: π stays π, -π maps to π; every result differs from the input by 2πk.
    np.testing.assert_allclose(wrap_angle(np.pi), np.pi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(wrap_angle(-np.pi), np.pi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(wrap_angle(3.0 * np.pi), np.pi, rtol=0, atol=1e-14)
    np.testing.assert_allclose(wrap_angle([0.1, -0.1, 2 * np.pi + 0.3, -2 * np.pi - 0.3]),
                               [0.1, -0.1, 0.3, -0.3], rtol=0, atol=1e-14)
    a = np.random.default_rng(0).uniform(-50.0, 50.0, size=1000)
    w = wrap_angle(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    k = (a - w) / (2.0 * np.pi)
    np.testing.assert_allclose(k, np.round(k), rtol=0, atol=1e-12)


def test_unicycle_dynamics_matches_motion_model() -> None:
    # Paper eq. (motionmodel): ξ̇ = (v cos θ, v sin θ, ω, a, ε).
    xi = np.array([1.0, -2.0, 0.7, 0.4, -0.3])
    u = np.array([0.25, -0.6])
    expected = [0.4 * np.cos(0.7), 0.4 * np.sin(0.7), -0.3, 0.25, -0.6]
    np.testing.assert_allclose(unicycle_dynamics(xi, u), expected, rtol=0, atol=1e-15)


def test_tracking_error_matches_paper_matrix() -> None:
    # Paper eq. (errordef): e = blkdiag(R(θ_d)ᵀ, 1, 1, 1)(ξ − ξ_d), heading wrapped.
    rng = np.random.default_rng(1)
    for _ in range(20):
        xi = rng.normal(size=5)
        xi_d = rng.normal(size=5)
        td = xi_d[2]
        T = np.eye(5)
        T[:2, :2] = [[np.cos(td), np.sin(td)], [-np.sin(td), np.cos(td)]]
        expected = T @ (xi - xi_d)
        np.testing.assert_allclose(tracking_error(xi, xi_d), expected, rtol=0, atol=1e-14)
    # Heading difference of 2π + 0.1 is reported as 0.1.
    e = tracking_error([0, 0, 2 * np.pi + 0.2, 0, 0], [0, 0, 0.1, 0, 0])
    np.testing.assert_allclose(e[2], 0.1, rtol=0, atol=1e-14)


def test_tracking_error_batched_equals_loop() -> None:
    rng = np.random.default_rng(2)
    xi = rng.normal(size=(6, 5))
    xi_d = rng.normal(size=(6, 5))
    E = tracking_error(xi, xi_d)
    assert E.shape == (6, 5)
    for i in range(6):
        np.testing.assert_allclose(E[i], tracking_error(xi[i], xi_d[i]), rtol=0, atol=0)


def test_error_dynamics_matches_paper_formula() -> None:
    # Paper eq. (emodel), written out term by term.
    ex, ey, eth, ev, ew = 0.1, -0.2, 0.3, 0.05, -0.4
    a, eps = 0.2, -0.1
    vd, wd, dvd, dwd = 0.6, 0.25, 0.05, -0.02
    expected = [
        np.cos(eth) * (ev + vd) - vd + ey * wd,
        np.sin(eth) * (ev + vd) - ex * wd,
        ew,
        a - dvd,
        eps - dwd,
    ]
    got = error_dynamics([ex, ey, eth, ev, ew], [a, eps], [vd, wd, dvd, dwd])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- Jacobians


def test_error_jacobians_vs_finite_differences() -> None:
    # A = ∂f/∂e (5×5), B_v = ∂f/∂v (5×4), ∂f/∂u = B_U; central differences, h = 1e-6, so the
    # truncation error is O(h²) ≈ 1e-12 and rounding ≈ 1e-10: tolerance 1e-8.
    rng = np.random.default_rng(3)
    E, U, V = _random_points(rng, 25)
    for e, u, v in zip(E, U, V, strict=True):
        A, Bv = error_jacobians(e, v)
        assert A.shape == (5, 5) and Bv.shape == (5, 4)
        A_fd = _fd_jacobian(lambda x, u=u, v=v: error_dynamics(x, u, v), e)
        Bv_fd = _fd_jacobian(lambda x, e=e, u=u: error_dynamics(e, u, x), v)
        Bu_fd = _fd_jacobian(lambda x, e=e, v=v: error_dynamics(e, x, v), u)
        np.testing.assert_allclose(A, A_fd, rtol=0, atol=1e-8)
        np.testing.assert_allclose(Bv, Bv_fd, rtol=0, atol=1e-8)
        np.testing.assert_allclose(B_U, Bu_fd, rtol=0, atol=1e-8)


def test_error_jacobians_batched_equals_pointwise() -> None:
    rng = np.random.default_rng(4)
    E, U, V = _random_points(rng, 7)
    A, Bv = error_jacobians(E, V)
    assert A.shape == (7, 5, 5) and Bv.shape == (7, 5, 4)
    for i in range(7):
        A_fd = _fd_jacobian(lambda x, i=i: error_dynamics(x, U[i], V[i]), E[i])
        Bv_fd = _fd_jacobian(lambda x, i=i: error_dynamics(E[i], U[i], x), V[i])
        np.testing.assert_allclose(A[i], A_fd, rtol=0, atol=1e-8)
        np.testing.assert_allclose(Bv[i], Bv_fd, rtol=0, atol=1e-8)
        Ai, Bvi = error_jacobians(E[i], V[i])
        np.testing.assert_allclose(A[i], Ai, rtol=0, atol=0)
        np.testing.assert_allclose(Bv[i], Bvi, rtol=0, atol=0)
    # A shared disturbance broadcasts against a batch of errors.
    A2, Bv2 = error_jacobians(E, V[0])
    assert A2.shape == (7, 5, 5) and Bv2.shape == (7, 5, 4)
    for i in range(7):
        Ai, Bvi = error_jacobians(E[i], V[0])
        np.testing.assert_allclose(A2[i], Ai, rtol=0, atol=0)
        np.testing.assert_allclose(Bv2[i], Bvi, rtol=0, atol=0)


def test_error_dynamics_batched_equals_pointwise() -> None:
    rng = np.random.default_rng(5)
    E, U, V = _random_points(rng, 7)
    F = error_dynamics(E, U, V)
    assert F.shape == (7, 5)
    for i in range(7):
        np.testing.assert_allclose(F[i], error_dynamics(E[i], U[i], V[i]), rtol=0, atol=0)


@pytest.mark.parametrize(
    ("e_shape", "u_shape", "v_shape"),
    [((7, 5), (7, 2), (7, 4)), ((7, 5), (2,), (4,)), ((5,), (7, 2), (4,)), ((7, 5), (2,), (7, 4))],
    ids=["all-batched", "shared-u-v", "batched-u-only", "shared-u"],
)
def test_error_dynamics_broadcasts_leading_dims(e_shape, u_shape, v_shape) -> None:
    # Module docstring: "Every function broadcasts over leading dimensions". A batch of errors
    # evaluated with one shared (u, v) must equal the point-by-point evaluation.
    rng = np.random.default_rng(6)
    e = rng.normal(size=e_shape) * 0.3
    u = rng.normal(size=u_shape) * 0.3
    v = rng.normal(size=v_shape) * 0.3
    F = error_dynamics(e, u, v)
    assert F.shape == (7, 5)
    eb = np.broadcast_to(e, (7, 5))
    ub = np.broadcast_to(u, (7, 2))
    vb = np.broadcast_to(v, (7, 4))
    for i in range(7):
        np.testing.assert_allclose(F[i], error_dynamics(eb[i], ub[i], vb[i]), rtol=0, atol=0)


@pytest.mark.parametrize(
    ("xi_shape", "u_shape"),
    [((7, 5), (7, 2)), ((7, 5), (2,)), ((5,), (7, 2))],
    ids=["all-batched", "shared-u", "batched-u-only"],
)
def test_unicycle_dynamics_broadcasts_leading_dims(xi_shape, u_shape) -> None:
    rng = np.random.default_rng(7)
    xi = rng.normal(size=xi_shape)
    u = rng.normal(size=u_shape)
    F = unicycle_dynamics(xi, u)
    assert F.shape == (7, 5)
    xb = np.broadcast_to(xi, (7, 5))
    ub = np.broadcast_to(u, (7, 2))
    for i in range(7):
        np.testing.assert_allclose(F[i], unicycle_dynamics(xb[i], ub[i]), rtol=0, atol=0)


# --------------------------------------------------------------------------- ė = f(e, u, v)


def _robot_input(t: float) -> np.ndarray:
    return np.array([0.3 * np.sin(1.3 * t), 0.5 * np.cos(2.0 * t)])


def _reference_input(t: float) -> np.ndarray:
    return np.array([0.2 * np.cos(t), -0.3 * np.sin(1.5 * t)])


def _rk4(rhs, x0: np.ndarray, h: float, n: int) -> np.ndarray:
    xs = np.empty((n + 1, x0.size))
    xs[0] = x0
    x = x0.copy()
    for k in range(n):
        t = k * h
        k1 = rhs(t, x)
        k2 = rhs(t + 0.5 * h, x + 0.5 * h * k1)
        k3 = rhs(t + 0.5 * h, x + 0.5 * h * k2)
        k4 = rhs(t + h, x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs[k + 1] = x
    return xs


def test_error_dynamics_is_time_derivative_of_tracking_error() -> None:
    # Integrate the robot (inputs u(t)) and the reference unicycle (inputs v̇_d(t), ω̇_d(t)) with
    # RK4 (h = 1 ms, global error ~1e-13), form e(t) and differentiate it with the 5-point
    # central stencil (error O(h⁴) ≈ 1e-12). ė must equal f(e, u, v); observed ≈ 5e-13, test 1e-9.
    h, n = 1e-3, 2000
    xi0 = np.array([0.05, -0.08, 0.35, 0.3, 0.2])
    xid0 = np.array([0.0, 0.0, 0.1, 0.4, -0.1])
    xi = _rk4(lambda t, x: unicycle_dynamics(x, _robot_input(t)), xi0, h, n)
    xid = _rk4(lambda t, x: unicycle_dynamics(x, _reference_input(t)), xid0, h, n)
    e = tracking_error(xi, xid)
    assert np.all(np.abs(e[:, 2]) < 2.5)  # stays clear of the ±π wrap
    # The trajectories must be genuinely curved and the errors non-trivial.
    assert np.ptp(xid[:, 2]) > 0.1 and np.max(np.abs(e[:, 1])) > 0.05
    de = (e[:-4] - 8 * e[1:-3] + 8 * e[3:-1] - e[4:]) / (12.0 * h)
    idx = np.arange(2, n - 1)
    t = idx * h
    u = np.stack([_robot_input(tk) for tk in t])
    v = np.column_stack([xid[idx, 3], xid[idx, 4], np.stack([_reference_input(tk) for tk in t])])
    f = error_dynamics(e[idx], u, v)
    np.testing.assert_allclose(de, f, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------- discretization


def _random_stable_ish(rng: np.random.Generator, shape: tuple[int, ...], n: int) -> np.ndarray:
    return rng.normal(size=(*shape, n, n)) * 0.8


def test_discretize_vs_expm_and_block_exponential() -> None:
    rng = np.random.default_rng(8)
    Ts = 0.1
    for _ in range(5):
        A = _random_stable_ish(rng, (), 5)
        B = rng.normal(size=(5, 3))
        Ad, Bd = discretize(A, B, Ts)
        np.testing.assert_allclose(Ad, expm(A * Ts), rtol=1e-12, atol=1e-14)
        M = np.zeros((8, 8))
        M[:5, :5] = A
        M[:5, 5:] = B
        E = expm(M * Ts)
        np.testing.assert_allclose(Bd, E[:5, 5:], rtol=1e-12, atol=1e-14)


def test_discretize_Bd_vs_integral_quadrature() -> None:
    # B_d = ∫₀^Ts e^{Aτ} dτ B: 20-node Gauss–Legendre quadrature of expm(Aτ) (the integrand is
    # entire, so the rule is exact to rounding for ‖A Ts‖ ≲ 1), independent of the block
    # exponential.
    rng = np.random.default_rng(9)
    A = _random_stable_ish(rng, (), 5)
    B = rng.normal(size=(5, 2))
    Ts = 0.3
    x, w = np.polynomial.legendre.leggauss(20)
    taus = 0.5 * Ts * (x + 1.0)
    integral = 0.5 * Ts * np.einsum("k,kij->ij", w, expm(A[None] * taus[:, None, None]))
    _, Bd = discretize(A, B, Ts)
    np.testing.assert_allclose(Bd, integral @ B, rtol=1e-12, atol=1e-14)


def test_discretize_vs_ode_solution_zoh() -> None:
    # ẋ = A x + B u with u held constant over [0, Ts]: x(Ts) = A_d x0 + B_d u (solve_ivp with
    # DOP853 at rtol 1e-12). From x0 = 0 this isolates B_d u; a random x0 checks A_d too.
    rng = np.random.default_rng(10)
    Ts = 0.1
    for _ in range(3):
        A = _random_stable_ish(rng, (), 5)
        B = rng.normal(size=(5, 2))
        u = rng.normal(size=2)
        Ad, Bd = discretize(A, B, Ts)
        for x0 in (np.zeros(5), rng.normal(size=5)):
            sol = solve_ivp(lambda t, x, A=A, B=B, u=u: A @ x + B @ u, (0.0, Ts), x0,
                            method="DOP853", rtol=1e-12, atol=1e-14)
            assert sol.success
            np.testing.assert_allclose(sol.y[:, -1], Ad @ x0 + Bd @ u, rtol=0, atol=1e-11)


def test_discretize_exact_for_error_model() -> None:
    # On the paper's model itself: A_d, [B_u,d | B_v,d] from the Jacobians at a random point,
    # propagated over Ts must agree with the ODE ė = A e + B_u u + B_v v (constant u, v).
    rng = np.random.default_rng(11)
    E, U, V = _random_points(rng, 1)
    A, Bv = error_jacobians(E[0], V[0])
    B = np.hstack([B_U, Bv])
    Ts = 0.1
    Ad, Bd = discretize(A, B, Ts)
    assert Bd.shape == (5, 6)
    w = np.concatenate([U[0], V[0]])
    e0 = E[0]
    sol = solve_ivp(lambda t, x: A @ x + B @ w, (0.0, Ts), e0, method="DOP853", rtol=1e-12,
                    atol=1e-14)
    np.testing.assert_allclose(sol.y[:, -1], Ad @ e0 + Bd @ w, rtol=0, atol=1e-11)


def test_discretize_batched_over_leading_dims() -> None:
    rng = np.random.default_rng(12)
    Ts = 0.1
    A = _random_stable_ish(rng, (4, 3), 5)
    B = rng.normal(size=(4, 3, 5, 2))
    Ad, Bd = discretize(A, B, Ts)
    assert Ad.shape == (4, 3, 5, 5) and Bd.shape == (4, 3, 5, 2)
    for i in range(4):
        for j in range(3):
            Adij, Bdij = discretize(A[i, j], B[i, j], Ts)
            np.testing.assert_allclose(Ad[i, j], Adij, rtol=1e-13, atol=1e-15)
            np.testing.assert_allclose(Bd[i, j], Bdij, rtol=1e-13, atol=1e-15)
            np.testing.assert_allclose(Ad[i, j], expm(A[i, j] * Ts), rtol=1e-12, atol=1e-14)
    # A constant input matrix broadcasts against a batch of A.
    Ad2, Bd2 = discretize(A, B[0, 0], Ts)
    assert Bd2.shape == (4, 3, 5, 2)
    np.testing.assert_allclose(Ad2, Ad, rtol=0, atol=0)
    _, Bd_ref = discretize(A[2, 1], B[0, 0], Ts)
    np.testing.assert_allclose(Bd2[2, 1], Bd_ref, rtol=1e-13, atol=1e-15)


def test_discretize_small_Ts_first_order() -> None:
    # A_d = I + A Ts + O(Ts²), B_d = B Ts + O(Ts²).
    rng = np.random.default_rng(13)
    A = _random_stable_ish(rng, (), 5)
    B = rng.normal(size=(5, 2))
    Ts = 1e-6
    Ad, Bd = discretize(A, B, Ts)
    np.testing.assert_allclose(Ad, np.eye(5) + A * Ts, rtol=0, atol=1e-11)
    np.testing.assert_allclose(Bd, B * Ts, rtol=0, atol=1e-11)


@pytest.mark.parametrize("Ts", [0.0, -0.1])
def test_discretize_rejects_nonpositive_Ts(Ts: float) -> None:
    with pytest.raises(ValueError, match="Ts"):
        discretize(np.eye(2), np.ones((2, 1)), Ts)
