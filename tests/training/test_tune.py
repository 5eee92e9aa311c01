"""``iarc-gym tune``: the search space, a small ASHA search on a local Ray, its table and
its best policy with a card like any training run's."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from extras import needs

from iarc_gym.cli import main
from iarc_gym.training import manifest as M


@pytest.fixture(autouse=True)
def key(tmp_path, monkeypatch):
    """This user's key for the manifests of runs (iarc_gym.training.manifest), in the
    test's folder."""
    monkeypatch.setenv(M.KEY_ENV, str(tmp_path / "keys" / "run.key"))


HP = """
iarc_gym/Intercept-v0:
  n_envs: 2
  policy: MlpPolicy
  n_steps: 32
  batch_size: 64
  n_epochs: 1
  policy_kwargs: "dict(net_arch=[16])"
"""


def test_search_spaces_are_checked(ray_session):
    from iarc_gym.training.tune import DEFAULT_SPACES, parse_space

    for algo, space in DEFAULT_SPACES.items():
        assert set(parse_space(space)) == set(space), algo
    assert parse_space({"gamma": 0.99}) == {"gamma": 0.99}
    for bad, msg in [
        ({}, "non-empty"),
        ({"lr": {"normal": [0, 1]}}, "one of"),
        ({"lr": {"loguniform": [0, 1]}}, "lo > 0"),
        ({"lr": {"uniform": [1, 1]}}, "lo < hi"),
        ({"n": {"randint": [1.5, 4]}}, "integers"),
        ({"g": {"choice": []}}, "non-empty list"),
    ]:
        with pytest.raises(ValueError, match=msg):
            parse_space(bad)


def test_tune_without_ray_names_the_extra(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "ray" else real(n, *a)
    )
    assert main(["tune", "--env", "iarc_gym/Intercept-v0", "--out", str(tmp_path / "t")]) == 2
    assert "pip install 'iarc-gym[ray]'" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--samples", "0"], "argument --samples"),
        (["--samples", "-1"], "argument --samples"),
        (["--samples", "1e9"], "argument --samples"),
        (["--steps", "0"], "argument --steps"),
        (["--evals", "0"], "argument --evals"),
        (["--grace", "0"], "argument --grace"),
        (["--eval-episodes", "-1"], "argument --eval-episodes"),
        (["--seed", "100"], "argument --seed"),
        (["--n-envs", "0"], "argument --n-envs"),
        (["--cpus-per-trial", "0"], "argument --cpus-per-trial"),
        (["--cpus-per-trial", "nan"], "argument --cpus-per-trial"),
        (["--workers", "0"], "argument --workers"),
        (["--out", ""], "argument --out: must name a folder"),
    ],
)
def test_bad_tune_counts_and_folders_end_with_one_line_and_exit_2(tmp_path, capsys, argv, msg):
    pytest.importorskip("ray")
    args = ["tune", "--env", "iarc_gym/Intercept-v0", *argv]
    if "--out" not in argv:
        args += ["--out", str(tmp_path / "t")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("iarc-gym tune: error:") and msg in err and "\n" not in err, err
    assert not (tmp_path / "t").exists()


def test_tune_refuses_an_output_that_is_a_file_and_a_tagged_or_coded_space(tmp_path, capsys):
    pytest.importorskip("ray")
    f = tmp_path / "file"
    f.write_text("x")
    for out, msg in [(f, "is a file, not a folder"), (f / "t", "is a file, so")]:
        assert main(["tune", "--env", "iarc_gym/Intercept-v0", "--out", str(out)]) == 2
        assert msg in capsys.readouterr().err
    marker = tmp_path / "ran"
    space = tmp_path / "space.yml"
    for text, msg in [
        (
            f"gamma: !!python/object/apply:os.system ['touch {marker}']\n",
            f"--space {space} is not plain YAML data",
        ),
        (
            'policy_kwargs: {choice: ["dict(net_arch=[64])", '
            f"\"__import__('os').system('touch {marker}')\"]}}\n",
            "--space policy_kwargs: ",
        ),
        ("learning_rate: {choice: [lin_3e-4, cos_1]}\n", "--space learning_rate: "),
    ]:
        space.write_text(text)
        assert (
            main(
                [
                    "tune",
                    "--env",
                    "iarc_gym/Intercept-v0",
                    "--space",
                    str(space),
                    "--out",
                    str(tmp_path / "t"),
                ]
            )
            == 2
        )
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"iarc-gym tune: error: {msg}") and "\n" not in err, err
    assert not marker.exists() and not (tmp_path / "t").exists()


