"""The fused step of Mission 7 (iarc_gym/envs/kernels.py) against the reference: the
separate calls it replaced (vehicle, world, observation) and the numpy rewards and info
of the earlier releases, kept here. Same seeds, same actions: observations, rewards,
terminated, truncated and infos equal bit for bit (rewards too: the kernels add in
numpy's order), for the single env, the vector env and Mission 7b's matches."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import iarc_gym.multiagent.mission7b_v0 as m7b
from iarc_gym.envs.faces import TaskEnv, TaskVectorEnv
from iarc_gym.envs.mission7a import Mission7aEnv, Mission7aVectorEnv, Mission7Batch
from iarc_gym.envs.obs import fill_mission_obs, fill_relative_obs, mission_scales
from iarc_gym.rules import PRESETS
from iarc_gym.sim.world import PARALLEL_THRESHOLD


class ReferenceBatch(Mission7Batch):
    """Mission7Batch as it was before the fused step: the vehicle, the world and the
    observation through their own calls, the rewards and the info in numpy."""

    def bind_observation(self, out) -> bool:
        return False

    def reset(self, mask=None) -> None:
        s = self.state
        if mask is None:
            mask = np.ones(self.n_worlds, np.bool_)
        self.world.reset(mask, rngs=self.rngs)
        self.uav.reset(mask, s.uav_pos, s.uav_vel, s.uav_extra)
        self._prev_score[mask] = s.score[mask]
        self._prev_faults[mask] = s.uav_faults[mask]
        self._prev_touches[mask] = s.uav_touches[mask]
        self._phi[mask] = self._potential()[mask]
        self.reward_score[mask] = 0.0
        self.reward_shaping[mask] = 0.0

    def step(self, active=None) -> None:
        s = self.state
        if active is None:
            active = ~self.world.done
        # a UAV that has left a match that goes on (7b) is held at rest
        held = (s.uav_faults >= self.rules.max_faults) & ~self.world.done[:, None]
        held &= active[:, None]
        pos, extra = s.uav_pos[held], s.uav_extra[held]
        self.uav.step(
            s.uav_pos,
            s.uav_vel,
            s.uav_extra,
            self._cmd,
            floor=s.uav_floor,
            active=active,
            dt=self.dt,
        )
        s.uav_pos[held], s.uav_extra[held], s.uav_vel[held] = pos, extra, 0.0
        self.world.step(self.dt, active)
        self._rewards(active)

    def _potential(self) -> np.ndarray:
        s = self.state
        w, wp = self.shaping.get("progress", 0.0), self.shaping.get("proximity", 0.0)
        y = s.target_pos[:, :, 1].mean(axis=1) / self.rules.half_size
        phi = np.zeros((self._b, max(self._k, 1)))
        for side in range(phi.shape[1]):
            phi[:, side] = w * (y if side == 0 else -y)
            if wp and side < self._k:
                d = np.hypot(
                    s.target_pos[:, :, 0] - s.uav_pos[:, side, None, 0],
                    s.target_pos[:, :, 1] - s.uav_pos[:, side, None, 1],
                )
                d = np.where(s.target_in_play, d, np.inf).min(axis=1)
                phi[:, side] -= wp * np.where(np.isfinite(d), d, 0.0) / self.rules.arena_size
        phi[s.terminated] = 0.0
        phi[:, : self._k][s.uav_faults >= self.rules.max_faults] = 0.0  # its run has ended
        return phi

    def _rewards(self, active) -> None:
        s, k = self.state, self._k
        np.multiply(s.score[:, :k] - self._prev_score[:, :k], 1e-3, out=self.reward_score)
        self._prev_score[:] = s.score
        shaping = self.reward_shaping
        if self.shaping:
            shaping[:] = 0.0
            w = self.shaping
            new_faults = s.uav_faults - self._prev_faults
            if w.get("fault"):
                shaping -= w["fault"] * new_faults
            if w.get("forfeit"):
                left = s.target_in_play.sum(axis=1) * (-self.rules.points_other * 1e-3)
                ended = (s.terminated[:, None] | (s.uav_faults >= self.rules.max_faults)) & (
                    new_faults > 0
                )
                shaping -= w["forfeit"] * np.where(ended, left[:, None], 0.0)
            if w.get("progress") or w.get("proximity"):
                phi = self._potential()
                shaping += (self.shaping_gamma * phi - self._phi)[:, :k]
                self._phi[active] = phi[active]
            if w.get("touch"):
                shaping += w["touch"] * (s.uav_touches - self._prev_touches)
            shaping[~active] = 0.0
            self._prev_faults[:] = s.uav_faults
            self._prev_touches[:] = s.uav_touches
            np.add(self.reward_score, shaping, out=self._reward)

    def observe(self, out=None, k=0, side=None):
        if out is None:
            out = np.empty((self.n_worlds, self.layout.size), np.float32)
        side = k if side is None else side
        if self.obs_frame == "relative":
            return fill_relative_obs(out, self.layout, self.state, k=k, side=side)
        scales = mission_scales(self.layout)
        fill_mission_obs(out, self._offsets, self.state, k=k, side=side, scales=scales)
        return out

    def info_arrays(self, agent: int = 0) -> dict[str, np.ndarray]:
        s, k = self.state, agent
        return {
            "score": s.score[:, k].copy(),
            "herded": s.herded[:, k].copy(),
            "lost": s.lost[:, k].copy(),
            "faults": s.uav_faults[:, k].copy(),
            "touches": s.uav_touches[:, k].copy(),
            "blocks": s.uav_blocks[:, k].copy(),
            "time": s.time.copy(),
            "reward_score": self.reward_score[:, k].copy(),
            "reward_shaping": self.reward_shaping[:, k].copy(),
            "is_success": s.herded[:, k] >= self.rules.success_herded,
        }

    def info(self, index: int = 0, agent: int = 0) -> dict[str, Any]:
        s, b, k = self.state, index, agent
        herded = int(s.herded[b, k])
        return {
            "score": float(s.score[b, k]),
            "herded": herded,
            "lost": int(s.lost[b, k]),
            "faults": int(s.uav_faults[b, k]),
            "touches": int(s.uav_touches[b, k]),
            "blocks": int(s.uav_blocks[b, k]),
            "time": float(s.time[b]),
            "reward_score": float(self.reward_score[b, k]),
            "reward_shaping": float(self.reward_shaping[b, k]),
            "is_success": herded >= self.rules.success_herded,
        }


class ReferenceEnv(TaskEnv):
    metadata = Mission7aEnv.metadata
    task_class = ReferenceBatch


class ReferenceVectorEnv(TaskVectorEnv):
    metadata = Mission7aVectorEnv.metadata
    task_class = ReferenceBatch


ALL_TERMS = {"progress": 0.7, "proximity": 0.5, "touch": 0.3, "fault": 2.0, "forfeit": 1.5}


def same(a, b, where: str) -> None:
    """a and b equal bit for bit (values, types and dtypes; dicts key by key, in order;
    tuples item by item)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), where
        for k in a:
            same(a[k], b[k], f"{where}[{k}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, where
        if a.dtype == object:
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                same(x, y, f"{where}[{i}]")
        else:
            assert a.tobytes() == b.tobytes(), where
    elif isinstance(a, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            same(x, y, f"{where}[{i}]")
    elif a is None:
        assert b is None, where
    else:
        assert type(a) is type(b) and (a == b or (a != a and b != b)), f"{where}: {a!r} {b!r}"


def actions(rng, shape):
    """Actions in and beyond [-1, 1], climbing and sinking in turns (faults come)."""
    a = rng.uniform(-1.3, 1.3, shape).astype(np.float32)
    a[..., 2] += 0.4 * rng.choice([-1.0, 1.0])
    return a


SINGLE = [
    dict(),
    dict(shaping=True),
    dict(shaping=False),
    dict(shaping=ALL_TERMS),
    dict(shaping={"proximity": 1.0, "fault": 0.0}),
    dict(shaping=ALL_TERMS, uav_model="x8"),
    dict(shaping=True, uav_model="x8"),
    dict(obs_format="dict", shaping=ALL_TERMS),
    dict(obs_frame="relative", shaping=ALL_TERMS),
    dict(shaping=ALL_TERMS, dt=0.5, shaping_gamma=0.9),
    *[dict(rules=name, shaping=ALL_TERMS) for name in PRESETS],
]


@pytest.mark.parametrize("kwargs", SINGLE, ids=lambda kw: repr(kw)[:60])
def test_single_env_equals_the_reference(kwargs):
    env, ref = Mission7aEnv(**kwargs), ReferenceEnv(**kwargs)
    for seed in (0, 3):
        same(env.reset(seed=seed), ref.reset(seed=seed), "reset")
        rng = np.random.default_rng(seed)
        for t in range(300):
            a = actions(rng, 3)
            out, want = env.step(a), ref.step(a)
            same(out, want, f"step {t}")
            if out[2] or out[3]:
                same(env.reset(), ref.reset(), "reset")


def test_single_env_with_perception_and_camera_equals_the_reference():
    for kwargs, steps in (
        (dict(obs_mode="perception", shaping=ALL_TERMS), 60),
        (dict(obs_mode="camera", camera_size=(64, 48)), 20),
    ):
        env, ref = Mission7aEnv(**kwargs), ReferenceEnv(**kwargs)
        same(env.reset(seed=1), ref.reset(seed=1), "reset")
        rng = np.random.default_rng(1)
        for t in range(steps):
            a = actions(rng, 3)
            same(env.step(a), ref.step(a), f"{kwargs} step {t}")


VECTOR = [
    dict(shaping=ALL_TERMS, max_episode_steps=70),
    dict(shaping=None, uav_model="x8", max_episode_steps=50),
    dict(shaping=False),
    dict(shaping=True, autoreset_mode=AutoresetMode.SAME_STEP, max_episode_steps=40),
    dict(obs_frame="relative", obs_format="dict", shaping=ALL_TERMS, max_episode_steps=60),
    dict(rules="thesis", shaping=ALL_TERMS, dt=0.25, max_episode_steps=30),
]
# 3 worlds run the serial kernel, 20 the parallel one
VECTOR_CASES = [(n, kw, 150) for kw in VECTOR for n in (3, PARALLEL_THRESHOLD)]
VECTOR_CASES.append((3, dict(obs_mode="perception", shaping=True), 40))


@pytest.mark.parametrize(("n", "kwargs", "steps"), VECTOR_CASES, ids=lambda v: repr(v)[:60])
def test_vector_env_equals_the_reference(n, kwargs, steps):
    env, ref = Mission7aVectorEnv(n, **kwargs), ReferenceVectorEnv(n, **kwargs)
    same(env.reset(seed=5), ref.reset(seed=5), "reset")
    rng = np.random.default_rng(5)
    for t in range(steps):
        a = actions(rng, (n, 3))
        same(env.step(a), ref.step(a), f"step {t}")
    mask = np.arange(n) % 2 == 0
    same(
        env.reset(options={"reset_mask": mask}),
        ref.reset(options={"reset_mask": mask}),
        "masked reset",
    )


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(shaping=ALL_TERMS),
        dict(),
        dict(uav_model="x8"),
        dict(shaping=True, zero_sum=True, uav_collision="penalty"),
        dict(shaping=ALL_TERMS, on_fault="end"),
        dict(uav_model="x8", on_fault="end"),
    ],
)
def test_mission7b_matches_equal_the_reference(kwargs, monkeypatch):
    def run():
        m = m7b.Mission7bMatches(4, **kwargs)
        for i in range(4):
            m.seed(i, 10 + i)
        m.reset()
        rng = np.random.default_rng(2)
        rows = []
        for _ in range(200):
            m.set_actions(actions(rng, (4, 2, 3)))
            m.step()
            rows.append(
                (
                    m.observe().copy(),
                    m.rewards().copy(),
                    m.terminated(),
                    m.truncated(),
                    m.info_arrays(0),
                    m.info_arrays(1),
                )
            )
            done = m.terminated() | m.truncated()
            if done.any():
                m.reset(done)
        return rows

    fused = run()
    # the actions fault UAVs: in the leave mode some seats play on alone
    assert kwargs.get("on_fault") == "end" or any(
        (row[4]["left"] != row[5]["left"]).any() for row in fused
    )
    monkeypatch.setattr(m7b, "Mission7Batch", ReferenceBatch)
    reference = run()
    for t, (a, b) in enumerate(zip(fused, reference, strict=True)):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            same(x, y, f"step {t} item {i}")


