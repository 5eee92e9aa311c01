"""The versus runner: sides swapped, results consistent with the world, files written."""

from __future__ import annotations

import csv
import json

import pytest
from extras import needs

from iarc_gym.cli import main
from iarc_gym.versus import load_policy, run_versus, summarize, write_results


def test_versus_swaps_sides_and_counts_results(tmp_path):
    res = run_versus("greedy_touch", "hover", episodes=4, seed=3, parallel=2, progress=False)
    assert [r.blue_side for r in res] == ["uav_0", "uav_1", "uav_0", "uav_1"]
    assert [r.seed for r in res] == [3, 4, 5, 6]
    for r in res:
        assert r.blue_score == 2000 * r.blue_herded - 1000 * r.blue_lost
        assert r.winner == (
            "blue"
            if r.blue_score > r.red_score
            else "red"
            if r.red_score > r.blue_score
            else "draw"
        )
    s = summarize(res)
    assert s["blue_wins"] + s["red_wins"] + s["draws"] == 4
    paths = write_results(res, s, tmp_path / "out" / "v")
    data = json.loads(paths[0].read_text())
    assert data["summary"]["episodes"] == 4 and len(data["matches"]) == 4
    rows = list(csv.DictReader(paths[1].open()))
    assert len(rows) == 4 and rows[1]["blue_side"] == "uav_1"


def test_versus_is_deterministic():
    a = run_versus("greedy_touch", "random", episodes=2, seed=1, progress=False)
    b = run_versus("greedy_touch", "random", episodes=2, seed=1, progress=False)
    assert a == b


def test_bad_policy_names_fail_clearly():
    with pytest.raises(ValueError, match="greedy_touch"):
        load_policy("no_such_policy")
    with pytest.raises(ValueError, match="nor a model file"):
        load_policy("missing_model.zip")
    with pytest.raises(ValueError, match="episodes"):
        run_versus("hover", "hover", episodes=0)


def test_a_saved_sb3_model_plays(tmp_path):
    needs("stable_baselines3")
    import math

    import numpy as np
    import torch
    from stable_baselines3 import PPO

    from iarc_gym.envs.sb3 import make_sb3_vec_env
    from iarc_gym.multiagent import AGENTS, Mission7bMatches

    model = PPO(
        "MlpPolicy",
        make_sb3_vec_env(num_envs=2, seed=0),
        n_steps=16,
        batch_size=32,
        n_epochs=1,
        device="cpu",
        seed=0,
    )
    # an untrained policy's mean action is about 0 (it would hover): make it fly flat out
    # along its own +x, so that its matches end in an arena fault and hover's do not
    with torch.no_grad():
        model.policy.action_net.bias.copy_(torch.tensor([5.0, 0.0, 0.0]))
    path = tmp_path / "ppo.zip"
    model.save(path)

    # the loaded policy is the saved model's deterministic predict on the first 115 values
    with pytest.raises(ValueError, match="can run arbitrary code"):
        load_policy(str(path))
    with pytest.raises(ValueError, match="names its algorithm"):
        load_policy(str(path), trust=True)
    (tmp_path / "ppo.json").write_text('{"algorithm": "ppo"}')  # its card
    policy = load_policy(str(path), trust=True)
    m = Mission7bMatches(3)
    for i in range(3):
        m.seed(i, 10 + i)
    m.reset()
    for _ in range(3):
        obs = m.observe()
        acts = {}
        for k, a in enumerate(AGENTS):
            want, _ = model.predict(obs[k][:, :115], deterministic=True)
            acts[a] = policy(obs[k])
            assert acts[a].shape == (3, 3) and acts[a].dtype == np.float32
            np.testing.assert_allclose(acts[a], want, rtol=0, atol=1e-6)
            assert np.all(acts[a][:, 0] == 1.0)  # the bias saturates +x (clipped to the space)
        m.set_actions(acts)
        m.step()

    res = run_versus(str(path), "hover", episodes=2, seed=5, progress=False, trust=True)
    assert res == run_versus(str(path), "hover", episodes=2, seed=5, progress=False, trust=True)
    assert [r.blue_side for r in res] == ["uav_0", "uav_1"] and [r.seed for r in res] == [5, 6]
    for r in res:
        assert math.isfinite(r.blue_score) and math.isfinite(r.red_score)
        assert r.blue_score == 2000 * r.blue_herded - 1000 * r.blue_lost
        assert r.red_score == 2000 * r.red_herded - 1000 * r.red_lost
        # the model's UAV leaves the arena (a fault): it leaves the match, and hover plays
        # on to the clock
        assert r.blue_faults >= 1 and r.red_faults == 0
        assert r.time == pytest.approx(600.0)
    # the older rule: the fault ends the match early
    end = run_versus(
        str(path), "hover", episodes=2, seed=5, progress=False, trust=True, on_fault="end"
    )
    for r in end:
        assert r.blue_faults >= 1 and r.red_faults == 0 and 0.0 < r.time < 60.0
    with pytest.raises(ValueError, match="on_fault must be one of"):
        run_versus("hover", "hover", episodes=2, progress=False, on_fault="stop")


