"""Settings of the MuJoCo plant (the ``[mujoco]`` table of a scenario file).

Kept apart from :mod:`pushmpc.plants.mujoco_plant` so that reading a scenario does not import
MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass

from pushmpc._schema import param

__all__ = ["MujocoSettings"]


@dataclass(frozen=True)
class MujocoSettings:
    """MuJoCo plant settings."""

    timestep: float = param(0.002, "physics timestep [s]; the control period must be a whole "
                            "multiple of it", lo=1e-5, hi=0.05)
    iterations: int = param(50, "constraint solver iterations", lo=1, hi=10000)
    noslip_iterations: int = param(10, "no-slip solver iterations", lo=0, hi=10000)
    wheel_kv: float = param(20.0, "wheel velocity-servo gain [N·m·s/rad]", lo=1e-3,
                            hi=1e6)
    wheel_torque: float = param(20.0, "wheel motor torque limit [N·m]", lo=1e-3,
                                hi=1e6)
