"""The compiled planner equals the numpy reference: the same target, the same costs and
commands within 1e-9, on real and random observations; a batch of one equals a batch of
n, and the serial kernel the parallel one, bit for bit."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import iarc_gym  # noqa: F401
from iarc_gym.multiagent import mission7b_v0
from iarc_gym.planning import GreedyPlanner
from iarc_gym.planning.kernels import plan_kernel, skills_kernel
from iarc_gym.planning.skills import SkillParams, block, hold, obstacle_velocity, safe, touch
from iarc_gym.planning.strategies import SEARCH_LOOP, PlannerParams
from iarc_gym.rules import PRESETS

TOL = 1e-9


def _same(kernel: GreedyPlanner, ref: GreedyPlanner, obs: np.ndarray, force=None) -> np.ndarray:
    """Both planners on ``obs``; asserts they agree and returns the kernel's commands."""
    got = kernel.command(obs, force)
    want = ref.reference_command(obs, force)
    np.testing.assert_array_equal(kernel.target, ref.target)
    np.testing.assert_array_equal(kernel.blocking, ref.blocking)
    np.testing.assert_array_equal(np.isfinite(kernel.cost), np.isfinite(ref.cost))
    fin = np.isfinite(ref.cost)
    np.testing.assert_allclose(kernel.cost[fin], ref.cost[fin], rtol=0, atol=TOL)
    np.testing.assert_allclose(got, want, rtol=0, atol=TOL)
    return got


def _fly(env_kwargs: dict, steps: int, worlds: int = 3) -> dict:
    """Fly the kernel planner on a Mission7a-v0 vector env, checking it against the
    reference at every step; what it did, for the caller to judge."""
    venv = gym.make_vec(
        "iarc_gym/Mission7a-v0",
        num_envs=worlds,
        vectorization_mode="vector_entry_point",
        **env_kwargs,
    )
    k, r = GreedyPlanner(venv), GreedyPlanner(venv)
    obs, _ = venv.reset(seed=list(range(11, 11 + worlds)))
    seen = {"targets": set(), "blocks": 0, "idle": 0}
    for _ in range(steps):
        o = k.view.check(obs)
        cmd = _same(k, r, o)
        seen["targets"].update(k.target.tolist())
        seen["blocks"] += int(k.blocking.sum())
        seen["idle"] += int((k.target < 0).sum())
        obs, *_ = venv.step(k.view.to_action(cmd))
    return seen


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_it_equals_the_reference_flying_every_rules_preset(preset):
    seen = _fly({"rules": preset}, 400)
    assert len(seen["targets"] - {-1}) >= 2  # it chose among targets, not one


def test_it_equals_the_reference_flying_the_x8():
    seen = _fly({"uav_model": "x8"}, 400)
    assert len(seen["targets"] - {-1}) >= 2


def test_it_equals_the_reference_flying_either_side_of_mission7b():
    env = mission7b_v0.parallel_env()
    k = {a: GreedyPlanner(env) for a in env.possible_agents}
    r = {a: GreedyPlanner(env) for a in env.possible_agents}
    obs, _ = env.reset(seed=2)
    chosen = {a: set() for a in env.possible_agents}
    for _ in range(400):
        act = {}
        for a, o in obs.items():
            cmd = _same(k[a], r[a], k[a].view.check(o)[None])
            chosen[a].update(k[a].target.tolist())
            act[a] = k[a].view.to_action(cmd)[0]
        obs, _, te, tr, _ = env.step(act)
        if any(te.values()) or any(tr.values()):
            obs, _ = env.reset(seed=3)
    assert all(len(c - {-1}) >= 2 for c in chosen.values())


def test_it_equals_the_reference_with_the_camera():
    venv = gym.make_vec(
        "iarc_gym/Mission7a-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        obs_mode="perception",
        camera_size=(64, 48),
    )
    k, r = GreedyPlanner(venv), GreedyPlanner(venv)
    assert k.camera
    obs, _ = venv.reset(seed=[5, 6])
    targets = set()
    for _ in range(150):
        cmd = _same(k, r, k.view.check(obs))
        targets.update(k.target.tolist())
        obs, *_ = venv.step(k.view.to_action(cmd))
    assert -1 in targets and len(targets) >= 2  # it searched, and it worked on targets


def _random_obs(layout, rng, n: int) -> np.ndarray:
    """n random observations within the layout's bounds, fields made plausible (unit
    headings, one-hot modes, 0/1 flags)."""
    obs = rng.uniform(layout.low(), layout.high(), (n, layout.size)).astype(np.float32)
    view = {f: layout.slice(obs, f) for f in layout.names}  # views into obs
    ang = rng.uniform(-np.pi, np.pi, view["target_heading"].shape[:-1])
    view["target_heading"][..., 0] = np.cos(ang)
    view["target_heading"][..., 1] = np.sin(ang)
    view["target_in_play"][:] = rng.random(view["target_in_play"].shape) < 0.8
    mode = rng.integers(0, 4, view["target_mode"].shape[:-1])
    view["target_mode"][:] = np.eye(4)[mode]
    view["uav_pos"][:, 2] = rng.uniform(0.0, 1.1, n)  # altitude over the ceiling: up to 3.3 m
    view["target_pos"][:] = rng.uniform(-1.05, 1.05, view["target_pos"].shape)
    return obs


