"""``iarc_gym/Mission7a-v0``: one UAV herds ten ground robots across the green line.

:class:`Mission7Batch` is the task (B Mission 7 worlds with K UAVs, the vehicle model,
actions, observation, reward, info); :class:`Mission7aEnv` and :class:`Mission7aVectorEnv`
are its Gymnasium faces (:mod:`iarc_gym.envs.faces`), and Mission 7b's matches
(:mod:`iarc_gym.multiagent.mission7b_v0`) run it with K = 2.

Quick example: the UAV starts landed at (0, -9) m, and the layout reads observations in
metres (docs/architecture.md):

>>> import gymnasium as gym
>>> import iarc_gym
>>> env = gym.make("iarc_gym/Mission7a-v0")
>>> obs, info = env.reset(seed=0)
>>> obs.shape, env.action_space.shape
((115,), (3,))
>>> env.unwrapped.layout.value(obs, "uav_pos").round(3)
array([ 0., -9.,  0.])
>>> obs, reward, terminated, truncated, info = env.step([0.0, 0.0, 0.0])
>>> reward, terminated, info["score"], info["herded"]
(0.0, False, 0.0, 0)
"""

from __future__ import annotations

from typing import Any

from .faces import TaskEnv, TaskVectorEnv
from .mission7_batch import (
    DEFAULT_SHAPING,
    DEFAULT_TERMS,
    SCORE_SCALE,
    SHAPING_GAMMA,
    SHAPING_TERMS,
    Mission7Batch,
    Mission7Scene,
    resolve_shaping,
    world_state_dict,
)

__all__ = [
    "DEFAULT_SHAPING",
    "DEFAULT_TERMS",
    "SCORE_SCALE",
    "SHAPING_GAMMA",
    "Mission7Batch",
    "Mission7aEnv",
    "Mission7aVectorEnv",
    "Mission7Scene",
    "SHAPING_TERMS",
    "resolve_shaping",
    "world_state_dict",
]


