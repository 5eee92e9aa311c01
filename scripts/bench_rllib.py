"""RLlib's sampling on Mission7a-v0's native vector env: env-steps/s against worlds per
env runner and env runners.

    python scripts/bench_rllib.py [--num-envs 256,1024] [--runners 1,2] [--steps 20000]
        [--iterations 3]

Each figure is the env steps a runner's ``sample()`` (PPO's module, exploring) returns per
second of wall time, after a warm-up sample: first the driver's own runner
(``num_env_runners=0``, what PPO uses on a small machine: sampling and learning take
turns, and the episodes never leave the process), then, with ``--runners R``, R remote
runners sampling at once on a local Ray of R CPUs, their steps added (their episodes
travel to the driver through Ray's object store). Last, whole PPO iterations with the
driver's runner (``algo.train()``: sampling and the learner's update), as env steps per
second of iteration. Prints the env alone for
comparison (``step()`` without RLlib, with zero actions, a hover, and with uniform
random actions, which fly into faults and so into frequent resets, as exploring does).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")


def main() -> None:
    import gymnasium as gym
    import numpy as np
    import ray
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    import iarc_gym  # noqa: F401
    from iarc_gym.training.rllib import mission7a_ppo

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-envs", default="256,1024")
    ap.add_argument("--runners", default="1,2")
    ap.add_argument("--steps", type=int, default=20_000, help="env steps per runner")
    ap.add_argument("--iterations", type=int, default=3, help="PPO iterations timed")
    args = ap.parse_args()
    sizes = [int(n) for n in args.num_envs.split(",")]
    runners = [int(r) for r in args.runners.split(",")]
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    for n in sizes:
        v = gym.make_vec(
            "iarc_gym/Mission7a-v0", num_envs=n, vectorization_mode="vector_entry_point"
        )
        rng = np.random.default_rng(0)
        k = max(1, args.steps // n)
        for what in ("zero", "random"):
            v.reset(seed=0)
            shape = (k, n) + v.single_action_space.shape
            acts = np.zeros(shape, np.float32) if what == "zero" else rng.uniform(-1, 1, shape)
            for a in acts[:5]:  # warm-up: the compiled kernels' first calls
                v.step(a.astype(np.float32))
            t0 = time.perf_counter()
            for a in acts:
                v.step(a.astype(np.float32))
            rate = n * k / (time.perf_counter() - t0)
            print(f"env alone, {what:6s} actions, {n:4d} worlds: {rate:9.0f} env-steps/s")
        v.close()
    ray.init(num_cpus=max(runners), include_dashboard=False, log_to_driver=False)
    for n in sizes:
        local = SingleAgentEnvRunner(config=mission7a_ppo(num_envs_per_env_runner=n))
        local.sample(num_timesteps=n * 4)  # warm-up
        t0 = time.perf_counter()
        steps = sum(len(e) for e in local.sample(num_timesteps=args.steps))
        print(
            f"RLlib PPO sampling, {n:4d} worlds, the driver's runner: "
            f"{steps / (time.perf_counter() - t0):9.0f} env-steps/s"
        )
        local.stop()
    remote = ray.remote(num_cpus=1)(SingleAgentEnvRunner)
    for n in sizes:
        cfg = mission7a_ppo(num_envs_per_env_runner=n)
        for r in runners:
            actors = [remote.remote(config=cfg) for _ in range(r)]
            ray.get([x.sample.remote(num_timesteps=n * 4) for x in actors])  # warm-up
            t0 = time.perf_counter()
            got = ray.get([x.sample.remote(num_timesteps=args.steps) for x in actors])
            wall = time.perf_counter() - t0
            steps = sum(len(e) for eps in got for e in eps)
            print(
                f"RLlib PPO sampling, {n:4d} worlds x {r} runners: {steps / wall:9.0f} env-steps/s"
            )
            for x in actors:
                ray.kill(x)
    for n in sizes:
        algo = mission7a_ppo(num_envs_per_env_runner=n).build_algo()
        algo.train()  # warm-up
        t0, steps, sampling = time.perf_counter(), 0, 0.0
        for _ in range(args.iterations):
            r = algo.train()
            steps += int(r["env_runners"]["num_env_steps_sampled"])
            sampling += float(r["timers"]["env_runner_sampling_timer"])
        wall = time.perf_counter() - t0
        print(
            f"RLlib PPO training, {n:4d} worlds, the driver's runner: {steps / wall:9.0f} "
            f"env-steps/s, its sampling {steps / sampling:9.0f} env-steps/s "
            f"({args.iterations} iterations of {steps // args.iterations} steps)"
        )
        algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
