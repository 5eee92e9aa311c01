"""Summaries of benchmark rows: means with bootstrap 95% intervals, paired differences.

Every policy flies the same seeds, so a policy is compared with the baseline seed by seed
(paired differences), which removes the spread between worlds from the comparison. The
intervals are percentile bootstraps (``N_BOOT`` resamples of the episodes, from a fixed
generator, so a summary is reproducible).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["METRICS", "summarize", "write_summary", "format_markdown", "plot"]

METRICS = ("herded", "lost", "score", "faults", "touches", "blocks", "time_to_4", "latency_p99_ms")
"""The per-episode figures summarised (``time_to_4`` over the episodes that reached it)."""

INTERCEPT_METRICS = ("success", "time_to_contact", "path_length", "min_clearance",
                     "latency_p99_ms")  # fmt: skip
"""Intercept-v0's figures (``time_to_contact`` over the episodes with a contact)."""

N_BOOT = 2000


def _ci(x: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    if x.size == 0:
        return (math.nan, math.nan)
    if x.size == 1:
        return (float(x[0]), float(x[0]))
    idx = rng.integers(0, x.size, (N_BOOT, x.size))
    means = x[idx].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return (float(lo), float(hi))


MATCH_METRICS = ("win", "score", "opponent_score", "herded", "lost", "faults")
"""Mission 7b's figures per match, from the policy's side."""

PAIRED = ("herded", "lost", "score", "faults")
"""The figures compared seed by seed with the baseline (Mission 7)."""


def summarize(
    rows: list[dict],
    baseline: str | None = None,
    seed: int = 0,
    metrics: tuple[str, ...] = METRICS,
    paired: tuple[str, ...] = PAIRED,
) -> dict:
    # fmt: skip
    """Per policy: the episode count, the fault rate (Mission 7), and each of ``metrics``
    as ``{"mean", "ci95", "n"}``; with ``baseline``, the paired difference policy -
    baseline of each of ``paired`` over the seeds both ran, ``{"mean", "ci95", "n"}``."""
    rng = np.random.default_rng(seed)
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    by = {p: {int(r["seed"]): r for r in rows if r["policy"] == p} for p in policies}
    out: dict = {"policies": {}, "baseline": baseline}
    for p in policies:
        eps = list(by[p].values())
        d: dict = {"episodes": len(eps)}
        if "faults" in eps[0]:
            d["fault_rate"] = float(np.mean([float(r["faults"]) > 0 for r in eps]))
        for m in metrics:
            x = np.array([float(r[m]) for r in eps])
            x = x[np.isfinite(x)]
            d[m] = {"mean": float(x.mean()) if x.size else math.nan, "ci95": _ci(x, rng),
                    "n": int(x.size)}  # fmt: skip
        if baseline is not None and baseline in by and p != baseline:
            common = sorted(set(by[p]) & set(by[baseline]))
            d["vs_baseline"] = {}
            for m in paired:
                x = np.array([float(by[p][s][m]) - float(by[baseline][s][m]) for s in common])
                x = x[np.isfinite(x)]  # pairs where both have the figure
                d["vs_baseline"][m] = {"mean": float(x.mean()) if x.size else math.nan,
                                       "ci95": _ci(x, rng), "n": int(x.size)}  # fmt: skip
        out["policies"][p] = d
    return out


def _fmt(v: dict, digits: int = 2) -> str:
    if not math.isfinite(v["mean"]):
        return "-"
    lo, hi = v["ci95"]
    return f"{v['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def format_markdown(summary: dict, title: str = "Benchmark") -> str:
    """The summary as markdown tables (means [95% interval])."""
    lines = [f"# {title}", "", "Means per episode with bootstrap 95% intervals.", "",
             "| policy | episodes | herded | other edges | score | faults | runs with a fault "
             "| touches | blocks | time to 4 herded, s | p99 decision latency, ms |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for p, d in summary["policies"].items():
        lines.append(
            f"| `{p}` | {d['episodes']} | {_fmt(d['herded'])} | {_fmt(d['lost'])} | "
            f"{_fmt(d['score'], 0)} | {_fmt(d['faults'])} | {100 * d['fault_rate']:.0f}% | "
            f"{_fmt(d['touches'], 1)} | {_fmt(d['blocks'], 1)} | "
            f"{_fmt(d['time_to_4'], 1)} (n={d['time_to_4']['n']}) | "
            f"{_fmt(d['latency_p99_ms'], 3)} |"
        )
    base = summary.get("baseline")
    diffs = [(p, d["vs_baseline"]) for p, d in summary["policies"].items() if "vs_baseline" in d]
    if base and diffs:
        lines += ["", f"Paired differences against `{base}` (same seeds):", "",
                  "| policy | seeds | herded | other edges | score | faults |",
                  "| --- | --- | --- | --- | --- | --- |"]  # fmt: skip
        for p, v in diffs:
            lines.append(
                f"| `{p}` | {v['herded']['n']} | {_fmt(v['herded'])} | "
                f"{_fmt(v['lost'])} | {_fmt(v['score'], 0)} | {_fmt(v['faults'])} |"
            )
    return "\n".join(lines) + "\n"


def format_intercept_markdown(summary: dict, title: str = "Benchmark") -> str:
    """An Intercept-v0 summary as markdown (means [95% interval])."""
    lines = [f"# {title}", "", "Means per episode with bootstrap 95% intervals.", "",
             "| policy | episodes | success | time to contact, s | path length, m "
             "| smallest clearance, m | p99 decision latency, ms |",
             "| --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for p, d in summary["policies"].items():
        lines.append(f"| `{p}` | {d['episodes']} | {_fmt(d['success'])} | "
                     f"{_fmt(d['time_to_contact'], 1)} (n={d['time_to_contact']['n']}) | "
                     f"{_fmt(d['path_length'], 1)} | {_fmt(d['min_clearance'])} | "
                     f"{_fmt(d['latency_p99_ms'], 3)} |")  # fmt: skip
    diffs = [(p, d["vs_baseline"]) for p, d in summary["policies"].items() if "vs_baseline" in d]
    if summary.get("baseline") and diffs:
        lines += [
            "",
            f"Paired differences against `{summary['baseline']}` (same seeds):",
            "",
            "| policy | seeds | success | time to contact, s |",
            "| --- | --- | --- | --- |",
        ]
        for p, v in diffs:  # fmt: skip
            lines.append(
                f"| `{p}` | {v['success']['n']} | {_fmt(v['success'])} | "
                f"{_fmt(v['time_to_contact'], 1)} |"
            )
    return "\n".join(lines) + "\n"


def format_match_markdown(summary: dict, title: str = "Benchmark") -> str:
    """A Mission 7b summary as markdown (means [95% interval])."""
    lines = [f"# {title}", "", "Means per match with bootstrap 95% intervals.", "",
             "| policy | matches | wins | score | opponent's score | herded | lost | faults |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for p, d in summary["policies"].items():
        lines.append(f"| `{p}` | {d['episodes']} | {_fmt(d['win'])} | {_fmt(d['score'], 0)} | "
                     f"{_fmt(d['opponent_score'], 0)} | {_fmt(d['herded'])} | "
                     f"{_fmt(d['lost'])} | {_fmt(d['faults'])} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def write_summary(summary: dict, out: Path, title: str = "Benchmark", fmt=None) -> list[Path]:
    """``out/summary.json`` and ``out/summary.md`` (written by ``fmt``, default
    :func:`format_markdown`)."""
    out = Path(out)
    js = out / "summary.json"
    js.write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n")
    md = out / "summary.md"
    md.write_text((fmt or format_markdown)(summary, title))
    return [js, md]


def plot_intercept(rows: list[dict], out: Path) -> list[Path]:
    """``out/time_to_contact.png``: the distribution of each policy's time to contact."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = list(dict.fromkeys(r["policy"] for r in rows))
    data = [[float(r["time_to_contact"]) for r in rows if r["policy"] == p] for p in policies]
    fig, ax = plt.subplots(figsize=(1.6 + 1.2 * len(policies), 4))
    ax.boxplot([[v for v in d if math.isfinite(v)] or [math.nan] for d in data])
    ax.set_xticks(range(1, len(policies) + 1), policies, rotation=20)
    ax.set_ylabel("time to contact, s")
    ax.set_title("Time to contact (runs with a contact)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(out) / "time_to_contact.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [path]


def plot(rows: list[dict], out: Path, time_limit: float) -> list[Path]:
    """``out/score.png`` (the score distribution of each policy) and ``out/herded.png``
    (mean targets herded against time)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    fig, ax = plt.subplots(figsize=(1.6 + 1.2 * len(policies), 4))
    ax.boxplot([[float(r["score"]) for r in rows if r["policy"] == p] for p in policies])
    ax.set_xticks(range(1, len(policies) + 1), policies, rotation=20)
    ax.set_ylabel("score per run")
    ax.set_title("Score distribution")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths = [out / "score.png"]
    fig.savefig(paths[0], dpi=100)
    plt.close(fig)
    t = np.linspace(0.0, time_limit, 121)
    fig, ax = plt.subplots(figsize=(6, 4))
    for p in policies:
        eps = [r for r in rows if r["policy"] == p]
        curves = []
        for r in eps:
            times = [float(v) for v in str(r["herded_times"]).split(";") if v]
            curves.append(np.searchsorted(np.sort(times), t, side="right"))
        ax.plot(t, np.mean(curves, axis=0), label=p)
    ax.set_xlabel("time, s")
    ax.set_ylabel("targets herded (mean)")
    ax.set_title("Herded against time")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    paths.append(out / "herded.png")
    fig.savefig(paths[1], dpi=100)
    plt.close(fig)
    return paths
