"""A thin wrapper: ``python scripts/train.py ARGS`` is ``iarc-gym train ARGS``."""

import sys

from iarc_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
