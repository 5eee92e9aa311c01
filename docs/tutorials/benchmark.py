"""The benchmark and its summary: two policies on the same eight evaluation seeds of
Mission7a-Herd1-v0, then summary.md, summary.json, episodes.csv and the paired
differences read back (docs/tutorials/benchmark.md, docs/benchmark.md)."""

import csv
import json
import math
from pathlib import Path

from iarc_gym.cli import main as iarc_gym_cli

# --8<-- [start:run]
# iarc-gym benchmark --env Mission7a-Herd1-v0 --policies planner,random \
#     --seed-set eval --episodes 8 --out results/herd1
rc = iarc_gym_cli(
    [
        "benchmark",
        "--env",
        "Mission7a-Herd1-v0",
        "--policies",
        "planner,random",
        "--seed-set",
        "eval",
        "--episodes",
        "8",
        "--out",
        "results/herd1",
        "--backend",
        "serial",
        "--quiet",
    ]
)
assert rc == 0
out = Path("results/herd1")
print(sorted(p.name for p in out.iterdir()))
# --8<-- [end:run]

# --8<-- [start:markdown]
print(Path(out, "summary.md").read_text())
# --8<-- [end:markdown]

# --8<-- [start:json]
summary = json.loads(Path(out, "summary.json").read_text())
print("seeds:", summary["seeds"]["text"], "| baseline:", summary["baseline"])
for name, row in summary["policies"].items():
    herded, score = row["herded"], row["score"]
    print(f"{name:8s} herded {herded['mean']:.2f} {herded['ci95']}", end="  ")
    print(f"score {score['mean']:.0f} {score['ci95']}  fault rate {row['fault_rate']:.0%}")
# --8<-- [end:json]

# --8<-- [start:paired]
with open(out / "episodes.csv", newline="") as f:
    rows = list(csv.DictReader(f))
by_policy: dict[str, dict[int, float]] = {}
for r in rows:
    by_policy.setdefault(r["policy"], {})[int(r["seed"])] = float(r["score"])
planner, rand = by_policy["planner"], by_policy["random"]
assert planner.keys() == rand.keys()  # paired: the same seeds for every policy
diffs = [rand[s] - planner[s] for s in sorted(planner)]
mean_diff = sum(diffs) / len(diffs)
print("random - planner, score, seed by seed:", diffs)
paired = summary["policies"]["random"]["vs_baseline"]["score"]
print(f"mean {mean_diff:.0f}; summary.json says {paired['mean']:.0f} {paired['ci95']}")
assert math.isclose(mean_diff, paired["mean"])
# --8<-- [end:paired]
