"""Thin entry point: ``python scripts/sweep.py ...`` is ``smcspo-sweep ...``."""

import sys

from smcspo_gym.cli.sweep import main

if __name__ == "__main__":
    sys.exit(main())
