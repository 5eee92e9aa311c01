"""PettingZoo faces of the suite: ``from iarc_gym.multiagent import mission7b_v0``."""

from .core import AGENTS, Mission7bMatches

__all__ = ["AGENTS", "Mission7bMatches"]
