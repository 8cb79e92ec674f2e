"""Thin entry point: ``python scripts/evaluate.py ...`` is ``smcspo-eval ...``."""

import sys

from smcspo_gym.cli.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
