"""ObsLayout (iarc_gym/layout.py): ``put`` is the inverse of ``value``, and every
observation fill of the suite writes what its layout says."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym.envs.intercept import InterceptBatch
from iarc_gym.envs.mission7a import Mission7Batch
from iarc_gym.envs.x8_velocity import X8VelocityBatch
from iarc_gym.layout import ObsField, ObsLayout
from iarc_gym.multiagent.mission7b_v0 import Mission7bMatches

LAYOUT = ObsLayout(
    [
        ObsField("pos", (3,), -2.0, 2.0, "x, y over 10 m, z over 3 m", (10.0, 10.0, 3.0)),
        ObsField("grid", (2, 2), -1.0, 1.0, "a grid over 4", 4.0),
        ObsField("flag", (1,), 0.0, 1.0, "a flag"),
    ]
)


def test_put_is_the_inverse_of_value_for_every_field_and_leading_shape():
    rng = np.random.default_rng(0)
    for lead in [(), (5,), (2, 3)]:
        obs = np.zeros(lead + (LAYOUT.size,), np.float64)
        for f in LAYOUT.fields:
            phys = rng.uniform(f.low, f.high, lead + f.shape) * np.asarray(f.scale)
            assert LAYOUT.put(obs, f.name, phys) is obs
            np.testing.assert_allclose(LAYOUT.value(obs, f.name), phys, rtol=1e-15)
        # the other fields are untouched by a put
        before = obs.copy()
        LAYOUT.put(obs, "flag", 1.0)
        np.testing.assert_array_equal(LAYOUT.slice(obs, "flag"), 1.0)
        np.testing.assert_array_equal(LAYOUT.slice(obs, "pos"), LAYOUT.slice(before, "pos"))


def test_put_broadcasts_one_value_to_every_row_and_clips_on_request():
    obs = np.zeros((4, LAYOUT.size), np.float32)
    LAYOUT.put(obs, "pos", [50.0, -5.0, 3.0], clip=True)
    np.testing.assert_array_equal(LAYOUT.slice(obs, "pos"), [[2.0, -0.5, 1.0]] * 4)
    LAYOUT.put(obs, "pos", [50.0, -5.0, 3.0])
    assert obs[0, 0] == 5.0


def test_put_divides_in_the_precision_of_the_value():
    obs = np.zeros(LAYOUT.size, np.float32)
    x = np.float32(0.1)
    LAYOUT.put(obs, "grid", np.full((2, 2), x))
    assert obs[3] == x / np.float32(4.0)
    LAYOUT.put(obs, "grid", np.full((2, 2), 0.1))
    assert obs[3] == np.float32(0.1 / 4.0)


def test_put_refuses_an_unknown_field_by_name_and_a_wrong_shape():
    obs = np.zeros((2, LAYOUT.size), np.float32)
    with pytest.raises(KeyError, match=r"'speed'.*pos, grid, flag"):
        LAYOUT.put(obs, "speed", 1.0)
    with pytest.raises(ValueError, match=r"'grid'.*\(2, 2\).*\(4,\)"):
        LAYOUT.put(obs, "grid", np.zeros(4))
    with pytest.raises(ValueError, match=r"'pos'.*\(3, 3\)"):
        LAYOUT.put(obs, "pos", np.zeros((3, 3)))  # a row count that is not out's
    with pytest.raises(ValueError, match=r"expected \(\.\.\., 8\)"):
        LAYOUT.put(np.zeros((2, 7)), "pos", 1.0)
    np.testing.assert_array_equal(obs, 0.0)  # nothing written


def _run(task, steps=5):
    task.seed(0, 1)
    task.seed(1, 2)
    task.reset(np.ones(2, np.bool_))
    rng = np.random.default_rng(0)
    shape = (2, *task.action_space.shape) if task.n_agents == 1 else (2, 2, 3)
    for _ in range(steps):
        task.set_actions(rng.uniform(-1, 1, shape))
        task.step(np.ones(2, np.bool_))
    out = np.zeros((2, task.layout.size) if task.n_agents == 1 else (2, 2, task.layout.size))
    return task.observe(out.astype(np.float32))


def _near(layout, obs, name, want):
    f = layout.field(name)
    s = np.asarray(f.scale)
    want = np.clip(np.asarray(want, np.float64), f.low * s, f.high * s)
    np.testing.assert_allclose(layout.value(obs, name), want, rtol=1e-6, atol=1e-6 * s.max())


@pytest.mark.parametrize("kw", [{}, {"rules": "thesis", "uav_model": "x8"}])
def test_the_mission7_fill_agrees_with_its_layout(kw):
    task = Mission7Batch(2, **kw)
    obs = _run(task)
    s, lay = task.state, task.layout
    _near(lay, obs, "uav_pos", s.uav_pos[:, 0])
    _near(lay, obs, "uav_vel", s.uav_vel[:, 0])
    _near(lay, obs, "target_pos", np.where(s.target_in_play[..., None], s.target_pos, 0.0))
    _near(lay, obs, "obstacle_pos", s.obstacle_pos)
    _near(lay, obs, "time_left", (task.rules.time_limit - s.time)[:, None])


def test_the_mission7b_fill_agrees_with_its_layout_in_each_agents_frame():
    task = Mission7bMatches(2)
    obs = _run(task)
    s, lay = task.batch.state, task.layout
    turn = np.array([-1.0, -1.0, 1.0])
    for k in range(2):
        sg = turn if k == 1 else 1.0
        _near(lay, obs[k], "uav_pos", sg * s.uav_pos[:, k])
        _near(lay, obs[k], "opponent_pos", sg * s.uav_pos[:, 1 - k])
        _near(lay, obs[k], "opponent_vel", sg * s.uav_vel[:, 1 - k])


def test_the_intercept_fill_agrees_with_its_layout():
    task = InterceptBatch(2)
    obs = _run(task)
    s, lay = task.state, task.layout
    _near(lay, obs, "uav_pos", s.uav_pos[:, 0])
    _near(lay, obs, "uav_vel", s.uav_vel[:, 0])
    _near(lay, obs, "target_pos", s.target_pos)
    _near(lay, obs, "target_vel", s.target_vel)
    _near(lay, obs, "time", s.time[:, None])


def test_the_x8_fill_agrees_with_its_layout():
    task = X8VelocityBatch(2)
    obs = _run(task)
    lay = task.layout
    _near(lay, obs, "vel", task.vel)
    _near(lay, obs, "v_ref", task.v_ref)
    _near(lay, obs, "altitude", task.pos[:, 2:3])


@pytest.mark.parametrize("kw", [{}, {"rules": "thesis", "uav_model": "x8"}])
def test_the_relative_fill_agrees_with_its_layout(kw):
    task = Mission7Batch(2, obs_frame="relative", **kw)
    obs = _run(task)
    s, lay = task.state, task.layout
    _near(lay, obs, "uav_pos", s.uav_pos[:, 0])
    _near(lay, obs, "uav_vel", s.uav_vel[:, 0])
    _near(lay, obs, "time_left", (task.rules.time_limit - s.time)[:, None])
    _near(lay, obs, "pole_height", s.pole_height)
    # slot 0 is the nearest target in play, at its horizontal distance over the arena size
    assert s.target_in_play.any(axis=1).all()
    dist = np.hypot(*np.moveaxis(s.target_pos - s.uav_pos[:, :1, :2], -1, 0))
    nearest = np.where(s.target_in_play, dist, np.inf).min(axis=1)
    np.testing.assert_allclose(lay.value(obs, "target_dist")[:, 0], nearest, rtol=1e-6)


def _tracks(n, rng):
    from types import SimpleNamespace

    confirmed = np.zeros(n, np.bool_)
    confirmed[: n // 2 + 1] = True
    return SimpleNamespace(
        confirmed=confirmed,
        seen=rng.uniform(size=n) < 0.5,
        pos=rng.uniform(-8, 8, (n, 2)),
        vel=rng.uniform(-0.5, 0.5, (n, 2)),
        unseen_s=rng.uniform(0, 20, n),
        pos_sigma=rng.uniform(0, 2, n),
    )


@pytest.mark.parametrize("side", [0, 1])
def test_the_mission7_track_fill_agrees_with_its_layout(side):
    from iarc_gym.envs.perception import perception_layout
    from iarc_gym.perception import PerceptionParams

    task = Mission7Batch(1)
    lay = perception_layout(task.layout, task.scene.n_slots)
    obs = np.full(lay.size, 9.0, np.float32)
    tracks = _tracks(task.rules.n_targets, np.random.default_rng(side))
    task.scene.fill_tracks(obs, lay, tracks, params=PerceptionParams(), agent=side)
    sg = -1.0 if side == 1 else 1.0
    ok = tracks.confirmed
    _near(lay, obs, "target_pos", np.where(ok[:, None], sg * tracks.pos, 0.0))
    np.testing.assert_array_equal(lay.value(obs, "target_in_play"), ok)
    np.testing.assert_array_equal(lay.value(obs, "target_mode"), 0.0)
    np.testing.assert_array_equal(lay.value(obs, "target_seen"), ok & tracks.seen)
    age = np.where(ok, np.minimum(tracks.unseen_s / PerceptionParams().age_scale_s, 1), 1)
    _near(lay, obs, "target_age", age)


def test_the_intercept_track_fill_agrees_with_its_layout():
    from iarc_gym.envs.perception import perception_layout
    from iarc_gym.perception import PerceptionParams

    task = InterceptBatch(1)
    task.seed(0, 0)
    task.reset(np.ones(1, np.bool_))
    scene = task.scene
    lay = perception_layout(task.layout, scene.n_slots)
    obs = np.full(lay.size, 9.0, np.float32)
    tracks = _tracks(1, np.random.default_rng(0))
    tracks.confirmed[:] = True
    scene.fill_tracks(obs, lay, tracks, params=PerceptionParams(), agent=0)
    want = [*(tracks.pos[0] + scene.centre), task.params.target_height]
    _near(lay, obs, "target_pos", want)
    _near(lay, obs, "target_vel", [*tracks.vel[0], 0.0])
    tracks.confirmed[:] = False
    scene.fill_tracks(obs, lay, tracks, params=PerceptionParams(), agent=0)
    np.testing.assert_array_equal(lay.value(obs, "target_pos"), 0.0)
    np.testing.assert_array_equal(lay.value(obs, "target_age"), 1.0)
