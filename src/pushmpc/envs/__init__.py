"""Gymnasium environments (optional extra ``pushmpc[gym]``).

Importing this package registers ``pushmpc/Push-v0`` with Gymnasium's registry::

    import gymnasium as gym
    import pushmpc.envs  # noqa: F401  (registers the environment)

    env = gym.make("pushmpc/Push-v0", render_mode="rgb_array")

:class:`PushEnv` works without the registry too (``PushEnv(scenario, plant=…)``); its docstring
documents the action, observation, reward, termination and randomness.
"""

from __future__ import annotations

import gymnasium as gym

from pushmpc.envs.push import DEFAULT_SCENARIO, OBS_NAMES, PushEnv, Uncertainty

__all__ = ["DEFAULT_SCENARIO", "ENV_ID", "OBS_NAMES", "PushEnv", "Uncertainty", "register"]

ENV_ID = "pushmpc/Push-v0"
"""The registered id of :class:`PushEnv` with its defaults."""


def register() -> None:
    """Register :data:`ENV_ID` (done on import; repeating it is harmless)."""
    if ENV_ID not in gym.envs.registry:
        gym.register(id=ENV_ID, entry_point="pushmpc.envs.push:PushEnv",
                     disable_env_checker=False)


register()
