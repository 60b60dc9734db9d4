"""Independent validation of the MuJoCo package's floor friction against the exact Coulomb law.

Helper module (not collected by pytest) shared by ``tests/test_support_model.py`` (small sizes)
and ``benchmarks/bench_support_model.py`` (full sizes). Nothing here uses the plant's support
model or :mod:`pushmpc.model.limit_surface`: the claimed pressure distribution is re-derived from
the :class:`~pushmpc.model.params.ObjectParams` fields, and the exact law is integrated by plain
quadrature,

    F = −μ ∬ p(r) v̂(r) dA,    τ = −μ ∬ p(r) (r × v̂(r)) dA,    v(r) = v + ω ẑ × r,

on an ``n × n`` midpoint grid over the footprint (the four corner points for ``"corners"``).
Wrenches are compared in the limit-surface metric ``(F/f_max, F/f_max, τ/m_max)``, with
``f_max = μ m g`` and ``m_max`` the exact pure-couple breakaway torque of the distribution
(``μ m g min_c ∬ p |r − c| dA``, found by Weiszfeld iterations).

The MuJoCo measurements run on the package of a :class:`~pushmpc.plants.mujoco_plant.
MujocoPlant` with the robot parked 5 m away:

* held twist: a velocity servo on the package's planar joints (the previous step's friction
  wrench fed forward, plus a stiff velocity feedback towards the wanted body-frame twist,
  re-rotated into the world every step); after a settling time the friction wrench is read from
  ``qfrc_constraint`` of the package's three dofs and compared with the exact law at the
  *measured* twist;
* constant-wrench slide: from a given twist, a constant world-frame wrench (``qfrc_applied``) of
  ``k`` times the limit wrench of that twist; the exact trajectory is integrated independently
  (Newton–Euler about the centre of mass, RK45, the quadrature law above);
* breakaway: the largest constant load (a force through the centre of pressure, or a couple)
  under which the package stays put for 1 s, by bisection;
* creep: displacement of the footprint's corners under 0.8× the breakaway load for 3 s.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.plants.mujoco_plant import MujocoPlant

G = 9.81
FAR = (-5.0, 0.0, 0.0)  # robot parked away from the package at the origin
Array = NDArray[np.float64]


# ----------------------------------------------------------------------- the claimed pressure
def pressure_points(obj: ObjectParams, n: int = 300) -> tuple[Array, Array]:
    """Quadrature ``(points (k, 2), weights (k,))`` of the claimed normalized pressure
    (weights sum to 1), in the package frame (origin at the footprint's centre)."""
    L, W = obj.size
    dx, dy = getattr(obj, "com_offset", (0.0, 0.0))
    grid = getattr(obj, "pressure_grid", None)
    if obj.pressure == "corners":
        sx = np.array([1.0, -1.0, -1.0, 1.0])
        sy = np.array([1.0, 1.0, -1.0, -1.0])
        pts = np.stack([sx * L / 2, sy * W / 2], axis=1)
        w = 0.25 * (1 + sx * 2 * dx / L) * (1 + sy * 2 * dy / W)
        return pts, w / w.sum()
    x = (np.arange(n) + 0.5) / n * L - L / 2
    y = (np.arange(n) + 0.5) / n * W - W / 2
    X, Y = np.meshgrid(x, y, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    if grid is not None:
        g = np.asarray(grid, dtype=float)
        i = np.minimum(((pts[:, 0] + L / 2) / L * g.shape[0]).astype(int), g.shape[0] - 1)
        j = np.minimum(((pts[:, 1] + W / 2) / W * g.shape[1]).astype(int), g.shape[1] - 1)
        w = g[i, j]
    else:
        # linear pressure with its centroid at (dx, dy): p ∝ 1 + 12 dx x / L² + 12 dy y / W²
        w = 1.0 + 12.0 * dx * pts[:, 0] / L**2 + 12.0 * dy * pts[:, 1] / W**2
    return pts, w / w.sum()


def pure_couple_radius(pts: Array, w: Array) -> float:
    """``min_c Σ w |r − c|`` (the geometric median's mean distance), Weiszfeld iterations."""
    c = (pts * w[:, None]).sum(axis=0)
    for _ in range(500):
        d = np.maximum(np.hypot(*(pts - c).T), 1e-12)
        c_new = (pts * (w / d)[:, None]).sum(axis=0) / (w / d).sum()
        if np.hypot(*(c_new - c)) < 1e-13:
            c = c_new
            break
        c = c_new
    return float((w * np.hypot(*(pts - c).T)).sum())


@dataclass(frozen=True)
class ExactLaw:
    """The exact Coulomb law of a pressure quadrature, scaled by ``μ m g``."""

    pts: Array
    w: Array
    mu_mg: float

    @classmethod
    def of(cls, obj: ObjectParams, n: int = 300) -> ExactLaw:
        pts, w = pressure_points(obj, n)
        return cls(pts, w, obj.mu_ground * obj.mass * G)

    @property
    def f_max(self) -> float:
        return self.mu_mg

    @property
    def m_max(self) -> float:
        return self.mu_mg * pure_couple_radius(self.pts, self.w)

    @property
    def cop(self) -> Array:
        return (self.pts * self.w[:, None]).sum(axis=0)

    def wrench(self, twist: Array, chunk: int = 8) -> Array:
        """Friction wrench ``(…, 3)`` [N, N·m] for body-frame twists ``(…, 3)`` (v_x, v_y, ω)."""
        t = np.atleast_2d(np.asarray(twist, dtype=float))
        out = np.empty_like(t)
        px, py = self.pts[:, 0], self.pts[:, 1]
        for s in range(0, len(t), chunk):
            tt = t[s:s + chunk]
            vx = tt[:, 0:1] - tt[:, 2:3] * py
            vy = tt[:, 1:2] + tt[:, 2:3] * px
            sp = np.hypot(vx, vy)
            sp[sp == 0] = np.inf
            fx, fy = -self.w * vx / sp, -self.w * vy / sp
            out[s:s + chunk, 0] = fx.sum(axis=1)
            out[s:s + chunk, 1] = fy.sum(axis=1)
            out[s:s + chunk, 2] = (px * fy - py * fx).sum(axis=1)
        return self.mu_mg * out.reshape(np.shape(twist))

    def compare(self, measured: Array, twist: Array) -> tuple[Array, Array]:
        """Direction error [deg] and magnitude ratio of ``measured`` wrenches against the law
        at ``twist``, in the metric ``(F/f_max, τ/m_max)``."""
        ref = self.wrench(twist)
        scale = np.array([1 / self.f_max, 1 / self.f_max, 1 / self.m_max])
        a, b = np.atleast_2d(measured) * scale, np.atleast_2d(ref) * scale
        na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        cos = np.clip((a * b).sum(axis=1) / (na * nb), -1.0, 1.0)
        return np.degrees(np.arccos(cos)), na / nb


def twist_directions(n: int, obj: ObjectParams) -> Array:
    """``n`` body-frame twist directions, a Fibonacci lattice on the sphere of
    ``(v_x, v_y, ω c)``, ``c`` the footprint's half-diagonal; unit ``|(v, ω c)|``."""
    c = 0.5 * math.hypot(*obj.size)
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = i * math.pi * (3 - math.sqrt(5))
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z / c], axis=1)


