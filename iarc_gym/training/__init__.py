"""Training learned policies: ``iarc-gym train`` (:mod:`iarc_gym.training.train`)."""

from .train import TRAIN_SEED_BASE, load_hyperparams, train

__all__ = ["TRAIN_SEED_BASE", "load_hyperparams", "train"]
