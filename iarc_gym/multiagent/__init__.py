"""PettingZoo faces of the suite: ``from iarc_gym.multiagent import mission7b_v0``."""

from .mission7b_v0 import AGENTS, Mission7bMatches

__all__ = ["AGENTS", "Mission7bMatches"]
