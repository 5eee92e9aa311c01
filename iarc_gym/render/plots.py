"""Plots of the thesis reproduction (matplotlib, imported lazily).

Each function reads results of :func:`iarc_gym.evaluation.thesis.run_experiments` and writes
small PNGs; none changes its input.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["thesis_figures"]

_COLOURS = {
    "pf": "tab:red",
    "pf_scaled": "tab:orange",
    "pfpn_unscaled": "tab:blue",
    "pfpn": "tab:green",
    "khatib": "tab:gray",
    "true_pn": "tab:purple",
    "pfpn_safe": "black",
}
_DPI = 80


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise ImportError(
            "the thesis plots need matplotlib: pip install matplotlib "
            "(or the package's plots extra)"
        ) from e
    return plt


def _obstacles(ax, obstacles):
    for x, y, r in np.asarray(obstacles).reshape(-1, 3):
        ax.add_patch(_plt().Circle((x, y), r, color="0.3", alpha=0.6, lw=0))


def _paths(ax, run, laws, only=None):
    traj, tgt = run["traj"], run["target"]
    for i, law in enumerate(laws):
        if only is not None and law not in only:
            continue
        k = min(int(round(run["time"][i] / 0.1)), len(traj) - 1)
        ax.plot(
            traj[: k + 1, i, 0],
            traj[: k + 1, i, 1],
            color=_COLOURS[law],
            lw=1.2,
            label=f"{law} ({run['time'][i]:.1f} s)",
        )
        ax.plot(traj[k, i, 0], traj[k, i, 1], "k*", ms=6)
    ax.plot(tgt[:, 0, 0], tgt[:, 0, 1], "k--", lw=0.8, label="target")


def thesis_figures(res: dict, out_dir) -> list[Path]:
    """Write the grid, Monte Carlo and failure-scenario figures; returns their paths."""
    plt = _plt()
    out_dir = Path(out_dir)
    g = res["grid"]
    mc, lim = res["mc"], res["config"].time_limit
    t = mc["censored"]  # {law: (n,) time to rendezvous, failures at the limit}
    return [
        _grid_paths(plt, g, out_dir),
        _grid_energy(plt, g, res["config"].dt, out_dir),
        _mc_scatter(plt, t, lim, out_dir),
        _mc_improvement(plt, t, out_dir),
        _mc_density(plt, mc, t, lim, out_dir),
        _failure_paths(plt, res["failures"], out_dir),
    ]


_FOUR = ("pf", "pf_scaled", "pfpn_unscaled", "pfpn")
"""The four variants of the thesis' grid figures."""


def _save(plt, fig, path: Path) -> Path:
    """Write ``fig`` to ``path`` and close it."""
    fig.savefig(path, dpi=_DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def _grid_paths(plt, g: dict, out_dir: Path) -> Path:
    """``grid_paths.png``: the grid49 paths of the four variants and pfpn_safe."""
    laws = list(g["laws"])
    drawn = (*_FOUR, "pfpn_safe")
    fig, ax = plt.subplots(figsize=(6, 5.5))
    _obstacles(ax, g["obstacles"])
    _paths(ax, g, laws, only=drawn)
    ax.set_aspect("equal")
    ax.set_xlim(-35, 20)
    ax.set_ylim(-3, 45)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("grid49: the four variants and pfpn_safe (* = contact)")
    ax.legend(fontsize=7, loc="lower left")
    return _save(plt, fig, out_dir / "grid_paths.png")


def _grid_energy(plt, g: dict, dt: float, out_dir: Path) -> Path:
    """``grid_energy.png``: the artificial potential U_art of the four variants over
    time (``dt`` s a step), and a zoom on the end."""
    laws = list(g["laws"])
    four = _FOUR
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.5))
    e = g["energy"]
    t = np.arange(e.shape[0]) * dt
    for i, law in enumerate(laws):
        if law in four:
            for ax in axs:
                ax.plot(t, e[:, i], color=_COLOURS[law], lw=1.2, label=law)
    axs[0].set_title("U_art over time")
    times = g["time"][[laws.index(x) for x in four]]
    tail = max(0.0, float(np.min(times)) * 0.6)
    end = float(np.max(times)) + 1.0
    axs[0].set_xlim(0.0, end)
    axs[1].set_xlim(tail, end)
    axs[1].set_ylim(0, float(np.nanmax(e[t >= tail])) * 1.05 if (t >= tail).any() else 1)
    axs[1].set_title("zoom on the end")
    for ax in axs:
        ax.set_xlabel("time (s)")
    axs[0].set_ylabel("U_art")
    axs[0].legend(fontsize=7)
    return _save(plt, fig, out_dir / "grid_energy.png")


def _mc_scatter(plt, t: dict, lim: float, out_dir: Path) -> Path:
    """``mc_scatter.png``: each Monte Carlo world's time to contact, pfpn and pfpn_safe
    against pf (failures at ``lim`` s)."""
    t_pf = t["pf"]
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    for law, marker in (("pfpn", "o"), ("pfpn_safe", "x")):
        ax.scatter(t_pf, t[law], s=6, marker=marker, color=_COLOURS[law], label=law, lw=0.6)
    ax.plot([0, lim], [0, lim], "k-", lw=0.8)
    ax.set_xlabel("pf time to contact (s)")
    ax.set_ylabel("time to contact (s)")
    ax.set_title(
        f"Monte Carlo (failures at {lim:.0f} s): below the line, faster than pf", fontsize=8
    )
    ax.legend(fontsize=7)
    return _save(plt, fig, out_dir / "mc_scatter.png")


def _mc_improvement(plt, t: dict, out_dir: Path) -> Path:
    """``mc_improvement.png``: the histogram of (pf - law) / pf, %, per world."""
    t_pf = t["pf"]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    bins = np.linspace(-50, 80, 53)
    for law in ("pfpn", "pfpn_safe"):
        imp = np.clip((t_pf - t[law]) / t_pf * 100, bins[0], bins[-1])
        ax.hist(imp, bins=bins, color=_COLOURS[law], alpha=0.6, label=law)
    ax.axvspan(15, 25, color="0.85", zorder=0, label="thesis: 15-25%")
    ax.set_xlabel("(pf - law) / pf x 100 (%), failures counted (clipped to the axis)")
    ax.set_ylabel("runs")
    ax.legend(fontsize=7)
    return _save(plt, fig, out_dir / "mc_improvement.png")


def _mc_density(plt, mc: dict, t: dict, lim: float, out_dir: Path) -> Path:
    """``mc_density.png``: the mean time to contact of each law against obstacle
    density."""
    dens = np.unique(mc["density"])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for law in t:
        means = [np.mean(t[law][mc["density"] == d]) for d in dens]
        ax.plot(dens, means, "o-", color=_COLOURS[law], label=law, ms=3)
    ax.set_xlabel("obstacle density (1/m^2)")
    ax.set_ylabel(f"mean time to contact (s), failures at {lim:.0f} s")
    ax.legend(fontsize=7)
    return _save(plt, fig, out_dir / "mc_density.png")


def _failure_paths(plt, fails: dict, out_dir: Path) -> Path:
    """``failure_paths.png``: every law's path in each named failure scenario."""
    fig, axs = plt.subplots(2, 3, figsize=(10, 7))
    for ax, (name, f) in zip(axs.ravel(), fails.items(), strict=False):
        _obstacles(ax, f["obstacles"])
        _paths(ax, f, list(f["laws"]))
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
    axs.ravel()[0].legend(fontsize=6, loc="upper left")
    return _save(plt, fig, out_dir / "failure_paths.png")