def test_bad_tune_arguments_exit_2(tmp_path, capsys):
    pytest.importorskip("ray")
    bad = tmp_path / "space.yml"
    bad.write_text("learning_rate: {normal: [0, 1]}\n")
    assert (
        main(
            [
                "tune",
                "--env",
                "iarc_gym/Intercept-v0",
                "--space",
                str(bad),
                "--out",
                str(tmp_path / "t"),
            ]
        )
        == 2
    )
    assert "learning_rate" in capsys.readouterr().err
    assert main(["tune", "--env", "iarc_gym/Nope-v0", "--out", str(tmp_path / "t")]) == 2
    assert "no entry for iarc_gym/Nope-v0" in capsys.readouterr().err
    assert (
        main(
            [
                "tune",
                "--env",
                "iarc_gym/Intercept-v0",
                "--grace",
                "5",
                "--evals",
                "2",
                "--out",
                str(tmp_path / "t"),
            ]
        )
        == 2
    )
    assert "grace" in capsys.readouterr().err


def test_a_small_search_writes_its_table_and_ships_its_best_trial(
    tmp_path, ray_session, monkeypatch
):
    from iarc_gym.agents.learned import file_sha256

    hp = tmp_path / "hp.yml"
    hp.write_text(HP)
    space = tmp_path / "space.yml"
    space.write_text(
        "learning_rate: {loguniform: [1.0e-4, 1.0e-3]}\ngamma: {choice: [0.9, 0.99]}\n"
    )
    out = tmp_path / "t"
    args = [
        "tune",
        "--env",
        "iarc_gym/Intercept-v0",
        "--hyperparams",
        str(hp),
        "--space",
        str(space),
        "--samples",
        "3",
        "--steps",
        "256",
        "--evals",
        "2",
        "--grace",
        "1",
        "--eval-episodes",
        "1",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args) == 0
    M.check_manifest(out)  # the run's manifest lists what it left
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3
    assert {"trial", "learning_rate", "gamma", "last_return", "stopped_by_asha"} <= set(rows[0])
    assert all(1e-4 <= float(r["learning_rate"]) <= 1e-3 for r in rows)
    assert rows[0]["stopped_by_asha"] == "0" and int(rows[0]["steps"]) == 256
    assert rows[0]["evaluations"] == "2"  # each evaluation reported, then the finished run
    assert all(int(r["evaluations"]) >= 1 for r in rows)  # ASHA's grace: 1 evaluation
    assert (out / "results.md").read_text().count("\n| ") == 5  # header, rule, 3 trials
    best = out / "best"
    card = json.loads((best / "card.json").read_text())
    assert card["sha256"] == file_sha256(best / "model.zip")
    assert card["steps"] == 256 and card["algorithm"] == "ppo"
    assert card["tune"]["config"]["learning_rate"] == card["hyperparams"]["learning_rate"]
    assert card["tune"]["config"]["gamma"] == card["hyperparams"]["gamma"]
    assert card["tune"]["trial"] == rows[0]["trial"]
    assert card["hyperparams"]["n_steps"] == 32  # the file's entries stay
    assert abs(card["tune"]["last_return"] - float(rows[0]["last_return"])) < 1e-9
    import shutil

    from iarc_gym.agents import learned

    shipped = tmp_path / "policies"  # shipped as any policy: loaded by name, hash checked
    shutil.copytree(best, shipped / "tuned_ppo")
    learned.update_manifest(shipped, "tuned_ppo")
    monkeypatch.setattr(learned, "shipped_dir", lambda: shipped)
    model, loaded = learned.load_model("tuned_ppo")
    assert loaded["tune"]["trial"] == rows[0]["trial"] and model.n_steps == 32
    # a rerun resumes the finished search: its manifest matches, nothing trains again
    assert main(args) == 0
    with open(out / "results.csv", newline="") as f:
        again = list(csv.DictReader(f))
    assert {r["trial"]: r for r in again} == {r["trial"]: r for r in rows}  # ties in any order
    M.check_manifest(out)


