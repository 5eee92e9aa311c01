"""What an ``iarc-gym train`` run writes besides its model (docs/training.md): the
checkpoints with their cards, the hook that hands each evaluation to a tuner, the
frozen observation statistics of the card and ``curve.png``."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..agents.learned import file_sha256


def _obs_normalization(venv) -> dict[str, Any] | None:
    """The frozen observation statistics of a VecNormalize, for the card (JSON, so a
    policy loads them without unpickling anything), or None."""
    rms = getattr(venv, "obs_rms", None)
    if rms is None:
        return None
    return {
        "mean": [float(v) for v in rms.mean],
        "var": [float(v) for v in rms.var],
        "clip": float(venv.clip_obs),
        "epsilon": float(venv.epsilon),
    }


def _checkpoints(every: int, folder: Path, card: dict[str, Any]):
    """A callback that saves the model every ``every`` calls as
    ``folder/model_<steps>_steps.zip`` with its card beside it (``<stem>.json``: the
    run's algorithm, env and residual, the steps so far, the observation statistics of
    that moment and the wall time since the callback was made), so that any checkpoint
    of a stopped run loads and evaluates as :class:`~iarc_gym.agents.learned.
    LearnedPolicy` (with ``trust=True``)."""
    from stable_baselines3.common.callbacks import BaseCallback

    t0 = time.perf_counter()

    class _Checkpoints(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls % every == 0:
                folder.mkdir(parents=True, exist_ok=True)
                path = folder / f"model_{self.num_timesteps}_steps.zip"
                self.model.save(path)
                c = dict(
                    card,
                    steps=int(self.num_timesteps),
                    wall_time_s=round(time.perf_counter() - t0, 1),
                    obs_normalization=_obs_normalization(self.model.get_env()),
                    sha256=file_sha256(path),
                )
                path.with_suffix(".json").write_text(json.dumps(c, indent=2) + "\n")
            return True

    return _Checkpoints()


def _after_eval(on_eval):
    """An SB3 callback that hands each evaluation's mean return to ``on_eval``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class AfterEval(BaseCallback):
        def _on_step(self) -> bool:
            on_eval(self.model, int(self.num_timesteps), float(self.parent.last_mean_reward))
            return True

    return AfterEval()


def _curve(out: Path, imitation: dict | None = None) -> Path | None:
    """``curve.png``: the evaluation return (mean and range over episodes) against steps;
    for a clone without reinforcement learning, the loss of each fit against samples."""
    f = out / "eval" / "evaluations.npz"
    if not f.is_file() and not imitation:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not f.is_file():
        p = imitation["params"]
        key = "mse" if "mse" in imitation else "cross_entropy"
        n = [p["steps"] + k * p["round_steps"] for k in range(len(imitation[key]))]
        fig, ax = plt.subplots(figsize=(5, 3.2), dpi=110)
        ax.semilogy(n, imitation[key], marker="o")
        ax.set_xlabel("steps of data: the expert, then DAgger rounds")
        ax.set_ylabel(
            "action MSE on the data" if key == "mse" else "cross-entropy on the data, nats"
        )
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / "curve.png")
        plt.close(fig)
        return out / "curve.png"
    d = np.load(f)
    r = d["results"]
    fig, ax = plt.subplots(figsize=(5, 3.2), dpi=110)
    ax.plot(d["timesteps"], r.mean(axis=1), marker="o", ms=3)
    ax.fill_between(d["timesteps"], r.min(axis=1), r.max(axis=1), alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("evaluation return")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "curve.png"
    fig.savefig(path)
    plt.close(fig)
    return path
