"""obs_mode="perception" and "camera" in Intercept-v0 and its vector env."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import iarc_gym  # noqa: F401
from iarc_gym.envs.intercept import InterceptScene, intercept_layout
from iarc_gym.envs.perception import PerceptionView
from iarc_gym.perception import Camera, SceneRenderer
from iarc_gym.rules import MissionRules

ENV_ID = "iarc_gym/Intercept-v0"


def checked(env):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    relevant = [
        w for w in caught if "iarc_gym" in str(w.filename) or "env_checker" in str(w.filename)
    ]
    assert not relevant, [str(w.message) for w in relevant]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"obs_mode": "perception"},
        {"obs_mode": "perception", "layout": "random", "target_motion": "random"},
        {"obs_mode": "perception", "degradations": {"noise": 2, "motion_blur": 1}},
        {"obs_mode": "camera"},
        {"obs_mode": "camera", "camera_size": (84, 84)},
    ],
)
def test_gymnasium_env_checker_passes(kwargs):
    checked(gym.make(ENV_ID, **kwargs))


def place_uav_near_target(state, i, altitude, offset=(0.3, -0.2)):
    """Put world i's (kinematic) UAV ``offset`` m from the target at ``altitude`` m."""
    state.uav_pos[i, 0, :2] = state.target_pos[i, :2] + np.asarray(offset)
    state.uav_pos[i, 0, 2] = altitude
    state.uav_vel[i, 0] = 0.0


def follow(state, i):
    """The action that flies world i's UAV at its target's velocity (kinematic: 6 m/s)."""
    v = state.target_vel[i]
    return np.array([v[0] / 6.0, v[1] / 6.0, 0.0], np.float32)


def test_layout_and_nothing_seen_far_from_the_target():
    env = gym.make(ENV_ID, obs_mode="perception")
    u = env.unwrapped
    lay = u.layout
    base = intercept_layout(u.task.task_params)
    assert lay.names == base.names + ["target_seen", "target_age", "target_sigma"]
    assert lay.size == base.size + 3 and env.observation_space.shape == (lay.size,)
    assert isinstance(u.perception, PerceptionView)
    assert isinstance(u.perception.scene, InterceptScene)
    obs, _ = env.reset(seed=0)  # the UAV at the origin, the target 50 m away
    assert env.observation_space.contains(obs)
    np.testing.assert_array_equal(lay.slice(obs, "target_pos"), 0.0)
    np.testing.assert_array_equal(lay.slice(obs, "target_vel"), 0.0)
    np.testing.assert_array_equal(lay.slice(obs, "target_seen"), 0.0)
    np.testing.assert_array_equal(lay.slice(obs, "target_age"), 1.0)
    np.testing.assert_array_equal(lay.slice(obs, "target_sigma"), 1.0)


@pytest.mark.parametrize("layout", ["grid49", "random"])
@pytest.mark.parametrize("altitude", [1.0, 2.0, 3.0])
def test_target_fields_hold_the_estimate_near_the_target(layout, altitude):
    env = gym.make(ENV_ID, obs_mode="perception", layout=layout)
    u = env.unwrapped
    s, lay, p, tp = u.task.state, u.layout, u.params, u.task.task_params
    env.reset(seed=2)
    place_uav_near_target(s, 0, altitude)
    for _ in range(8):
        obs, *_ = env.step(follow(s, 0))
    assert env.observation_space.contains(obs)
    est = lay.slice(obs, "target_pos") * tp.pos_scale
    assert np.hypot(*(est[:2] - s.target_pos[0, :2])) < 0.1
    assert est[2] == pytest.approx(p.target_height, abs=1e-6)
    vel = lay.slice(obs, "target_vel") * tp.vel_scale
    assert np.hypot(*(vel[:2] - s.target_vel[0, :2])) < 0.3
    assert lay.slice(obs, "target_seen")[0] == 1.0
    assert lay.slice(obs, "target_age")[0] == 0.0
    assert 0.0 < lay.slice(obs, "target_sigma")[0] < 0.1
    # every other field is the truth observation's
    truth = u.task.observe()[0]
    target = {"target_pos", "target_vel"}
    for name in intercept_layout(tp).names:
        if name not in target:
            np.testing.assert_array_equal(lay.slice(obs, name), u.task.layout.slice(truth, name))


def test_camera_observation_is_uint8_rgb_at_camera_size():
    env = gym.make(ENV_ID, obs_mode="camera")
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.uint8 and obs.shape == (480, 640, 3)
    assert env.observation_space == gym.spaces.Box(0, 255, (480, 640, 3), np.uint8)
    small = gym.make(ENV_ID, obs_mode="camera", camera_size=(64, 48))
    o, _ = small.reset(seed=0)
    assert o.shape == (48, 64, 3) and o.dtype == np.uint8 and small.observation_space.contains(o)
    o, *_ = small.step(np.zeros(3, np.float32))
    assert o.shape == (48, 64, 3) and small.observation_space.contains(o)


def test_camera_sees_the_target_and_the_obstacles():
    env = gym.make(ENV_ID, obs_mode="camera")
    s = env.unwrapped.task.state
    env.reset(seed=0)
    floor = np.array(env.unwrapped.perception.params.scene.floor_rgb)
    place_uav_near_target(s, 0, 2.0, offset=(0.0, 0.0))
    img, *_ = env.step(follow(s, 0))
    centre = img[230:250, 310:330].reshape(-1, 3).astype(int)
    assert np.abs(centre - floor).sum(axis=1).min() > 30  # the target's plate, not floor
    # over an obstacle of grid49 (radius 1 m) at 2 m altitude: its column fills the centre
    s.uav_pos[0, 0] = (0.0, 5.0, 2.0)
    img, *_ = env.step(np.zeros(3, np.float32))
    pole = np.array(env.unwrapped.perception.params.scene.pole_rgb)
    assert (np.abs(img.astype(int) - pole).sum(axis=-1) < 10).mean() > 0.5


