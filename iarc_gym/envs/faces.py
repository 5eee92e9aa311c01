"""The Gymnasium faces of every task: one ``gymnasium.Env`` and one native ``VectorEnv``.

An env module declares ``class XEnv(TaskEnv): task_class = XTask`` (and the same with
:class:`TaskVectorEnv`); everything else a face does is written here once:

- keyword arguments: the task's own (its constructor's, declared nowhere else:
  :func:`~iarc_gym.envs.task.keyword_parameters`), plus the face's (``render_mode``,
  :class:`Observation`'s ``obs_format``, ``obs_mode``, ``camera_size``, ``perception``,
  ``degradations``, and ``render_size``; the vector env adds ``num_envs``,
  ``max_episode_steps`` and ``autoreset_mode``); an unknown one is a ``TypeError`` that
  lists the valid ones, and ``inspect.signature`` / ``help()`` show them all. The
  PettingZoo env of Mission 7b is built by the same :meth:`_Face._build`;
- seeding (``reset(seed=s)``; the vector env takes an int s, giving world i the seed
  s + i, or a list of seeds), ``reset(options={"reset_mask": mask})``, and a clear error
  for unknown options, ``seed=True``, integer masks, ``step`` before ``reset`` or after
  the episode ended (single env);
- actions of exactly ``action_space.shape`` (single) or ``(num_envs, *shape)`` (vector),
  of a real numeric dtype (float or int; a ``Discrete`` space's integers, integral floats
  too): None, bool, complex, str or object is a ``TypeError`` naming it, any other
  shape, NaN or inf a ``ValueError``, and nothing is stepped
  (:func:`~iarc_gym.checks.check_space_actions`). This is the only check: the task gets
  float64 (int64 for ``Discrete``) actions of its batched shape and does not check them
  again;
- observations (:class:`Observation`): flat or dict, truth, perception or camera;
- auto-reset: ``AutoresetMode.NEXT_STEP`` (Gymnasium's default: the step after a world's
  episode ended resets it, with reward 0, its action ignored, neither terminated nor
  truncated) or ``SAME_STEP`` (reset at once; ``info["final_obs"]`` and
  ``info["final_info"]`` hold the last observation and info); info as (N,) arrays with
  Gymnasium's ``_key`` masks.

World i of a vector env seeded with s_i runs bit for bit as the single env seeded with s_i.
"""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..checks import (
    check_actions,
    check_int,
    check_kwargs,
    check_mask,
    check_seed,
    check_space_actions,
    resolve_seeds,
)
from .perception import PerceptionView
from .task import keyword_names, keyword_parameters, optional

__all__ = ["TaskEnv", "TaskVectorEnv", "Observation", "OBS_FORMATS", "OBS_MODES"]

OBS_FORMATS = ("flat", "dict")
OBS_MODES = ("truth", "perception", "camera")
"""``obs_mode``: ground-truth targets, targets from the camera's tracker, or the image."""