# ----------------------------------------------------------------------- MuJoCo measurements
@dataclass
class Package:
    """The package of a MuJoCo plant, its robot parked away; ``reset`` restores it."""

    plant: MujocoPlant
    obj: ObjectParams

    @classmethod
    def of(cls, obj: ObjectParams, **kw: object) -> Package:
        p = MujocoPlant(RobotParams(), obj, 0.1, robot_pose=FAR, object_pose=(0, 0, 0), **kw)
        p.reset()
        return cls(p, obj)

    @property
    def m(self) -> mujoco.MjModel:
        return self.plant.model

    @property
    def d(self) -> mujoco.MjData:
        return self.plant.data

    @property
    def qa(self) -> int:
        return self.plant.geometry.package_qpos

    @property
    def va(self) -> int:
        return self.plant.geometry.package_qvel

    def reset(self, yaw: float = 0.0, twist_world: Array | None = None) -> None:
        self.plant.reset(object_pose=(0.0, 0.0, yaw))
        d = self.d
        d.qfrc_applied[:] = 0.0
        d.xfrc_applied[:] = 0.0
        if twist_world is not None:
            d.qvel[self.va:self.va + 3] = twist_world
            mujoco.mj_forward(self.m, d)

    def pose(self) -> Array:
        return self.d.qpos[self.qa:self.qa + 3].copy()

    def corners(self) -> Array:
        return corners_of(self.pose(), self.obj)


def corners_of(pose: Array, obj: ObjectParams) -> Array:
    L, W = obj.size
    c, s = math.cos(pose[2]), math.sin(pose[2])
    loc = np.array([[L, W], [-L, W], [-L, -W], [L, -W]]) / 2
    return pose[:2] + loc @ np.array([[c, s], [-s, c]])


