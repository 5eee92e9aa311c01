"""iarc-gym: Gymnasium and PettingZoo environments for IARC Mission 7 UAV herding.

Importing the package registers the environment ids with Gymnasium.
"""

from __future__ import annotations

import gymnasium as gym

from .rules import PRESETS, MissionRules, get_rules

__version__ = "0.1.0"
__all__ = ["MissionRules", "PRESETS", "get_rules", "__version__"]


def _register() -> None:
    ids = {
        "iarc_gym/Mission7a-v0": dict(
            entry_point="iarc_gym.envs.mission7a:Mission7aEnv",
            vector_entry_point="iarc_gym.envs.mission7a:Mission7aVectorEnv",
        ),
        "iarc_gym/Mission7aMacro-v0": dict(
            entry_point="iarc_gym.envs.mission7a_macro:Mission7aMacroEnv",
            vector_entry_point="iarc_gym.envs.mission7a_macro:Mission7aMacroVectorEnv",
        ),
        "iarc_gym/Intercept-v0": dict(
            entry_point="iarc_gym.envs.intercept:InterceptEnv",
            vector_entry_point="iarc_gym.envs.intercept:InterceptVectorEnv",
        ),
        "iarc_gym/X8Velocity-v0": dict(
            entry_point="iarc_gym.envs.x8_velocity:X8VelocityEnv",
            vector_entry_point="iarc_gym.envs.x8_velocity:X8VelocityVectorEnv",
        ),
    }
    for env_id, kw in ids.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **kw)
    # the ladder of Mission 7a (iarc_gym/envs/ladder.py, docs/ladder.md)
    from .envs.ladder import RUNGS

    for rung in RUNGS:
        if rung.id not in gym.registry:
            gym.register(**rung.register_kwargs())


_register()
