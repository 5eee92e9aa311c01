"""Mission7a-v0's learning-friendly observation, ``obs_frame="relative"``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from iarc_gym.envs.mission7a import Mission7Batch
from iarc_gym.envs.obs import POS_BOUND, relative_order
from iarc_gym.sim import TargetMode

ENV_ID = "iarc_gym/Mission7a-v0"


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
def test_the_checkers_pass(obs_format):
    env = gym.make(ENV_ID, obs_frame="relative", obs_format=obs_format)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
def test_the_sb3_checker_passes(obs_format):
    checker = pytest.importorskip("stable_baselines3.common.env_checker")
    checker.check_env(gym.make(ENV_ID, obs_frame="relative", obs_format=obs_format).unwrapped)


def _flown(steps=300, seed=4):
    env = gym.make(ENV_ID, obs_frame="relative")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = rng.uniform(-0.3, 0.3, 3).astype(np.float32)
        a[2] = 0.2 if env.unwrapped.world_state()["uav_pos"][2] < 1.0 else 0.0
        obs, *_ = env.step(a)
    return env, obs


def test_targets_are_relative_to_the_uav_nearest_first_with_what_the_goal_frame_hides():
    env, obs = _flown()
    lay, ws, ru = env.unwrapped.layout, env.unwrapped.world_state(), env.unwrapped.rules
    rel = lay.value(obs, "target_rel")
    dist = lay.value(obs, "target_dist")
    assert (np.diff(dist) >= -1e-5).all()  # nearest first
    true_rel = ws["target_pos"] - ws["uav_pos"][:2]
    order = np.argsort(np.hypot(*true_rel.T), kind="stable")
    np.testing.assert_allclose(rel, true_rel[order], atol=1e-5)
    np.testing.assert_allclose(dist, np.hypot(*true_rel[order].T), atol=1e-5)
    mode = ws["target_mode"][order]
    moving = (mode == TargetMode.FORWARD) | (mode == TargetMode.NOISE)
    vel = lay.value(obs, "target_vel")
    np.testing.assert_allclose(
        vel[moving], ru.target_speed * ws["target_dir"][order][moving], atol=1e-6
    )
    assert (vel[~moving] == 0).all()
    np.testing.assert_allclose(lay.value(obs, "pole_height"), ws["pole_height"], atol=1e-6)
    np.testing.assert_allclose(
        lay.value(obs, "target_noise_in"),
        ru.noise_period - ws["target_noise_elapsed"][order],
        atol=1e-5,
    )
    np.testing.assert_allclose(
        lay.value(obs, "target_to_green"), ru.half_size - ws["target_pos"][order, 1], atol=1e-5
    )
    turning = lay.value(obs, "target_turn_left")
    np.testing.assert_allclose(
        turning[~moving], ws["target_maneuver_left"][order][~moving], atol=1e-5
    )


def test_targets_out_of_play_are_padding_at_the_end():
    b = Mission7Batch(1, obs_frame="relative")
    b.seed(0, 1)
    b.reset()
    b.state.target_in_play[0, [0, 3]] = False
    o = b.observe()[0]
    valid = b.layout.slice(o, "target_valid")
    np.testing.assert_array_equal(valid, [1] * 8 + [0, 0])
    assert (b.layout.slice(o, "target_rel")[8:] == 0).all()


def test_the_second_side_sees_its_own_goal_frame():
    b = Mission7Batch(1, obs_frame="relative", n_uavs=2)
    b.seed(0, 2)
    b.reset()
    b.state.uav_pos[0, 0] = (1.0, -9.0, 1.0)
    b.state.uav_pos[0, 1] = (-1.0, 9.0, 1.0)  # the mirror image of UAV 0
    o0, o1 = b.observe(k=0)[0], b.observe(k=1)[0]
    lay = b.layout
    np.testing.assert_allclose(lay.slice(o0, "uav_pos"), lay.slice(o1, "uav_pos"), atol=1e-6)
    # the targets start point-symmetric about the centre: each side sees the same field
    np.testing.assert_allclose(
        np.sort(lay.slice(o0, "target_dist")), np.sort(lay.slice(o1, "target_dist")), atol=1e-5
    )


def test_bad_frames_are_named():
    with pytest.raises(ValueError, match="obs_frame"):
        gym.make(ENV_ID, obs_frame="polar")
    with pytest.raises(ValueError, match="obs_mode must be 'truth'"):
        gym.make(ENV_ID, obs_frame="relative", obs_mode="perception")


def reference_relative_obs(layout, state, k, side, rules, uav_model):
    """The relative observation written with numpy, field by field, as its layout's
    descriptions say: the oracle of the compiled kernel."""
    s, b = state, POS_BOUND
    out = np.empty((len(s.time), layout.size), np.float32)
    sg = -1.0 if side == 1 else 1.0
    h, a = rules.half_size, rules.arena_size
    upos = s.uav_pos[:, k]
    play = s.target_in_play
    rel = sg * (s.target_pos - upos[:, None, :2])
    dist = np.hypot(rel[..., 0], rel[..., 1])
    order = relative_order(s, k)

    def tk(x):  # targets in the order, out-of-play slots zeroed
        x = np.take_along_axis(x, order.reshape(order.shape + (1,) * (x.ndim - 2)), axis=1)
        v = np.take_along_axis(play, order, axis=1)
        return np.where(v.reshape(v.shape + (1,) * (x.ndim - 2)), x, 0.0)

    moving = (s.target_mode == TargetMode.FORWARD) | (s.target_mode == TargetMode.NOISE)
    tvel = np.where(moving[..., None], sg * s.target_dir, 0.0)
    mode = np.zeros(play.shape + (4,))
    np.put_along_axis(mode, s.target_mode.astype(np.int64)[..., None], 1.0, axis=-1)
    fields = {
        "uav_pos": np.clip(
            np.concatenate([sg * upos[:, :2] / h, upos[:, 2:] / rules.ceiling], axis=1), -b, b
        ),
        "uav_vel": np.clip(
            np.concatenate(
                [
                    sg * s.uav_vel[:, k, :2] / uav_model.max_speed_xy,
                    s.uav_vel[:, k, 2:] / uav_model.max_speed_z,
                ],
                axis=1,
            ),
            -b,
            b,
        ),
        "time_left": np.clip(1.0 - s.time[:, None] / rules.time_limit, 0.0, 1.0),
        "target_valid": np.take_along_axis(play, order, axis=1).astype(np.float64),
        "target_rel": np.clip(tk(rel / h), -b, b),
        "target_dist": np.clip(tk(dist / a), 0.0, b),
        "target_vel": tk(tvel),
        "target_heading": tk(sg * s.target_dir),
        "target_mode": tk(mode),
        "target_reverse_in": tk(
            np.clip(1.0 - s.target_reverse_elapsed / rules.reverse_period, 0.0, 1.0)
        ),
        "target_noise_in": tk(np.clip(1.0 - s.target_noise_elapsed / rules.noise_period, 0.0, 1.0)),
        "target_turn_left": tk(
            np.where(
                moving, 0.0, np.clip(s.target_maneuver_left / rules.reverse_duration, 0.0, 1.0)
            )
        ),
        "target_to_green": tk(np.clip((h - sg * s.target_pos[..., 1]) / a, 0.0, b)),
        "obstacle_rel": np.clip(sg * (s.obstacle_pos - upos[:, None, :2]) / h, -b, b),
        "obstacle_vel": np.where(
            s.obstacle_stopped[..., None],
            0.0,
            sg * np.stack([np.cos(s.obstacle_heading), np.sin(s.obstacle_heading)], axis=-1),
        ),
        "pole_height": np.clip(s.pole_height / rules.ceiling, 0.0, 1.0),
    }
    assert set(fields) == set(layout.names)
    for name, v in fields.items():
        o = layout.offset(name)
        out[:, o : o + layout.field(name).size] = v.reshape(len(out), -1)
    return out


@pytest.mark.parametrize("n_worlds", [3, 300])  # the serial and the parallel kernel
@pytest.mark.parametrize("rules", ["firmware", "thesis"])
def test_the_compiled_observation_is_the_numpy_reference(n_worlds, rules):
    b = Mission7Batch(n_worlds, obs_frame="relative", n_uavs=2, rules=rules)
    for i in range(n_worlds):
        b.seed(i, 11 + i)
    b.reset()
    rng = np.random.default_rng(5)
    s = b.state
    for step in range(120):
        b.set_actions(rng.uniform(-1, 1, (n_worlds, 2, 3)))
        b.step()
        if step % 40 == 39:  # out of play, stopped, ties in distance, far outside the arena
            s.target_in_play[rng.random(s.target_in_play.shape) < 0.3] = False
            s.obstacle_stopped[rng.random(s.obstacle_stopped.shape) < 0.5] = True
            s.target_pos[:, 1] = s.target_pos[:, 0]
            s.uav_pos[0, 0, :2] = (40.0, -40.0)
        for k in (0, 1):
            got = b.observe(k=k)
            want = reference_relative_obs(b.layout, s, k, k, b.rules, b.uav)
            np.testing.assert_array_equal(got, want)
