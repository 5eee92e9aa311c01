"""The batched Mission 7 world: state, robot state machines, contacts and referee.

It knows nothing of Gymnasium, rewards or observations.
"""

from .state import WORLD_STATE_KEYS, Edge, Fault, TargetMode, WorldState
from .world import World

__all__ = ["World", "WorldState", "TargetMode", "Edge", "Fault", "WORLD_STATE_KEYS"]
