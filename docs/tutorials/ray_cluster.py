"""Scaling on Ray: the benchmark on a local Ray (the same rows as a serial run), then a
small `iarc-gym tune` search; on a cluster the same commands take --ray-address
(docs/tutorials/ray_cluster.md, docs/scaling.md). Needs the `ray` extra:
pip install 'iarc-gym[ray]'."""

import csv
import os
from pathlib import Path

import ray  # noqa: F401  (the `ray` extra; this script needs it)

from iarc_gym.cli import main as iarc_gym_cli

SMALL = os.environ.get("IARC_GYM_TUTORIAL_SMALL") == "1"  # the tests' small budget

# --8<-- [start:benchmark]
# iarc-gym benchmark --backend ray --workers 2 --env Mission7a-Herd1-v0 \
#     --policies planner,hover --seed-set dev --episodes 8 --chunk-size 4 --out results/ray
common = [
    "benchmark",
    "--env",
    "Mission7a-Herd1-v0",
    "--policies",
    "planner,hover",
    "--seed-set",
    "dev",
    "--episodes",
    "8",
    "--chunk-size",
    "4",
    "--quiet",
]
assert iarc_gym_cli([*common, "--backend", "ray", "--workers", "2", "--out", "results/ray"]) == 0
assert iarc_gym_cli([*common, "--backend", "serial", "--out", "results/serial"]) == 0


def rows(folder):
    with open(Path(folder, "episodes.csv"), newline="") as f:
        # the measured columns (wall-clock latencies) differ from run to run
        return [(r["policy"], r["seed"], r["herded"], r["score"]) for r in csv.DictReader(f)]


assert rows("results/ray") == rows("results/serial")  # the chunks' results do not move
print(Path("results/ray/summary.md").read_text())
# --8<-- [end:benchmark]

# --8<-- [start:tune]
# iarc-gym tune --algo ppo --env iarc_gym/Intercept-v0 --samples 8 --steps 200000 \
#     --evals 10 --grace 3 --out runs/tune_ppo
small = [
    "--samples",
    "2",
    "--steps",
    "512",
    "--evals",
    "2",
    "--grace",
    "1",
    "--eval-episodes",
    "1",
    "--n-envs",
    "2",
    "--workers",
    "2",
]
full = ["--samples", "8", "--steps", "200000", "--evals", "10", "--grace", "3"]
rc = iarc_gym_cli(
    [
        "tune",
        "--algo",
        "ppo",
        "--env",
        "iarc_gym/Intercept-v0",
        "--out",
        "runs/tune_ppo",
        "--quiet",
        *(small if SMALL else full),
    ]
)
assert rc == 0
print(Path("runs/tune_ppo/results.md").read_text())
print(sorted(os.listdir("runs/tune_ppo/best")))  # model.zip, card.json: ship or load it
# --8<-- [end:tune]
