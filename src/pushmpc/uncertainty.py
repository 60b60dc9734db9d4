"""What the world does to a closed loop that the controller's model does not: sensing, shoves
and solver faults.

Three scenario sections, each a frozen settings dataclass validated like the others
(:mod:`pushmpc.scenario`), and the machinery :func:`pushmpc.simulate` wires between plant and
policy::

    true = plant.step(command)            # the plant's true poses (what the metrics use)
    true = shoves.apply(plant, true)      # [[disturbances]]: the package displaced at its time
    seen = channel(true)                  # [sensing]: noise, delay, dropout
    step = policy.step(seen)              # the controller only ever sees ``seen``
                                          # [faults]: its QP solve reported failed at random

* :class:`SensingSettings` / :class:`MeasurementChannel` — Gaussian noise on the measured robot
  and package positions and headings, a delay of whole control periods, and dropout (a missing
  measurement: the policy gets the last one delivered). A delivered measurement carries the
  current time ``t`` (the controller's clock) with the poses and velocity sampled
  ``age`` periods earlier.
* :class:`Disturbance` / :class:`DisturbanceSchedule` — the package shoved by ``(dx, dy, dθ)``
  (world frame) at the first control instant at or after ``time``, just before that instant's
  measurement; the plant does it (``displace_object``), so the contact resolves physically.
* :class:`FaultSettings` / :class:`QPFaultInjector` — each QP solve is reported failed with
  probability ``qp_failure_rate`` (the controller then uses its fallbacks).

Randomness comes from one top-level ``seed``: :func:`random_streams` spawns independent NumPy
generators for the sensing channel and the fault injector, so the same seed gives the same run
bit for bit and enabling one feature does not change the other's draws. With everything at its
default (no noise, no delay, no dropout, no shoves, no faults) nothing is wrapped and a run is
exactly the unperturbed one.

This module sits at the simulation layer: it imports only :mod:`pushmpc.interfaces`,
:mod:`pushmpc._schema` and NumPy.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import MISSING, dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from pushmpc._schema import param
from pushmpc.interfaces import Measurement
from pushmpc.model.robot import wrap_angle

__all__ = [
    "Disturbance",
    "DisturbanceSchedule",
    "FaultSettings",
    "MeasurementChannel",
    "QPFaultInjector",
    "SensingSettings",
    "Shovable",
    "random_streams",
]


@dataclass(frozen=True)
class SensingSettings:
    """What the controller receives (the ``[sensing]`` table); all off by default."""

    position_noise: float = param(0.0, "σ of the Gaussian noise on each measured position "
                                  "coordinate, robot and package [m]", lo=0.0, hi=1.0)
    heading_noise_deg: float = param(0.0, "σ of the Gaussian noise on the measured robot and "
                                     "package headings [deg]", lo=0.0, hi=45.0)
    delay_steps: int = param(0, "measurements arrive this many control periods late",
                             lo=0, hi=100)
    dropout: float = param(0.0, "probability that a measurement is missing (the policy gets the "
                           "last one delivered)", lo=0.0, hi=0.99)

    @property
    def active(self) -> bool:
        """True when the channel changes anything."""
        return bool(self.position_noise or self.heading_noise_deg or self.delay_steps
                    or self.dropout)


@dataclass(frozen=True)
class Disturbance:
    """One shove of the package (a ``[[disturbances]]`` table)."""

    time: float = param(MISSING, "when the package is displaced [s] (the first control instant "
                        "at or after it)", lo=0.0, hi=1e5)
    object_shift: tuple[float, float, float] = param(
        MISSING, "displacement (dx, dy, dθ) of the package in the world frame [m, m, rad]",
        lo=-2.0, hi=2.0, n=3)


@dataclass(frozen=True)
class FaultSettings:
    """Injected solver faults (the ``[faults]`` table); off by default."""

    qp_failure_rate: float = param(0.0, "probability that a QP solve is reported failed "
                                   "(exercises the controller's fallbacks)", lo=0.0, hi=1.0)

    @property
    def active(self) -> bool:
        """True when faults are injected."""
        return self.qp_failure_rate > 0.0


def random_streams(seed: int, n: int = 2) -> list[np.random.Generator]:
    """``n`` independent generators from one seed: ``[sensing, faults]`` for a run."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


