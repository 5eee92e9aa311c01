"""The Task protocol: what every environment of the suite is, below its faces.

A task is B worlds of one problem stepped together (``n_worlds`` = B). The faces of
:mod:`iarc_gym.envs.faces` (the single ``gymnasium.Env``, the native ``VectorEnv``), the
Stable-Baselines3 adapter (:mod:`iarc_gym.envs.sb3`), the perception view
(:mod:`iarc_gym.envs.perception`) and the PettingZoo env of Mission 7b are written once
over this protocol; a task module holds only its task, its observation layout and its
docstring. ``docs/new_task.md`` registers a new task in under 150 lines.

:mod:`iarc_gym.checks` checks what users pass (numbers, seeds, masks, actions) with
errors that name what is wrong; every task and face uses it, so a rule of input is
written once.
"""

from __future__ import annotations

import inspect
from typing import Any, Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from ..checks import check_seed
from ..layout import ObsLayout

__all__ = [
    "OPTIONAL",
    "Task",
    "SceneAdapter",
    "SeededWorlds",
    "keyword_names",
    "keyword_parameters",
    "optional",
]


@runtime_checkable
class Task(Protocol):
    """B worlds of one task (module docstring). Shapes: B worlds, A = ``n_agents``.

    Attributes:
        n_worlds: B.
        n_agents: A; the single-agent faces take tasks with A = 1.
        dt: seconds per step.
        layout: the :class:`~iarc_gym.layout.ObsLayout` of one agent's flat observation.
        action_space: one agent's action in one world.
        rngs: one ``numpy.random.Generator`` per world; a world draws only from its own.

    Optional members (:data:`OPTIONAL` holds their defaults; a task that subclasses
    :class:`Task` inherits them, and the faces read a task that declares neither as
    having them):

        render_modes: the render modes the task can draw; ``()`` (the default): none, and
            then it needs no ``render(index, size)``.
        scene: a :class:`SceneAdapter` for ``obs_mode="perception"`` / ``"camera"``, or
            None (the default: truth observations only). A task that builds its adapter
            per instance names the adapter's class on its class, so that the faces offer
            the perception keywords.
    """

    n_worlds: int
    n_agents: int
    dt: float
    layout: ObsLayout
    action_space: spaces.Box
    rngs: list
    render_modes: tuple = ()
    scene: Any = None

    def seed(self, index: int, seed: int | None) -> None:
        """Give world ``index`` a fresh generator seeded with ``seed`` (None: entropy)."""

    def reset(self, mask: np.ndarray) -> None:
        """Start a new episode in the worlds where ``mask`` (B,) is true, drawing from their
        generators; the other worlds are unchanged."""

    def set_actions(self, actions: np.ndarray) -> None:
        """Keep ``actions`` ((B, *action_shape); (B, A, *action_shape) when A > 1) for the
        next :meth:`step`. The face has checked them (:func:`~iarc_gym.checks.check_actions`:
        float64 of that shape, finite; int64 for a ``Discrete`` space): the task does not
        check them again."""

    def step(self, active: np.ndarray) -> None:
        """Advance the worlds where ``active`` (B,) is true by ``dt``; the others are left
        exactly as they are."""

    def observe(self, out: np.ndarray) -> np.ndarray:
        """Fill and return ``out`` ((B, layout.size); (A, B, layout.size) when A > 1)."""

    def rewards(self) -> np.ndarray:
        """The last step's rewards, (B,) (or (B, A)) float64."""

    def terminated(self) -> np.ndarray:
        """(B,) bool: the episode ended in a terminal state (possibly the task's own array:
        read it, do not keep or change it; the same for :meth:`rewards`)."""

    def truncated(self) -> np.ndarray:
        """(B,) bool: the episode was cut (time limit), not terminated."""

    def info_arrays(self, agent: int = 0) -> dict[str, np.ndarray]:
        """Agent ``agent``'s info of every world, as arrays with a leading (B,) axis.
        (A task may also define ``info(index, agent=0)``, world ``index``'s info as Python
        scalars with the same keys: the single env's fast path.)"""

    def world_state(self, index: int) -> dict[str, Any]:
        """World ``index``'s full state as named numpy arrays (copies, SI units)."""


OPTIONAL: dict[str, Any] = {"render_modes": (), "scene": None}
"""The optional members of :class:`Task` and their defaults."""


def optional(task, name: str):
    """Member ``name`` of :data:`OPTIONAL` of ``task`` (an instance or a class), or its
    default where the task does not declare it."""
    return getattr(task, name, OPTIONAL[name])


class SceneAdapter(Protocol):
    """What the perception view needs of a task (see :mod:`iarc_gym.envs.perception`).

    ``rules`` is the scene's geometry for the renderer and detector (a
    :class:`~iarc_gym.rules.MissionRules`); ``camera_inputs(i, agent)`` returns world i's
    camera pose inputs and scene in the renderer's frame; ``fill_tracks`` writes tracks
    into an observation (the env, not perception, builds observations).
    """

    rules: Any
    n_slots: int

    def perception_params(self, params): ...

    def rng_key(self, index: int) -> int: ...

    def camera_inputs(self, index: int, agent: int) -> dict[str, Any]: ...

    def fill_tracks(self, out, layout, tracks, *, params, agent: int) -> None: ...


class SeededWorlds:
    """Mixin: ``rngs`` (one generator per world) and :meth:`seed`."""

    rngs: list

    def _init_rngs(self, n: int) -> None:
        self.rngs = [seeding.np_random(None)[0] for _ in range(n)]

    def seed(self, index: int, seed: int | None) -> None:
        """Give world ``index`` a fresh generator seeded with ``seed``."""
        self.rngs[index] = seeding.np_random(check_seed(seed))[0]


def keyword_parameters(cls) -> list[inspect.Parameter]:
    """The keyword parameters users may give ``cls``'s constructor (after the world
    count; without the names in its ``hidden_kwargs``). A constructor that takes
    ``**kwargs`` hands them on to its base class's, so the base's keywords follow its
    own, up the classes until one takes no ``**kwargs``: a task that subclasses
    :class:`~iarc_gym.envs.mission7a.Mission7Batch` with ``def __init__(self, n,
    my_option=1, **kw)`` takes ``dt``, ``rules`` and the rest too."""
    hidden = set(getattr(cls, "hidden_kwargs", ()))
    kinds = (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    out: list[inspect.Parameter] = []
    seen: set[str] = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        params = list(inspect.signature(init).parameters.values())[2:]
        for p in params:
            if p.kind in kinds and p.name not in hidden and p.name not in seen:
                out.append(p)
                seen.add(p.name)
        if not any(p.kind == inspect.Parameter.VAR_KEYWORD for p in params):
            break
    return out


def keyword_names(cls) -> list[str]:
    """The names of :func:`keyword_parameters`."""
    return [p.name for p in keyword_parameters(cls)]
