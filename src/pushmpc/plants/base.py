"""The plant protocol: what the closed loop needs from a simulated (or real) robot.

A plant takes velocity commands ``(v, ω)`` — as a Pioneer 3-DX takes them over ROS — advances
one control period, and returns what the robot would measure. Plants are physical models in
their own right: neither plant reuses the controller's prediction code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.scenario import Scenario

__all__ = ["Measurement", "Plant", "make_plant"]


@dataclass(frozen=True)
class Measurement:
    """What the robot measures at one control instant (Σ_w, SI units)."""

    t: float
    """Time since reset [s]."""
    robot_pose: NDArray[np.float64]
    """Robot axle centre and heading ``(x, y, θ)`` [m, m, rad]."""
    robot_velocity: NDArray[np.float64]
    """Measured forward speed and turn rate ``(v, ω)`` [m/s, rad/s]."""
    object_pose: NDArray[np.float64]
    """Object centre and heading ``(x, y, θ)`` [m, m, rad]."""


@runtime_checkable
class Plant(Protocol):
    """A robot pushing an object. ``reset`` then repeated ``step``."""

    name: str

    def reset(
        self, scenario: Scenario, robot_pose: ArrayLike, object_pose: ArrayLike
    ) -> Measurement:
        """Place robot (at rest) and object; returns the first measurement (t = 0)."""
        ...

    def step(self, v: float, omega: float) -> Measurement:
        """Apply the velocity command for one control period ``scenario.controller.Ts``."""
        ...

    def close(self) -> None:
        """Release resources (renderers, files)."""
        ...


def make_plant(kind: str, *, video: bool = False) -> Plant:
    """Construct a plant by name: ``"quasistatic"`` or ``"mujoco"`` (``video``: MuJoCo only)."""
    if kind == "quasistatic":
        if video:
            raise ValueError("video recording needs the MuJoCo plant")
        from pushmpc.plants.quasistatic import QuasiStaticPlant

        return QuasiStaticPlant()
    if kind == "mujoco":
        from pushmpc.plants.mujoco_plant import MujocoPlant

        return MujocoPlant(render=True) if video else MujocoPlant()
    raise ValueError(f"unknown plant {kind!r}; choose quasistatic or mujoco")
