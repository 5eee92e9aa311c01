"""From-scratch baselines: every algorithm of a rung, three training seeds each, a fixed
budget, learning curves and the evaluation on the held-out seeds.

    python scripts/run_from_scratch.py [--rungs Mission7a-Herd1-v0,Mission7aMacro-Herd1-v0]
        [--seeds 0,1,2] [--episodes 100] [--jobs 2] [--runs runs/from_scratch]
        [--out baselines/learned/from_scratch]

Each run starts from random weights (no clone, no residual, no ``--init``) and trains
with its algorithm's entry for the rung (``hyperparams/ppo_native.yml`` for
``native_ppo``, ``hyperparams/<algo>.yml`` for the Stable-Baselines3 ones): the entry's
``n_timesteps`` is the run's budget in env steps (macro decisions on the macro rungs), the
same for its three seeds. Training worlds draw their seeds from 2,000,000 on (never the
evaluation set). Then, per run:

- every checkpoint (five or more, each with its card: steps, wall time, observation
  statistics) flies 16 development seeds (50,000 on): the herded curve;
- the final model flies the first ``--episodes`` seeds of the evaluation set through the
  benchmark's own episode runner (:func:`iarc_gym.evaluation.run.mission7a_episodes`).

``OUT/<rung>/`` gets ``results.json`` (every run's budget, wall time, rate, curve and
evaluation rows' means), ``results.md`` (the table: per algorithm the three seeds' herded
on the evaluation seeds, their pooled mean with a bootstrap 95% interval, success rate,
runs with a fault, budget, wall time) and ``curves.png`` (evaluation return and herded
against env steps and against wall time, each algorithm's mean over seeds with the
seeds' range shaded). Model files stay under ``--runs`` (not committed). What fails is
reported as it is.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ALGOS = {
    "Mission7a": (("native_ppo", "native", "ppo"), ("ppo", "sb3", "ppo"), ("sac", "sb3", "sac")),
    "Mission7aMacro": (("maskable_ppo", "sb3", "maskable_ppo"), ("ppo", "sb3", "ppo")),
}
"""Per family: (label, backend, algorithm) of every learner run on its rungs."""

CURVE_EPISODES = 16
CURVE_SEED = 50_000


def _train(job: dict) -> dict:
    """One training run (in a worker process); returns its folder and timing."""
    import torch

    torch.set_num_threads(job["threads"])
    from iarc_gym.training.native import read_native_entry, train_native
    from iarc_gym.training.train import train

    out = Path(job["runs"]) / job["rung"] / job["label"] / f"seed{job['seed']}"
    env_id = f"iarc_gym/{job['rung']}"
    t0 = time.perf_counter()
    if job["backend"] == "native":
        params, kw = read_native_entry(env_id)
        train_native(
            env_id,
            seed=job["seed"],
            out=out,
            params=params,
            env_kwargs=kw,
            eval_episodes=CURVE_EPISODES,
            n_evals=8,
            progress=False,
            torch_threads=job["threads"],
        )
    else:
        train(
            env_id,
            job["algo"],
            seed=job["seed"],
            out=out,
            eval_episodes=CURVE_EPISODES,
            n_evals=8,
            progress=False,
            torch_threads=job["threads"],
        )
    return dict(job, folder=str(out), wall_s=time.perf_counter() - t0)


def _evaluate(run: dict, episodes: int) -> dict:
    """The run's herded curve over its checkpoints (development seeds) and its final
    model's evaluation rows (the evaluation set)."""
    from iarc_gym.evaluation.run import mission7a_episodes
    from iarc_gym.seeds import seed_set

    env_id = f"iarc_gym/{run['rung']}"
    folder = Path(run["folder"])
    card = json.loads((folder / "card.json").read_text())
    curve = []
    for ck in sorted(folder.glob("checkpoints/*.zip"), key=lambda p: _steps(p)):
        c = json.loads(ck.with_suffix(".json").read_text())
        rows = mission7a_episodes(
            str(ck),
            range(CURVE_SEED, CURVE_SEED + CURVE_EPISODES),
            trust=True,
            env_id=env_id,
            batch=CURVE_EPISODES,
        )
        curve.append(
            {
                "steps": c["steps"],
                "wall_s": c.get("wall_time_s"),
                "herded": [r.herded for r in rows],
            }
        )
    rows = mission7a_episodes(
        str(folder / "model.zip"),
        seed_set("eval", episodes),
        trust=True,
        env_id=env_id,
        batch=min(episodes, 100),
    )
    ev = np.load(folder / "eval" / "evaluations.npz")
    return dict(
        run,
        steps=card["steps"],
        train_wall_s=card["wall_time_s"],
        env_steps_per_s=round(card["steps"] / max(card["wall_time_s"], 1e-9)),
        curve=curve,
        returns={
            "steps": ev["timesteps"].tolist(),
            "mean": ev["results"].mean(axis=1).tolist(),
        },
        eval={
            k: [float(getattr(r, k)) for r in rows] for k in ("herded", "lost", "score", "faults")
        },
        torch_threads=card.get("torch_threads"),
    )