def test_a_search_killed_mid_way_resumes_and_finishes(tmp_path, ray_session):
    """``tune`` killed (SIGKILL, no clean-up) while its trials run: the manifest it kept
    current lets the rerun resume the folder, the unfinished trials start again and
    finish, and ``best/`` is a finished trial's."""
    hp = tmp_path / "hp.yml"
    hp.write_text(HP)
    out = tmp_path / "t"
    args = [
        "tune",
        "--env",
        "iarc_gym/Intercept-v0",
        "--hyperparams",
        str(hp),
        "--samples",
        "2",
        "--steps",
        "8192",
        "--evals",
        "4",
        "--grace",
        "4",
        "--eval-episodes",
        "1",
        "--out",
        str(out),
        "--quiet",
    ]
    proc = subprocess.Popen(
        [sys.executable, "-m", "iarc_gym.cli", *args, "--workers", "2"],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 600
        while True:  # until a trial has reported an evaluation with its checkpoint
            assert proc.poll() is None, "the search ended before it was killed"
            assert time.monotonic() < deadline, "no checkpoint in 600 s"
            done = (
                json.loads((out / M.MANIFEST).read_text()) if (out / M.MANIFEST).is_file() else {}
            )
            if done.get("checkpoints"):
                try:
                    M.check_manifest(out)
                    break
                except ValueError:  # Ray is saving its state: the refresh follows
                    pass
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not (out / "results.csv").exists()  # killed mid-way
    assert main(args) == 0
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and rows[0]["stopped_by_asha"] == "0"
    assert int(rows[0]["steps"]) == 8192 and rows[0]["evaluations"] == "4"
    card = json.loads((out / "best" / "card.json").read_text())
    assert card["steps"] == 8192 and card["tune"]["trial"] == rows[0]["trial"]
    M.check_manifest(out)


def test_best_is_never_copied_from_an_unverified_checkpoint(tmp_path):
    """Of two finished trials, the better one's checkpoint is marked unverified in the
    manifest: best/ is the other's."""
    pd = needs("pandas")

    from iarc_gym.training.tune import METRIC, _write_results

    out = tmp_path / "t"
    results = []
    for i, ret in enumerate((5.0, 3.0)):
        ckpt = out / "trials" / f"_trial_{i}" / "checkpoint_000001"
        ckpt.mkdir(parents=True)
        (ckpt / "model.zip").write_bytes(f"model {i}".encode())
        (ckpt / "card.json").write_text(json.dumps({"trial": i}))

        class Ckpt:
            path = str(ckpt)

            def to_directory(self, dest, src=ckpt):
                import shutil

                shutil.copytree(src, dest)

        df = pd.DataFrame({METRIC: [ret - 1, ret], "timesteps": [128, 256], "finished": [0, 1]})
        results.append(
            type(
                "R",
                (),
                {
                    "metrics_dataframe": df,
                    "metrics": {"trial_id": str(i)},
                    "config": {"gamma": 0.9},
                    "error": None,
                    "checkpoint": Ckpt(),
                },
            )()
        )
    M.write_manifest(out, ["trials/_trial_0/checkpoint_000001/model.zip"])
    search = {"env_id": "E", "algo": "ppo", "samples": 2, "steps": 256, "grace": 1, "evals": 1}
    best = _write_results(results, out, search)
    card = json.loads((best / "card.json").read_text())
    assert card["trial"] == 1 and card["tune"]["trial"] == "1"
    assert (best / "model.zip").read_bytes() == b"model 1"
    with open(out / "results.csv", newline="") as f:
        assert [r["trial"] for r in csv.DictReader(f)] == ["0", "1"]  # the table keeps both


def test_tune_runs_with_an_empty_home(tmp_path):
    """On a machine where Ray never ran: no ``~/.ray/auth_token`` (docs/scaling.md)."""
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
        args = "tune --env iarc_gym/Intercept-v0 --samples 1 --steps 64 --evals 1 --grace 1"
        args = [*args.split(), "--eval-episodes", "1", "--quiet"]
        args += ["--hyperparams", str(hp), "--out", str(out)]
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
