"""Ship trained policies: benchmark every training seed's model beside the scripted
baselines on the evaluation seeds, copy the chosen run into ``policies/NAME/``
with its card, and write the card's ``README.md`` and ``baselines/learned/NAME/``.

    python scripts/ship_policy.py --name ppo_intercept --env Intercept-v0 \\
        --runs runs/ppo_intercept_s0 runs/ppo_intercept_s1 runs/ppo_intercept_s2 \\
        --baselines pfpn,planner --ship 0 --command "iarc-gym train ..."

The shipped run is chosen by the caller (``--ship`` index, picked on development seeds
beforehand); the evaluation seeds only report. Every model is benchmarked as a trusted
file (these are the runs just trained here). The shipped card's SHA-256 goes into
``policies/MANIFEST.json``, which a shipped policy must match to load
(:mod:`iarc_gym.agents.learned`).
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _benchmark(env, policies, episodes, out, extra):
    cmd = [
        sys.executable,
        "-m",
        "iarc_gym.cli",
        "benchmark",
        "--env",
        env,
        "--policies",
        ",".join(policies),
        "--episodes",
        str(episodes),
        "--seed-set",
        "eval",
        "--out",
        str(out),
        "--trust-model",
        "--quiet",
        *extra,
    ]
    subprocess.run(cmd, check=True, cwd=ROOT)
    return json.loads((out / "summary.json").read_text())


def _pooled(out: Path, runs: list[str], metric: str, rng) -> dict:
    """The mean of ``metric`` over every episode of every training seed's model, with a
    bootstrap 95% interval that resamples seeds, then episodes within them."""
    import csv

    with (out / "episodes.csv").open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["policy"] in runs]
    per = [np.array([float(r[metric]) for r in rows if r["policy"] == p]) for p in runs]
    per = [x[np.isfinite(x)] for x in per]
    if not all(len(x) for x in per):
        return {"mean": float("nan"), "ci95": [float("nan")] * 2}
    boots = []
    for _ in range(2000):
        pick = rng.integers(0, len(per), len(per))
        boots.append(
            np.mean([per[i][rng.integers(0, len(per[i]), len(per[i]))].mean() for i in pick])
        )
    return {
        "mean": float(np.mean([x.mean() for x in per])),
        "ci95": [float(v) for v in np.percentile(boots, [2.5, 97.5])],
    }


METRICS = {
    "Intercept-v0": [("success", "success", 2), ("time to contact, s", "time_to_contact", 1)],
    "Mission7a-v0": [("herded", "herded", 2), ("other edges", "lost", 2), ("score", "score", 0),
                     ("faults", "faults", 2)],
    "Mission7aMacro-v0": [("herded", "herded", 2), ("other edges", "lost", 2),
                          ("score", "score", 0), ("faults", "faults", 2)],
    "mission7b_v0": [("wins", "win", 2), ("score", "score", 0), ("herded", "herded", 2),
                     ("faults", "faults", 2)],
    "X8Velocity-v0": [("failed", "failed", 2), ("hover drift, m", "hover_drift", 3),
                      ("1 m/s step: rise, s", "rise_time", 2),
                      ("steady error, m/s", "step_error", 3)],
}  # fmt: skip


RETRAIN = (
    "What a retrain reproduces: on the same machine, the same build (the library versions "
    "above) and the same thread count, identical parameters; on another CPU, the benchmark "
    "figure within its interval, not bit-identical parameters (float reductions differ "
    "between CPUs and BLAS builds), and another wall time."
)
"""The statement of a card README's "Reproducing" section (docs/training.md, "Cards and
what a retrain reproduces")."""


def machine_line(card: dict) -> str:
    """The machine ``card`` was trained on, in words: its CPU model, cores, torch threads
    and the library versions it records (``not recorded`` for what it lacks)."""
    from iarc_gym.training.machine import LIBRARIES

    cpu = card.get("cpu") or "CPU model not recorded"
    cores = card.get("cpu_count")
    threads = card.get("torch_threads")
    parts = [cpu + (f", {cores} cores" if cores else "")]
    if threads:
        parts.append(f"{threads} torch thread{'s' if threads != 1 else ''}")
    libs = [f"python {card['python']}"] if card.get("python") else []
    libs += [f"{k} {card[k]}" for k in LIBRARIES if card.get(k)]
    return "; ".join(parts) + ("; " + ", ".join(libs) if libs else "")