class MeasurementChannel:
    """Between plant and policy: noise, delay and dropout (see the module docstring).

    Per control instant ``k`` the plant's true measurement is corrupted (six normal draws: robot
    x, y, θ, package x, y, θ) and queued; the sample taken at ``k − delay_steps`` arrives (before
    that, only the first sample is known) and is lost with probability ``dropout`` (one uniform
    draw; the first sample is never lost). The policy receives the last sample that arrived,
    stamped with the current time. Draws happen every instant whatever the settings, so the noise
    sequence of a seed does not depend on the delay or the dropout.
    """

    def __init__(self, settings: SensingSettings, rng: np.random.Generator) -> None:
        self.settings = settings
        self.rng = rng
        self._sig_p = float(settings.position_noise)
        self._sig_h = math.radians(settings.heading_noise_deg)
        self._queue: deque[tuple[int, Measurement]] = deque(maxlen=settings.delay_steps + 1)
        self._held: tuple[int, Measurement] | None = None
        self._k = 0
        self.dropped = 0
        """Samples lost so far."""

    @property
    def age(self) -> int:
        """Control periods between the delivered sample and now."""
        return 0 if self._held is None else self._k - 1 - self._held[0]

    def _corrupt(self, m: Measurement) -> Measurement:
        n = self.rng.standard_normal(6)
        r = np.array(m.robot_pose, dtype=float)
        o = np.array(m.object_pose, dtype=float)
        if self._sig_p:
            r[:2] += self._sig_p * n[:2]
            o[:2] += self._sig_p * n[3:5]
        if self._sig_h:  # headings stay in (-π, π]; without noise they are passed on exactly
            r[2] = float(wrap_angle(r[2] + self._sig_h * n[2]))
            o[2] = float(wrap_angle(o[2] + self._sig_h * n[5]))
        return Measurement(t=m.t, robot_pose=r, robot_velocity=np.array(m.robot_velocity,
                                                                        dtype=float),
                           object_pose=o)

    def reset(self) -> None:
        """Forget every sample (the next call is instant 0)."""
        self._queue.clear()
        self._held = None
        self._k = 0
        self.dropped = 0

    def __call__(self, true: Measurement) -> Measurement:
        """The measurement the policy receives at ``true.t``."""
        k = self._k
        self._queue.append((k, self._corrupt(true)))
        lost = self.rng.random() < self.settings.dropout
        d = self.settings.delay_steps
        if k == 0:
            self._held = self._queue[0]
        elif k >= d:
            if lost:
                self.dropped += 1
            else:
                self._held = self._queue[0]
        self._k = k + 1
        assert self._held is not None
        s = self._held[1]
        return Measurement(t=true.t, robot_pose=s.robot_pose, robot_velocity=s.robot_velocity,
                           object_pose=s.object_pose)


@runtime_checkable
class Shovable(Protocol):
    """A plant whose package can be displaced (both of pushmpc's plants are)."""

    def displace_object(self, delta: ArrayLike) -> Measurement:
        """Move the package by ``(dx, dy, dθ)`` (world frame), at rest; return the
        measurement after the contacts have resolved."""
        ...


class DisturbanceSchedule:
    """Applies :class:`Disturbance` shoves to a plant at their times."""

    def __init__(self, disturbances: tuple[Disturbance, ...] | list[Disturbance]) -> None:
        self.disturbances = tuple(sorted(disturbances, key=lambda d: d.time))
        self.reset()

    def reset(self) -> None:
        """None applied yet."""
        self._next = 0
        self.applied: list[tuple[float, Disturbance]] = []
        """``(t, disturbance)``: the control instant at which each was applied."""

    def apply(self, plant: object, measurement: Measurement) -> Measurement:
        """Apply every shove due at ``measurement.t``; return the (new) true measurement."""
        m = measurement
        while (self._next < len(self.disturbances)
               and self.disturbances[self._next].time <= m.t + 1e-9):
            if not isinstance(plant, Shovable):
                raise TypeError(f"plant {getattr(plant, 'name', plant)!r} has no "
                                "displace_object(): it cannot take [[disturbances]]")
            dist = self.disturbances[self._next]
            m = plant.displace_object(np.asarray(dist.object_shift, dtype=float))
            self.applied.append((float(m.t), dist))
            self._next += 1
        return m


class QPFaultInjector:
    """``injector()`` is True with probability ``rate``: give it to
    :class:`~pushmpc.control.LTVMPC` (``fault_injector``) to report that many QP solves failed."""

    def __init__(self, rate: float, rng: np.random.Generator) -> None:
        if not 0.0 <= rate <= 1.0:
            raise ValueError(f"rate must be in [0, 1], got {rate!r}")
        self.rate = float(rate)
        self.rng = rng
        self.calls = 0
        self.injected = 0

    def __call__(self) -> bool:
        self.calls += 1
        hit = bool(self.rng.random() < self.rate)
        self.injected += hit
        return hit
