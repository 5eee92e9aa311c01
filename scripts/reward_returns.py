"""Expected returns of hover, random, an immediate crash and a competent policy in every
env, under each reward mode: the tables of the env docstrings and docs/rewards.md.

    python scripts/reward_returns.py [--worlds 32] [--env Mission7a-v0 ...]

Development seeds (5000 and up), never the evaluation set. Undiscounted returns, mean
over the worlds, one full episode each.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import iarc_gym  # noqa: F401  (registers the envs)
from iarc_gym import agents

SEED0 = 5000


def x8_velocity_pd(env, gain: float = 2.0):
    """X8Velocity-v0's velocity loop (the ``x8_pd`` policy)."""
    from iarc_gym.agents.scripted import X8VelocityPD, X8VelocityPDParams

    return X8VelocityPD(env, X8VelocityPDParams(gain=gain))


def _crash(env_id, venv, n):
    """Actions that end the run as soon as they can: up through the ceiling (Mission 7),
    no thrust (X8Velocity: it falls), at full speed into the nearest obstacle (Intercept)."""
    if "X8Velocity" in env_id:
        a = np.zeros((n, 4), np.float32)
        a[:, 3] = -1.0
        return lambda obs: a
    if "Intercept" in env_id:
        lay = venv.unwrapped.layout

        def into_obstacle(obs):
            rel = lay.value(obs, "obstacle_rel")
            d = np.where(
                lay.slice(obs, "obstacle_valid") > 0.5, np.linalg.norm(rel, axis=-1), np.inf
            )
            j = np.argmin(d, axis=1)
            r = rel[np.arange(len(obs)), j]
            a = np.zeros((len(obs), 3), np.float32)
            a[:, :2] = r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-9)
            return a

        return into_obstacle
    a = np.zeros((n, 3), np.float32)
    a[:, 2] = 1.0
    return lambda obs: a


def _policy(name, env_id, venv, n):
    if name == "crash":
        return _crash(env_id, venv, n)
    if name == "random":
        rng = np.random.default_rng(0)
        shape = (n,) + venv.single_action_space.shape
        return lambda obs: rng.uniform(-1, 1, shape).astype(np.float32)
    if name == "hover":
        if "X8Velocity" in env_id:
            a = np.tile(venv.unwrapped.task.hover_action.astype(np.float32), (n, 1))
            return lambda obs: a
        if "Intercept" in env_id:
            return lambda obs: np.zeros((n, 3), np.float32)
        return agents.make("hover", venv)
    if name == "competent":
        if "X8Velocity" in env_id:
            return x8_velocity_pd(venv)
        return agents.make("planner" if "Mission7a" in env_id else "pfpn", venv)
    raise ValueError(name)


def returns(env_id: str, n: int, **kwargs) -> dict[str, float]:
    """{policy: mean undiscounted return} over n development seeds."""
    out = {}
    for name in ("crash", "hover", "random", "competent"):
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
        obs, _ = venv.reset(seed=list(range(SEED0, SEED0 + n)))
        pol = _policy(name, env_id, venv, n)
        ret, done = np.zeros(n), np.zeros(n, bool)
        while not done.all():
            obs, r, te, tr, _ = venv.step(pol(obs))
            ret += np.where(done, 0.0, r)
            done |= te | tr
        out[name] = float(ret.mean())
        venv.close()
    return out


MODES = {
    "iarc_gym/Mission7a-v0": {
        "default": {},
        "shaping=False": {"shaping": False},
        "shaping=True": {"shaping": True},
    },
    "iarc_gym/X8Velocity-v0": {"default": {}},
    "iarc_gym/Intercept-v0": {"default": {}},
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=32)
    ap.add_argument("--env", nargs="*", default=list(MODES))
    args = ap.parse_args(argv)
    print("| env | reward | crash | hover | random | competent |")
    print("| --- | --- | --- | --- | --- | --- |")
    for env_id in args.env:
        for mode, kw in MODES[env_id].items():
            r = returns(env_id, args.worlds, **kw)
            cells = " | ".join(f"{r[k]:.2f}" for k in ("crash", "hover", "random", "competent"))
            print(f"| {env_id.split('/')[1]} | {mode} | {cells} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
