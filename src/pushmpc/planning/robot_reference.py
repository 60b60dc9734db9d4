"""Robot-only references: the robot drives without pushing (repositioning between pushes).

A :class:`RobotPathReference` is made of legs (:class:`RobotLeg`) that start and stop at rest,
each a sequence of segments (:class:`RobotSegment`: straights and arcs, driven forward or in
reverse, or turns in place) driven with one smooth :class:`~pushmpc.reference.SpeedProfile`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.planning.errors import PlanningError
from pushmpc.reference import SpeedProfile

__all__ = ["RobotLeg", "RobotPathReference", "RobotSegment"]


@dataclass(frozen=True)
class RobotSegment:
    """One piece of a robot-only path.

    ``line``: straight, ``length`` [m]; ``arc``: the axle on a circle of ``radius`` [m], heading
    change ``angle`` [rad] (sign = turn direction, whichever way the robot drives); ``turn``:
    rotation in place by ``angle`` [rad].
    """

    kind: str
    length: float = 0.0
    radius: float = 0.0
    angle: float = 0.0

    def __post_init__(self) -> None:
        if self.kind == "line":
            if not self.length > 0.0:
                raise PlanningError(f"line: length must be > 0, got {self.length}")
        elif self.kind == "arc":
            if not (self.radius > 0.0 and self.angle != 0.0):
                raise PlanningError("arc: needs radius > 0 and a non-zero angle")
        elif self.kind == "turn":
            if self.angle == 0.0:
                raise PlanningError("turn: needs a non-zero angle")
        else:
            raise PlanningError(f"kind: {self.kind!r}; choose line, arc or turn")

    @property
    def parameter_length(self) -> float:
        """Length of the path parameter: metres (line, arc) or radians (turn)."""
        if self.kind == "line":
            return self.length
        if self.kind == "arc":
            return self.radius * abs(self.angle)
        return abs(self.angle)


@dataclass(frozen=True)
class RobotLeg:
    """Segments driven with one smooth start-stop speed profile (:class:`SpeedProfile`).

    A leg is either all ``turn`` segments (``speed`` in rad/s) or lines and arcs (``speed`` in
    m/s, driven backward when ``reverse``).
    """

    segments: tuple[RobotSegment, ...]
    speed: float
    ramp_time: float
    reverse: bool = False
    label: str = ""

    def __post_init__(self) -> None:
        if not self.segments:
            raise PlanningError("a leg needs at least one segment")
        turns = [s.kind == "turn" for s in self.segments]
        if any(turns) and not all(turns):
            raise PlanningError("a leg mixes turns in place with lines/arcs")
        if not (self.speed > 0.0 and self.ramp_time > 0.0):
            raise PlanningError("leg speed and ramp_time must be > 0")


class RobotPathReference:
    """Robot-only reference ``ξ_d(t)`` and disturbance ``v(t)`` through a sequence of legs.

    Each leg starts and stops at rest; within a leg the path parameter follows
    :class:`SpeedProfile` (so v, ω, v̇, ω̇ are analytic and the acceleration is continuous).
    With σ = ±1 the driving direction (0 for turns) and κ = dθ/ds: ``v_d = σ ṡ``, ``ω_d = κ ṡ``,
    ``v̇_d = σ s̈``, ``ω̇_d = κ s̈``. Exposes :meth:`robot` like :class:`PathReference`, which is
    all :class:`~pushmpc.control.mpc.LTVMPC` reads from a reference.
    """

    #: No object is pushed on this reference (``LTVMPC``'s object feedback must stay off).
    d: float = 0.0
    #: The robot's heading is the reference heading (no push direction offset, as for a rear
    #: push; :class:`~pushmpc.planning.pushes.PushReference` has the face's α).
    alpha: float = 0.0

    def __init__(self, start: ArrayLike, legs: Sequence[RobotLeg], t0: float = 0.0,
                 pause: float = 0.0) -> None:
        if not legs:
            raise PlanningError("a robot reference needs at least one leg")
        self.legs = tuple(legs)
        self.t0 = float(t0)
        self.start = np.asarray(start, dtype=float).reshape(3).copy()
        x, y, th = (float(c) for c in self.start)
        t = self.t0
        self._legs: list[dict[str, NDArray[np.float64] | SpeedProfile | float]] = []
        for leg in self.legs:
            s0, kap, sig, poses = [], [], [], []
            acc = 0.0
            for seg in leg.segments:
                L = seg.parameter_length
                if seg.kind == "line":
                    k, sg = 0.0, (-1.0 if leg.reverse else 1.0)
                elif seg.kind == "arc":
                    k, sg = seg.angle / L, (-1.0 if leg.reverse else 1.0)
                else:
                    k, sg = math.copysign(1.0, seg.angle), 0.0
                s0.append(acc)
                kap.append(k)
                sig.append(sg)
                poses.append((x, y, th))
                x, y, th = self._advance(x, y, th, k, sg, L)
                acc += L
            prof = SpeedProfile(acc, leg.speed, leg.ramp_time)
            self._legs.append({"t0": t, "s0": np.array(s0), "kappa": np.array(kap),
                               "sigma": np.array(sig), "pose0": np.array(poses), "profile": prof})
            t += prof.duration + pause
        self.end = np.array([x, y, th])
        self._starts = np.array([float(lg["t0"]) for lg in self._legs])  # type: ignore[arg-type]
        self._duration = t - pause

    @staticmethod
    def _advance(x: float, y: float, th: float, k: float, sg: float,
                 s: float) -> tuple[float, float, float]:
        if k == 0.0:
            return x + sg * s * math.cos(th), y + sg * s * math.sin(th), th
        th1 = th + k * s
        return (x + sg * (math.sin(th1) - math.sin(th)) / k,
                y - sg * (math.cos(th1) - math.cos(th)) / k, th1)

    @property
    def duration(self) -> float:
        """Absolute time at which the last leg stops [s]."""
        return self._duration

    def leg_times(self) -> list[tuple[str, float, float]]:
        """``(label, t_start, t_end)`` of every leg (absolute times) [s]."""
        out = []
        for leg, lg in zip(self.legs, self._legs, strict=True):
            prof = lg["profile"]
            assert isinstance(prof, SpeedProfile)
            t0 = float(lg["t0"])  # type: ignore[arg-type]
            out.append((leg.label, t0, t0 + prof.duration))
        return out

    def label_at(self, t: float) -> str:
        """Label of the leg active at time ``t`` (the last leg's after the end)."""
        i = int(np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0,
                        len(self.legs) - 1))
        return self.legs[i].label

    def robot(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Robot reference ``ξ_d(t)`` (…, 5) and disturbance ``v(t)`` = (v_d, ω_d, v̇_d, ω̇_d)."""
        t_in = np.asarray(t, dtype=float)
        tt = np.atleast_1d(t_in).ravel()
        xi = np.empty((tt.size, 5))
        vv = np.empty((tt.size, 4))
        which = np.clip(np.searchsorted(self._starts, tt, side="right") - 1, 0,
                        len(self._legs) - 1)
        for i, lg in enumerate(self._legs):
            m = which == i
            if not m.any():
                continue
            prof = lg["profile"]
            assert isinstance(prof, SpeedProfile)
            s, sd, sdd = prof.evaluate(tt[m] - float(lg["t0"]))  # type: ignore[arg-type]
            s0, kap, sig, pose0 = (np.asarray(lg[k]) for k in ("s0", "kappa", "sigma", "pose0"))
            j = np.clip(np.searchsorted(s0, s, side="right") - 1, 0, len(s0) - 1)
            ds = s - s0[j]
            k, sg = kap[j], sig[j]
            x0, y0, th0 = pose0[j, 0], pose0[j, 1], pose0[j, 2]
            th = th0 + k * ds
            straight = k == 0.0
            ks = np.where(straight, 1.0, k)
            x = np.where(straight, x0 + sg * ds * np.cos(th0),
                         x0 + sg * (np.sin(th) - np.sin(th0)) / ks)
            y = np.where(straight, y0 + sg * ds * np.sin(th0),
                         y0 - sg * (np.cos(th) - np.cos(th0)) / ks)
            xi[m] = np.stack([x, y, th, sg * sd, k * sd], axis=-1)
            vv[m] = np.stack([sg * sd, k * sd, sg * sdd, k * sdd], axis=-1)
        shape = t_in.shape
        return xi.reshape((*shape, 5)), vv.reshape((*shape, 4))

