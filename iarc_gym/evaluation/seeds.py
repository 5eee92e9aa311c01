"""Named seed sets. The evaluation set is held out: no training or tuning may use it.

| name | seeds | use |
| --- | --- | --- |
| `eval` | 1,000,000 + i, i < 100,000 | the benchmark's figures; never trained or tuned on |
| `dev` | i, i < 100,000 | development, tuning, quick looks |

Training code draws its seeds below :data:`EVAL_SEED_BASE` (and may check with
:func:`is_evaluation_seed`), so the two sets never meet.
"""

from __future__ import annotations

__all__ = ["EVAL_SEED_BASE", "SEED_SETS", "seed_set", "is_evaluation_seed"]

EVAL_SEED_BASE = 1_000_000
"""The first seed of the evaluation set."""

SET_SIZE = 100_000

SEED_SETS = {"eval": EVAL_SEED_BASE, "dev": 0}
"""Each set's first seed; a set holds :data:`SET_SIZE` consecutive seeds."""


def seed_set(name: str, n: int) -> list[int]:
    """The first ``n`` seeds of the set ``name`` (``ValueError`` for an unknown set or an
    ``n`` outside [1, SET_SIZE])."""
    if name not in SEED_SETS:
        raise ValueError(f"unknown seed set {name!r}; valid sets: {', '.join(SEED_SETS)}")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= SET_SIZE:
        raise ValueError(f"the number of episodes must be an int in [1, {SET_SIZE}], got {n!r}")
    base = SEED_SETS[name]
    return list(range(base, base + n))


def is_evaluation_seed(seed: int) -> bool:
    """Whether ``seed`` belongs to the held-out evaluation set."""
    return EVAL_SEED_BASE <= int(seed) < EVAL_SEED_BASE + SET_SIZE