class Mission7aEnv(TaskEnv):
    """IARC Mission 7a: one UAV herds ten wandering ground robots across the green line.

    ## Description
    A 20 m x 20 m arena (ENU frame, origin at the centre). Ten target robots start on a
    1 m circle facing outward and follow the official firmware: straight at 0.33 m/s, a
    noise turn every 5 s, a 180 deg clockwise reversal every 20 s, a 45 deg clockwise
    spin when the UAV touches their top plate, a reversal when their front bumper hits
    something (another robot, an obstacle robot, the UAV standing on the floor). Four
    obstacle robots with poles circle clockwise on a 5 m circle. Every target that leaves
    through the green line (y = +10) scores +2000, through any other edge -1000; it is
    then out of play. The UAV starts on the floor 1 m inside the red edge (y = -9).
    The rules are :class:`iarc_gym.rules.MissionRules` (``rules=``).

    ## Action Space
    ``Box(-1, 1, (3,), float32)``: a world-frame velocity command. (a0, a1) times the
    vehicle's top horizontal speed (6 m/s for the default kinematic model), shortened to
    that speed when longer; a2 times its top climb rate (2 m/s). Finite values outside
    [-1, 1] are clipped; NaN or inf, or an action that cannot be read as shape (3,),
    raises ``ValueError`` and leaves the world unchanged.

    ## Observation Space
    With ``obs_mode="truth"`` (the default), a finite ``Box`` of 115 float32 values (or a
    ``Dict`` of the same named fields with ``obs_format="dict"``);
    ``env.unwrapped.layout.slice(obs, name)`` reads a field:

    | field | shape | meaning (normalised) |
    | --- | --- | --- |
    | `uav_pos` | (3,) | x, y over 10 m; altitude over the 3 m ceiling |
    | `uav_vel` | (3,) | vx, vy over the top speed; vz over the top climb rate |
    | `target_pos` | (10, 2) | x, y over 10 m (0 when out of play) |
    | `target_heading` | (10, 2) | cos, sin of the heading |
    | `target_in_play` | (10,) | 1 while in the arena |
    | `target_mode` | (10, 4) | one-hot FORWARD, NOISE, REVERSE, TOUCH |
    | `target_reverse_in` | (10,) | time to the next timed reversal over 20 s |
    | `obstacle_pos` | (4, 2) | x, y over 10 m |
    | `time_left` | (1,) | time left over 600 s |

    Positions and velocities are clipped to [-2, 2].

    ``obs_mode="perception"`` (thesis chapter 5): the target fields come from the UAV's
    downward camera through Hough-circle detection and the tracker of
    :mod:`iarc_gym.perception`, one frame per step; slot j is track j, filled only for
    confirmed tracks (estimated position, heading from the estimated velocity, in play 1;
    mode and reversal time 0, which a camera does not see), and 30 values follow:
    `target_seen` (10,), `target_age` (10,) (time unseen over 10 s) and `target_sigma`
    (10,) (position standard deviation over 1 m), 145 in all. The UAV, obstacle and time
    fields stay true. ``obs_mode="camera"``: the image itself, ``Box(0, 255, (H, W, 3),
    uint8)`` RGB at ``camera_size`` (default the camera's 640 x 480). The ground truth
    stays in ``world_state()`` and ``info``.

    ``obs_frame="relative"`` (for learners; truth only) gives 187 values, everything
    relative to the UAV and targets sorted nearest first (:func:`~iarc_gym.envs.obs.
    relative_layout`): `uav_pos` (3,), `uav_vel` (3,), `time_left` (1,), then per target
    slot `target_valid` (10,) (0 for the padding of targets out of play, which come last),
    `target_rel` (10, 2), `target_dist` (10,), `target_vel` (10, 2) (over 0.33 m/s; 0
    while it turns in place), `target_heading` (10, 2), `target_mode` (10, 4),
    `target_reverse_in` (10,), `target_noise_in` (10,) (the noise timer),
    `target_turn_left` (10,) (the turn in progress), `target_to_green` (10,), and per
    obstacle `obstacle_rel` (4, 2), `obstacle_vel` (4, 2), `pole_height` (4,) (the pole
    heights, over the 3 m ceiling). Scripted policies read the default ``"goal"`` frame.

    ## Rewards
    The change of score this step divided by 1000 (+2 for a target out through the green
    line, -1 for one out through another edge), plus the terms of ``shaping``
    (docs/rewards.md; ``info["reward_score"]`` and ``info["reward_shaping"]`` report the
    two parts, and ``info["score"]`` stays the referee's):

    - default (``shaping=None``): ``fault`` -1 per fault, and ``forfeit``: a fault that
      ends the run costs every target still in play as if lost (-1 each), so that
      crashing is never worth more than any way hovering could end;
    - ``shaping=True``: those and the potential-based ``progress`` term (gamma x phi' -
      phi, phi the targets' mean position toward the green line over 10 m; gamma
      ``shaping_gamma``, default 1, so that it telescopes);
    - ``shaping={"progress": w, "proximity": w, "touch": w, "fault": w, "forfeit": w}``
      (``proximity`` is potential-based too, ``touch`` +w per top touch; ``fault`` and
      ``forfeit`` keep weight 1 unless given);
    - ``shaping=False``: the score alone (a crash then costs nothing).

    Expected returns (mean over 32 development seeds, 600 s;
    ``python scripts/reward_returns.py``):

    | reward | crash (up through the ceiling) | hover | random | ``planner`` |
    | --- | --- | --- | --- | --- |
    | default | -11.00 | -0.06 | -11.00 | 15.19 |
    | ``shaping=True`` | -11.00 | -0.06 | -11.00 | 15.61 |
    | ``shaping=False`` | 0.00 | -0.06 | 0.00 | 15.19 |

    ## Starting State
    Deterministic positions (targets on the 1 m circle, obstacles on the 5 m circle, the
    UAV at (0, -9, 0)); the seed sets the pole heights (uniform in the rules' range) and
    the stream of noise turns.

    ## Episode End
    - Termination: a fault (contact with an obstacle or its pole, above the 3 m ceiling,
      outside the arena, up to ``max_faults``), or no target left in play.
    - Truncation: 600 s of simulated time (6000 steps at the default ``dt``), counted by
      the env itself so that it holds for any ``dt``.

    ## Info
    ``score``, ``herded``, ``lost``, ``faults``, ``touches``, ``blocks`` (reversals the
    UAV's body started), ``time`` (s),
    ``reward_score``, ``reward_shaping``, ``is_success`` (at least 4 herded).

    ## Arguments
    | argument | default | meaning |
    | --- | --- | --- |
    | `render_mode` | None | None or "rgb_array" (top-down view) |
    | `rules` | "firmware" | preset name (firmware, create2, thesis, rules_text) or MissionRules |
    | `dt` | 0.1 | env step, s, in (0, 1] |
    | `uav_model` | "kinematic" | name (see `iarc_gym.vehicle.uav_model_names()`) or a UAVModel |
    | `obs_format` | "flat" | "flat" (Box) or "dict" (Dict) |
    | `shaping` | None | None (fault costs), True, False, or {term: weight} |
    | `shaping_gamma` | 1.0 | discount of the potential-based terms, in (0, 1] |
    | `obs_frame` | "goal" | "goal" (the table above) or "relative" (for learners) |
    | `render_size` | 512 | side of the rendered image, px |
    | `obs_mode` | "truth" | "truth", "perception" or "camera" (see Observation Space) |
    | `camera_size` | None | (w, h) of the camera observation, px (downscaled), or None |
    | `perception` | None | an `iarc_gym.perception.PerceptionParams` (camera, detector, tracker) |
    | `degradations` | None | {name: severity 0-5}, see `iarc_gym.perception.degrade` |

    ``env.unwrapped.world_state()`` returns the full state as named numpy arrays.

    ## Version History
    - v0: first release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    task_class = Mission7Batch

    def world_state(self, index: int = 0) -> dict[str, Any]:
        """The world's full state as a dict of named numpy arrays (copies).

        Keys (SI units, world frame) include ``time`` (s), ``target_pos`` (10, 2) m,
        ``target_heading`` (10,) rad, ``target_in_play`` (10,) bool, ``target_mode``
        (10,) :class:`~iarc_gym.sim.TargetMode`, ``obstacle_pos`` (4, 2) m,
        ``pole_height`` (4,) m, ``uav_pos`` (3,) m, ``uav_vel`` (3,) m/s, ``score``,
        ``herded``, ``lost``, ``faults``, and every other field of
        :class:`~iarc_gym.sim.WorldState` without its batch axis.
        """
        return self.task.world_state(index)


class Mission7aVectorEnv(TaskVectorEnv):
    """N Mission7a-v0 worlds stepped together (see :class:`Mission7aEnv` for the task,
    spaces and arguments; :mod:`iarc_gym.envs.faces` for ``num_envs``,
    ``max_episode_steps``, ``autoreset_mode`` and ``reset_mask``). With
    ``obs_mode="perception"`` or ``"camera"`` each world has its own camera, detector and
    tracker; a world's tracks are forgotten when it resets.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": TaskVectorEnv.metadata["autoreset_mode"],
    }
    task_class = Mission7Batch
