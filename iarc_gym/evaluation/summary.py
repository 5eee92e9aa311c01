"""Summaries of benchmark rows: means with bootstrap 95% intervals, paired differences.

Every policy flies the same seeds, so a policy is compared with the baseline seed by seed
(paired differences), which removes the spread between worlds from the comparison. The
intervals are percentile bootstraps (``N_BOOT`` resamples of the episodes, from a fixed
generator, so a summary is reproducible).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

__all__ = ["METRICS", "summarize", "write_summary", "format_markdown", "plot", "replace_text"]

METRICS = ("herded", "lost", "score", "faults", "touches", "blocks", "time_to_4", "latency_p99_ms")
"""The per-episode figures summarised (``time_to_4`` over the episodes that reached it)."""

INTERCEPT_METRICS = ("success", "time_to_contact", "path_length", "min_clearance", "latency_p99_ms")
"""Intercept-v0's figures (``time_to_contact`` over the episodes with a contact)."""

X8_METRICS = (
    "failed",
    "hover_drift",
    "hover_drift_xy",
    "hover_drift_z",
    "rise_time",
    "overshoot",
    "step_error",
    "latency_p99_ms",
)
"""X8Velocity-v0's figures (:class:`~iarc_gym.evaluation.run.X8Row`; over the flights
that did not fail, ``failed`` over all)."""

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
    *,
    seed: int = 0,
    metrics: tuple[str, ...] = METRICS,
    paired: tuple[str, ...] = PAIRED,
) -> dict:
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
            d[m] = {
                "mean": float(x.mean()) if x.size else math.nan,
                "ci95": _ci(x, rng),
                "n": int(x.size),
            }
        if baseline is not None and baseline in by and p != baseline:
            common = sorted(set(by[p]) & set(by[baseline]))
            d["vs_baseline"] = {}
            for m in paired:
                x = np.array([float(by[p][s][m]) - float(by[baseline][s][m]) for s in common])
                x = x[np.isfinite(x)]  # pairs where both have the figure
                d["vs_baseline"][m] = {
                    "mean": float(x.mean()) if x.size else math.nan,
                    "ci95": _ci(x, rng),
                    "n": int(x.size),
                }
        out["policies"][p] = d
    return out


def _fmt(v: dict, digits: int = 2) -> str:
    if not math.isfinite(v["mean"]):
        return "-"
    lo, hi = v["ci95"]
    return f"{v['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _cell(d: dict, key: str, digits: int) -> str:
    if key == "fault_rate":
        return f"{100 * d['fault_rate']:.0f}%"
    if key in ("time_to_4", "time_to_contact"):  # over the episodes that have one
        return f"{_fmt(d[key], digits)} (n={d[key]['n']})"
    return _fmt(d[key], digits)


def _table(summary: dict, title: str, unit: str, columns, paired=()) -> str:
    """Markdown: the seed set (``summary["seeds"]``, when there), a row per policy of
    ``columns`` ((header, key, digits), means [95% interval]) and, with a baseline, a
    row per policy of the ``paired`` differences."""
    heads = " | ".join(h for h, _, _ in columns)
    plural = "matches" if unit == "match" else unit + "s"
    seeds = summary.get("seeds")
    lines = (
        [f"# {title}", ""]
        + ([f"Seed set {seeds['text']}.", ""] if seeds else [])
        + [
            f"Means per {unit} with bootstrap 95% intervals.",
            "",
            f"| policy | {plural} | {heads} |",
            "| --- | --- |" + " --- |" * len(columns),
        ]
    )
    for p, d in summary["policies"].items():
        cells = " | ".join(_cell(d, k, g) for _, k, g in columns)
        lines.append(f"| `{p}` | {d['episodes']} | {cells} |")
    diffs = [(p, d["vs_baseline"]) for p, d in summary["policies"].items() if "vs_baseline" in d]
    if paired and summary.get("baseline") and diffs:
        lines += [
            "",
            f"Paired differences against `{summary['baseline']}` (same seeds):",
            "",
            "| policy | seeds | " + " | ".join(h for h, _, _ in paired) + " |",
            "| --- | --- |" + " --- |" * len(paired),
        ]
        for p, v in diffs:
            n = v[paired[0][1]]["n"]
            lines.append(
                f"| `{p}` | {n} | " + " | ".join(_fmt(v[k], g) for _, k, g in paired) + " |"
            )
    return "\n".join(lines) + "\n"


