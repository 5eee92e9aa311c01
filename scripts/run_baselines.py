"""Regenerate ``baselines/mission7a/``: the benchmark of the scripted policies on the
evaluation seeds, one folder per configuration (rules, vehicle model, observation mode).

    python scripts/run_baselines.py [--episodes 100] [--only NAME ...]

Each folder is what ``iarc-gym benchmark`` writes (``episodes.csv``, ``summary.md``,
``summary.json``, ``score.png``, ``herded.png``); a rerun resumes.
"""

from __future__ import annotations

import argparse
import sys

from iarc_gym.cli import main

SCRIPTED = (
    "planner,planner_lookahead,no_uav,hover,greedy_touch,khatib,pf,pf_scaled,pfpn_unscaled,"
    "pfpn,true_pn,augmented_pn"
)
CONFIGS = {
    "firmware_kinematic_truth": ["--policies", SCRIPTED],
    "firmware_x8_truth": ["--policies", "planner,hover,pfpn", "--uav-model", "x8"],
    "rules_text_kinematic_truth": ["--policies", "planner,hover,pfpn", "--rules", "rules_text"],
    # hover ignores its observation: its perception rows are its truth rows
    "firmware_kinematic_perception": ["--policies", "planner", "--obs-mode", "perception"],
}


def run(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--only", nargs="*", choices=list(CONFIGS), default=list(CONFIGS))
    ap.add_argument("--out", default="baselines/mission7a")
    args = ap.parse_args(argv)
    for name in args.only:
        base = "hover" if "hover" in CONFIGS[name][1].split(",") else CONFIGS[name][1].split(",")[0]
        cmd = ["benchmark", *CONFIGS[name], "--baseline", base, "--seed-set", "eval",
               "--episodes", str(args.episodes), "--out", f"{args.out}/{name}", "--batch", "50",
               "--quiet"]  # fmt: skip
        print(f"{name}: iarc-gym {' '.join(cmd)}", flush=True)
        if main(cmd) != 0:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(run())