def test_the_reference_is_not_the_fused_path():
    """The comparison above means something: the reference steps through the separate
    calls (its step never reaches the fused kernel) and binds no observation."""
    env, ref = gym.make("iarc_gym/Mission7a-v0").unwrapped, ReferenceEnv()
    assert env.obs._bound and not ref.obs._bound
    ref.reset(seed=0)
    ref.task._fused = None  # would raise if the reference called it
    ref.step(np.zeros(3, np.float32))


def test_active_must_be_a_bool_mask_and_nothing_moves_otherwise():
    batch = Mission7Batch(2)
    batch.reset()
    before = batch.state.uav_pos.copy()
    batch.set_actions(np.ones((2, 3)))
    for bad in (np.ones(2, np.int64), np.ones(3, np.bool_), [True, True]):
        with pytest.raises(ValueError, match="active must be a"):
            batch.step(bad)
    assert np.array_equal(batch.state.uav_pos, before) and batch.state.time.max() == 0.0


def test_a_pickled_or_copied_env_steps_on_its_own_arrays():
    """The fused step's argument object is rebuilt from the copy's arrays: the copy goes
    on exactly as the original, and stepping it leaves the original alone."""
    import copy
    import pickle

    env = Mission7aEnv(shaping=ALL_TERMS)
    env.reset(seed=4)
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        before = env.task.state.uav_pos.copy()
        a = np.array([0.5, -0.2, 0.3], np.float32)
        got = clone.step(a)
        assert np.array_equal(env.task.state.uav_pos, before)
        same(got, env.step(a), "copy")
        env.reset(seed=4)