MISSION7_COLUMNS = (("herded", "herded", 2), ("other edges", "lost", 2), ("score", "score", 0),
                    ("faults", "faults", 2), ("runs with a fault", "fault_rate", 0),
                    ("touches", "touches", 1), ("blocks", "blocks", 1),
                    ("time to 4 herded, s", "time_to_4", 1),
                    ("p99 decision latency, ms", "latency_p99_ms", 3))  # fmt: skip


def format_markdown(summary: dict, title: str = "Benchmark") -> str:
    """A Mission7a-v0 summary as markdown tables (means [95% interval])."""
    return _table(
        summary,
        title,
        "episode",
        MISSION7_COLUMNS,
        MISSION7_COLUMNS[:2] + (("score", "score", 0), ("faults", "faults", 2)),
    )


def format_intercept_markdown(summary: dict, title: str = "Benchmark") -> str:
    """An Intercept-v0 summary as markdown (means [95% interval])."""
    cols = (
        ("success", "success", 2),
        ("time to contact, s", "time_to_contact", 1),
        ("path length, m", "path_length", 1),
        ("smallest clearance, m", "min_clearance", 2),
        ("p99 decision latency, ms", "latency_p99_ms", 3),
    )
    return _table(
        summary, title, "episode", cols, cols[:1] + (("time to contact, s", "time_to_contact", 1),)
    )


def format_x8_markdown(summary: dict, title: str = "Benchmark") -> str:
    """An X8Velocity-v0 summary as markdown (means [95% interval]; drifts in cm)."""
    for d in summary["policies"].values():
        for k in ("hover_drift", "hover_drift_xy", "hover_drift_z"):
            d[k + "_cm"] = {
                **d[k],
                "mean": 100 * d[k]["mean"],
                "ci95": tuple(100 * v for v in d[k]["ci95"]),
            }
    cols = (("failed", "failed", 2), ("hover drift, cm", "hover_drift_cm", 2),
            ("horizontal, cm", "hover_drift_xy_cm", 2), ("vertical, cm", "hover_drift_z_cm", 2),
            ("1 m/s step: 10-90% rise, s", "rise_time", 2), ("overshoot", "overshoot", 3),
            ("steady error, m/s", "step_error", 3),
            ("p99 decision latency, ms", "latency_p99_ms", 3))  # fmt: skip
    return _table(summary, title, "flight", cols)


def format_match_markdown(summary: dict, title: str = "Benchmark") -> str:
    """A Mission 7b summary as markdown (means [95% interval])."""
    cols = (
        ("wins", "win", 2),
        ("score", "score", 0),
        ("opponent's score", "opponent_score", 0),
        ("herded", "herded", 2),
        ("lost", "lost", 2),
        ("faults", "faults", 2),
    )
    return _table(summary, title, "match", cols)


def write_summary(summary: dict, out: Path, title: str = "Benchmark", fmt=None) -> list[Path]:
    """``out/summary.json`` and ``out/summary.md`` (written by ``fmt``, default
    :func:`format_markdown`)."""
    out = Path(out)
    js, md = out / "summary.json", out / "summary.md"
    text = (fmt or format_markdown)(summary, title)  # before either file is replaced
    replace_text(js, json.dumps(summary, indent=2, allow_nan=True) + "\n")
    replace_text(md, text)
    return [js, md]


def replace_text(path: Path, text: str) -> None:
    """``path`` holds ``text``, whole: written aside, then renamed."""
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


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
