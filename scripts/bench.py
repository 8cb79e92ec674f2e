"""Thin entry point of the speed benchmark; the same as ``smcspo-bench``.

Run ``python scripts/bench.py --help`` for the options.
"""

from smcspo_gym.cli.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
