"""The retrain card: the cheapest from-scratch recipe (PPO on Mission7aMacro-Herd1-v0 with
a short budget), its three training seeds' herded on the first evaluation seeds, their
pooled bootstrap interval and the band a retrain must land in, for
``tests/training/test_retrain.py`` (docs/training.md, "Cards and what a retrain
reproduces").

    python scripts/retrain_card.py [--steps 120000] [--seeds 0,1,2] [--episodes 32]
        [--runs runs/retrain] [--out baselines/learned/from_scratch/retrain_card.json]

Each seed trains with ``iarc-gym train`` (the command written into the card, with its
``--seed``), one after the other, one torch thread; its model flies the first
``--episodes`` seeds of the evaluation set through the benchmark's episode runner
(:func:`iarc_gym.evaluation.run.mission7a_episodes`). The interval is a bootstrap 95%
one that resamples training seeds, then episodes within them (as
``scripts/ship_policy.py``'s pooled row). Model files stay under ``--runs``.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ENV = "iarc_gym/Mission7aMacro-Herd1-v0"
TOLERANCE = 0.2
"""How far past the pooled interval a retrain's herded mean may fall (targets per
episode, of 1); :data:`TOLERANCE_NOTE` says why."""
TOLERANCE_NOTE = (
    "the pooled interval widened by this much each side (clipped to [0, 1]): three seeds "
    "that all herd nearly every target give a near-empty interval, while a retrain on "
    "another CPU follows another trajectory, like another training seed. The floor, 0.8, is "
    "the rung's learned mark; on development seeds 80,000 decisions left two of seven "
    "training seeds at 0.94 and 0.88 (120,000 bring both to 1.0), and 40,000 left 0.625 "
    "and 0.0: a budget too short to learn falls below the band"
)


def command(steps: int, seed: int, n_envs: int = 16) -> str:
    """The training command of the recipe, for ``seed``."""
    return (
        f"iarc-gym train --algo ppo --env {ENV} --steps {steps} --n-envs {n_envs} "
        f"--seed {seed} --out runs/retrain_s{seed}"
    )


def pooled(per: list[np.ndarray], rng) -> tuple[float, list[float]]:
    """The mean over training seeds of each seed's mean, and its bootstrap 95% interval
    (2,000 resamples of seeds, then of episodes within each)."""
    boots = []
    for _ in range(2000):
        pick = rng.integers(0, len(per), len(per))
        boots.append(
            np.mean([per[i][rng.integers(0, len(per[i]), len(per[i]))].mean() for i in pick])
        )
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return float(np.mean([x.mean() for x in per])), [float(lo), float(hi)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=120_000)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--episodes", type=int, default=32)
    ap.add_argument("--runs", default="runs/retrain")
    ap.add_argument("--out", default="baselines/learned/from_scratch/retrain_card.json")
    args = ap.parse_args(argv)
    from iarc_gym.cli import main as cli
    from iarc_gym.evaluation.run import mission7a_episodes
    from iarc_gym.seeds import seed_set
    from iarc_gym.training.machine import machine_fields

    seeds = [int(s) for s in args.seeds.split(",")]
    eval_seeds = seed_set("eval", args.episodes)
    runs, per = [], []
    for seed in seeds:
        out = Path(args.runs) / f"s{seed}"
        argv = shlex.split(command(args.steps, seed))[1:-2] + ["--out", str(out), "--quiet"]
        load = os.getloadavg()[0]
        if cli(argv) != 0:
            raise SystemExit(f"training seed {seed} failed")
        card = json.loads((out / "card.json").read_text())
        rows = mission7a_episodes(
            policy=str(out / "model.zip"), seeds=eval_seeds, trust=True, env_id=ENV
        )
        herded = np.array([r.herded for r in rows], float)
        runs.append(
            {
                "seed": seed,
                "wall_time_s": card["wall_time_s"],
                "load_average_before": round(load, 2),
                "herded": float(herded.mean()),
                "parameters_sha256": card["parameters_sha256"],
            }
        )
        print(json.dumps(runs[-1]), flush=True)
        per.append(herded)
    mean, ci = pooled(per, np.random.default_rng(0))
    accept = [max(0.0, ci[0] - TOLERANCE), min(1.0, ci[1] + TOLERANCE)]
    result = {
        "recipe": "PPO from random weights on the first macro rung of the ladder",
        "env_id": ENV,
        "command": command(args.steps, 0),
        "steps": args.steps,
        "n_envs": 16,
        "eval_seeds": f"the first {args.episodes} of the eval set",
        "metric": "herded (targets per episode, of 1), mean over the evaluation seeds",
        "machine": machine_fields(1),
        "training_seeds": runs,
        "wall_time_note": "seconds of training, one after the other on one torch thread; the "
        "1-minute load average before each shows what else shared the cores",
        "herded": round(mean, 4),
        "ci95": [round(v, 4) for v in ci],
        "ci95_note": "bootstrap 95%, resampling training seeds, then episodes within them",
        "tolerance": TOLERANCE,
        "tolerance_note": TOLERANCE_NOTE,
        "accept": [round(v, 4) for v in accept],
        "reproduces": "same machine, same build, same thread count: identical parameters "
        "(each seed's parameters_sha256); "
        "other CPUs: herded within accept, not bit-identical "
        "(float reductions differ between CPUs and BLAS builds)",
        "made_by": "python scripts/retrain_card.py",
    }
    path = ROOT / args.out if not Path(args.out).is_absolute() else Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {path}: herded {mean:.3f} {ci}, accept {accept}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
