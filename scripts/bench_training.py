"""Whole training loops side by side on one task and budget: env-steps/s of collection and
updates together, with the env alone in the same run.

    python scripts/bench_training.py [--env iarc_gym/Mission7a-v0] [--worlds 1024]
        [--n-steps 64] [--budget 1048576] [--which env,native,sb3,sb3_recipe,rllib,torchrl]

Every learner runs PPO with the same work per sample: ``--worlds`` worlds of the suite's
native vector env, rollouts of ``--n-steps`` steps of each, 4 epochs of 4 minibatches,
an actor and a critic of [64, 64] tanh each, for ``--budget`` env steps (after a warm-up
rollout that compiles and allocates); the rate is the budget over the wall time of the
whole loop. Rows:

- ``env``: the vector env alone, stepping the policy's first actions (Gaussian noise);
- ``native``: ``iarc-gym train --backend native`` (:mod:`iarc_gym.training.native`);
- ``sb3``: Stable-Baselines3's PPO on :func:`iarc_gym.envs.sb3.make_sb3_vec_env`;
- ``sb3_recipe``: SB3 as ``hyperparams/ppo.yml`` ships it for Mission7a-v0 (16 worlds,
  [256, 256], 5 epochs), on ``--recipe-budget`` steps;
- ``rllib``: RLlib's PPO (new API stack), the driver's env runner on one native vector
  env (:func:`iarc_gym.training.rllib.mission7a_ppo`);
- ``torchrl``: TorchRL's PPO (``SyncDataCollector``, GAE, ``ClipPPOLoss``) on a thin
  ``EnvBase`` over the native vector env (TorchRL's ``GymWrapper`` reads each step's info
  dict and runs at a few thousand env-steps/s, so it is not used).

Prints the machine, its load before and after, and each row's rate and ratio to the env
alone. docs/training.md, "Training at the world's speed", gives the figures.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

import numpy as np

ROWS = ("env", "native", "sb3", "sb3_recipe", "rllib", "torchrl")


def _vec(env_id, n, same_step=True):
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    import iarc_gym  # noqa: F401

    mode = AutoresetMode.SAME_STEP if same_step else AutoresetMode.NEXT_STEP
    return gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode
    )


def bench_env(args) -> float:
    v = _vec(args.env, args.worlds)
    v.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = np.clip(rng.normal(0, 0.6, (32, args.worlds, 3)), -1, 1).astype(np.float32)
    for a in acts[:4]:
        v.step(a)
    k = max(1, args.budget // args.worlds // 4)
    t0 = time.perf_counter()
    for i in range(k):
        v.step(acts[i % len(acts)])
    rate = k * args.worlds / (time.perf_counter() - t0)
    v.close()
    return rate


def bench_native(args) -> float:
    import tempfile

    from iarc_gym.training.native import NativePPOParams, train_native

    p = NativePPOParams(
        n_envs=args.worlds,
        n_steps=args.n_steps,
        n_timesteps=args.budget,
        n_epochs=4,
        n_minibatches=4,
        net_arch=(64, 64),
    )
    with tempfile.TemporaryDirectory() as d:
        warm = NativePPOParams(**{**p.__dict__, "n_timesteps": p.batch_size})
        train_native(
            args.env, out=d + "/w", params=warm, eval_episodes=1, n_evals=1, progress=False
        )
        t0 = time.perf_counter()
        train_native(args.env, out=d + "/r", params=p, eval_episodes=1, n_evals=1, progress=False)
        return p.batch_size * -(-args.budget // p.batch_size) / (time.perf_counter() - t0)


def _sb3(args, n, n_steps, arch, epochs, budget) -> float:
    import torch
    from stable_baselines3 import PPO

    from iarc_gym.envs.sb3 import make_sb3_vec_env

    torch.set_num_threads(min(2, os.cpu_count() or 1))
    venv = make_sb3_vec_env(args.env, num_envs=n, seed=0)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=n_steps,
        batch_size=n * n_steps // 4,
        n_epochs=epochs,
        device="cpu",
        verbose=0,
        seed=0,
        policy_kwargs=dict(net_arch=dict(pi=list(arch), vf=list(arch))),
    )
    model.learn(n * n_steps)  # warm-up
    t0 = time.perf_counter()
    model.learn(budget, reset_num_timesteps=False)
    rate = n * n_steps * -(-budget // (n * n_steps)) / (time.perf_counter() - t0)
    venv.close()
    return rate


def bench_sb3(args) -> float:
    return _sb3(args, args.worlds, args.n_steps, (64, 64), 4, args.budget)


def bench_sb3_recipe(args) -> float:
    return _sb3(args, 16, 256, (256, 256), 5, args.recipe_budget)


def bench_rllib(args) -> float:
    import ray

    from iarc_gym.training.rllib import mission7a_ppo

    ray.init(num_cpus=min(2, os.cpu_count() or 1), include_dashboard=False, log_to_driver=False)
    try:
        cfg = mission7a_ppo(
            num_envs_per_env_runner=args.worlds, rollout_fragment_length=args.n_steps
        )
        batch = args.worlds * args.n_steps
        cfg = cfg.training(num_epochs=4, minibatch_size=batch // 4).rl_module(
            model_config={
                "fcnet_hiddens": [64, 64],
                "fcnet_activation": "tanh",
                "vf_share_layers": False,
            }
        )
        algo = cfg.build_algo()
        algo.train()  # warm-up
        t0, steps = time.perf_counter(), 0
        while steps < args.budget:
            r = algo.train()
            steps += int(r["env_runners"]["num_env_steps_sampled"])
        rate = steps / (time.perf_counter() - t0)
        algo.stop()
    finally:
        ray.shutdown()
    return rate


def bench_torchrl(args) -> float:
    import torch
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torchrl.collectors import Collector as SyncDataCollector
    from torchrl.data import LazyTensorStorage, ReplayBuffer
    from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
    from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE

    torch.set_num_threads(min(2, os.cpu_count() or 1))
    torch.manual_seed(0)
    env = _native_torchrl_env(_vec(args.env, args.worlds))
    d, k = env.n_obs, env.n_act

    def mlp(out):
        return torch.nn.Sequential(
            torch.nn.Linear(d, 64),
            torch.nn.Tanh(),
            torch.nn.Linear(64, 64),
            torch.nn.Tanh(),
            torch.nn.Linear(64, out),
        )

    actor_net = torch.nn.Sequential(mlp(2 * k), NormalParamExtractor())
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, ["observation"], ["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
        return_log_prob=True,
        spec=env.action_spec,
    )
    critic = ValueOperator(mlp(1), in_keys=["observation"])
    batch = args.worlds * args.n_steps
    collector = SyncDataCollector(
        env, actor, frames_per_batch=batch, total_frames=args.budget + batch
    )
    gae = GAE(gamma=0.99, lmbda=0.95, value_network=critic, average_gae=True)
    loss = ClipPPOLoss(actor, critic, clip_epsilon=0.2, entropy_coeff=0.0)
    opt = torch.optim.Adam(loss.parameters(), lr=3e-4)
    rb = ReplayBuffer(
        storage=LazyTensorStorage(batch), sampler=SamplerWithoutReplacement(), batch_size=batch // 4
    )
    t0, frames = None, 0
    for i, data in enumerate(collector):
        with torch.no_grad():
            gae(data)
        rb.extend(data.reshape(-1))
        for _ in range(4):
            for _ in range(4):
                sub = rb.sample()
                out = loss(sub)
                total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                opt.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(loss.parameters(), 0.5)
                opt.step()
        collector.update_policy_weights_()
        if i == 0:
            t0 = time.perf_counter()  # the first batch is the warm-up
        else:
            frames += data.numel()
    collector.shutdown()
    return frames / (time.perf_counter() - t0)


def _native_torchrl_env(v):
    """A TorchRL ``EnvBase`` over a native vector env in ``SAME_STEP`` mode: a world whose
    episode ends returns its last observation as ``next`` and its new episode's first at
    the partial reset that TorchRL then asks for (no second reset of the world)."""
    import torch
    from tensordict import TensorDict
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase

    n, d, k = v.num_envs, v.single_observation_space.shape[0], v.single_action_space.shape[0]

    class NativeVec(EnvBase):
        def __init__(self):
            super().__init__(batch_size=torch.Size([n]), device="cpu")
            self.n_obs, self.n_act = d, k
            self.observation_spec = Composite(observation=Unbounded((n, d)), shape=(n,))
            self.action_spec = Bounded(-1.0, 1.0, (n, k))
            self.reward_spec = Unbounded((n, 1))
            self.done_spec = Composite(
                done=Categorical(2, (n, 1), dtype=torch.bool),
                terminated=Categorical(2, (n, 1), dtype=torch.bool),
                truncated=Categorical(2, (n, 1), dtype=torch.bool),
                shape=(n,),
            )
            self._next_first = None

        def _reset(self, td):
            if self._next_first is None:
                obs, _ = v.reset(seed=0)
                self._next_first = torch.from_numpy(np.asarray(obs, np.float32))
            z = torch.zeros((n, 1), dtype=torch.bool)
            return TensorDict(
                observation=self._next_first.clone(),
                done=z,
                terminated=z.clone(),
                truncated=z.clone(),
                batch_size=[n],
            )

        def _step(self, td):
            obs, r, term, trunc, info = v.step(td["action"].numpy())
            obs = np.asarray(obs, np.float32)
            self._next_first = torch.from_numpy(obs.copy())
            ended = term | trunc
            if ended.any():
                obs = obs.copy()
                for i in np.flatnonzero(ended):
                    obs[i] = info["final_obs"][i]
            return TensorDict(
                observation=torch.from_numpy(obs),
                reward=torch.from_numpy(np.asarray(r, np.float32)).unsqueeze(-1),
                done=torch.from_numpy(ended).unsqueeze(-1),
                terminated=torch.from_numpy(term).unsqueeze(-1),
                truncated=torch.from_numpy(trunc).unsqueeze(-1),
                batch_size=[n],
            )

        def _set_seed(self, seed):
            return seed

    return NativeVec()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="iarc_gym/Mission7a-v0")
    ap.add_argument("--worlds", type=int, default=1024)
    ap.add_argument("--n-steps", type=int, default=64)
    ap.add_argument("--budget", type=int, default=1 << 20, help="env steps per learner")
    ap.add_argument(
        "--recipe-budget",
        type=int,
        default=1 << 14,
        help="env steps of the shipped SB3 recipe (it is slow)",
    )
    ap.add_argument("--which", default=",".join(ROWS))
    args = ap.parse_args()
    which = [w for w in args.which.split(",") if w]
    for w in which:
        if w not in ROWS:
            ap.error(f"--which: unknown row {w!r}; valid: {', '.join(ROWS)}")
    from iarc_gym.training.machine import cpu_name as _cpu_name

    print(
        f"{_cpu_name()}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}; "
        f"{args.env}, {args.worlds} worlds x {args.n_steps} steps a rollout, "
        f"budget {args.budget:,} env steps"
    )
    rates = {}
    for w in which:
        try:
            rates[w] = globals()[f"bench_{w}"](args)
        except ImportError as e:
            print(f"{w:11s} skipped: {e}")
            continue
        ratio = (
            f"{rates[w] / rates['env']:6.3f} of the env" if "env" in rates and w != "env" else ""
        )
        print(f"{w:11s} {rates[w]:11,.0f} env-steps/s  {ratio}", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
