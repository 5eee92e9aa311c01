"""Head-to-head Mission 7b matches between two policies: ``iarc-gym versus``.

    iarc-gym versus --blue pfpn --red greedy_touch --episodes 100 --out results/versus

Blue plays ``uav_0`` in even-numbered matches and ``uav_1`` in odd ones, so each policy
plays each side half of the time; match i is seeded with ``seed + i`` (``--seed``, default
0), or with the i-th seed of ``--seed-set`` (``eval``, ``dev`` or ``START:COUNT``, as the
benchmark's: :mod:`iarc_gym.seeds`). The matches run
in batches over one batched world. A policy is any scripted policy name
(``iarc_gym.agents.names()``, the shipped learned ones included) or the path of a saved
Stable-Baselines3 model (``.zip``, with ``--trust-model``: loading one can run code);
a model trained on Mission7a-v0 (115 inputs) reads the first 115 values of the Mission 7b
observation, which are Mission7a's layout in the agent's own frame.

A match is won by the side with the higher score; equal scores are a draw. A UAV that
faults leaves the match and keeps its score while the other plays on (``--on-fault
leave``, the default; ``end``: the first fault ends the match for both; docs/rules.md,
"UAV faults").
"""

from .cli import add_parser, arg_prefix, check_out_prefix, cmd_versus  # noqa: F401
from .matches import (  # noqa: F401  (the package's names, as before)
    DEFAULT_MATCHES,
    MAX_MATCHES,
    MAX_PARALLEL,
    MatchResult,
    format_summary,
    load_policy,
    run_versus,
    summarize,
    write_results,
)

__all__ = ["MatchResult", "load_policy", "run_versus", "summarize"]
