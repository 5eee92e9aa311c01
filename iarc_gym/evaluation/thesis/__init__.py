"""The thesis' chapter 6 experiments with the scripted guidance baselines, and the
questions they leave open.

:func:`run_experiments` runs, on Intercept-v0 worlds stepped in batches (each world until
its first episode ends; the batch kernels on ``threads`` threads):

- ``grid``: the grid scenario (grid49) with the thesis' four variants pf, pf_scaled,
  pfpn_unscaled and pfpn, the khatib and true_pn references and pfpn_safe (PF-PN with a
  safety filter, docs/guidance.md), recording paths and U_art over time;
- ``mc``: the Monte Carlo, 12 densities x ``n_offsets`` UAV starts 2 m apart along x, for
  each of :data:`MC_LAWS`; a (density, start) pair has one world seed for every law, so
  each pair of laws meets the same obstacles; ``mc2``: the same at ``second_speed``;
- ``sweep``: target speed x speed cap, the grid and a Monte Carlo on every
  ``sweep_every``-th start (the same worlds as the Monte Carlo's);
- ``slow``: the grid with every speed and gain scaled by ``slow_scale``, the thesis'
  order of absolute times;
- ``free``: obstacle-free runs against a constant-velocity target, each law's time to
  contact over the analytic intercept bound;
- ``failures``: each named weakness of potential fields with every law.

A run that ends without a rendezvous (a crash, an obstacle contact or the time limit)
counts, wherever times are compared, as taking the time limit (:func:`censored_times`):
a time it never achieved, so the figures understate how much a failing law loses.
:func:`write_report` turns the results into ``results.md`` and plots.

The runner is :mod:`.experiments`, the report :mod:`.report`; the policies they fly are
:class:`~iarc_gym.agents.laws.GuidancePolicy` by law name.
"""

from .experiments import (
    ALL_LAWS,
    DEV_SEED,
    GRID_LAWS,
    MC_LAWS,
    NEW_LAW,
    PAIRS,
    THESIS_GRID_TIMES,
    THESIS_LAWS,
    ThesisConfig,
    censored_times,
    compare,
    run_experiments,
    sweep_cells,
)
from .report import solved, write_report

__all__ = [
    "ThesisConfig",
    "run_experiments",
    "write_report",
    "solved",
    "censored_times",
    "compare",
    "sweep_cells",
    "THESIS_GRID_TIMES",
    "THESIS_LAWS",
    "GRID_LAWS",
    "ALL_LAWS",
    "NEW_LAW",
    "MC_LAWS",
    "PAIRS",
    "DEV_SEED",
]
