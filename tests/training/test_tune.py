"""``iarc-gym tune``: the search space, a small ASHA search on a local Ray, its table and
its best policy with a card like any training run's."""

from __future__ import annotations

import csv
import json

import pytest

from iarc_gym.cli import main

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
    for bad, msg in [({}, "non-empty"), ({"lr": {"normal": [0, 1]}}, "one of"),
                     ({"lr": {"loguniform": [0, 1]}}, "lo > 0"),
                     ({"lr": {"uniform": [1, 1]}}, "lo < hi"),
                     ({"n": {"randint": [1.5, 4]}}, "integers"),
                     ({"g": {"choice": []}}, "non-empty list")]:  # fmt: skip
        with pytest.raises(ValueError, match=msg):
            parse_space(bad)


def test_tune_without_ray_names_the_extra(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda n, *a: None if n == "ray" else real(n, *a))  # fmt: skip
    assert main(["tune", "--env", "iarc_gym/Intercept-v0", "--out", str(tmp_path / "t")]) == 2
    assert "pip install 'iarc-gym[ray]'" in capsys.readouterr().err


def test_bad_tune_arguments_exit_2(tmp_path, capsys):
    pytest.importorskip("ray")
    bad = tmp_path / "space.yml"
    bad.write_text("learning_rate: {normal: [0, 1]}\n")
    assert main(["tune", "--env", "iarc_gym/Intercept-v0", "--space", str(bad),
                 "--out", str(tmp_path / "t")]) == 2  # fmt: skip
    assert "learning_rate" in capsys.readouterr().err
    assert main(["tune", "--env", "iarc_gym/Nope-v0", "--out", str(tmp_path / "t")]) == 2
    assert "no entry for iarc_gym/Nope-v0" in capsys.readouterr().err
    assert main(["tune", "--env", "iarc_gym/Intercept-v0", "--grace", "5", "--evals", "2",
                 "--out", str(tmp_path / "t")]) == 2  # fmt: skip
    assert "grace" in capsys.readouterr().err


def test_a_small_search_writes_its_table_and_ships_its_best_trial(tmp_path, ray_session,
                                                                  monkeypatch):  # fmt: skip
    from iarc_gym.agents.learned import file_sha256

    hp = tmp_path / "hp.yml"
    hp.write_text(HP)
    space = tmp_path / "space.yml"
    space.write_text(
        "learning_rate: {loguniform: [1.0e-4, 1.0e-3]}\ngamma: {choice: [0.9, 0.99]}\n"
    )
    out = tmp_path / "t"
    args = ["tune", "--env", "iarc_gym/Intercept-v0", "--hyperparams", str(hp), "--space",
            str(space), "--samples", "3", "--steps", "256", "--evals", "2", "--grace", "1",
            "--eval-episodes", "1", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(args) == 0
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
    monkeypatch.setattr(learned, "shipped_dir", lambda: shipped)
    model, loaded = learned.load_model("tuned_ppo")
    assert loaded["tune"]["trial"] == rows[0]["trial"] and model.n_steps == 32
