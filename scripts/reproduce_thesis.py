"""Reproduce the thesis' chapter 6 with the scripted guidance baselines.

Writes ``baselines/thesis/`` (results.md and plots); same as ``iarc-gym reproduce-thesis``.
"""

from __future__ import annotations

import sys

from iarc_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["reproduce-thesis", *sys.argv[1:]]))
