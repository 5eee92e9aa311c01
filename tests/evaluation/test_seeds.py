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