def _steps(p: Path) -> int:
    return int(p.stem.split("_")[1])


def _ci(x) -> tuple[float, float]:
    x = np.asarray(x, float)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, x.size, (2000, x.size))
    lo, hi = np.percentile(x[idx].mean(axis=1), [2.5, 97.5])
    return float(lo), float(hi)


def _report(rung: str, runs: list[dict], out: Path, n_targets: int, machine: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(runs, indent=1) + "\n")
    need = math.ceil(0.9 * n_targets - 1e-9)
    lines = [
        f"# From scratch on `iarc_gym/{rung}`",
        "",
        f"{machine}. Each algorithm: 3 training seeds from random weights, its entry's budget; "
        "the final model of each seed on the first "
        f"{len(runs[0]['eval']['herded'])} seeds of the evaluation set "
        "(1,000,000 on). `herded` pools the three seeds' episodes (mean, bootstrap 95% "
        f"interval); `success`: episodes with >= {need} of {n_targets} herded. "
        "`python scripts/run_from_scratch.py` made this page.",
        "",
        "| algorithm | herded (3 seeds pooled) | per seed | success | other edges "
        "| runs with a fault | budget, env steps | wall time per seed, s | env-steps/s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label in dict.fromkeys(r["label"] for r in runs):
        rs = [r for r in runs if r["label"] == label]
        h = np.concatenate([r["eval"]["herded"] for r in rs])
        lo, hi = _ci(h)
        per = ", ".join(f"{np.mean(r['eval']['herded']):.2f}" for r in rs)
        succ = np.mean(h >= need)
        lost = np.mean(np.concatenate([r["eval"]["lost"] for r in rs]))
        fault = np.mean(np.concatenate([np.asarray(r["eval"]["faults"]) > 0 for r in rs]))
        walls = ", ".join(f"{r['train_wall_s']:.0f}" for r in rs)
        rate = np.mean([r["env_steps_per_s"] for r in rs])
        lines.append(
            f"| `{label}` | {h.mean():.2f} [{lo:.2f}, {hi:.2f}] | {per} | {succ:.0%} | "
            f"{lost:.2f} | {fault:.0%} | {rs[0]['steps']:,} | {walls} | {rate:,.0f} |"
        )
    lines += ["", "![learning curves](curves.png)", ""]
    (out / "results.md").write_text("\n".join(lines))
    _plot(runs, out / "curves.png", rung)


def _plot(runs: list[dict], path: Path, rung: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(9, 6), dpi=100)
    for k, label in enumerate(dict.fromkeys(r["label"] for r in runs)):
        rs = [r for r in runs if r["label"] == label]
        color = f"C{k}"
        # herded over checkpoints: steps and wall time of each seed's checkpoints
        steps = np.array([[p["steps"] for p in r["curve"]] for r in rs], float)
        walls = np.array([[p["wall_s"] for p in r["curve"]] for r in rs], float)
        herd = np.array([[np.mean(p["herded"]) for p in r["curve"]] for r in rs])
        for col, x in enumerate((steps.mean(axis=0), walls.mean(axis=0))):
            ax = axes[1, col]
            ax.plot(x, herd.mean(axis=0), color=color, marker="o", ms=3, label=label)
            ax.fill_between(x, herd.min(axis=0), herd.max(axis=0), color=color, alpha=0.2)
        # return during training (the runs' own evaluations), against steps and against
        # the wall time interpolated from the checkpoints' (steps, wall time)
        m = min(len(r["returns"]["steps"]) for r in rs)
        rsteps = np.array([r["returns"]["steps"][:m] for r in rs], float).mean(axis=0)
        ret = np.array([r["returns"]["mean"][:m] for r in rs])
        rwall = np.interp(rsteps, steps.mean(axis=0), walls.mean(axis=0))
        for col, x in enumerate((rsteps, rwall)):
            ax = axes[0, col]
            ax.plot(x, ret.mean(axis=0), color=color, marker="o", ms=3, label=label)
            ax.fill_between(x, ret.min(axis=0), ret.max(axis=0), color=color, alpha=0.2)
    for row, ylab in enumerate(("evaluation return", "herded (16 dev seeds)")):
        for col, xlab in enumerate(("env steps", "wall time, s (2 cores)")):
            ax = axes[row, col]
            ax.set_xlabel(xlab)
            ax.set_ylabel(ylab)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"iarc_gym/{rung}: from scratch, 3 seeds (mean; range shaded)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rungs", default="Mission7a-Herd1-v0,Mission7aMacro-Herd1-v0")
    ap.add_argument("--algos", default="", help="labels to run (default: every one)")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--runs", default="runs/from_scratch")
    ap.add_argument("--out", default="baselines/learned/from_scratch")
    ap.add_argument(
        "--evaluate-only",
        action="store_true",
        help="evaluate and report the runs already under --runs",
    )
    args = ap.parse_args()
    import gymnasium as gym

    import iarc_gym  # noqa: F401
    from iarc_gym.training.machine import cpu_name as _cpu_name

    seeds = [int(s) for s in args.seeds.split(",")]
    only = [a for a in args.algos.split(",") if a]
    jobs = []
    for rung in args.rungs.split(","):
        gym.spec(f"iarc_gym/{rung}")
        family = rung.split("-")[0]
        for label, backend, algo in ALGOS[family]:
            if only and label not in only:
                continue
            for s in seeds:
                jobs.append(
                    dict(
                        rung=rung,
                        label=label,
                        backend=backend,
                        algo=algo,
                        seed=s,
                        runs=args.runs,
                        threads=max(1, (os.cpu_count() or 1) // args.jobs),
                    )
                )
    machine = (
        f"{_cpu_name()}, {os.cpu_count()} cores, {args.jobs} runs at once, "
        f"load average {os.getloadavg()[0]:.1f} at the start"
    )
    print(machine, f"; {len(jobs)} runs", flush=True)
    done = []
    if args.evaluate_only:
        for j in jobs:
            folder = Path(j["runs"]) / j["rung"] / j["label"] / f"seed{j['seed']}"
            if (folder / "card.json").is_file():
                done.append(dict(j, folder=str(folder), wall_s=math.nan))
        jobs = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for r in pool.map(_train, jobs):
            print(
                f"trained {r['rung']} {r['label']} seed {r['seed']} in {r['wall_s']:.0f} s",
                flush=True,
            )
            done.append(r)
    for rung in args.rungs.split(","):
        runs = [_evaluate(r, args.episodes) for r in done if r["rung"] == rung]
        if not runs:
            continue
        n_targets = gym.make(f"iarc_gym/{rung}").unwrapped.rules.n_targets
        _report(rung, runs, Path(args.out) / rung, n_targets, machine)
        print((Path(args.out) / rung / "results.md").read_text(), flush=True)


if __name__ == "__main__":
    main()
