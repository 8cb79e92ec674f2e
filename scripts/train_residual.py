"""Thin entry point: the same as the ``smcspo-train`` console script."""

import sys

from smcspo_gym.cli.train import main

if __name__ == "__main__":
    sys.exit(main())
