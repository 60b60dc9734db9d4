"""Plants: the quasi-static pushing model and the MuJoCo physics simulation, by name.

A plant takes the robot's and the object's parameters and the control period at construction
and implements :class:`pushmpc.interfaces.Plant`. Plants are physical models in their own right:
neither reuses the controller's prediction code. :func:`create_plant` builds one by name from
the registry; :func:`register_plant` adds your own (a real robot, another simulator). Modules
are imported on first use, so ``import pushmpc.plants`` does not import MuJoCo.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from numpy.typing import ArrayLike

from pushmpc.interfaces import Measurement, Plant
from pushmpc.model.params import ObjectParams, RobotParams

__all__ = ["Measurement", "Plant", "create_plant", "plant_names", "register_plant"]

PlantFactory = Callable[..., Plant]
"""``factory(robot, obj, Ts, *, robot_pose, object_pose, **options) -> Plant``."""

_REGISTRY: dict[str, PlantFactory | str] = {
    "quasistatic": "pushmpc.plants.quasistatic:QuasiStaticPlant",
    "mujoco": "pushmpc.plants.mujoco_plant:MujocoPlant",
}


def register_plant(name: str, factory: PlantFactory) -> None:
    """Make ``factory`` available as ``create_plant(name, …)`` (replaces an existing name)."""
    if not name or not isinstance(name, str):
        raise ValueError(f"plant name must be a non-empty string, got {name!r}")
    _REGISTRY[name] = factory


def plant_names() -> tuple[str, ...]:
    """Names of the registered plants."""
    return tuple(_REGISTRY)


def _factory(name: str) -> PlantFactory:
    try:
        entry = _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown plant {name!r}; choose one of "
                         f"{', '.join(_REGISTRY)}") from None
    if isinstance(entry, str):
        module, attr = entry.split(":")
        entry = getattr(importlib.import_module(module), attr)
        _REGISTRY[name] = entry
    return entry


def create_plant(name: str, robot: RobotParams, obj: ObjectParams, Ts: float, *,
                 robot_pose: ArrayLike = (0.0, 0.0, 0.0), object_pose: ArrayLike | None = None,
                 **options: Any) -> Plant:
    """Construct the plant ``name`` (``"quasistatic"``, ``"mujoco"`` or a registered one).

    ``robot_pose``/``object_pose`` are the poses :meth:`~pushmpc.interfaces.Plant.reset` uses by
    default (``object_pose=None``: the box touching the bumper, centred on it); ``options`` go to
    the plant (MuJoCo: ``settings``, ``render``, ``width``, ``height``, ``fps``, …).
    """
    return _factory(name)(robot, obj, Ts, robot_pose=robot_pose, object_pose=object_pose,
                          **options)