def test_versus_checks_out_and_policies_before_playing(tmp_path, capsys):
    from iarc_gym.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("")
    args = ["versus", "--blue", "hover", "--red", "hover", "--episodes", "2", "--quiet"]
    assert main(args + ["--out", str(blocker / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot write" in err[0]
    assert main(["versus", "--blue", "nope", "--red", "hover", "--out", str(tmp_path / "v")]) == 2
    assert "unknown policy" in capsys.readouterr().err
    assert not (tmp_path / "v.json").exists()


def test_versus_plays_a_named_seed_set_or_a_range_and_says_which(tmp_path, capsys):
    args = ["versus", "--blue", "hover", "--red", "random", "--quiet"]
    assert main(args + ["--seed-set", "7:2", "--out", str(tmp_path / "r")]) == 0
    data = json.loads((tmp_path / "r.json").read_text())
    assert [m["seed"] for m in data["matches"]] == [7, 8]  # COUNT matches of the range
    assert data["summary"]["seeds"]["name"] == "7:2"
    assert "on seed set 7:2 (a range): seeds 7 to 8" in capsys.readouterr().out
    assert main(args + ["--seed-set", "eval", "--episodes", "1", "--out", str(tmp_path / "e")]) == 0
    assert json.loads((tmp_path / "e.json").read_text())["matches"][0]["seed"] == 1_000_000
    assert "eval (the held-out evaluation set)" in capsys.readouterr().out
    assert main(args + ["--seed", "3", "--episodes", "1", "--out", str(tmp_path / "s")]) == 0
    assert json.loads((tmp_path / "s.json").read_text())["matches"][0]["seed"] == 3
    assert "--seed 3: seeds 3 to 3" in capsys.readouterr().out


@pytest.mark.parametrize(
    "extra, msg",
    [
        (["--episodes", "1e11"], "--episodes"),
        (["--episodes", "0"], "--episodes"),
        (["--episodes", "100001"], "--episodes"),
        (["--parallel", "0"], "--parallel"),
        (["--parallel", "5000"], "--parallel"),
        (["--seed", "-1"], "--seed"),
        (["--seed", "1.5"], "--seed"),
        (["--seed", "4294967295", "--episodes", "2"], "last seed"),
        (["--seed", "1", "--seed-set", "dev"], "not allowed with"),
        (["--seed-set", "5:0"], "COUNT"),
        (["--seed-set", "dev:5"], "unknown seed set"),
        (["--seed-set", "5:3", "--episodes", "4"], "more than the 3 seeds"),
        (["--out", ""], "empty"),
        (["--out", "."], "is a folder"),
        (["--out", "x/"], "is a folder"),
    ],
)
def test_bad_versus_arguments_are_one_line_and_status_2(extra, msg, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["versus", "--blue", "hover", "--red", "hover", "--quiet"]
    assert main(argv + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("iarc-gym versus: error: ") and msg in err[0]
    assert list(tmp_path.iterdir()) == []  # no match was played, nothing written


def test_run_versus_checks_its_counts():
    for kw, err in [
        (dict(episodes=1e11), TypeError),
        (dict(episodes=10**7), ValueError),
        (dict(parallel=0), ValueError),
        (dict(seed=-1), ValueError),
        (dict(seed=None), TypeError),
    ]:
        with pytest.raises(err, match=next(iter(kw))):
            run_versus("hover", "hover", **{"episodes": 1, **kw})