@pytest.mark.parametrize("env_id", ["Mission7a-v0", "mission7b"])
def test_it_equals_the_reference_on_random_observations_and_forced_targets(env_id):
    env = (
        mission7b_v0.parallel_env() if env_id == "mission7b" else gym.make("iarc_gym/Mission7a-v0")
    )
    k, r = GreedyPlanner(env), GreedyPlanner(env)
    rng = np.random.default_rng(7)
    n, n_t = 64, k.rules.n_targets
    lay = k.view.layout
    kinds = {"block": 0, "touch": 0, "idle": 0, "forced": 0}
    for step in range(60):
        obs = _random_obs(lay, rng, n)
        # time runs down (the memory keeps its target) but now and then a new run starts
        lay.slice(obs, "time_left")[:, 0] = 1.0 - step / 100 + (rng.random(n) < 0.1)
        force = np.where(rng.random(n) < 0.3, rng.integers(-1, n_t, n), -1)
        _same(k, r, obs, force if step % 2 else None)
        kinds["block"] += int(k.blocking.sum())
        kinds["touch"] += int(((k.target >= 0) & ~k.blocking).sum())
        kinds["idle"] += int((k.target < 0).sum())
        if step % 2:
            kinds["forced"] += int(((force >= 0) & (k.target == force)).sum())
    assert min(kinds.values()) > 0, kinds


def test_a_batch_of_one_equals_a_batch_of_n_and_serial_equals_parallel():
    venv = gym.make_vec(
        "iarc_gym/Mission7a-v0", num_envs=24, vectorization_mode="vector_entry_point"
    )
    batch = GreedyPlanner(venv)
    batch.parallel_threshold = 2  # the batch on the parallel kernel, the singles serial
    singles = [GreedyPlanner(venv) for _ in range(24)]
    obs, _ = venv.reset(seed=list(range(24)))
    for _ in range(40):
        o = batch.view.check(obs)
        cmd = batch.command(o)
        for i, s in enumerate(singles):
            np.testing.assert_array_equal(s.command(o[i : i + 1])[0], cmd[i])
            np.testing.assert_array_equal(s.cost[0], batch.cost[i])
            assert s.target[0] == batch.target[i] and s.blocking[0] == batch.blocking[i]
        obs, *_ = venv.step(batch.view.to_action(cmd))
    out = {}
    for par in (False, True):
        n = o.shape[0]
        res = (np.empty((n, 3)), np.empty((n, 10)), np.empty(n, np.int64), np.empty(n, np.bool_))
        prev = (np.full(n, -1, np.int64), np.full(n, np.inf))
        plan_kernel(par)(
            o,
            batch._off,
            batch._scale,
            batch._rec,
            SEARCH_LOOP,
            np.full(n, -1, np.int64),
            *prev,
            *batch._no_beliefs,
            *res,
        )
        out[par] = res
    for a, b in zip(out[False], out[True], strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_macro_skills_kernel_equals_the_numpy_skills():
    from iarc_gym.planning.kernels import plan_record
    from iarc_gym.rules import get_rules

    rules = get_rules(None)
    sp = dataclasses.replace(SkillParams(), ceiling_brake=True)
    rec = plan_record(PlannerParams(skills=sp), rules, 0.2, False)
    rng = np.random.default_rng(1)
    b, m = 300, 4
    kind = rng.integers(0, 3, b)
    uav = np.column_stack([rng.uniform(-10, 10, (b, 2)), rng.uniform(0, 2.5, b)])
    uvel = rng.normal(0, 1.5, (b, 3))
    tp = uav[:, :2] + rng.normal(0, 1.0, (b, 2))
    head = rng.normal(size=(b, 2))
    head /= np.linalg.norm(head, axis=1, keepdims=True)
    spinning = rng.random(b) < 0.3
    tvel = np.where(spinning[:, None], 0.0, rules.target_speed * head)
    spot = tp + sp.block_ahead * head
    rev = rng.random(b) < 0.3
    anchor = rng.uniform(-8, 8, (b, 2))
    obst = uav[:, None, :2] + rng.normal(0, 2.0, (b, m, 2))
    ovel = obstacle_velocity(obst, rules.obstacle_speed)
    reach = np.full(m, rules.obstacle_radius + 0.2)
    want = np.zeros((b, 3))
    for k, f in enumerate(
        (
            lambda s: touch(
                uav[s], tp[s], tvel[s], spinning[s], plate_height=rules.target_height, p=sp
            ),
            lambda s: block(uav[s], tp[s], head[s], spot[s], reversing=rev[s], p=sp),
            lambda s: hold(uav[s], anchor[s], sp),
        )
    ):
        want[kind == k] = f(kind == k)
    want = safe(want, uav, obst, ovel, reach=reach, half=rules.half_size, p=sp, uav_vel=uvel)
    for par in (False, True):
        got = np.empty((b, 3))
        skills_kernel(par)(
            kind,
            uav,
            uvel,
            tp,
            tvel,
            spinning,
            head,
            spot,
            rev,
            anchor,
            obst,
            ovel,
            reach,
            rec,
            got,
        )
        np.testing.assert_allclose(got, want, rtol=0, atol=TOL)


def test_bad_observations_and_forced_targets_are_refused():
    env = gym.make("iarc_gym/Mission7a-v0")
    k = GreedyPlanner(env)
    obs = np.zeros((2, k.view.layout.size), np.float32)
    with pytest.raises(ValueError, match="expected"):
        k.command(obs[:, :-1])
    with pytest.raises(ValueError, match="force"):
        k.command(obs, np.array([0, k.rules.n_targets]))
    with pytest.raises(ValueError, match="force"):
        k.command(obs, np.array([0]))
