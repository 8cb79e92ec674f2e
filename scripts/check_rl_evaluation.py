"""Re-evaluate a saved smcspo-train run with the current code and compare with its evaluation.json.

Every number of the run's ``evaluation.json`` (but its ``training`` entry, which is wall time) is
compared with ``==`` against a fresh :func:`smcspo_gym.rl.evaluate.evaluate_run` of the saved
``model.zip`` (and of the pure-RL comparison in ``RUN/pure-rl``, if there is one), on the
references the run's ``config.json`` gives. Exit status 0 when all are equal::

    python scripts/check_rl_evaluation.py runs/sac-residual
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import Any

from smcspo_gym.io import json_text
from smcspo_gym.rl.config import residual_settings, saved_config
from smcspo_gym.rl.evaluate import evaluate_run, evaluation_references, robot_reference, start_pose
from smcspo_gym.rl.policies import load_trained
from smcspo_gym.rl.run_dir import EVALUATION_NAME, MODEL_NAME, PURE_RL_DIR


def differences(old: Any, new: Any, where: str = "") -> tuple[int, list[str]]:
    """``(numbers compared, differences)`` between two JSON values."""
    if isinstance(old, dict) and isinstance(new, dict):
        count, found = 0, []
        for key in old:
            if key not in new:
                found.append(f"{where}/{key}: missing")
                continue
            c, f = differences(old[key], new[key], f"{where}/{key}")
            count, found = count + c, found + f
        return count, found
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return 0, [f"{where}: {len(old)} items, now {len(new)}"]
        count, found = 0, []
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            c, f = differences(a, b, f"{where}[{i}]")
            count, found = count + c, found + f
        return count, found
    number = isinstance(old, (int, float)) and not isinstance(old, bool)
    same = old == new or (number and isinstance(new, float) and math.isnan(old) and math.isnan(new))
    return int(number), [] if same else [f"{where}: {old!r}, now {new!r}"]


def main(argv: list[str] | None = None) -> int:
    """Run the check; 0 when every number is equal."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a smcspo-train run directory")
    args = parser.parse_args(argv)
    config = saved_config(args.run)
    with open(os.path.join(args.run, EVALUATION_NAME), encoding="utf-8") as f:
        old = json.load(f)
    env, model = load_trained(args.run, config.env_id, config.env_kwargs)
    env.close()
    pure = None
    if os.path.exists(os.path.join(args.run, PURE_RL_DIR, MODEL_NAME)) and config.residual:
        env, pure = load_trained(
            os.path.join(args.run, PURE_RL_DIR), config.env_id, config.env_kwargs
        )
        env.close()
    n = len(start_pose(config.env_id, config.env_kwargs))
    references = evaluation_references(
        robot_reference(config.env_id, n),
        n,
        config.amplitude_range,  # type: ignore[arg-type]
        config.period_range,  # type: ignore[arg-type]
        config.payload_range,
    )
    new = evaluate_run(
        config.env_id,
        config.env_kwargs,
        config.seed,
        references,
        model,
        residual_settings(config),
        pure,
    )
    new = json.loads(json_text(new))  # as written: tuples become lists
    old.pop("training", None)
    old.pop("notes", None)
    count, found = differences(old, new)
    print(f"{args.run}: {count} numbers compared, {len(found)} differ")
    for line in found[:30]:
        print("  " + line)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
