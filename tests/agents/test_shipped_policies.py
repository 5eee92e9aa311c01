"""Every shipped policy (policies/<name>/) loads by name on the env of its card,
after its hash check, acts in that env's action space, is under 5 MB, and has a card
README with its benchmark table and learning curve."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from macro_helpers import mean_herded

from iarc_gym import agents
from iarc_gym.agents.learned import (
    RLLIB_ALGOS,
    file_sha256,
    shipped_dir,
    shipped_names,
    tree_sha256,
)

pytest.importorskip("stable_baselines3")
NAMES = shipped_names()


def _algorithm(name):
    return json.loads((shipped_dir() / name / "card.json").read_text())["algorithm"]


SB3_NAMES = [n for n in NAMES if _algorithm(n) not in RLLIB_ALGOS]
RLLIB_NAMES = [n for n in NAMES if _algorithm(n) in RLLIB_ALGOS]


def _env(card):
    if card["env_id"] == "mission7b_v0":
        from iarc_gym.multiagent import mission7b_v0

        return mission7b_v0.parallel_env(**card["env_kwargs"])
    return gym.make(card["env_id"], **card["env_kwargs"])


def test_the_manifest_holds_every_shipped_card_and_nothing_else():
    """policies/MANIFEST.json names each shipped policy with its card's SHA-256
    (scripts/ship_policy.py writes it), and every shipped card passes its checks."""
    from iarc_gym.agents.learned import MANIFEST, shipped_card

    table = json.loads((shipped_dir() / MANIFEST).read_text())
    assert sorted(table) == NAMES
    for name in NAMES:
        assert table[name] == file_sha256(shipped_dir() / name / "card.json"), name
        assert shipped_card(name)["sha256"]


def test_the_issue_s_policies_are_shipped():
    assert {
        "ppo_intercept",
        "bc_x8velocity",
        "ppo_selfplay_7b",
        "maskable_ppo_macro",
        "maskable_ppo_macro_rl",
        "rllib_selfplay_7b",
    } <= set(NAMES)


def _ship_policy():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "ship_policy.py"
    spec = importlib.util.spec_from_file_location("ship_policy", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", NAMES)
def test_a_card_readme_says_what_a_retrain_reproduces(name):
    """The README's "Reproducing" section (scripts/ship_policy.py) names the machine and
    says a retrain on another CPU gives the benchmark figure, not the parameters; no card
    claims bit-identical parameters anywhere else (docs/training.md, "Cards and what a
    retrain reproduces")."""
    ship = _ship_policy()
    readme = (shipped_dir() / name / "README.md").read_text()
    head, sep, section = readme.partition("## Reproducing\n")
    assert sep and "- trained on: " in section and "- wall time there: " in section
    assert "the benchmark figure within its interval" in section
    if _algorithm(name) not in RLLIB_ALGOS:
        assert ship.RETRAIN in section
    assert "bit-identical" not in head


def test_the_reproducing_section_names_the_card_s_machine_and_wall_time():
    card = {
        "cpu": "Some CPU",
        "cpu_count": 8,
        "torch_threads": 2,
        "python": "3.11.7",
        "torch": "2.13.0+cpu",
        "numba": "0.68.1",
        "wall_time_s": 1234.5,
        "seed": 1,
    }
    ship = _ship_policy()
    text = ship.reproducing(card, "```bash\ncmd\n```")
    assert text.startswith("## Reproducing\n\n```bash\ncmd\n```")
    machine = "Some CPU, 8 cores; 2 torch threads; python 3.11.7, torch 2.13.0+cpu, numba 0.68.1"
    assert f"- trained on: {machine}\n" in text
    assert "- wall time there: 1,234 s (seed 1)" in text and ship.RETRAIN in text
    assert "CPU model not recorded" in ship.machine_line({"cpu_count": 2})


@pytest.mark.rllib
@pytest.mark.parametrize("name", RLLIB_NAMES)
def test_a_shipped_rllib_policy_loads_by_name_and_plays(name):
    pytest.importorskip("ray.rllib")
    from iarc_gym.multiagent import mission7b_v0

    folder = shipped_dir() / name
    card = json.loads((folder / "card.json").read_text())
    assert card["sha256"] == tree_sha256(folder / "module")
    size = sum(f.stat().st_size for f in (folder / "module").rglob("*") if f.is_file())
    assert size < 5e6
    readme = (folder / "README.md").read_text()
    assert "## Benchmark" in readme and card["command"] in readme
    env = mission7b_v0.parallel_env(**card["env_kwargs"])
    pol = agents.make(name, env)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        acts = {a: np.asarray(pol(o), np.float32) for a, o in obs.items()}
        assert all(env.action_space(a).contains(v) for a, v in acts.items())
        obs, *_ = env.step(acts)
    assert name in agents.names("mission7b_v0")


@pytest.mark.parametrize("name", SB3_NAMES)
def test_a_shipped_policy_loads_by_name_and_acts(name):
    folder = shipped_dir() / name
    card = json.loads((folder / "card.json").read_text())
    assert card["sha256"] == file_sha256(folder / "model.zip")
    assert (folder / "model.zip").stat().st_size < 5e6
    readme = (folder / "README.md").read_text()
    assert "## Benchmark" in readme and "pooled" in readme and card["command"] in readme
    assert (folder / "curve.png").stat().st_size > 0
    env = _env(card)
    pol = agents.make(name, env)
    assert pol.model.tensorboard_log is None  # the file names no path of a machine
    if card["env_id"] == "mission7b_v0":
        obs, _ = env.reset(seed=0)
        a = pol(obs["uav_0"])
        assert env.action_space("uav_0").contains(np.asarray(a, np.float32))
        return
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        a = pol(obs)
        assert env.action_space.contains(np.asarray(a, env.action_space.dtype)), name
        obs, *_ = env.step(a)
    assert name in agents.names(card["env_id"])


def test_the_residual_self_play_policy_adds_the_planner():
    from iarc_gym.multiagent import mission7b_v0

    env = mission7b_v0.parallel_env()
    pol = agents.make("ppo_selfplay_7b", env)
    assert pol.card["residual"] == {"base": "planner", "scale": 0.3}
    obs, _ = env.reset(seed=5)
    o = obs["uav_0"]
    raw = pol.model.predict(pol._norm_obs(o[None]), deterministic=True)[0][0]
    want = np.clip(agents.make("planner", env)(o) + 0.3 * np.clip(raw, -1, 1), -1, 1)
    np.testing.assert_allclose(pol(o), want, atol=1e-6)


def test_the_cloned_intercept_policy_follows_pfpn_safe():
    env = gym.make("iarc_gym/Intercept-v0", layout="random", target_motion="random")
    pol = agents.make("ppo_intercept", env)
    assert pol.card["imitation"]["expert"] == "pfpn_safe" and not pol.card.get("residual")
    expert = agents.make("pfpn_safe", env)
    err = []
    obs, _ = env.reset(seed=5)
    for _ in range(100):
        a = pol(obs)
        err.append(np.abs(a - expert(obs)).max())
        obs, _, te, tr, _ = env.step(a)
        if te or tr:
            break
    assert np.median(err) < 0.1  # actions in [-1, 1]: the clone flies as its expert


def test_the_cloned_x8_controller_holds_a_hover_and_tracks_a_step():
    """The benchmark's X8 flight (settle, 10 s hover hold, 1 m/s step) on development
    seeds: the hover drift stays under 5 cm on average and the step is tracked."""
    from iarc_gym.evaluation.run import x8_episodes

    rows = x8_episodes("bc_x8velocity", range(8))
    assert not any(r.failed for r in rows)
    assert np.mean([r.hover_drift for r in rows]) < 0.05
    assert max(r.rise_time for r in rows) < 1.0
    assert max(r.step_error for r in rows) < 0.02


def _herded_on_dev_arenas(names) -> dict[str, float]:
    """Mean targets herded by each macro policy of ``names`` on 6 development arenas
    (seeds 0 to 5), 180 s runs of Mission7aMacro-v0."""
    herded = {}
    for name in names:
        venv = gym.make_vec(
            "iarc_gym/Mission7aMacro-v0",
            num_envs=6,
            time_limit=180.0,
            vectorization_mode="vector_entry_point",
        )
        obs, _ = venv.reset(seed=list(range(6)))
        herded[name] = mean_herded(name, venv, obs)
    return herded


def test_the_cloned_macro_policy_herds_as_its_expert_does():
    """On short runs of development arenas the shipped macro policy herds far more than
    random skills, and within one target of ``planner_macro``, the expert it was cloned
    from."""
    herded = _herded_on_dev_arenas(("maskable_ppo_macro", "planner_macro", "random"))
    assert herded["maskable_ppo_macro"] > herded["random"] + 1.0, herded
    assert herded["maskable_ppo_macro"] > herded["planner_macro"] - 1.0, herded


def test_the_fine_tuned_macro_policy_herds_more_than_its_clone_and_the_expert():
    """Reinforcement learning from the clone (``--init maskable_ppo_macro``) takes the
    macro policy past both the clone and ``planner_macro``, the expert the clone copied,
    on short runs of development arenas."""
    herded = _herded_on_dev_arenas(("maskable_ppo_macro_rl", "maskable_ppo_macro", "planner_macro"))
    assert herded["maskable_ppo_macro_rl"] > herded["maskable_ppo_macro"], herded
    assert herded["maskable_ppo_macro_rl"] > herded["planner_macro"], herded
