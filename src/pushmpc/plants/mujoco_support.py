"""The MuJoCo package's floor friction: a cell quadrature of the Coulomb law of its support
pressure, realised as elliptic-cone contacts whose normal force is fixed.

The exact friction of a box sliding with twist ``(v, ω)`` on a support pressure ``p`` is
``F = −μ ∬ p v̂ dA``, ``τ = −μ ∬ p (r × v̂) dA`` (``v(r) = v + ω ẑ × r``). The footprint is cut
into at most 12 cells of equal weight (:func:`support_cells`: strips of equal weight along one
axis, each cut into cells of equal weight along the other; 4 × 3 for a square, more cells along
the axis whose pressure varies more). Each cell becomes one support point at its centre of
pressure ``c_i``, carrying its weight ``w_i m g``, with an isotropic Coulomb disc for sliding
and a torsional friction of radius ``ρ_i`` for turning on the spot, coupled as MuJoCo's
elliptic friction cone couples them:
``(f, τ_spin) = −μ w_i m g (v_i, ρ_i² ω) / √(|v_i|² + ρ_i² ω²)``. This is exact for a cell
that translates, off by second order in the cell's size when the instantaneous centre of
rotation is far from it, and bounded otherwise. ``ρ_i = α · (RMS radius of the cell's
pressure about c_i)``, one ``α`` per package (≈ 0.7–0.8) solved for so that the pure-couple
breakaway torque of the cells equals the exact one. The force breakaway ``μ m g`` (through
the centre of pressure) is exact by construction. ``"corners"`` is four point loads: four
discs, exact.

Each support point is a small sphere on the package's bottom face in contact with the floor
through an explicit pair (``condim`` 4: two tangential directions and torsion; 3 for a point
load). The package moves on planar joints, so a contact's normal direction is no degree of
freedom (its Jacobian row is zero) and its normal force is whatever the constraint's reference
and regularization give; with a fixed penetration and solver impedance it is constant. The
plant calibrates it once after compiling (:func:`calibrate_support`) and sets each pair's
friction coefficients so that ``μ_1 f_n = μ_ground w_i m g`` and ``μ_3 / μ_1 = ρ_i``.

MuJoCo's elliptic cone adds a normal force that grows with the slip speed (the "spurious
separating force" of ``scene.xml``; here it cannot lift the box but raises its friction). It
grows with ``μ_1²``, so the torsional coefficient is kept at MuJoCo's smallest friction
coefficient (1e-5, with a 5 % margin): then the friction rises by about 0.2 % at 0.2 m/s and
0.4 % at 0.4 m/s. What is left trades against creep below the limit through the contacts'
impedance ``d`` and slip damping ``b`` (``solimp``, ``solreffriction``; measured: the product of
the two is fixed by ``μ_1``); ``d = 0.99``, ``b ≈ 200 /s`` keep creep under 0.1 mm in 3 s at
0.8× the limit with the default 10 no-slip iterations. A point load (``condim`` 3, ``μ_1`` at
the floor) has no such coupling and gets ``d = 0.9999``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from pushmpc.model.limit_surface import (
    GRAVITY,
    PressureSamples,
    couple_centre,
    pressure_samples,
)
from pushmpc.model.params import ObjectParams

__all__ = ["SupportCells", "add_support", "calibrate_support", "support_cells"]

_N_CELLS = 12  # most support cells (12 contacts × 4 constraint rows)
_FOOT_RADIUS = 0.01  # radius of the support spheres [m]
_FOOT_DEPTH = 1e-3  # their fixed penetration into the floor [m]
_IMPEDANCE = 0.99  # solimp of the support contacts with torsion (constant: dmin = dmax)
_IMPEDANCE_POINT = 0.9999  # solimp of a point load's contact (μ_1 = 1.05e-5: no coupling)
_FRICTION_REF = (0.01, 1.0)  # solreffriction: slip damping b = 2/(d · 0.01 s) ≈ 200 /s
_MIN_MU = 1.05e-5  # smallest friction coefficient set (MuJoCo clamps at 1e-5)
_MIN_SPIN_RADIUS = 1e-3  # below this a cell is a point load (condim 3) [m]


@dataclass(frozen=True)
class SupportCells:
    """Support points of the package, box frame: ``points (n, 2)`` [m], ``weights (n,)``
    (fractions of the weight, summing to 1), torsional radii ``spin_radii (n,)`` [m] (0: a
    point load) and the scale ``alpha`` of the radii (1 for point loads)."""

    points: NDArray[np.float64]
    weights: NDArray[np.float64]
    spin_radii: NDArray[np.float64]
    alpha: float


def _grid_shape(s: PressureSamples, length: float, width: float) -> tuple[int, int]:
    """The cell grid ``n_x × n_y``: the most cells ``≤ _N_CELLS`` with a nominal cell aspect
    ratio within 1:2 … 2:1, the squarest of those; between a grid and its transpose (a square
    footprint: 4 × 3 or 3 × 4) more cells go along the axis whose marginal pressure departs
    more from uniform (an offset along x: 4 along x)."""
    shapes = []
    for nx in range(1, _N_CELLS + 1):
        ny = _N_CELLS // nx
        skew = abs(math.log((length / nx) / (width / ny)))
        shapes.append((nx * ny if skew <= math.log(2.0) + 1e-9 else 0, -round(skew, 9), nx, ny))
    top = max(shapes)
    nx, ny = top[2], top[3]
    if (ny, nx) in [(c[2], c[3]) for c in shapes if c[:2] == top[:2]]:
        w = s.weights.reshape(s.shape)
        mx, my = w.sum(axis=1), w.sum(axis=0)
        ux, uy = np.abs(mx - mx.mean()).sum(), np.abs(my - my.mean()).sum()
        if abs(uy - ux) > 1e-9 and (uy > ux) == (nx > ny):
            nx, ny = ny, nx
    return nx, ny


def _equal_splits(mass: NDArray[np.float64], k: int) -> NDArray[np.intp]:
    """Index of the part (of ``k`` of about equal mass) each of the consecutive ``mass`` goes
    to, by the cumulative mass at its midpoint."""
    total = mass.sum()
    mid = (np.cumsum(mass) - 0.5 * mass) / total
    return np.minimum((mid * k).astype(np.intp), k - 1)


def _partition(s: PressureSamples, nx: int, ny: int) -> SupportCells:
    """Cells of equal weight (see the module docstring), ``alpha`` solved for."""
    nsx, nsy = s.shape
    w = s.weights.reshape(nsx, nsy)
    strip = _equal_splits(w.sum(axis=1), nx)  # strip of each sample column
    cell = np.empty((nsx, nsy), dtype=np.intp)
    for i in range(nx):
        cols = strip == i
        cell[cols] = i * ny + _equal_splits(w[cols].sum(axis=0), ny)[None, :]
    ids, P = cell.ravel(), s.points
    mass = np.bincount(ids, s.weights, nx * ny)
    keep = mass > 1e-9
    mass_k = np.where(keep, mass, 1.0)
    cx = np.bincount(ids, s.weights * P[:, 0], nx * ny) / mass_k
    cy = np.bincount(ids, s.weights * P[:, 1], nx * ny) / mass_k
    r2 = np.bincount(ids, s.weights * (P[:, 0] ** 2 + P[:, 1] ** 2), nx * ny) / mass_k
    rms = np.sqrt(np.maximum(r2 - cx**2 - cy**2, 0.0))
    pts = np.stack([cx, cy], axis=1)[keep]
    wts, rms = mass[keep] / mass[keep].sum(), rms[keep]
    target = couple_centre(P, s.weights)[1]
    lo, hi = 0.0, 2.0  # the cells' couple torque grows with alpha; at 0 it is below target
    for _ in range(50):
        alpha = 0.5 * (lo + hi)
        if couple_centre(pts, wts, alpha * rms)[1] > target:
            hi = alpha
        else:
            lo = alpha
    alpha = 0.5 * (lo + hi)
    radii = alpha * rms
    radii[radii < _MIN_SPIN_RADIUS] = 0.0
    return SupportCells(pts, wts, radii, alpha)


def support_cells(obj: ObjectParams) -> SupportCells:
    """The support points of ``obj`` (see the module docstring)."""
    length, width = obj.size
    s = pressure_samples(length, width, obj.pressure, obj.com_offset, obj.pressure_grid)
    if s.shape == (4,):
        keep = s.weights > 0
        return SupportCells(s.points[keep], s.weights[keep], np.zeros(int(keep.sum())), 1.0)
    return _partition(s, *_grid_shape(s, length, width))


def add_support(spec: mujoco.MjSpec, obj: ObjectParams, cells: SupportCells) -> SupportCells:
    """Add the support spheres ``support{i}`` of ``cells`` to the package body of ``spec`` and
    their floor pairs ``floor_support{i}`` (friction set later by :func:`calibrate_support`)."""
    body = spec.body("package")
    z = -0.5 * obj.height + _FOOT_RADIUS - _FOOT_DEPTH
    for i, ((x, y), rho) in enumerate(zip(cells.points, cells.spin_radii, strict=True)):
        d = _IMPEDANCE if rho > 0 else _IMPEDANCE_POINT
        body.add_geom(name=f"support{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[_FOOT_RADIUS, 0.0, 0.0], pos=[float(x), float(y), z], contype=0,
                      conaffinity=0, group=3, mass=0.0, rgba=[0.2, 0.6, 0.9, 1.0])
        spec.add_pair(name=f"floor_support{i}", geomname1="floor", geomname2=f"support{i}",
                      condim=4 if rho > 0 else 3, solref=[-1.0, 0.0],
                      solreffriction=list(_FRICTION_REF), solimp=[d, d, 0.001, 0.5, 2.0],
                      friction=[1.0, 1.0, max(float(rho), _MIN_MU), _MIN_MU, _MIN_MU])
    return cells


def calibrate_support(model: mujoco.MjModel, obj: ObjectParams, cells: SupportCells) -> None:
    """Set the support pairs' normal stiffness and friction of a compiled ``model`` so that
    each support point carries its share of the weight as friction (see the module docstring).

    The normal force of a pair is proportional to its (direct) stiffness and read from one
    ``mj_forward`` at rest; the stiffness is then scaled to the wanted normal force
    ``f_n = w_i μ_ground m g ρ_i / μ_3`` (``f_n = w_i μ_ground m g / μ_1`` for a point load).
    """
    pairs = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PAIR, f"floor_support{i}")
             for i in range(len(cells.weights))]
    data = mujoco.MjData(model)
    for j in range(model.njnt):  # everything on a free joint (the robot) far away, at rest
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            data.qpos[model.jnt_qposadr[j]] -= 100.0
    mujoco.mj_forward(model, data)
    fn = np.zeros(len(pairs))
    f6 = np.zeros(6)
    geom_of = {int(model.pair_geom2[p]): k for k, p in enumerate(pairs)}
    for c in range(data.ncon):
        g1, g2 = (int(g) for g in data.contact[c].geom)
        k = geom_of.get(g2, geom_of.get(g1, -1))
        if k >= 0:
            mujoco.mj_contactForce(model, data, c, f6)
            fn[k] = f6[0]
    if not (fn > 0).all():
        raise RuntimeError("support calibration: a support point does not touch the floor")
    weight = obj.mu_ground * obj.mass * GRAVITY
    for k, p in enumerate(pairs):
        load = weight * float(cells.weights[k])  # the point's friction force when sliding
        rho = float(cells.spin_radii[k])
        mu1 = _MIN_MU / rho if rho > 0 else _MIN_MU
        mu1 = max(mu1, _MIN_MU)
        target = load / mu1
        model.pair_solref[p, 0] *= target / fn[k]
        model.pair_friction[p, :3] = (mu1, mu1, max(mu1 * rho, _MIN_MU))