def _rot(yaw: float) -> Array:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def held_twist(pkg: Package, twist_body: Array, yaw: float = 0.0, settle: float = 0.1,
               gain: float = 0.5) -> tuple[Array, Array]:
    """Hold the package at a body-frame twist; return the body-frame friction wrench and the
    body-frame twist measured at the last step.

    The servo applies the negated friction wrench of the previous step plus a velocity feedback
    ``gain · M / dt · (v_ref − v)`` (M: the package dofs' diagonal of the mass matrix); in steady
    sliding the twist equals the reference exactly.
    """
    m, d, va = pkg.m, pkg.d, pkg.va
    tb = np.asarray(twist_body, dtype=float)

    def world(tb: Array, psi: float) -> Array:
        return np.r_[_rot(psi) @ tb[:2], tb[2]]

    pkg.reset(yaw, world(tb, yaw))
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    k = gain * np.diag(M)[va:va + 3] / m.opt.timestep
    for _ in range(max(1, round(settle / m.opt.timestep))):
        v = d.qvel[va:va + 3]
        psi = d.qpos[pkg.qa + 2]  # the pose the step's constraint forces are computed at
        d.qfrc_applied[va:va + 3] = -d.qfrc_constraint[va:va + 3] + k * (world(tb, psi) - v)
        mujoco.mj_step(m, d)
    R = _rot(psi)
    f = d.qfrc_constraint[va:va + 3]
    v = d.qvel[va:va + 3]  # the end-of-step twist the (implicit) friction acts against
    return np.r_[R.T @ f[:2], f[2]], np.r_[R.T @ v[:2], v[2]]

def exact_slide(law: ExactLaw, obj: ObjectParams, inertia_cm: float, com: Array,
                twist0_body: Array, wrench_world: Array, T: float, h: float = 1e-4) -> Array:
    """Pose ``(x, y, ψ)`` of the footprint's centre after ``T`` under a constant world wrench
    (force at the centre, torque about it), from the body twist ``twist0_body`` at the origin;
    Newton–Euler about the centre of mass (``com``, body frame).

    Distributed pressure: the law is continuous away from rest, RK45 (rtol 1e-8). Point supports
    (``"corners"``): a support point can stick while the box pivots on it, so the law is
    integrated by implicit (backward-Euler) time steps of ``h`` (0.1 ms), each the exact
    minimization of ``½ Δuᵀ M Δu + h Σ F_i |v_i|`` over the end-of-step velocities (Newton
    iterations).
    """
    m = obj.mass
    Fa, ta = np.asarray(wrench_world[:2], float), float(wrench_world[2])
    com = np.asarray(com, float)

    def to_cm(psi: float, vc: Array, om: float) -> Array:
        r = _rot(psi) @ com
        return vc + om * np.array([-r[1], r[0]])

    if len(law.w) > 16 or getattr(law, "smooth", False):
        def rhs(_t: float, s: Array) -> Array:
            psi, vc, om = s[2], s[3:5], s[5]
            R = _rot(psi)
            fb = law.wrench(np.r_[R.T @ vc, om])
            F = Fa + R @ fb[:2]
            tau_c = ta + fb[2]
            r = R @ com
            om_dot = (tau_c - (r[0] * F[1] - r[1] * F[0])) / inertia_cm
            a_c = F / m - om_dot * np.array([-r[1], r[0]]) + om**2 * r
            return np.r_[vc, om, a_c, om_dot]

        s0 = np.r_[0.0, 0.0, 0.0, twist0_body]
        sol = solve_ivp(rhs, (0.0, T), s0, method="RK45", rtol=1e-8, atol=1e-10)
        return sol.y[:3, -1]
    return _implicit_slide(law, m, inertia_cm, com, np.asarray(twist0_body, float), Fa, ta, T,
                           to_cm, h)