@pytest.mark.parametrize("mode", ["perception", "camera"])
def test_vector_env_equals_single_envs(mode):
    kw = {"camera_size": (64, 48)} if mode == "camera" else {}
    kw.update(layout="random", target_motion="random", degradations={"noise": 2})
    n, seeds = 3, [4, 5, 6]
    venv = gym.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", obs_mode=mode, **kw
    )
    singles = [gym.make(ENV_ID, obs_mode=mode, **kw) for _ in range(n)]
    ov, _ = venv.reset(seed=seeds)
    os_ = np.stack([e.reset(seed=sd)[0] for e, sd in zip(singles, seeds, strict=True)])
    np.testing.assert_array_equal(ov, os_)
    vs = venv.unwrapped.task.state
    for i, e in enumerate(singles):
        place_uav_near_target(vs, i, 1.5 + 0.5 * i)
        place_uav_near_target(e.unwrapped.task.state, 0, 1.5 + 0.5 * i)
    for _ in range(6):
        acts = np.stack([follow(vs, i) for i in range(n)])
        ov, *_ = venv.step(acts)
        os_ = np.stack([e.step(a)[0] for e, a in zip(singles, acts, strict=True)])
        assert venv.observation_space.contains(ov)
        np.testing.assert_array_equal(ov, os_)
    if mode == "perception":
        lay = venv.unwrapped.layout
        assert (np.stack([lay.slice(o, "target_seen") for o in ov]) == 1.0).all()


def test_same_seed_same_observations_with_degradations():
    def run():
        env = gym.make(ENV_ID, obs_mode="perception", degradations={"noise": 3, "defocus": 1})
        env.reset(seed=11)
        s = env.unwrapped.task.state
        place_uav_near_target(s, 0, 2.0)
        return np.array([env.step(follow(s, 0))[0] for _ in range(5)])

    np.testing.assert_array_equal(run(), run())


def test_truth_mode_is_unchanged():
    default = gym.make(ENV_ID, layout="random", target_motion="random")
    truth = gym.make(ENV_ID, layout="random", target_motion="random", obs_mode="truth")
    perc = gym.make(ENV_ID, layout="random", target_motion="random", obs_mode="perception")
    assert default.unwrapped.perception is None and truth.unwrapped.perception is None
    assert default.observation_space == truth.observation_space
    assert default.observation_space.shape == (45,)
    assert default.unwrapped.layout.names == intercept_layout().names
    envs = (default, truth, perc)
    obs = [e.reset(seed=3)[0] for e in envs]
    np.testing.assert_array_equal(obs[0], obs[1])
    act = np.array([0.2, 0.7, -0.1], np.float32)
    for _ in range(10):
        steps = [e.step(act) for e in envs]
        np.testing.assert_array_equal(steps[0][0], steps[1][0])
        for k in (1, 2, 3):  # reward, terminated, truncated
            assert steps[0][k] == steps[1][k] == steps[2][k]
        assert steps[0][4] == steps[1][4] == steps[2][4]
    # the perception env's world is the truth env's (perception draws nothing from it)
    for name, v in default.unwrapped.world_state().items():
        np.testing.assert_array_equal(v, perc.unwrapped.world_state()[name])
    vd = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    vt = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", obs_mode="truth")
    assert vd.unwrapped.perception is None and vd.single_observation_space.shape == (45,)
    np.testing.assert_array_equal(vd.reset(seed=1)[0], vt.reset(seed=1)[0])
    acts = np.stack([act, act])
    for _ in range(5):
        np.testing.assert_array_equal(vd.step(acts)[0], vt.step(acts)[0])


def test_bad_options_are_rejected():
    with pytest.raises(ValueError, match="truth.*perception.*camera"):
        gym.make(ENV_ID, obs_mode="lidar")
    with pytest.raises(ValueError, match="obs_mode"):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", obs_mode="lidar")
    with pytest.raises(ValueError, match="camera_size"):
        gym.make(ENV_ID, camera_size=(84, 84))
    with pytest.raises(ValueError, match="camera_size"):
        gym.make(ENV_ID, obs_mode="camera", camera_size=(4000, 10))
    with pytest.raises(TypeError, match="camera_size"):
        gym.make(ENV_ID, obs_mode="camera", camera_size=84)
    with pytest.raises(TypeError, match="PerceptionParams"):
        gym.make(ENV_ID, obs_mode="perception", perception={"camera": None})
    with pytest.raises(ValueError, match="unknown degradation"):
        gym.make(ENV_ID, obs_mode="perception", degradations={"rain": 1})


def test_renderer_default_radii_are_the_rules():
    rules = MissionRules()
    cam = Camera()
    r = SceneRenderer(rules, cam)
    pose = cam.pose((0.3, 0.1, 1.5), (0.05, -0.04, 0.3))
    args = (np.array([[0.2, 0.4]]), np.array([[1.0, 0.0]]), np.array([True]))
    kw = dict(obstacle_pos=np.array([[-0.3, 0.0], [0.6, -0.5]]), pole_height=np.array([1.0, 2.5]))
    default = r.render(pose, *args, **kw)
    same = r.render(pose, *args, **kw, obstacle_radius=np.full(2, rules.obstacle_radius))
    np.testing.assert_array_equal(default, same)
    wide = r.render(pose, *args, **kw, obstacle_radius=np.full(2, 0.5), pole_radius=np.full(2, 0.5))
    assert not np.array_equal(default, wide)
