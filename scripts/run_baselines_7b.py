"""Regenerate ``baselines/mission7b/``: the planner against every other scripted policy in
Mission 7b, sides swapped every match, on the evaluation seeds.

    python scripts/run_baselines_7b.py [--episodes 100]

Writes one ``planner_vs_NAME.json`` / ``.csv`` pair per opponent (what ``iarc-gym versus``
writes) and ``summary.md``, a table of wins, losses, draws and mean scores.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from iarc_gym.seeds import SEED_SETS
from iarc_gym.versus import run_versus, summarize, write_results

OPPONENTS = ("hover", "greedy_touch", "pf", "pfpn", "true_pn")


def run(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--out", default="baselines/mission7b")
    args = ap.parse_args(argv)
    out = Path(args.out)
    rows = [
        "| planner against | matches | planner wins | losses | draws | planner mean score "
        "| opponent mean score | planner faults / match |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for opp in OPPONENTS:
        res = run_versus("planner", opp, args.episodes, seed=SEED_SETS["eval"], progress=False)
        s = summarize(res)
        write_results(res, s, out / f"planner_vs_{opp}")
        rows.append(
            f"| `{opp}` | {s['episodes']} | {s['blue_wins']} | {s['red_wins']} | "
            f"{s['draws']} | {s['blue_mean_score']:.0f} | {s['red_mean_score']:.0f} | "
            f"{s['blue_mean_faults']:.2f} |"
        )
        print(rows[-1], flush=True)
    text = (
        "# Mission 7b baselines\n\nThe planner against each scripted policy, sides "
        "swapped every match, on the evaluation seeds (firmware rules, kinematic UAVs; "
        "a UAV that faults leaves the match with the score it had and the other plays "
        "on, a UAV-UAV collision is a fault of both). Regenerate with "
        "`python scripts/run_baselines_7b.py`; `league.md` is every policy against "
        "every other.\n\n" + "\n".join(rows) + "\n"
    )
    (out / "summary.md").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(run())
