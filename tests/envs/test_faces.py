"""The generic faces over the Task protocol: one contract for every env of the suite."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import iarc_gym  # noqa: F401
from iarc_gym.envs.intercept import InterceptBatch, InterceptEnv
from iarc_gym.envs.mission7a import Mission7aEnv, Mission7Batch
from iarc_gym.envs.task import Task
from iarc_gym.envs.x8_velocity import X8VelocityBatch
from iarc_gym.multiagent import Mission7bMatches

IDS = ["iarc_gym/Mission7a-v0", "iarc_gym/Intercept-v0", "iarc_gym/X8Velocity-v0"]
N = 5  # unlike any action size, so that a transposed batch has another shape


def vec(env_id, n=N, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def snapshot(venv):
    return [venv.unwrapped.world_state(i) for i in range(venv.num_envs)]


def same_states(a, b) -> bool:
    return all(
        np.array_equal(x[k], y[k], equal_nan=True) for x, y in zip(a, b, strict=True) for k in x
    )


@pytest.mark.parametrize(
    "task", [Mission7Batch(2), InterceptBatch(2), X8VelocityBatch(2), Mission7bMatches(2)]
)
def test_every_task_implements_the_protocol(task):
    assert isinstance(task, Task)
    assert task.n_worlds == 2 and task.n_agents in (1, 2)
    shape = (2, task.layout.size) if task.n_agents == 1 else (2, 2, task.layout.size)
    out = np.zeros(shape, np.float32)
    task.seed(0, 1)
    task.seed(1, 2)
    task.reset(np.ones(2, np.bool_))
    assert task.observe(out) is out
    assert task.terminated().shape == (2,) and task.truncated().shape == (2,)
    assert all(v.shape[0] == 2 for v in task.info_arrays().values())


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("bad", ["transposed", "flat", "padded", "short"])
def test_vector_actions_of_another_shape_raise_and_change_nothing(env_id, bad):
    venv = vec(env_id)
    venv.reset(seed=0)
    a = venv.action_space.sample()  # (N, d)
    wrong = {"transposed": a.T, "flat": a.reshape(-1), "padded": a[:, None, :], "short": a[:-1]}[
        bad
    ]
    before = snapshot(venv)
    with pytest.raises(ValueError, match="shape"):
        venv.step(wrong)
    assert same_states(snapshot(venv), before)
    venv.step(a)  # still steps
    assert not same_states(snapshot(venv), before)


@pytest.mark.parametrize("env_id", IDS)
def test_single_env_takes_exactly_its_action_shape(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    a = env.action_space.sample()
    before = env.world_state()
    for wrong in (a[None], np.concatenate([a, a]), a[:-1]):
        with pytest.raises(ValueError, match="shape"):
            env.step(wrong)
    nan = a.copy()
    nan[0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        env.step(nan)
    after = env.world_state()
    assert all(np.array_equal(after[k], v, equal_nan=True) for k, v in before.items())


@pytest.mark.parametrize("env_id", IDS)
def test_step_before_reset_and_after_the_end_raise(env_id):
    env = gym.make(env_id, disable_env_checker=True).unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.sample())
    env.reset(seed=0)
    venv = vec(env_id)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(venv.action_space.sample())


def test_x8velocity_refuses_to_step_after_its_episode_ended():
    env = gym.make("iarc_gym/X8Velocity-v0", disable_env_checker=True).unwrapped
    env.reset(seed=0)
    crash = np.array([0.0, 0.0, 0.0, -1.0], np.float32)  # no thrust: it falls and crashes
    for _ in range(2000):
        _, r, te, tr, info = env.step(crash)
        if te or tr:
            break
    assert te and info["crashed"] and info["reward_crash"] < 0
    with pytest.raises(RuntimeError, match="ended"):
        env.step(crash)  # no second crash penalty


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize(
    "dt, err",
    [
        (1e6, ValueError),
        (0.0, ValueError),
        (-0.1, ValueError),
        (float("nan"), ValueError),
        ("0.1", TypeError),
        (True, TypeError),
        (None, TypeError),
    ],
)
def test_dt_is_a_bounded_number(env_id, dt, err):
    with pytest.raises(err, match="dt"):
        gym.make(env_id, dt=dt)
    with pytest.raises(err, match="dt"):
        vec(env_id, dt=dt)


@pytest.mark.parametrize(
    "kw, err",
    [
        (dict(episode_seconds="20"), TypeError),
        (dict(tilt_limit=True), TypeError),
        (dict(max_setpoint_xy=1e9), ValueError),
        (dict(crash_penalty=float("inf")), ValueError),
    ],
)
def test_x8velocity_options_are_named_bounded_numbers(kw, err):
    with pytest.raises(err, match=next(iter(kw))):
        gym.make("iarc_gym/X8Velocity-v0", **kw)


def test_x8_integration_rate_is_bounded():
    from iarc_gym.vehicle.x8 import X8Params

    with pytest.raises(ValueError, match="rate_hz"):
        X8Params(rate_hz=1e9)


@pytest.mark.parametrize("env_id", IDS)
def test_bad_reset_arguments_are_named(env_id):
    env = gym.make(env_id).unwrapped
    with pytest.raises(TypeError, match="seed"):
        env.reset(seed=True)
    with pytest.raises(ValueError, match="option"):
        env.reset(seed=0, options={"reset_maks": True})
    venv = vec(env_id)
    with pytest.raises(TypeError, match="seed"):
        venv.reset(seed=True)
    with pytest.raises(ValueError, match="seeds"):
        venv.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="option"):
        venv.reset(seed=0, options={"reset_maks": np.ones(N, bool)})
    venv.reset(seed=0)
    before = snapshot(venv)
    with pytest.raises(ValueError, match="boolean"):
        venv.reset(options={"reset_mask": np.array([0, 2])})
    with pytest.raises(ValueError, match="shape"):
        venv.reset(options={"reset_mask": np.ones(N + 1, bool)})
    assert same_states(snapshot(venv), before)


@pytest.mark.parametrize("env_id", IDS)
def test_unknown_keyword_arguments_list_the_valid_ones(env_id):
    with pytest.raises(TypeError, match="valid keyword arguments: .*dt"):
        gym.make(env_id, colour="red")
    with pytest.raises(TypeError, match="num_envs"):
        vec(env_id, colour="red")


def test_signatures_show_every_keyword():
    m7 = inspect.signature(Mission7aEnv).parameters
    assert {"render_mode", "rules", "dt", "uav_model", "shaping", "obs_mode"} <= set(m7)
    ic = inspect.signature(InterceptEnv).parameters
    assert {"layout", "density", "target_speed", "params", "task_params"} <= set(ic)
    assert "n_uavs" not in m7  # the task's own, not the env's


@pytest.mark.parametrize("env_id", IDS)
def test_same_step_autoreset_matches_next_step(env_id):
    """SAME_STEP returns at the end step what NEXT_STEP returns one step later, and the
    final observation and info of the ended episode in info."""
    kw = dict(max_episode_steps=7)
    nxt, same = vec(env_id, 2, **kw), vec(env_id, 2, autoreset_mode=AutoresetMode.SAME_STEP, **kw)
    assert same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    o_n, _ = nxt.reset(seed=3)
    o_s, _ = same.reset(seed=3)
    np.testing.assert_array_equal(o_n, o_s)
    acts = np.random.default_rng(0).uniform(-1, 1, (20, 2, nxt.single_action_space.shape[0]))
    acts = acts.astype(np.float32)
    t = 0
    for _ in range(14):
        o_n, r_n, te_n, tr_n, i_n = nxt.step(acts[t])
        o_s, r_s, te_s, tr_s, i_s = same.step(acts[t])
        np.testing.assert_array_equal(r_n, r_s)
        np.testing.assert_array_equal(te_n | tr_n, te_s | tr_s)
        t += 1
        if (te_n | tr_n).any():
            ended = te_n | tr_n
            assert np.array_equal(i_s["_final_obs"], ended)
            for i in np.flatnonzero(ended):
                np.testing.assert_array_equal(i_s["final_obs"][i], o_n[i])
            o_n, r_n, *_ = nxt.step(acts[t])  # NEXT_STEP resets now: reward 0
            assert np.all(r_n[ended] == 0.0)
            np.testing.assert_array_equal(o_n[ended], o_s[ended])
            break
    else:
        pytest.fail("no episode ended")


def test_vector_world_i_equals_the_single_env_for_every_env():
    for env_id in IDS:
        venv = vec(env_id, 3)
        obs, _ = venv.reset(seed=[7, 8, 9])
        singles = [gym.make(env_id).unwrapped for _ in range(3)]
        first = [e.reset(seed=s)[0] for e, s in zip(singles, [7, 8, 9], strict=True)]
        np.testing.assert_array_equal(obs, np.stack(first))
        rng = np.random.default_rng(1)
        for _ in range(30):
            a = rng.uniform(-1, 1, venv.action_space.shape).astype(np.float32)
            obs, r, te, tr, _ = venv.step(a)
            for i, e in enumerate(singles):
                o, ri, *_ = e.step(a[i])
                np.testing.assert_array_equal(obs[i], o)
                assert r[i] == ri
            if (te | tr).any():
                break


# --- only real numbers are actions, in every env and face ------------------------------

REGISTERED = sorted(i for i in gym.registry if i.startswith("iarc_gym/"))
GYM_FACES = ("single", "vector", "sb3")
BAD_DTYPES = ("None", "bool", "complex", "str", "object")
_ENVS: dict = {}  # one env per (id, face): a refused action changes nothing


def _face(env_id, face):
    """(step(actions), a valid action batch or action, the world states) of ``face``."""
    key = (env_id, face)
    if key in _ENVS:
        return _ENVS[key]
    if face == "single":
        env = gym.make(env_id)
        env.reset(seed=0)
        made = (env.step, env.action_space.sample(), lambda: [env.unwrapped.world_state()])
    elif face == "vector":
        venv = vec(env_id, 2)
        venv.reset(seed=0)
        made = (venv.step, venv.action_space.sample(), lambda: snapshot(venv))
    elif face == "sb3":
        pytest.importorskip("stable_baselines3")
        from iarc_gym.envs.sb3 import make_sb3_vec_env

        s = make_sb3_vec_env(env_id, num_envs=2, seed=0)
        s.reset()
        good = np.stack([s.action_space.sample() for _ in range(2)])
        made = (s.step, good, lambda: [s.world_state(i) for i in range(2)])
    elif face == "parallel":
        from iarc_gym.multiagent import mission7b_v0

        p = mission7b_v0.parallel_env()
        p.reset(seed=0)
        ok = np.zeros(3, np.float32)

        def step(a):  # the bad action for uav_1, a good one for uav_0
            return p.step({"uav_0": ok, "uav_1": a})

        made = (step, ok, lambda: [p.world_state()])
    elif face == "aec":
        from iarc_gym.multiagent import mission7b_v0

        e = mission7b_v0.env()
        e.reset(seed=0)
        made = (e.step, np.zeros(3, np.float32), lambda: [e.unwrapped.world_state()])
    else:  # SB3 self-play over the matches
        pytest.importorskip("stable_baselines3")
        from iarc_gym.multiagent.sb3 import SelfPlayVecEnv

        s = SelfPlayVecEnv(1, seed=0)
        s.reset()
        made = (s.step, np.zeros((2, 3), np.float32), lambda: [s.world_state(0)])
    _ENVS[key] = made
    return made


def _bad(good, dtype: str):
    g = np.asarray(good)
    return None if dtype == "None" else g.astype({"object": object}.get(dtype, dtype))


CASES = [(i, f) for i in REGISTERED for f in GYM_FACES] + [
    ("mission7b_v0", f) for f in ("parallel", "aec", "selfplay")
]


def test_every_registered_env_is_covered():
    from iarc_gym.envs.ladder import RUNGS

    base = {
        "iarc_gym/Mission7a-v0",
        "iarc_gym/Mission7aMacro-v0",
        "iarc_gym/Intercept-v0",
        "iarc_gym/X8Velocity-v0",
    }
    assert set(REGISTERED) == base | {r.id for r in RUNGS}


@pytest.mark.parametrize("dtype", BAD_DTYPES)
@pytest.mark.parametrize("env_id, face", CASES)
def test_actions_that_are_not_real_numbers_are_a_type_error_naming_them(env_id, face, dtype):
    step, good, states = _face(env_id, face)
    bad = _bad(good, dtype)
    before = states()
    with pytest.raises(TypeError, match=rf"\b{dtype}\b") as err:
        step(bad)
    assert "NaN" not in str(err.value)  # None is named as None, not as a missing number
    if face in ("parallel", "aec"):
        assert "uav_" in str(err.value)  # the agent that sent it
    assert same_states(states(), before)  # nothing was stepped


@pytest.mark.parametrize("face", GYM_FACES)
def test_discrete_actions_are_integers_and_shown_as_given(face):
    step, good, states = _face("iarc_gym/Mission7aMacro-v0", face)
    shape = np.shape(good)
    before = states()
    for value, msg in [
        (1e30, r"got 1e\+30"),
        (2.5, r"integers in \[0, 20\], got 2\.5"),
        (-1, r"in \[0, 20\], got -1"),
        (21, "got 21"),
        (float("nan"), "got nan"),
        (2**63 + 5, str(2**63 + 5)),
    ]:
        dtype = np.uint64 if value == 2**63 + 5 else None
        with pytest.raises(ValueError, match=msg) as err:
            step(np.full(shape, value, dtype))
        assert "-9223372036854775808" not in str(err.value)  # not the value cast to int64
    with pytest.raises(TypeError, match="bool"):
        step(True if shape == () else np.ones(shape, bool))
    assert same_states(states(), before)
    for ok in (np.full(shape, 20.0), np.full(shape, 20, np.int8), np.full(shape, 20, np.uint16)):
        step(ok)  # integral floats and any int dtype are actions
    assert not same_states(states(), before)