def _implicit_slide(law: ExactLaw, m: float, inertia_cm: float, com: Array, tw0: Array,
                    Fa: Array, ta: float, T: float, to_cm: object, h: float = 1e-4) -> Array:
    Minv = np.array([1 / m, 1 / m, 1 / inertia_cm])
    Mdiag = 1 / Minv
    F = law.mu_mg * law.w
    p = np.zeros(2) + _rot(0.0) @ com  # centre of mass, world
    psi = 0.0
    u = np.r_[to_cm(0.0, tw0[:2], tw0[2]), tw0[2]]  # (v_cm, ω)
    eps = 1e-12
    for _ in range(round(T / h)):
        R = _rot(psi)
        arm = (R @ (law.pts - com).T).T  # support points relative to the centre of mass
        r = R @ com
        tau_cm = ta - (r[0] * Fa[1] - r[1] * Fa[0])
        u0 = u + h * Minv * np.r_[Fa, tau_cm]
        # J_i u = v + ω ẑ × arm_i
        J = np.zeros((len(F), 2, 3))
        J[:, 0, 0] = J[:, 1, 1] = 1.0
        J[:, 0, 2], J[:, 1, 2] = -arm[:, 1], arm[:, 0]
        x = u0.copy()
        for _it in range(100):
            vi = J @ x
            s = np.sqrt((vi**2).sum(axis=1) + eps**2)
            g = Mdiag * (x - u0) + h * np.einsum("i,ikj,ik->j", F / s, J, vi)
            P = np.eye(2)[None] / s[:, None, None] - vi[:, :, None] * vi[:, None, :] / s[:, None,
                                                                                         None]**3
            H = np.diag(Mdiag) + h * np.einsum("i,iaj,iab,ibk->jk", F, J, P, J)
            step = np.linalg.solve(H, g)

            t, f0 = 1.0, _phi(x, u0, Mdiag, J, F, h, eps)
            while (_phi(x - t * step, u0, Mdiag, J, F, h, eps) > f0 - 1e-4 * t * float(g @ step)
                   and t > 1e-12):
                t *= 0.5
            x = x - t * step
            if np.abs(t * step).max() < 1e-13:
                break
        u = x
        p = p + h * u[:2]
        psi = psi + h * u[2]
    centre = p - _rot(psi) @ com
    return np.r_[centre, psi]


def _phi(y: Array, u0: Array, Mdiag: Array, J: Array, F: Array, h: float, eps: float) -> float:
    """The implicit step's objective ``½ (y − u0)ᵀ M (y − u0) + h Σ F_i |J_i y|``."""
    return float(0.5 * (Mdiag * (y - u0) ** 2).sum()
                 + h * (F * np.sqrt(((J @ y) ** 2).sum(axis=1) + eps**2)).sum())


def mujoco_slide(pkg: Package, twist0_body: Array, wrench_world: Array, T: float) -> Array:
    pkg.reset(0.0, np.asarray(twist0_body, float))
    d, va = pkg.d, pkg.va
    d.qfrc_applied[va:va + 3] = wrench_world
    mujoco.mj_step(pkg.m, d, nstep=round(T / pkg.m.opt.timestep))
    return pkg.pose()


def moves(pkg: Package, load: Array, T: float = 1.0, ramp: float = 0.1,
          tol: float = 5e-4) -> tuple[bool, float]:
    """Apply a constant generalized load ``(F_x, F_y, τ)`` (after a linear ramp) for ``T``.

    Returns (slides, creep): ``slides`` when a corner moves more than ``tol`` during the last half
    of ``T`` (above the limit by 0.05 % the default package gains 1 mm/s in 0.4 s); ``creep`` the
    largest corner displacement over the whole run [m].
    """
    pkg.reset()
    c0 = pkg.corners()
    m, d, va = pkg.m, pkg.d, pkg.va
    nr = max(1, round(ramp / m.opt.timestep))
    n = round(T / m.opt.timestep)
    for i in range(n):
        d.qfrc_applied[va:va + 3] = np.asarray(load) * min(1.0, (i + 1) / nr)
        mujoco.mj_step(m, d)
        if i == n // 2:
            c_half = pkg.corners()
    c1 = pkg.corners()
    return (bool(np.hypot(*(c1 - c_half).T).max() > tol),
            float(np.hypot(*(c1 - c0).T).max()))


def breakaway(pkg: Package, unit_load: Array, lo: float = 0.95, hi: float = 1.05,
              iters: int = 7) -> float:
    """Bisection for the breakaway multiple of ``unit_load`` (resolution (hi − lo)/2^iters)."""
    if moves(pkg, np.asarray(unit_load) * lo)[0]:
        return lo
    if not moves(pkg, np.asarray(unit_load) * hi)[0]:
        return hi
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if moves(pkg, np.asarray(unit_load) * mid)[0]:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def force_through(point: Array, direction: float, magnitude: float) -> Array:
    """Generalized load of a force ``magnitude`` at angle ``direction`` through ``point``
    (package frame at yaw 0), expressed about the footprint's centre."""
    f = magnitude * np.array([math.cos(direction), math.sin(direction)])
    return np.r_[f, point[0] * f[1] - point[1] * f[0]]
