"""A Mission 7b league: three scripted policies, every one against every other, on two
development seeds, each seed played from both sides; then its standings read back
(docs/tutorials/league.md, docs/benchmark.md "Mission 7b league")."""

import csv
import json
from pathlib import Path

from iarc_gym.cli import main as iarc_gym_cli

# --8<-- [start:run]
# iarc-gym league --policies planner,hover,greedy_touch --seed-set dev --seeds 2 \
#     --out results/league
rc = iarc_gym_cli(
    [
        "league",
        "--policies",
        "planner,hover,greedy_touch",
        "--seed-set",
        "dev",
        "--seeds",
        "2",
        "--out",
        "results/league",
        "--quiet",
    ]
)
assert rc == 0
print(Path("results/league.md").read_text())
# --8<-- [end:run]

# --8<-- [start:read]
league = json.loads(Path("results/league.json").read_text())
for rank, s in enumerate(league["standings"], 1):
    print(
        f"{rank} {s['policy']:13s} rating {s['rating']:.0f}  "
        f"{s['wins']}-{s['draws']}-{s['losses']}  win rate {s['win_rate']:.2f} "
        f"[{s['win_rate_low']:.2f}, {s['win_rate_high']:.2f}]"
    )

with open("results/league.csv", newline="") as f:
    matches = list(csv.DictReader(f))
# 3 pairs x 2 seeds x 2 sides
assert len(matches) == 3 * 2 * 2
for m in matches[:4]:
    winner = {"a": m["a"], "b": m["b"]}.get(m["winner"], "draw")
    print(
        f"seed {m['seed']}: {m['a']} ({m['a_side']}) {float(m['a_score']):.0f} vs "
        f"{m['b']} {float(m['b_score']):.0f} -> {winner}"
    )
# --8<-- [end:read]
