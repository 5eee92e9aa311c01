"""Regenerate ``baselines/mission7a/``: the benchmark of the scripted policies on the
evaluation seeds, one folder per configuration (rules, vehicle model, observation mode).

    python scripts/run_baselines.py [--episodes 100] [--only NAME ...]
    python scripts/run_baselines.py --faults [--models kinematic x8]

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
    "create2_kinematic_truth": ["--policies", "planner,hover,pfpn", "--rules", "create2"],
    "thesis_kinematic_truth": ["--policies", "planner,hover,no_uav,pfpn", "--rules", "thesis"],
}
PRESETS = ("firmware", "create2", "rules_text", "thesis")
MODELS = ("kinematic", "x8")
FAULT_EPISODES = 1000
"""Episodes of ``planner`` per preset and vehicle model in ``--faults`` mode."""


def run(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--only", nargs="*", choices=list(CONFIGS), default=list(CONFIGS))
    ap.add_argument("--out", default="baselines/mission7a")
    ap.add_argument(
        "--faults",
        action="store_true",
        help=f"instead: {FAULT_EPISODES} episodes of planner on every preset and "
        "vehicle model, into OUT/faults/PRESET_MODEL (its fault runs and herding)",
    )
    ap.add_argument("--models", nargs="*", choices=MODELS, default=list(MODELS))
    args = ap.parse_args(argv)
    if args.faults:
        for model in args.models:
            for preset in PRESETS:
                cmd = [
                    "benchmark",
                    "--policies",
                    "planner",
                    "--rules",
                    preset,
                    "--uav-model",
                    model,
                    "--seed-set",
                    "eval",
                    "--episodes",
                    str(FAULT_EPISODES),
                    "--out",
                    f"{args.out}/faults/{preset}_{model}",
                    "--backend",
                    "processes",
                    "--quiet",
                ]
                print(f"faults {preset} {model}: iarc-gym {' '.join(cmd)}", flush=True)
                if main(cmd) != 0:
                    return 1
        return 0
    for name in args.only:
        base = "hover" if "hover" in CONFIGS[name][1].split(",") else CONFIGS[name][1].split(",")[0]
        cmd = [
            "benchmark",
            *CONFIGS[name],
            "--baseline",
            base,
            "--seed-set",
            "eval",
            "--episodes",
            str(args.episodes),
            "--out",
            f"{args.out}/{name}",
            "--quiet",
        ]
        print(f"{name}: iarc-gym {' '.join(cmd)}", flush=True)
        if main(cmd) != 0:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(run())
