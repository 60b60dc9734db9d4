"""Reference trajectories: the object's path from segments, a smooth speed profile, and the
matching robot reference ξ_d(t) with the measured disturbance v(t) = (v_d, ω_d, v̇_d, ω̇_d).

Geometry of a face-centred push: the robot's axle centre sits ``d = bumper_offset + length/2``
behind the object's centre, with the same heading, and the pair moves as one rigid body. The
robot is a unicycle, so the pair's motion is fixed by the robot's path:

* ``line`` of length L: robot and object both travel L straight;
* ``arc`` of radius R (the circle traced by the object's centre) through angle Δ: the pair
  turns by Δ about the arc centre, the robot's axle on the concentric circle of radius
  ``√(R² − d²)``, the object's centre on the circle of radius R.

The path is driven along the robot's arc length with a speed profile that starts and stops
smoothly: during the ramps ``v = V (3τ² − 2τ³)`` with τ = t/T_r, so the acceleration
``6V τ(1 − τ)/T_r`` is continuous and zero at both ends (no acceleration jumps). Turn rate and
its derivative follow as ``ω_d = κ v_d`` and ``ω̇_d = κ v̇_d`` with κ the robot path's curvature;
at a junction between a line and an arc the curvature, hence ω_d, is discontinuous (ω̇_d has an
impulse there that the reference leaves out) unless the speed is zero there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import Segment

__all__ = ["PathReference", "SpeedProfile"]


@dataclass(frozen=True)
class SpeedProfile:
    """Smooth start-cruise-stop profile over a path of length ``length`` [m].

    Cruise speed ``speed`` [m/s] is reduced when the path is too short for two full ramps.
    """

    length: float
    speed: float
    ramp_time: float

    @property
    def cruise(self) -> float:
        """Cruise speed actually used [m/s]."""
        return min(self.speed, self.length / self.ramp_time)

    @property
    def duration(self) -> float:
        """Time from start to stop [s]."""
        if self.length <= 0.0:
            return 0.0
        return self.length / self.cruise + self.ramp_time

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """Arc length s(t) [m], speed ṡ [m/s] and acceleration s̈ [m/s²] at times ``t``."""
        t = np.asarray(t, dtype=float)
        if self.length <= 0.0:
            z = np.zeros_like(t)
            return z, z.copy(), z.copy()
        V, Tr, T = self.cruise, self.ramp_time, self.duration
        tc = np.clip(t, 0.0, T)
        tau_up = np.clip(tc / Tr, 0.0, 1.0)
        tau_dn = np.clip((T - tc) / Tr, 0.0, 1.0)
        ramp_s = lambda x: V * Tr * (x**3 - 0.5 * x**4)  # noqa: E731
        ramp_v = lambda x: V * (3 * x**2 - 2 * x**3)  # noqa: E731
        ramp_a = lambda x: V * 6 * x * (1 - x) / Tr  # noqa: E731
        up = tc < Tr
        down = tc > T - Tr
        s = np.where(up, ramp_s(tau_up), 0.5 * V * Tr + V * (tc - Tr))
        s = np.where(down, self.length - ramp_s(tau_dn), s)
        v = np.where(up, ramp_v(tau_up), V)
        v = np.where(down, ramp_v(tau_dn), v)
        a = np.where(up, ramp_a(tau_up), 0.0)
        a = np.where(down, -ramp_a(tau_dn), a)
        if Tr >= T - Tr:  # ramps meet (short path): blend is exact at the midpoint
            mid = T / 2
            s = np.where(tc <= mid, ramp_s(tau_up), self.length - ramp_s(tau_dn))
            v = np.where(tc <= mid, ramp_v(tau_up), ramp_v(tau_dn))
            a = np.where(tc <= mid, ramp_a(tau_up), -ramp_a(tau_dn))
        outside = (t < 0.0) | (t > T)
        v = np.where(outside, 0.0, v)
        a = np.where(outside, 0.0, a)
        return s, v, a


class PathReference:
    """Robot and object references along a sequence of segments (see the module docstring).

    ``start`` is the object's pose ``(x, y, θ)`` at t = 0; ``d`` the axle-to-object-centre
    distance [m]. All sampling methods are vectorised over ``t``.
    """

    alpha: float = 0.0
    """Push direction relative to the object's heading [rad]: the object's reference heading is
    the robot's minus ``alpha`` (0: pushed on its rear face)."""

    def __init__(
        self,
        segments: Sequence[Segment],
        speed: float,
        ramp_time: float,
        start: ArrayLike,
        d: float,
        t0: float = 0.0,
    ) -> None:
        if not segments:
            raise ValueError("a reference needs at least one segment")
        self.d = float(d)
        self.t0 = float(t0)
        self.segments = tuple(segments)
        x0, y0, th0 = (float(c) for c in np.asarray(start, dtype=float))
        self.object_start = np.array([x0, y0, th0])
        # Robot start: d behind the object along the common heading.
        px, py, th = x0 - d * math.cos(th0), y0 - d * math.sin(th0), th0
        s_acc = 0.0
        starts, lengths, curv, poses = [], [], [], []
        for seg in self.segments:
            if seg.kind == "line":
                L, k = seg.length, 0.0
            elif seg.kind == "arc":
                if seg.radius <= d:
                    raise ValueError(f"arc radius {seg.radius} m must exceed d = {d:.3f} m")
                rr = math.sqrt(seg.radius**2 - d**2)
                ang = math.radians(seg.angle_deg)
                L, k = rr * abs(ang), math.copysign(1.0 / rr, ang)
            else:
                raise ValueError(f"unknown segment kind {seg.kind!r}")
            starts.append(s_acc)
            lengths.append(L)
            curv.append(k)
            poses.append((px, py, th))
            px, py, th = self._advance(px, py, th, k, L)
            s_acc += L
        self._s0 = np.array(starts)
        self._len = np.array(lengths)
        self._kappa = np.array(curv)
        self._pose0 = np.array(poses)
        self.length = s_acc
        self.profile = SpeedProfile(s_acc, speed, ramp_time)

    @staticmethod
    def _advance(x: float, y: float, th: float, k: float, s: float) -> tuple[float, float, float]:
        if k == 0.0:
            return x + s * math.cos(th), y + s * math.sin(th), th
        th1 = th + k * s
        return x + (math.sin(th1) - math.sin(th)) / k, y - (math.cos(th1) - math.cos(th)) / k, th1

    @property
    def duration(self) -> float:
        """Time at which the reference stops [s] (absolute, including ``t0``)."""
        return self.t0 + self.profile.duration

    def robot(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Robot reference ``ξ_d(t)`` (…, 5) and disturbance ``v(t)`` = (v_d, ω_d, v̇_d, ω̇_d)."""
        t = np.asarray(t, dtype=float)
        s, sd, sdd = self.profile.evaluate(t - self.t0)
        idx = np.clip(np.searchsorted(self._s0, s, side="right") - 1, 0, len(self._s0) - 1)
        ds = s - self._s0[idx]
        k = self._kappa[idx]
        x0, y0, th0 = self._pose0[idx, 0], self._pose0[idx, 1], self._pose0[idx, 2]
        th = th0 + k * ds
        straight = k == 0.0
        ksafe = np.where(straight, 1.0, k)
        x = np.where(straight, x0 + ds * np.cos(th0), x0 + (np.sin(th) - np.sin(th0)) / ksafe)
        y = np.where(straight, y0 + ds * np.sin(th0), y0 - (np.cos(th) - np.cos(th0)) / ksafe)
        xi = np.stack([x, y, th, sd, k * sd], axis=-1)
        v = np.stack([sd, k * sd, sdd, k * sdd], axis=-1)
        return xi, v

    def object(self, t: ArrayLike) -> NDArray[np.float64]:
        """Object reference pose ``χ_d(t)`` (…, 3): ``d`` ahead of the robot reference."""
        xi, _ = self.robot(t)
        c, s = np.cos(xi[..., 2]), np.sin(xi[..., 2])
        return np.stack([xi[..., 0] + self.d * c, xi[..., 1] + self.d * s, xi[..., 2]], axis=-1)

    def min_turn_radius(self) -> float:
        """Smallest turning radius of the robot's path [m] (inf for straight paths)."""
        k = np.abs(self._kappa).max(initial=0.0)
        return math.inf if k == 0 else 1.0 / k

