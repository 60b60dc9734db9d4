"""Unicycle robot model and the tracking-error dynamics of the paper (Section "Robot Model").

Conventions (SI units throughout):

* robot state ``xi = (x, y, theta, v, omega)`` in the world frame Σ_w: position [m], heading
  [rad], forward speed [m/s], turn rate [rad/s] — paper eq. (state);
* input ``u = (a, eps)``: forward acceleration [m/s²] and angular acceleration [rad/s²];
* measured disturbance ``v = (v_d, omega_d, vdot_d, omegadot_d)``: the reference's speed, turn
  rate and their derivatives;
* error ``e = (e_x, e_y, e_theta, e_v, e_omega)`` expressed in the reference frame — paper
  eq. (errordef).

Every function broadcasts over leading dimensions: ``e`` may have shape ``(..., 5)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "B_U",
    "error_dynamics",
    "error_jacobians",
    "tracking_error",
    "unicycle_dynamics",
    "wrap_angle",
]

#: Input matrix B_u of the LTV model (paper, Section "LTV Model Approximation"): u = (a, ε)
#: drives the error-velocity components directly.
B_U: NDArray[np.float64] = np.array(
    [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
)
B_U.setflags(write=False)


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to (-π, π]."""
    a = np.asarray(angle, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def unicycle_dynamics(xi: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
    """Second-order unicycle, paper eq. (motionmodel): ξ̇ = (v cos θ, v sin θ, ω, a, ε)."""
    xi = np.asarray(xi, dtype=float)
    u = np.asarray(u, dtype=float)
    shape = np.broadcast_shapes(xi.shape[:-1], u.shape[:-1])
    th, v, w = (np.broadcast_to(xi[..., i], shape) for i in (2, 3, 4))
    a, eps = (np.broadcast_to(u[..., i], shape) for i in (0, 1))
    return np.stack([v * np.cos(th), v * np.sin(th), w, a, eps], axis=-1)


def tracking_error(xi: ArrayLike, xi_d: ArrayLike) -> NDArray[np.float64]:
    """Tracking error of the robot, paper eq. (errordef).

    ``e = blkdiag(R(θ_d)ᵀ, 1, 1, 1) (ξ − ξ_d)`` with the heading difference wrapped to (-π, π].
    """
    xi = np.asarray(xi, dtype=float)
    xi_d = np.asarray(xi_d, dtype=float)
    if xi.shape == (5,) and xi_d.shape == (5,):
        # one state (the controller's every step): scalar math, the same operations
        x, y, th, v, w = xi.tolist()
        xd, yd, thd, vd, wd = xi_d.tolist()
        dx, dy = x - xd, y - yd
        cd, sd = math.cos(thd), math.sin(thd)
        dth = math.pi - (math.pi - (th - thd)) % (2.0 * math.pi)
        return np.array([cd * dx + sd * dy, -sd * dx + cd * dy, dth, v - vd, w - wd])
    d = xi - xi_d
    c, s = np.cos(xi_d[..., 2]), np.sin(xi_d[..., 2])
    ex = c * d[..., 0] + s * d[..., 1]
    ey = -s * d[..., 0] + c * d[..., 1]
    return np.stack([ex, ey, wrap_angle(d[..., 2]), d[..., 3], d[..., 4]], axis=-1)


def error_dynamics(e: ArrayLike, u: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Nonlinear error dynamics ė = f(e, u, v), paper eq. (emodel).

    ``f = (cos(e_θ)(e_v + v_d) − v_d + e_y ω_d,  sin(e_θ)(e_v + v_d) − e_x ω_d,  e_ω,
    a − v̇_d,  ε − ω̇_d)``.
    """
    e = np.asarray(e, dtype=float)
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    shape = np.broadcast_shapes(e.shape[:-1], u.shape[:-1], v.shape[:-1])
    ex, ey, eth, ev, ew = (np.broadcast_to(e[..., i], shape) for i in range(5))
    vd, wd, dvd, dwd = (np.broadcast_to(v[..., i], shape) for i in range(4))
    a, eps = (np.broadcast_to(u[..., i], shape) for i in range(2))
    speed = ev + vd
    return np.stack(
        [np.cos(eth) * speed - vd + ey * wd, np.sin(eth) * speed - ex * wd, ew, a - dvd,
         eps - dwd],
        axis=-1,
    )


def error_jacobians(e: ArrayLike, v: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Analytic Jacobians of the error dynamics (paper, Section "LTV Model Approximation").

    Returns ``(A, B_v)`` with ``A = ∂f/∂e`` of shape ``(..., 5, 5)`` and ``B_v = ∂f/∂v`` of shape
    ``(..., 5, 4)``, evaluated at ``(e, v)``. ``B_u = ∂f/∂u`` is the constant :data:`B_U`.
    """
    e = np.asarray(e, dtype=float)
    v = np.asarray(v, dtype=float)
    shape = np.broadcast_shapes(e.shape[:-1], v.shape[:-1])
    ex, ey, eth, ev = (np.broadcast_to(e[..., i], shape) for i in range(4))
    vd, wd = np.broadcast_to(v[..., 0], shape), np.broadcast_to(v[..., 1], shape)
    c, s = np.cos(eth), np.sin(eth)
    speed = ev + vd
    A = np.zeros((*shape, 5, 5))
    A[..., 0, 1] = wd
    A[..., 0, 2] = -s * speed
    A[..., 0, 3] = c
    A[..., 1, 0] = -wd
    A[..., 1, 2] = c * speed
    A[..., 1, 3] = s
    A[..., 2, 4] = 1.0
    Bv = np.zeros((*shape, 5, 4))
    Bv[..., 0, 0] = c - 1.0
    Bv[..., 0, 1] = ey
    Bv[..., 1, 0] = s
    Bv[..., 1, 1] = -ex
    Bv[..., 3, 2] = -1.0
    Bv[..., 4, 3] = -1.0
    return A, Bv
