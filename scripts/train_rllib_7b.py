"""Train a Mission 7b policy with RLlib PPO in shared-policy self-play, and save it with
its card (``iarc_gym.training.rllib.save_policy``).

    python scripts/train_rllib_7b.py --out runs/rllib_7b [--minutes 10] [--base planner]
        [--scale 0.3] [--log-std -1.5] [--env-runners 1] [--seed 0]

Both seats act with one module; with ``--base`` each action is a residual on that
scripted policy (``--scale`` times the module's action, clipped), which the card records
so that the shipped policy acts the same way; the module then starts as its base (the
means of its policy head zeroed, ``start_at_base``) with noise of ``exp(--log-std)``
times the scale. Trains for ``--minutes`` of wall time (at least one iteration) and saves
after every iteration.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")


def main() -> None:
    import ray
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    from iarc_gym.training.rllib import mission7b_self_play, save_policy, start_at_base

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--base", default="planner", help="'' for no residual")
    ap.add_argument("--scale", type=float, default=0.3)
    ap.add_argument(
        "--log-std", type=float, default=-1.5, help="the residual's starting log standard deviation"
    )
    ap.add_argument("--env-runners", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    env_config = {"zero_sum": True}
    if args.base:
        env_config["residual"] = {"base": args.base, "scale": args.scale}
    ray.init(num_cpus=max(2, args.env_runners + 1), include_dashboard=False, log_to_driver=False)
    cfg = (
        mission7b_self_play(num_env_runners=args.env_runners, env_config=env_config, seed=args.seed)
        # a loaded machine may take minutes for a fragment: RLlib's default 60 s wait
        # would return an iteration without samples
        .env_runners(rollout_fragment_length=500, sample_timeout_s=900.0)
        .training(
            lr=1e-4,
            gamma=0.995,
            train_batch_size_per_learner=2000,
            minibatch_size=500,
            num_epochs=5,
        )
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[128, 128]))
    )
    algo = cfg.build_algo()
    if args.base:
        start_at_base(algo, log_std=args.log_std)
    t0, steps, it = time.perf_counter(), 0, 0
    log = []
    while it == 0 or time.perf_counter() - t0 < 60 * args.minutes:
        r = algo.train()
        it += 1
        runners = r.get("env_runners") or {}  # empty when no samples came back
        steps = int(runners.get("num_env_steps_sampled_lifetime", steps))
        ret = runners.get("episode_return_mean")
        log.append(
            {
                "iteration": it,
                "env_steps": steps,
                "episode_return_mean": ret,
                "wall_s": round(time.perf_counter() - t0, 1),
            }
        )
        print(json.dumps(log[-1]), flush=True)
        save_policy(
            algo,
            args.out,
            steps=steps,
            extra={
                "training": {
                    "command": "python scripts/train_rllib_7b.py "
                    + " ".join(
                        f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items() if k != "out"
                    ),
                    "iterations": it,
                    "wall_time_s": log[-1]["wall_s"],
                    "cpu_count": os.cpu_count(),
                    "self_play": "one module in both seats",
                    "log": log,
                }
            },
        )
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
