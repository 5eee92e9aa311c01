"""Named seed sets: the evaluation set is held out from every other."""

from __future__ import annotations

import pytest

from iarc_gym.evaluation import EVAL_SEED_BASE, is_evaluation_seed, seed_set


def test_sets_are_disjoint_and_the_evaluation_set_is_recognised():
    ev, dev = seed_set("eval", 1000), seed_set("dev", 1000)
    assert not set(ev) & set(dev)
    assert ev[0] == EVAL_SEED_BASE and ev == sorted(set(ev))
    assert all(is_evaluation_seed(s) for s in ev) and not any(map(is_evaluation_seed, dev))


@pytest.mark.parametrize("name, n", [("train", 5), ("eval", 0), ("eval", 10**7), ("dev", 2.0)])
def test_bad_requests_are_named(name, n):
    with pytest.raises(ValueError, match="seed set|episodes"):
        seed_set(name, n)


def test_a_range_is_its_own_set():
    from iarc_gym.seeds import parse_seed_set

    r = parse_seed_set("5000:200")
    assert (r.name, r.first, r.size, r.named) == ("5000:200", 5000, 200, False)
    assert r.seeds() == list(range(5000, 5200)) and r.seeds(3) == [5000, 5001, 5002]
    assert seed_set("0:3") == [0, 1, 2] and seed_set("007:2") == [7, 8]
    assert parse_seed_set("007:2").name == "7:2"  # one spelling of each range
    assert r.settings() == {"seed_set": "range", "first_seed": 5000}
    assert parse_seed_set("eval").settings() == {"seed_set": "eval"}
    with pytest.raises(ValueError, match="range 5000:200"):
        r.seeds(201)
    with pytest.raises(ValueError, match="needs a number"):
        parse_seed_set("dev").seeds()
    near = parse_seed_set(f"{EVAL_SEED_BASE - 2}:5").describe(5)
    assert near["evaluation"] and "with evaluation seeds" in near["text"]
    assert not parse_seed_set("dev").describe(10)["evaluation"]
    assert parse_seed_set("eval").describe(2)["text"] == (
        "eval (the held-out evaluation set): seeds 1,000,000 to 1,000,001, 2 per policy"
    )


@pytest.mark.parametrize(
    "spec, msg",
    [
        ("-1:5", "START must be >= 0"),
        ("5:0", "COUNT"),
        ("5:-2", "COUNT"),
        ("5:100001", "COUNT"),
        ("4294967295:2", "32-bit"),
        ("1e3:5", "unknown"),
        ("5", "unknown"),
        (":5", "unknown"),
        ("5:", "unknown"),
        ("a:b", "unknown"),
        ("9" * 40 + ":1", "unknown"),
        ("", "unknown"),
    ],
)
def test_bad_ranges_are_named(spec, msg):
    import argparse

    from iarc_gym.seeds import arg_seed_set, parse_seed_set

    with pytest.raises(ValueError, match=msg):
        parse_seed_set(spec)
    with pytest.raises(argparse.ArgumentTypeError, match=msg):
        arg_seed_set(spec)
