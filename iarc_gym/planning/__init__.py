"""Mission-level planning: which target to work on and how (touch, block, wait).

Batched over worlds, reading observations only (through the env's public layout):
:mod:`~iarc_gym.planning.predict` (what a target does if left alone, what a touch or a
block does to it), :mod:`~iarc_gym.planning.skills` (the velocity commands of a top touch,
a block and a wait, with obstacle, pole, arena and ceiling avoidance always on),
:mod:`~iarc_gym.planning.memory` (what a herder with a camera remembers of the targets),
:mod:`~iarc_gym.planning.strategies` (the greedy herder),
:mod:`~iarc_gym.planning.kernels` (the greedy herder compiled, one world at a time, as it
flies; the numpy modules are its readable reference) and
:mod:`~iarc_gym.planning.lookahead` (plans scored by rolling the simulator forward).
"""

from .lookahead import LookaheadParams, LookaheadPlanner
from .strategies import GreedyPlanner, PlannerParams

__all__ = ["GreedyPlanner", "LookaheadParams", "LookaheadPlanner", "PlannerParams"]
