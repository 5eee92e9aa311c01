"""The benchmark core: named seed sets, episodes run into rows, summaries and plots.

``iarc-gym benchmark`` (:mod:`iarc_gym.evaluation.cli`) runs policies on the same
evaluation seeds (paired) and writes one row per episode, a summary with bootstrap
confidence intervals and paired differences, and plots.
"""

from ..seeds import EVAL_SEED_BASE, SEED_SETS, is_evaluation_seed, seed_set

__all__ = ["EVAL_SEED_BASE", "SEED_SETS", "is_evaluation_seed", "seed_set"]
