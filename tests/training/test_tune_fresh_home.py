"""``iarc-gym tune`` on a machine where Ray never ran: an empty HOME, so no
``~/.ray/auth_token`` (docs/scaling.md, "On one machine")."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from extras import needs

HP = """
iarc_gym/Intercept-v0:
  n_envs: 2
  policy: MlpPolicy
  n_steps: 32
  batch_size: 64
  n_epochs: 1
"""


def test_tune_runs_with_an_empty_home(tmp_path):
    needs("ray")
    needs("stable_baselines3")
    home = Path(tempfile.mkdtemp(prefix="home"))  # not pytest's: Ray's socket paths are short
    raytmp = Path(tempfile.mkdtemp(prefix="ray"))
    hp = tmp_path / "hp.yml"
    hp.write_text(HP)
    out = tmp_path / "t"
    try:
        env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
        env.update(HOME=str(home), RAY_TMPDIR=str(raytmp), RAY_USAGE_STATS_ENABLED="0")
        args = [
            "tune",
            "--env",
            "iarc_gym/Intercept-v0",
            "--hyperparams",
            str(hp),
            "--samples",
            "1",
            "--steps",
            "64",
            "--evals",
            "1",
            "--grace",
            "1",
            "--eval-episodes",
            "1",
            "--out",
            str(out),
            "--quiet",
        ]
        done = subprocess.run(
            [sys.executable, "-m", "iarc_gym.cli", *args],
            env=env,
            text=True,
            capture_output=True,
            timeout=900,
        )
    finally:
        shutil.rmtree(home, ignore_errors=True)
        shutil.rmtree(raytmp, ignore_errors=True)
    assert done.returncode == 0, done.stderr[-3000:]
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and int(rows[0]["steps"]) == 64
    assert (out / "best" / "model.zip").is_file()