class Observation:
    """How a face turns a task into observations, for each of its agents.

    Args:
        task: the :class:`~iarc_gym.envs.task.Task`.
        obs_format: ``"flat"`` (a Box) or ``"dict"`` (a Dict of the layout's fields).
        obs_mode: ``"truth"``, ``"perception"`` or ``"camera"`` (:data:`OBS_MODES`).
        camera_size, perception, degradations: perception options (not with "truth").
        bind: let a task that offers ``bind_observation(out)`` write the true
            observations into this object's buffer while it steps (one agent; not with
            "camera"); the face that asks must not change the state between a step and
            :meth:`get`.

    Its keyword parameters (but ``bind``) are the observation options of every face
    (:func:`~iarc_gym.envs.task.keyword_parameters`); those in :attr:`scene_kwargs` need a
    task with a camera scene.
    """

    hidden_kwargs = ("bind",)
    scene_kwargs = ("obs_mode", "camera_size", "perception", "degradations")

    def __init__(
        self,
        task,
        *,
        obs_format: str = "flat",
        obs_mode: str = "truth",
        camera_size=None,
        perception=None,
        degradations=None,
        bind: bool = True,
    ) -> None:
        if obs_format not in OBS_FORMATS:
            raise ValueError(f"obs_format must be one of {OBS_FORMATS}, got {obs_format!r}")
        if obs_mode not in OBS_MODES:
            raise ValueError(f"obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
        if obs_mode == "camera" and obs_format != "flat":
            raise ValueError('obs_mode="camera" gives an image; use obs_format="flat"')
        if obs_mode == "truth" and not (
            camera_size is None and perception is None and degradations is None
        ):
            raise ValueError(
                'camera_size, perception and degradations need obs_mode="perception" or "camera"'
            )
        self.task = task
        self.format = obs_format
        self.mode = obs_mode
        b, a = task.n_worlds, task.n_agents
        self.views: list[PerceptionView] = []
        if obs_mode != "truth":
            self.views = [
                PerceptionView(
                    task,
                    obs_mode,
                    camera_size=camera_size,
                    params=perception,
                    degradations=degradations,
                    agent=k,
                )
                for k in range(a)
            ]
        self.layout = self.views[0].layout if obs_mode == "perception" else task.layout
        if obs_mode == "camera":
            self.space = self.views[0].space()
        else:
            self.space = self.layout.box() if obs_format == "flat" else self.layout.dict_space()
        shape = (b, task.layout.size) if a == 1 else (a, b, task.layout.size)
        self._truth = np.zeros(shape, np.float32)
        self._pobs = np.zeros((a, b, self.layout.size), np.float32)
        self._fast = obs_mode == "truth" and obs_format == "flat" and a == 1
        binder = getattr(task, "bind_observation", None) if bind else None
        self._bound = bool(
            binder is not None and obs_mode != "camera" and a == 1 and binder(self._truth)
        )

    def reset(self, mask: np.ndarray) -> None:
        """Forget the tracks of the worlds in ``mask`` (they start a new episode)."""
        for view in self.views:
            view.reset(mask)

    def get(self, dt) -> list:
        """Each agent's observations of every world (new arrays): (B, size) flat, a dict
        of (B, *shape) fields, or (B, H, W, 3) images. ``dt`` (B,) s since each world's
        last camera frame; NaN: no new frame (the world's last perception observation is
        repeated). Truth observations do not depend on ``dt``."""
        task, a = self.task, self.task.n_agents
        if self.mode == "camera":
            return [np.stack([v.image(i) for i in range(task.n_worlds)]) for v in self.views]
        truth = self._truth if self._bound else task.observe(self._truth)
        truth = truth[None] if a == 1 else truth
        if self.mode == "perception":
            dt = np.broadcast_to(np.asarray(dt, np.float64), (task.n_worlds,))
            for k, view in enumerate(self.views):
                for i in np.flatnonzero(~np.isnan(dt)):
                    view.fill(i, truth[k, i], float(dt[i]), self._pobs[k, i])
            flat = [self._pobs[k].copy() for k in range(a)]
        else:
            flat = [truth[k].copy() for k in range(a)]
        if self.format == "dict":
            return [
                {n: np.ascontiguousarray(v) for n, v in self.layout.unpack(f).items()} for f in flat
            ]
        return flat

    def first(self, dt) -> Any:
        """Agent 0's observation of world 0 (the single env's): a new array or dict."""
        if self._fast:
            return (self._truth if self._bound else self.task.observe(self._truth))[0].copy()
        return row(self.get(dt)[0], 0)


def row(obs, i: int):
    """World i's observation from batched observations (a copy; dicts field by field)."""
    if isinstance(obs, dict):
        return {k: v[i].copy() for k, v in obs.items()}
    return obs[i].copy()


def info_row(info: dict[str, np.ndarray], i: int) -> dict[str, Any]:
    """World i's info as Python scalars (arrays for vector-valued keys)."""
    return {k: (v[i].item() if np.ndim(v) == 1 else np.array(v[i])) for k, v in info.items()}


_OBS_KWARGS = tuple(keyword_names(Observation))
"""The observation options every face takes (:class:`Observation`'s keywords)."""


def _face_kwargs(cls) -> dict[str, Any]:
    """The face's own keywords and defaults for its task class: no perception options
    for a task without a camera scene (its class's ``scene`` None or not declared), no
    render size for one that draws nothing (:data:`~iarc_gym.envs.task.OPTIONAL`)."""
    out = dict(cls._face_defaults)
    if optional(cls.task_class, "scene") is None:
        for k in Observation.scene_kwargs:
            del out[k]
    if not optional(cls.task_class, "render_modes"):
        del out["render_size"]
    return out


def _lead_parameters(init) -> list[inspect.Parameter]:
    """The named parameters of a face's ``__init__(self, ..., **kwargs)``, without self."""
    params = list(inspect.signature(init).parameters.values())[1:]
    return [p for p in params if p.kind != inspect.Parameter.VAR_KEYWORD]


def _face_signature(cls, lead: list[inspect.Parameter]) -> inspect.Signature:
    """The face's full signature: ``lead``, the task's keywords, then the face's."""
    kw = inspect.Parameter.KEYWORD_ONLY
    own = [inspect.Parameter(n, kw, default=d) for n, d in _face_kwargs(cls).items()]
    task = [p.replace(kind=kw) for p in keyword_parameters(cls.task_class)]
    return inspect.Signature(lead + task + own)


def face_init(init):
    """Mark a face's ``__init__(self, <lead parameters>, **kwargs)`` that hands its
    keywords to :meth:`_Face._build`: a class with a ``task_class`` whose constructor is
    such an ``__init__`` (its own or inherited) shows the full signature, the lead
    parameters, the task's keywords, then the face's (``inspect.signature``, ``help()``)."""
    init.face_init = True
    return init


class _Face:
    """What the single and the vector face share: construction from the task.

    Args:
        render_mode: None or one of the env's ``metadata["render_modes"]``
            (``"rgb_array"``: a top-down image, uint8 RGB, ``render_size`` square).
        obs_format: ``"flat"`` (a Box) or ``"dict"`` (a Dict of the layout's fields).
        obs_mode: ``"truth"``, ``"perception"`` or ``"camera"`` (:data:`OBS_MODES`;
            the last two where the task has a camera scene).
        camera_size: (width, height) of the camera image, px, each from 8 to the
            camera's own size (None: the camera's own); not with ``"truth"``.
        perception: the camera, detector and tracker parameters (a
            ``PerceptionParams`` or a mapping of its fields); not with ``"truth"``.
        degradations: image degradations, a mapping such as ``{"motion_blur": 2,
            "noise": 1}`` (``iarc_gym.perception.degrade``); not with ``"truth"``.
        render_size: side of a rendered frame, px, in [16, 4096].
        num_envs: worlds of the vector face, in [1, 1,048,576].
        max_episode_steps: the vector face's step limit (None: the task's own clock).
        autoreset_mode: the vector face's ``AutoresetMode``, NEXT_STEP or SAME_STEP.
    """

    task_class: type | None = None
    _face_defaults = dict(
        {p.name: p.default for p in keyword_parameters(Observation)}, render_size=512
    )

    def __init_subclass__(cls, **kw) -> None:
        super().__init_subclass__(**kw)
        if cls.task_class is not None and getattr(cls.__init__, "face_init", False):
            cls.__signature__ = _face_signature(cls, _lead_parameters(cls.__init__))

    def _build(self, n: int, render_mode, kwargs: dict) -> None:
        """Check ``kwargs`` (the task's and the face's keywords), build the task of ``n``
        worlds from them and the face's :class:`Observation`; error messages name the
        face by its ``metadata["name"]`` or class name."""
        if self.task_class is None:
            raise TypeError(f"{type(self).__name__} has no task_class")
        init = next(
            k.__dict__["__init__"]
            for k in type(self).__mro__
            if getattr(k.__dict__.get("__init__"), "face_init", False)
        )
        lead = [p.name for p in _lead_parameters(init)]
        valid = keyword_names(self.task_class) + list(_face_kwargs(type(self)))
        check_kwargs(self.metadata.get("name", type(self).__name__), kwargs, lead + valid)
        face = {k: kwargs.pop(k, d) for k, d in self._face_defaults.items()}
        self.task = task = self.task_class(n, **kwargs)
        modes = list(optional(task, "render_modes"))
        if render_mode is not None and render_mode not in modes:
            raise ValueError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
        self.render_mode = render_mode
        self.render_size = check_int("render_size", face.pop("render_size"), 16, 4096)
        # a face whose step hook changes the state (the real vehicle's) observes after it
        bind = getattr(type(self), "_on_step", TaskEnv._on_step) is TaskEnv._on_step
        self.obs = Observation(task, **{k: face[k] for k in _OBS_KWARGS}, bind=bind)
        self.obs_format, self.obs_mode = self.obs.format, self.obs.mode
        self.layout = self.obs.layout
        self.perception = self.obs.views[0] if self.obs.views else None
        self.dt = task.dt
        self.rules = getattr(task, "rules", None)
        self.uav_model = getattr(task, "uav", None)
        self.params = getattr(task, "params", None)
        self.metadata = dict(self.metadata, render_modes=modes, render_fps=round(1.0 / task.dt))
        self._started = False

    def world_state(self, index: int = 0) -> dict[str, Any]:
        """World ``index``'s full state as named numpy arrays (copies; see the task)."""
        return self.task.world_state(int(index))


class TaskEnv(_Face, gym.Env):
    """A task of one world as a ``gymnasium.Env`` (module docstring)."""

    metadata: dict[str, Any] = {"render_modes": [], "render_fps": 10}

    @face_init
    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self._build(1, render_mode, kwargs)
        self.observation_space = self.obs.space
        self.action_space = self.task.action_space
        self._all = np.ones(1, np.bool_)
        self._ended = False
        # per-step lookups done once: the task's scalar info (the fast path), a Box
        # action's check (check_space_actions' own for a Box, without the dispatch)
        self._task_info = getattr(self.task, "info", None)
        space = self.action_space
        self._box_shape = space.shape if type(space) is gym.spaces.Box else None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        check_seed(seed)
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; this env takes none")
        super().reset(seed=seed)
        self.task.rngs[0] = self.np_random
        self.task.reset(self._all)
        self._on_reset()
        self.obs.reset(self._all)
        self._started, self._ended = True, False
        return self.obs.first(0.0), self._info()

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("the episode has ended; call reset()")
        task = self.task
        if self._box_shape is not None:
            a = check_actions(action, self._box_shape)
        else:
            a = check_space_actions(action, self.action_space, finite=True)
        task.set_actions(a[None])  # checked: the task does not check again
        task.step(self._all)
        self._on_step()
        te = bool(task.terminated()[0]) or self._halted()
        tr = bool(task.truncated()[0]) and not te
        self._ended = te or tr
        return self.obs.first(self.dt), float(task.rewards()[0]), te, tr, self._info()

    # hooks for faces that add to the task (the MAVLink env flies a real vehicle)
    def _on_reset(self) -> None:
        """Called after the task's reset, before the first observation."""

    def _on_step(self) -> None:
        """Called after each task step, before its observation."""

    def _halted(self) -> bool:
        """True ends the episode (terminated) whatever the task says."""
        return False

    def _info(self) -> dict[str, Any]:
        info = self._task_info
        return info(0) if info is not None else info_row(self.task.info_arrays(), 0)

    def render(self):
        if self.render_mode is None:
            return None
        return self.task.render(0, self.render_size)


class TaskVectorEnv(_Face, VectorEnv):
    """N worlds of a task as a native Gymnasium ``VectorEnv`` (module docstring)."""

    metadata: dict[str, Any] = {
        "render_modes": [],
        "render_fps": 10,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    _face_defaults = dict(
        _Face._face_defaults, max_episode_steps=None, autoreset_mode=AutoresetMode.NEXT_STEP
    )

    @face_init
    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        n = check_int("num_envs", num_envs, 1, 1 << 20)
        steps = kwargs.pop("max_episode_steps", None)
        mode = kwargs.pop("autoreset_mode", AutoresetMode.NEXT_STEP)
        try:
            mode = AutoresetMode(mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode!r}"
            ) from None
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode!r}")
        self._build(n, render_mode, kwargs)
        self.num_envs = n
        self.autoreset_mode = mode
        self.metadata["autoreset_mode"] = mode
        self.max_episode_steps = (
            None if steps is None else check_int("max_episode_steps", steps, 1, 1 << 40)
        )
        self.single_observation_space = self.obs.space
        self.single_action_space = self.task.action_space
        self.observation_space = batch_space(self.obs.space, n)
        self.action_space = batch_space(self.task.action_space, n)
        self._autoreset = np.zeros(n, np.bool_)
        self._steps = np.zeros(n, np.int64)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ):
        n = self.num_envs
        options = dict(options or {})
        mask = np.ones(n, np.bool_)
        if "reset_mask" in options:
            mask = check_mask(options.pop("reset_mask"), n)
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; valid: reset_mask")
        seeds = resolve_seeds(seed, n)
        super().reset(seed=seeds[0] if isinstance(seed, (int, np.integer)) else None)
        if seed is not None or not self._started:
            for i in np.flatnonzero(mask):
                self.task.seed(int(i), seeds[i])
        self.task.reset(mask)
        self.obs.reset(mask)
        self._autoreset[mask] = False
        self._steps[mask] = 0
        self._started = True
        # worlds outside the mask keep their last camera frame (no time has passed)
        return self.obs.get(np.where(mask, 0.0, np.nan))[0], self._infos()

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        space = self.single_action_space
        return self.step_checked(
            check_space_actions(actions, space, (self.num_envs,), "actions", finite=True)
        )

    def step_checked(self, actions: np.ndarray):
        """:meth:`step` with ``actions`` a face over this env has already checked
        (:func:`~iarc_gym.checks.check_space_actions`, ``finite=True``): no check again."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        task = self.task
        task.set_actions(actions)
        resetting = self._autoreset.copy()
        active = ~resetting
        task.step(active)
        self._steps[active] += 1
        rewards = np.array(task.rewards(), np.float64)
        rewards[resetting] = 0.0
        if resetting.any():
            self._reset_worlds(resetting)
        terminated = task.terminated() & active
        truncated = task.truncated() & active & ~terminated
        if self.max_episode_steps is not None:
            truncated |= (self._steps >= self.max_episode_steps) & active & ~terminated
        ended = terminated | truncated
        dt = np.where(resetting, 0.0, self.dt) if self.obs.views else None
        obs = self.obs.get(dt)[0]
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._autoreset = ended
            return obs, rewards, terminated, truncated, self._infos()
        infos = {}
        if ended.any():
            final_info = self._infos(ended)
            final_obs = np.empty(self.num_envs, object)
            for i in np.flatnonzero(ended):
                final_obs[i] = row(obs, i)
            self._reset_worlds(ended)
            obs = self.obs.get(np.where(ended, 0.0, np.nan))[0]
            infos = dict(
                final_obs=final_obs, _final_obs=ended, final_info=final_info, _final_info=ended
            )
        return obs, rewards, terminated, truncated, {**self._infos(), **infos}

    def _reset_worlds(self, mask: np.ndarray) -> None:
        self.task.reset(mask)
        self.obs.reset(mask)
        self._steps[mask] = 0

    def _infos(self, mask: np.ndarray | None = None) -> dict[str, np.ndarray]:
        mask = np.ones(self.num_envs, np.bool_) if mask is None else mask
        out: dict[str, np.ndarray] = {}
        for k, v in self.task.info_arrays().items():
            out[k] = v
            out["_" + k] = mask
        return out

    def render(self):
        if self.render_mode is None:
            return None
        return tuple(self.task.render(i, self.render_size) for i in range(self.num_envs))
