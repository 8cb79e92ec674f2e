"""Thin entry point: ``python scripts/score.py ...`` is ``smcspo-score ...``."""

import sys

from smcspo_gym.cli.score import main

if __name__ == "__main__":
    sys.exit(main())
