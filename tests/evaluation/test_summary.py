"""Summaries: means, bootstrap intervals that hold the mean, paired differences."""

from __future__ import annotations

import numpy as np

from iarc_gym.evaluation.summary import format_markdown, summarize


def rows(policy, scores, herded):
    return [
        dict(
            policy=policy,
            seed=s,
            score=v,
            herded=h,
            lost=0,
            faults=0,
            touches=0,
            blocks=0,
            time_to_4=float("nan"),
            latency_p99_ms=0.1,
        )
        for s, (v, h) in enumerate(zip(scores, herded, strict=True))
    ]


def test_means_intervals_and_paired_differences():
    rng = np.random.default_rng(0)
    base = rng.normal(0, 1000, 50)
    a = rows("a", base, [1] * 50)
    b = rows("b", base + 500, [2] * 50)  # the same worlds, 500 points better each
    s = summarize(a + b, baseline="a")
    sa, sb = s["policies"]["a"], s["policies"]["b"]
    assert sa["score"]["mean"] == np.mean(base)
    lo, hi = sa["score"]["ci95"]
    assert lo < np.mean(base) < hi and hi - lo > 300  # wide: the worlds differ a lot
    d = sb["vs_baseline"]["score"]
    assert d["mean"] == 500 and d["ci95"] == (500, 500) and d["n"] == 50  # paired: no spread
    assert sb["vs_baseline"]["herded"]["mean"] == 1
    assert sa["time_to_4"]["n"] == 0 and np.isnan(sa["time_to_4"]["mean"])
    assert summarize(a + b, baseline="a", seed=0) == s  # reproducible
    md = format_markdown(s)
    assert "| `b` | 50 |" in md and "500 [500, 500]" in md
