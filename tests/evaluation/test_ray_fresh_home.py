"""The ray backend on a machine where Ray never ran: an empty HOME holds no
``~/.ray/auth_token``, which a Ray head started through the node API needs when Ray's
token authentication is on (docs/scaling.md)."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

TIMED = {"latency_mean_ms", "latency_p99_ms"}


def rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMED} for r in csv.DictReader(f)]


def test_benchmark_on_ray_with_an_empty_home_gives_the_serial_rows(tmp_path):
    pytest.importorskip("ray", reason="needs Ray (pip install 'iarc-gym[ray]')")
    home = Path(tempfile.mkdtemp(prefix="home"))  # not pytest's: Ray's socket paths are short
    raytmp = Path(tempfile.mkdtemp(prefix="ray"))
    try:
        env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
        env.update(HOME=str(home), RAY_TMPDIR=str(raytmp), RAY_USAGE_STATS_ENABLED="0")
        base = [
            sys.executable,
            "-m",
            "iarc_gym.cli",
            "benchmark",
            "--policies",
            "hover",
            "--episodes",
            "4",
            "--chunk-size",
            "2",
            "--seed-set",
            "dev",
            "--quiet",
        ]
        for name, extra in [("ray", ["--backend", "ray", "--workers", "2"]), ("serial", [])]:
            done = subprocess.run(
                [*base, "--out", str(tmp_path / name), *extra],
                env=env,
                text=True,
                capture_output=True,
                timeout=600,
            )
            assert done.returncode == 0, done.stderr[-3000:]
    finally:
        shutil.rmtree(home, ignore_errors=True)
        shutil.rmtree(raytmp, ignore_errors=True)
    got, want = rows(tmp_path / "ray" / "episodes.csv"), rows(tmp_path / "serial" / "episodes.csv")
    assert len(want) == 4 and got == want
