"""The interface every UAV model implements: a commanded velocity in, UAV state out.

A model advances ``uav_pos`` (B, K, 3) m and ``uav_vel`` (B, K, 3) m/s in the world frame
(z up; z is the altitude of the UAV's underside) and its own state ``uav_extra``
(B, K, E), in place, for the worlds where ``active`` is true. It never sinks below
``floor`` (B, K) m, the surface under each UAV that the world reports. It knows nothing
of the arena.
"""

from __future__ import annotations

import abc

import numpy as np
from numba import njit

__all__ = ["UAVModel"]


class UAVModel(abc.ABC):
    """A batched UAV plant with its controller, driven by world-frame velocity commands.

    A model keeps its constants in ``self.params``, a dataclass with at least
    ``max_speed_xy``, ``max_speed_z`` and ``body_radius``; the properties below read them
    (override them for a model whose limits come from elsewhere).
    """

    name: str = "abstract"
    """Registry name (``uav_model=`` in the envs)."""

    params: object
    """The model's parameter dataclass."""

    @property
    def max_speed_xy(self) -> float:
        """Largest horizontal speed a command may ask for, m/s (an action of 1 maps here)."""
        return self.params.max_speed_xy

    @property
    def max_speed_z(self) -> float:
        """Largest climb or descent rate a command may ask for, m/s."""
        return self.params.max_speed_z

    @property
    def body_radius(self) -> float:
        """Radius of the cylinder that stands for the vehicle in contacts, m."""
        return self.params.body_radius

    @property
    def extra_size(self) -> int:
        """Width E of the model's own state per UAV."""
        return 0

    def reset(self, mask: np.ndarray, pos: np.ndarray, vel: np.ndarray, extra: np.ndarray) -> None:
        """Initialise the model's own state for the worlds in ``mask`` (at rest)."""
        if extra.shape[-1]:
            extra[mask] = 0.0

    @abc.abstractmethod
    def step(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        extra: np.ndarray,
        cmd_vel: np.ndarray,
        *,
        floor: np.ndarray,
        active: np.ndarray,
        dt: float,
    ) -> None:
        """Advance the worlds in ``active`` by ``dt`` s toward ``cmd_vel`` (B, K, 3) m/s."""

    def command_from_action(self, action: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Scale actions in [-1, 1] (B, K, 3) to world-frame velocity commands, m/s.

        Each action is clipped to [-1, 1]; (a0, a1) times ``max_speed_xy`` is the
        horizontal command, shortened to ``max_speed_xy`` when longer; a2 times
        ``max_speed_z`` the vertical one. Raises ``ValueError`` (and leaves ``out``
        unchanged) if any value is NaN or inf.
        """
        a = np.ascontiguousarray(action, dtype=np.float64)
        if a.ndim != 3 or a.shape[2] != 3:
            raise ValueError(f"actions must have shape (B, K, 3), got {a.shape}")
        cmd = np.empty(a.shape, np.float64) if out is None else out
        bad = actions_to_commands(a, self.max_speed_xy, self.max_speed_z, cmd)
        if bad >= 0:
            idx = np.unravel_index(bad, a.shape)
            raise ValueError(
                f"action contains NaN or inf at index {tuple(map(int, idx))} "
                f"(value {a[idx]}); the world was not stepped"
            )
        return cmd


@njit(cache=True)
def actions_to_commands(a, vmax_xy, vmax_z, out):
    """Write the velocity commands of actions ``a`` (B, K, 3) into ``out`` (see
    :meth:`UAVModel.command_from_action`). Returns the flat index of the first value
    that is not finite (and writes nothing), or -1."""
    flat = a.ravel()
    for i in range(flat.size):
        if not np.isfinite(flat[i]):
            return i
    for b in range(a.shape[0]):
        for k in range(a.shape[1]):
            x = max(-1.0, min(1.0, a[b, k, 0])) * vmax_xy
            y = max(-1.0, min(1.0, a[b, k, 1])) * vmax_xy
            z = max(-1.0, min(1.0, a[b, k, 2])) * vmax_z
            n = np.sqrt(x * x + y * y)
            if n > vmax_xy:
                x *= vmax_xy / n
                y *= vmax_xy / n
            out[b, k, 0] = x
            out[b, k, 1] = y
            out[b, k, 2] = z
    return -1
