"""The Mission 7b league (iarc_gym/evaluation/league.py): Wilson intervals, the
Bradley-Terry fit, both sides of every seed, and the command."""

from __future__ import annotations

import json
import math
import random

import numpy as np
import pytest

from iarc_gym.cli import main
from iarc_gym.evaluation.league import (
    ELO_MEAN,
    LeagueMatch,
    bradley_terry,
    run_league,
    standings,
    wilson,
)


def test_wilson_interval_matches_the_formula_s_known_values():
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    assert wilson(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    for k, n in ((-1, 5), (6, 5), (0, 0)):
        with pytest.raises(ValueError, match="0 <= k <= n"):
            wilson(k, n)
    with pytest.raises(TypeError, match="ints"):
        wilson(0.5, 3)


def test_bradley_terry_is_the_maximum_likelihood_fit():
    # a beats b 30 of 40: odds 3 to 1, 400 log10(3) points apart without the prior
    r = bradley_terry(np.array([[0, 30], [10, 0]]), prior_draws=0.0)
    assert r[0] - r[1] == pytest.approx(400 * math.log10(3), abs=1e-6)
    assert r.mean() == pytest.approx(ELO_MEAN)
    # three policies: at the maximum, each one's expected wins equal its wins
    w = np.array([[0, 12, 30], [8, 0, 25], [10, 15, 0]], float)
    r = bradley_terry(w, prior_draws=0.0)
    g = np.exp(r / (400 / math.log(10)))
    n = w + w.T
    expected = (n * g[:, None] / (g[:, None] + g[None, :])).sum(1)
    np.testing.assert_allclose(expected, w.sum(1), rtol=1e-9)
    # a cycle of equal records: equal ratings; one that never wins stays finite
    cyc = np.array([[0, 3, 1], [1, 0, 3], [3, 1, 0]], float)
    np.testing.assert_allclose(bradley_terry(cyc), ELO_MEAN, atol=1e-6)
    r = bradley_terry(np.array([[0, 40], [0, 0]]))
    assert np.isfinite(r).all() and r[0] - r[1] == pytest.approx(400 * math.log10(40.5 / 0.5))
    with pytest.raises(ValueError, match="square"):
        bradley_terry(np.ones((2, 3)))


def _match(a, b, winner, seed=0):
    sa, sb = {"a": (2000.0, 0.0), "b": (0.0, 2000.0), "draw": (0.0, 0.0)}[winner]
    return LeagueMatch(
        a=a,
        b=b,
        seed=seed,
        a_side="uav_0",
        a_score=sa,
        b_score=sb,
        a_herded=int(sa > 0),
        b_herded=int(sb > 0),
        a_faults=0,
        b_faults=0,
        time=600.0,
        winner=winner,
    )


def test_standings_do_not_depend_on_the_order_of_the_matches():
    rng = random.Random(0)
    pols = ["x", "y", "z"]
    matches = [
        _match(a, b, rng.choice(["a", "b", "draw"]), s)
        for s in range(15)
        for a, b in (("x", "y"), ("x", "z"), ("y", "z"))
    ]
    table, wins = standings(pols, matches)
    shuffled = matches[:]
    rng.shuffle(shuffled)
    table2, wins2 = standings(pols, shuffled)
    assert [(s.policy, s.rating, s.wins, s.draws) for s in table] == [
        (s.policy, s.rating, s.wins, s.draws) for s in table2
    ]
    np.testing.assert_array_equal(wins, wins2)
    assert [s.rating for s in table] == sorted((s.rating for s in table), reverse=True)
    for s in table:
        assert s.wins + s.draws + s.losses == s.matches == 30
        assert s.win_rate_low <= s.win_rate <= s.win_rate_high


def test_each_pair_plays_each_seed_on_both_sides():
    matches = run_league(["hover", "true_pn"], [5, 6], progress=False)
    assert [(m.seed, m.a_side) for m in matches] == [
        (5, "uav_0"),
        (5, "uav_1"),
        (6, "uav_0"),
        (6, "uav_1"),
    ]
    # true_pn faults at once and leaves with the score it had; hover plays on to the clock
    assert all(
        m.b_faults >= 1 and m.b_score == 0.0 and m.time == pytest.approx(600.0) for m in matches
    )
    with pytest.raises(ValueError, match="two different policies"):
        run_league(["hover", "hover"], [5], progress=False)


def test_the_command_writes_the_table_and_the_raw_matches(tmp_path, capsys):
    out = tmp_path / "league"
    assert (
        main(
            [
                "league",
                "--policies",
                "hover,true_pn",
                "--seed-set",
                "7:1",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    md = (tmp_path / "league.md").read_text()
    assert "| rank | policy | rating |" in md and "`hover`" in md and "2 matches" in md
    data = json.loads((tmp_path / "league.json").read_text())
    assert data["settings"]["on_fault"] == "leave" and len(data["matches"]) == 2
    rows = (tmp_path / "league.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("a,b,seed,a_side")


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--policies", "hover,nope"], "policy nope"),
        (["--policies", "hover,hover"], "twice"),
        (["--seed-set", "7:2", "--seeds", "3"], "more than the 2 seeds"),
    ],
)
def test_bad_arguments_are_one_line_errors_and_nothing_runs(tmp_path, capsys, argv, msg):
    out = tmp_path / "league"
    assert main(["league", "--out", str(out), "--quiet", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("iarc-gym league: error:") and msg in err and "\n" not in err
    assert not list(tmp_path.iterdir())
