"""``smcspo-train``: train a residual (on SMCSPO) or pure-RL Stable-Baselines3 policy.

Argument parsing only; the work is :func:`smcspo_gym.rl.train.train`. Examples::

    smcspo-train --env PUMA560-v0 --algo sac --timesteps 30000 --seed 0 --out runs/sac-residual
    smcspo-train --env PUMA560-v0 --algo sac --no-residual --out runs/sac-pure
    smcspo-train --out runs/sac-residual --resume
    smcspo-train --base ctm:tde --torque-change-penalty 100 --out runs/sac-smooth
    smcspo-train --protocol track-v1 --env Panda-v0 --seed 1 --out runs/panda-s1
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

import gymnasium as gym

from smcspo_gym import __version__
from smcspo_gym.cli import positive_int as _positive_int
from smcspo_gym.cli._common import emit, folder_name, guard_streams, non_negative_float
from smcspo_gym.cli.set_options import parse_set_options

if TYPE_CHECKING:  # the RL layer is imported when the parser is built, not with this module
    from smcspo_gym.rl.config import TrainConfig


def _numbers(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None
    return values


class _UsageError(Exception):
    """A bad command line, reported as one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``smcspo-train``."""
    from smcspo_gym.rl.config import TrainConfig
    from smcspo_gym.rl.policies import UNTRUSTED_HINT

    d = TrainConfig()
    p = _Parser(
        prog="smcspo-train",
        description="Train a Stable-Baselines3 policy: a torque residual on top of a classical "
        "controller (--base, default smcspo-ff: SMCSPO plus its identified Coulomb feedforward) "
        "or pure RL (--no-residual); writes model.zip, config.json and evaluation.json to --out.",
        epilog=f"Model files (--pure-rl RUN, --resume checkpoints): {UNTRUSTED_HINT}.",
    )
    _add_training_arguments(p, d)
    _add_residual_arguments(p, d)
    _add_run_directory_arguments(p, d)
    add_protocol_arguments(p)
    return p


def _add_training_arguments(p: argparse.ArgumentParser, d: TrainConfig) -> None:
    """What is trained, on which env, for how long: ``--env`` to ``--set``."""
    from smcspo_gym.rl.config import default_hyperparameters

    ppo_rollout = default_hyperparameters("ppo")["n_steps"]
    starts = default_hyperparameters("sac")["learning_starts"]
    p.add_argument(
        "--env",
        default=d.env_id,
        help=f"env id (default {d.env_id}); the residual scale and the reference ranges "
        "default to that robot's own",
    )
    p.add_argument(
        "--algo",
        default=d.algo,
        choices=("sac", "td3", "ppo"),
        help=f"Stable-Baselines3 algorithm (default {d.algo}); PPO trains whole rollouts of "
        f"{ppo_rollout} agent steps per env, and warns when --timesteps is not a multiple",
    )
    p.add_argument(
        "--timesteps",
        type=_positive_int,
        default=None,
        help="total agent steps; a residual step is --hold-steps control steps (default "
        f"{d.timesteps}; with --resume, the run's own). SAC and TD3 take no gradient step in "
        f"their first learning_starts = {starts} steps: a run of {starts} steps or fewer (in "
        "total, a resumed one too) trains nothing, and warns",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=d.seed,
        help=f"seed of the model, the training envs and the evaluation episodes (default {d.seed})",
    )
    p.add_argument(
        "--out", type=folder_name, default=d.out, help=f"run directory (default {d.out})"
    )
    p.add_argument("--no-residual", action="store_true", help="pure RL: the policy is the torque")
    p.add_argument(
        "--n-envs",
        type=_positive_int,
        default=d.n_envs,
        help=f"training envs, stepped in one process (default {d.n_envs})",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env option for training and evaluation, as for smcspo-eval (repeatable)",
    )


def _add_residual_arguments(p: argparse.ArgumentParser, d: TrainConfig) -> None:
    """The residual on its base controller, and the pure-RL comparison: ``--base`` on."""
    from smcspo_gym import ALL_ENV_IDS
    from smcspo_gym.agent_names import base_help
    from smcspo_gym.rl.config import robot_defaults

    scales = "; ".join(
        f"{env_id}: {','.join(f'{s:g}' for s in robot_defaults(env_id)['scale'])}"
        for env_id in ALL_ENV_IDS
    )
    p.add_argument(
        "--base",
        default=None,
        metavar="AGENT",
        help=base_help(d.base) + " (not with --no-residual, which has none)",
    )
    p.add_argument(
        "--scale",
        type=_numbers,
        default=None,
        help="residual torque per unit action, N*m, one or one per joint (default: the "
        f"robot's residual_scale; {scales})",
    )
    p.add_argument(
        "--hold-steps",
        type=_positive_int,
        default=d.hold_steps,
        help=f"control steps each residual action is held (default {d.hold_steps})",
    )
    p.add_argument(
        "--torque-change-penalty",
        type=non_negative_float,
        default=None,
        metavar="WEIGHT",
        help="weight of the training reward's smoothness term, the env option "
        "torque_change_penalty: -WEIGHT * sum(((u_k - u_(k-1)) / limit)^2) per control step "
        "(default: none, 0); training only, recorded in config.json's train_env_kwargs",
    )
    p.add_argument(
        "--pure-rl",
        default=None,
        metavar="RUN|train",
        help="pure-RL comparison in evaluation.json: a pure-RL run directory, or 'train' to "
        "train one in OUT/pure-rl in this call (default: none). Its model.zip is loaded "
        "without unpickling, but use only runs you trust",
    )


def _add_run_directory_arguments(p: argparse.ArgumentParser, d: TrainConfig) -> None:
    """Checkpoints, the learning curve, resuming and the logs: ``--checkpoint-freq`` on."""
    p.add_argument(
        "--checkpoint-freq",
        type=_positive_int,
        default=d.checkpoint_freq,
        help=f"agent steps between checkpoints in OUT/checkpoints (default {d.checkpoint_freq})",
    )
    p.add_argument(
        "--eval-freq",
        type=int,
        default=d.eval_freq,
        help=f"agent steps between learning-curve points, 0 for none (default {d.eval_freq})",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its last checkpoint, with its saved settings; its "
        "replay buffer is read as plain arrays without unpickling (numpy.load with "
        "allow_pickle=False), and a pickled buffer of an earlier version is refused",
    )
    p.add_argument(
        "--tensorboard",
        metavar="DIR",
        default=None,
        help="folder of SB3's own TensorBoard logs (default OUT/tensorboard); view them with "
        "tensorboard --logdir DIR",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar or progress lines (the final results table is still printed)",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")


def add_protocol_arguments(p: argparse.ArgumentParser) -> None:
    """``--protocol`` and ``--base-lambda-scale`` (issue 27: training for the benchmark)."""
    from smcspo_gym.benchmark import PROTOCOLS

    p.add_argument(
        "--protocol",
        default=None,
        choices=tuple(PROTOCOLS),
        help="train on a benchmark protocol's reference families and conditions, with "
        "training seeds disjoint from its evaluation seeds, each episode the protocol's length "
        "(default: the randomised eq. (57) references and payloads); the run folder scores "
        "with smcspo-score run residual:OUT",
    )
    p.add_argument(
        "--base-lambda-scale",
        type=_positive_float,
        default=1.0,
        metavar="FACTOR",
        help="the factor on the base's lambda_d, the paper's design rule (default 1; 2: a "
        "base at twice the bandwidth, the frontier suite's 'smcspo x2')",
    )
    p.add_argument(
        "--action-tau",
        type=non_negative_float,
        default=0.0,
        metavar="SECONDS",
        help="low-pass the residual action, first order with this time constant (default 0: "
        "none); the filter's state joins the observation",
    )
    p.add_argument(
        "--estimate-history",
        type=_positive_int,
        default=None,
        metavar="K",
        help="add the base's perturbation estimate of the last K agent steps to the "
        "observation (default: none)",
    )


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def _show_warning(message: Warning | str, *args: object, **kwargs: object) -> None:
    print(f"smcspo-train: warning: {message}", file=sys.stderr)


def _error(exc: BaseException) -> int:
    message = " ".join(str(exc).split())
    print(f"smcspo-train: error: {message}", file=sys.stderr)
    return 2


def _interrupted(from_command_line: bool) -> int:
    """Exit status 130; from the command line, exit at once, skipping the interpreter's teardown.

    Everything is saved by then (atomically, fsync-ed). The teardown of torch and SB3's modules
    alone took 7.6 s of the 8.6 s from SIGINT to exit on a loaded machine (load 14 on 2 cores),
    which is what made a Ctrl-C slow to answer.
    """
    if from_command_line:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(130)
    return 130


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``smcspo-train``; returns the exit code (0 done, 130 interrupted, 2 bad input).

    Called without ``argv`` (the command line), an interrupted run exits the process at once
    after its checkpoint is saved (see :func:`_interrupted`).
    """
    guard_streams()
    try:
        args = build_parser().parse_args(argv)
    except _UsageError as exc:
        return _error(exc)
    if args.no_residual and args.base is not None:  # a pure-RL policy has no base
        return _error(f"--base {args.base} is for a residual policy; --no-residual has no base")
    if os.path.exists(args.out) and not os.path.isdir(args.out):  # before any work
        return _error(f"--out {args.out} exists and is not a folder")
    try:
        from smcspo_gym.rl.evaluate import summary_table
        from smcspo_gym.rl.train import TrainConfig, saved_config, train

        steps = {} if args.timesteps is None else {"timesteps": args.timesteps}
        shown = {
            "progress_bar": not args.quiet,
            "verbose": not args.quiet,
            "tensorboard": args.tensorboard,
        }
        if args.resume:  # the run's own settings; only --timesteps (if given) and --quiet apply
            config = saved_config(args.out, resume=True, **steps, **shown)
        else:
            penalty = {}
            if args.torque_change_penalty is not None:  # training only: the reward's terms
                train_env = dict(TrainConfig(env_id=args.env).train_env_kwargs)
                train_env["torque_change_penalty"] = args.torque_change_penalty
                penalty = {"train_env_kwargs": train_env}
            config = TrainConfig(
                env_id=args.env,
                algo=args.algo,
                seed=args.seed,
                out=args.out,
                residual=not args.no_residual,
                n_envs=args.n_envs,
                env_kwargs=parse_set_options(args.set),
                scale=None if args.scale is None else tuple(args.scale),
                base=args.base or TrainConfig.base,
                hold_steps=args.hold_steps,
                checkpoint_freq=args.checkpoint_freq,
                eval_freq=args.eval_freq,
                pure_rl=args.pure_rl,
                protocol=args.protocol,
                base_lambda_scale=args.base_lambda_scale,
                action_tau=args.action_tau,
                estimate_history=args.estimate_history or 0,
                **penalty,
                **steps,
                **shown,
            )
        with warnings.catch_warnings():
            warnings.simplefilter("always", UserWarning)
            warnings.showwarning = _show_warning
            result = train(config)
    except KeyboardInterrupt:  # outside model.learn (evaluation, pure-RL comparison, start-up)
        print(f"smcspo-train: interrupted; what was saved is in {args.out}", file=sys.stderr)
        return _interrupted(argv is None)
    except (ValueError, FileNotFoundError, ImportError, gym.error.Error) as exc:
        return _error(exc)
    if result["status"] == "interrupted":
        return _interrupted(argv is None)
    emit(summary_table(result["evaluation"]))  # the results: printed also with --quiet
    if not args.quiet:
        emit(
            f"wrote {config.out}/model.zip, config.json, evaluation.json "
            f"({result['timesteps']} steps in {result['wall_s']:.0f} s)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
