"""Seed sets. The evaluation set is held out: no training or tuning may use it.

| name | seeds | use |
| --- | --- | --- |
| `eval` | 1,000,000 + i, i < 100,000 | the benchmark's figures; never trained or tuned on |
| `dev` | i, i < 100,000 | development, tuning, quick looks |
| `START:COUNT` | START + i, i < COUNT | a range of your own (START >= 0, COUNT <= 100,000) |

A run takes the first n seeds of its set (``iarc-gym benchmark --episodes n``; a range
defaults to all of it). Training code draws its seeds below :data:`EVAL_SEED_BASE` (and
may check with :func:`is_evaluation_seed`), so the named sets never meet; a range may
overlap the evaluation set, and :meth:`SeedSet.describe` says so.
"""

from __future__ import annotations

import argparse
import re
from dataclasses import dataclass

from .checks import SEED_MAX

__all__ = [
    "EVAL_SEED_BASE",
    "SEED_SETS",
    "SET_SIZE",
    "SeedSet",
    "arg_seed_set",
    "is_evaluation_seed",
    "parse_seed_set",
    "seed_set",
]

EVAL_SEED_BASE = 1_000_000
"""The first seed of the evaluation set."""

SET_SIZE = 100_000
"""The seeds of a named set, and the most a range may hold."""

SEED_SETS = {"eval": EVAL_SEED_BASE, "dev": 0}
"""Each named set's first seed; a set holds :data:`SET_SIZE` consecutive seeds."""

_RANGE = re.compile(r"([+-]?\d{1,12}):([+-]?\d{1,12})")


@dataclass(frozen=True)
class SeedSet:
    """``size`` consecutive seeds from ``first``: a named set (``name`` in
    :data:`SEED_SETS`) or a range (``name`` ``"START:COUNT"``)."""

    name: str
    first: int
    size: int

    @property
    def named(self) -> bool:
        return self.name in SEED_SETS

    def seeds(self, n: int | None = None) -> list[int]:
        """The first ``n`` seeds of the set (all of a range with None); ``ValueError``
        for an ``n`` outside [1, size]."""
        if n is None:
            if self.named:
                raise ValueError(f"the seed set {self.name} needs a number of episodes")
            n = self.size
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= self.size:
            what = "episodes" if self.named else f"episodes of the range {self.name}"
            raise ValueError(f"the number of {what} must be an int in [1, {self.size}], got {n!r}")
        return list(range(self.first, self.first + n))

    def settings(self) -> dict:
        """What a benchmark's settings record of the set: the name of a named set, the
        first seed of a range (a longer range from the same seed resumes)."""
        return (
            {"seed_set": self.name}
            if self.named
            else {"seed_set": "range", "first_seed": self.first}
        )

    def describe(self, n: int) -> dict:
        """The set and the ``n`` seeds that ran, for a summary: ``name``, ``first``,
        ``last``, ``count``, ``evaluation`` (whether any of them is an evaluation seed)
        and ``text``, the set and its seeds in words (``eval (the held-out evaluation
        set): seeds 1,000,000 to 1,000,099, 100 per policy``)."""
        seeds = self.seeds(n)
        lo, hi = seeds[0], seeds[-1]
        ev = lo < EVAL_SEED_BASE + SET_SIZE and hi >= EVAL_SEED_BASE
        what = {"eval": "the held-out evaluation set", "dev": "the development set"}.get(
            self.name, "a range" + (", with evaluation seeds" if ev else "")
        )
        text = f"{self.name} ({what}): seeds {lo:,} to {hi:,}, {n:,} per policy"
        return {
            "name": self.name,
            "first": lo,
            "last": hi,
            "count": n,
            "evaluation": ev,
            "text": text,
        }


def parse_seed_set(spec: str) -> SeedSet:
    """The set ``spec`` names: ``eval``, ``dev`` or ``START:COUNT`` (decimal integers,
    START >= 0, COUNT in [1, :data:`SET_SIZE`], the last seed at most
    :data:`~iarc_gym.checks.SEED_MAX`); ``ValueError`` naming what is wrong."""
    if not isinstance(spec, str):
        raise TypeError(f"a seed set is a string, got {spec!r}")
    if spec in SEED_SETS:
        return SeedSet(spec, SEED_SETS[spec], SET_SIZE)
    m = _RANGE.fullmatch(spec.strip())
    if m is None:
        raise ValueError(
            f"unknown seed set {spec!r}; valid: {', '.join(SEED_SETS)} or "
            "START:COUNT (e.g. 5000:200)"
        )
    start, count = int(m[1]), int(m[2])
    if start < 0:
        raise ValueError(f"the seed set {spec}: START must be >= 0, got {start}")
    if not 1 <= count <= SET_SIZE:
        raise ValueError(f"the seed set {spec}: COUNT must be in [1, {SET_SIZE}], got {count}")
    if start + count - 1 > SEED_MAX:
        raise ValueError(
            f"the seed set {spec}: its last seed {start + count - 1} is over "
            f"{SEED_MAX} (seeds are 32-bit)"
        )
    return SeedSet(f"{start}:{count}", start, count)


def arg_seed_set(text: str) -> SeedSet:
    """An argparse ``type``: :func:`parse_seed_set`."""
    try:
        return parse_seed_set(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


arg_seed_set.__name__ = "seed set"


def seed_set(name: str, n: int | None = None) -> list[int]:
    """The first ``n`` seeds of the set ``name`` (:func:`parse_seed_set`; all of a range
    with None); ``ValueError`` for an unknown set or an ``n`` outside [1, its size]."""
    return parse_seed_set(name).seeds(n)


def is_evaluation_seed(seed: int) -> bool:
    """Whether ``seed`` belongs to the held-out evaluation set."""
    return EVAL_SEED_BASE <= int(seed) < EVAL_SEED_BASE + SET_SIZE