def reproducing(card: dict, body: str) -> str:
    """A card README's "Reproducing" section: ``body`` (the command, as Markdown), the
    machine the card was trained on, its wall time there and :data:`RETRAIN`."""
    wall = card.get("wall_time_s")
    wall = f"{wall:,.0f} s" if isinstance(wall, (int, float)) else "not recorded"
    return (
        f"## Reproducing\n\n{body}\n\n- trained on: {machine_line(card)}\n"
        f"- wall time there: {wall} (seed {card.get('seed')})\n\n{RETRAIN}\n"
    )


def _cell(d, digits):
    if not np.isfinite(d["mean"]):
        return "-"
    lo, hi = d["ci95"]
    return f"{d['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--name", required=True)
    ap.add_argument("--env", required=True, choices=list(METRICS))
    ap.add_argument("--runs", nargs="+", required=True, help="training output folders")
    ap.add_argument("--baselines", default="", help="comma-separated scripted policies")
    ap.add_argument("--ship", type=int, default=0, help="index of the run to ship")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--command", required=True, help="the training command, for the card")
    ap.add_argument("--note", default="", help="a paragraph for the card")
    ap.add_argument(
        "--extra", default="", help='more benchmark arguments, one string (e.g. "--opponent pfpn")'
    )
    ap.add_argument(
        "--shield",
        default=None,
        choices=["safety"],
        help="ship the runs' models behind this shield (iarc_gym.agents.shield); "
        "each is benchmarked with it",
    )
    ap.add_argument(
        "--work",
        default=None,
        help="the benchmark's folder, kept (a rerun resumes it); default a temporary one",
    )
    args = ap.parse_args(argv)

    runs = [Path(r) for r in args.runs]
    models = [str((r / "model.zip").resolve()) for r in runs]
    from iarc_gym.agents.learned import read_card, update_manifest

    cards = [read_card(r / "card.json") for r in runs]
    base = [p for p in args.baselines.split(",") if p]
    out = ROOT / "baselines" / "learned" / args.name
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(args.work) if args.work else out / "_bench"
    if tmp.exists() and not args.work:
        shutil.rmtree(tmp)
    if args.shield:
        # each run's model with its card and the shield, where the benchmark loads it
        models = []
        for i, (r, c) in enumerate(zip(runs, cards, strict=True)):
            d = (tmp / "shielded" / f"run{i}").resolve()
            d.mkdir(parents=True, exist_ok=True)
            shutil.copy(r / "model.zip", d / "model.zip")
            (d / "card.json").write_text(json.dumps(dict(c, shield=args.shield)) + "\n")
            models.append(str(d / "model.zip"))
    summary = _benchmark(args.env, base + models, args.episodes, tmp, shlex.split(args.extra))
    rng = np.random.default_rng(0)
    cols = METRICS[args.env]
    label = {m: f"{args.name} seed {c['seed']}" for m, c in zip(models, cards, strict=True)}
    head = "| policy | " + " | ".join(h for h, _, _ in cols) + " |"
    lines = [head, "| --- |" + " --- |" * len(cols)]
    for p in base + models:
        d = summary["policies"][p]
        lines.append(
            f"| `{label.get(p, p)}` | " + " | ".join(_cell(d[k], g) for _, k, g in cols) + " |"
        )
    pooled = {k: _pooled(tmp, models, k, rng) for _, k, _ in cols}
    lines.append(
        f"| **`{args.name}`, {len(models)} training seeds pooled** | "
        + " | ".join(_cell(pooled[k], g) for _, k, g in cols)
        + " |"
    )
    table = "\n".join(lines)
    # rows with the runs' names, not this machine's paths
    rows = (tmp / "episodes.csv").read_text()
    for m, name in label.items():
        rows = rows.replace(m, name.replace(" ", "_"))
    (out / "episodes.csv").write_text(rows)
    if not args.work:
        shutil.rmtree(tmp)
    seeds_note = (
        f"{args.episodes} evaluation seeds (the `eval` set), "
        f"{len(models)} training seeds; intervals: bootstrap 95%, the pooled one "
        "resampling training seeds, then episodes"
    )
    (out / "summary.md").write_text(f"# `{args.name}` on {args.env}\n\n{seeds_note}.\n\n{table}\n")

    ship, card = runs[args.ship], dict(cards[args.ship])
    dest = ROOT / "policies" / args.name
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy(ship / "model.zip", dest / "model.zip")
    if (ship / "curve.png").is_file():
        shutil.copy(ship / "curve.png", dest / "curve.png")
    card["name"] = args.name
    if args.shield:
        card["shield"] = args.shield
    card["command"] = args.command
    (dest / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    update_manifest(dest.parent, args.name)
    size = (dest / "model.zip").stat().st_size
    hp = "\n".join(f"| `{k}` | `{v}` |" for k, v in card["hyperparams"].items())
    extra = []
    if card.get("residual"):
        r = card["residual"]
        extra.append(
            f"- **residual** on `{r['base']}`: the action is clip({r['base']}(obs) + "
            f"{r['scale']} x network(obs)) (`iarc_gym.agents.residual`)"
        )
    if card.get("shield"):
        extra.append(
            f"- **shield** `{card['shield']}`: every action passes through the safety "
            "filter of `pfpn_safe` (`iarc_gym.agents.shield`, docs/guidance.md)"
        )
    if card.get("imitation"):
        im = card["imitation"]
        key, what = ("mse", "MSE") if "mse" in im else ("cross_entropy", "cross-entropy, nats,")
        agree = (
            f"; the clone chose the expert's action on {im['agreement']:.0%} of the last "
            "round's states"
            if im.get("agreement") is not None
            else ""
        )
        extra.append(
            f"- **behaviour cloning** from `{im['expert']}` with DAgger "
            f"({im['params']['rounds']} rounds, {im['samples']} samples; {what} per fit "
            + ", ".join(f"{v:.2e}" for v in im[key])
            + agree
            + ")"
        )
    if card.get("init"):
        i = card["init"]
        warm = card.get("critic_warmup_steps") or 0
        extra.append(
            f"- **started from** `{i['policy']}` (SHA-256 `{str(i['sha256'])[:12]}...`)"
            + (f", its critic trained alone for {warm:,} env steps first" if warm else "")
        )
    if card.get("obs_normalization"):
        extra.append("- observations normalised with frozen statistics stored in `card.json`")
    extra_cli = f" {args.extra}" if args.extra else ""
    walls = ", ".join(f"{c['wall_time_s']:.0f} s" for c in cards)
    readme = f"""# `{args.name}`

{args.note}

- algorithm: `{card["algorithm"]}` (Stable-Baselines3 {card.get("stable_baselines3", "")}), \
policy `{card["policy"]}`
- env: `{card["env_id"]}` with `{card["env_kwargs"]}`
{chr(10).join(extra)}
- steps: {card["steps"]:,} (reinforcement learning), {card["n_envs"]} worlds
- wall time on {card["cpu_count"]} cores, {card["torch_threads"]} torch thread: {walls} \
(training seeds {", ".join(str(c["seed"]) for c in cards)}); this file is seed {card["seed"]}
- training seeds of the worlds: {card["train_seeds"][0]:,} on (never the evaluation set)
- model: `model.zip`, {size / 1e6:.2f} MB, SHA-256 `{card["sha256"]}` (checked on load)

Load it: `iarc_gym.agents.make("{args.name}", env)`, or `--policy {args.name}` /
`--policies {args.name}` on the command line.

## Benchmark

`iarc-gym benchmark --env {args.env} --policies {",".join(base + [args.name])} \
--episodes {args.episodes} --seed-set eval{extra_cli}` ({seeds_note}; every training seed's model is
a row; `baselines/learned/{args.name}/`):

{table}

## Learning curve

![evaluation return against steps](curve.png)

## Hyperparameters

| key | value |
| --- | --- |
{hp}

{reproducing(card, f"```bash{chr(10)}{args.command}{chr(10)}```")}"""
    (dest / "README.md").write_text(readme)
    print(f"shipped {dest} ({size / 1e6:.2f} MB)")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
