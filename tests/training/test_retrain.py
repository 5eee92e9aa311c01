"""A retrain of the cheapest from-scratch recipe lands in the band its card records
(baselines/learned/from_scratch/retrain_card.json, written by scripts/retrain_card.py;
docs/training.md, "Cards and what a retrain reproduces"): on the card's machine, build
and thread count it trains the same parameters; on another CPU the parameters differ, the
benchmark figure does not leave its interval."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")  # the skip names the extra, iarc-gym[train] (tests/extras.py)
pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[2]
CARD = ROOT / "baselines" / "learned" / "from_scratch" / "retrain_card.json"


def _card():
    return json.loads(CARD.read_text())


def test_the_retrain_card_states_its_recipe_machine_and_band():
    card = _card()
    assert card["env_id"] == "iarc_gym/Mission7aMacro-Herd1-v0"
    assert f"--steps {card['steps']}" in card["command"] and "--seed 0" in card["command"]
    assert len(card["training_seeds"]) == 3
    assert [r["seed"] for r in card["training_seeds"]][0] == 0
    assert all(len(r["parameters_sha256"]) == 64 for r in card["training_seeds"])
    lo, hi = card["ci95"]
    assert 0 <= card["accept"][0] <= lo <= card["herded"] <= hi <= card["accept"][1] <= 1
    assert card["accept"][0] >= 0.5  # a band a policy that herds nothing cannot reach
    for key in (
        "cpu",
        "cpu_count",
        "torch_threads",
        "python",
        "numpy",
        "torch",
        "stable_baselines3",
        "gymnasium",
        "numba",
    ):
        assert card["machine"][key], key


def test_a_retrain_herds_within_the_card_s_band(tmp_path):
    from iarc_gym.cli import main
    from iarc_gym.evaluation.run import mission7a_episodes
    from iarc_gym.seeds import seed_set

    card = _card()
    argv = shlex.split(card["command"])
    assert argv[0] == "iarc-gym" and argv[-2] == "--out"
    out = tmp_path / "run"
    assert main([*argv[1:-2], "--out", str(out), "--quiet"]) == 0
    trained = json.loads((out / "card.json").read_text())
    assert trained["steps"] == card["steps"] and trained["cpu"] and trained["numba"]
    if {k: trained.get(k) for k in card["machine"]} == card["machine"]:
        # the card's own machine, build and thread count: the very parameters
        assert trained["parameters_sha256"] == card["training_seeds"][0]["parameters_sha256"]
    rows = mission7a_episodes(
        policy=str(out / "model.zip"), seeds=seed_set("eval", 32), trust=True, env_id=card["env_id"]
    )
    herded = float(np.mean([r.herded for r in rows]))
    lo, hi = card["accept"]
    assert lo <= herded <= hi, (
        f"a retrain herded {herded:.3f} on the first 32 evaluation "
        f"seeds, outside the card's band [{lo}, {hi}]"
    )
