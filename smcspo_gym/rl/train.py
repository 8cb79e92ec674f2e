"""Stable-Baselines3 training of residual and pure-RL policies.

A residual is added to a base controller (:mod:`smcspo_gym.rl.bases`; default ``smcspo-ff``,
SMCSPO plus its identified Coulomb feedforward). One call of :func:`train` (``smcspo-train``)
flows one way, each step reading the one frozen :class:`~smcspo_gym.rl.plan.TrainPlan`:

0. resolves the configuration (:func:`~smcspo_gym.rl.plan.resolve_run`): checks it, and for
   ``smcspo-ff`` calibrates the base once on the robot's default reference and records its
   levels in the plan's config (``base_kwargs``);
1. builds ``n_envs`` training envs whose reference and payload are drawn afresh at every episode
   (:mod:`smcspo_gym.rl.envs`: :func:`training_trajectory`, :class:`RandomPayload`; with
   ``protocol``, the protocol's families and conditions, :mod:`smcspo_gym.rl.episode_sources`),
   wrapped in
   :class:`~smcspo_gym.envs.wrappers.ResidualAction` unless ``residual=False`` (pure RL);
2. trains SAC, TD3 or PPO with a progress bar, TensorBoard logs when tensorboard is installed,
   a checkpoint every ``checkpoint_freq`` steps (model and, off-policy, replay buffer), and a
   learning curve: every ``eval_freq`` steps the deterministic policy's RMS tracking error on the
   robot's own reference is appended to ``curve.csv`` (:mod:`smcspo_gym.rl.callbacks`);
3. writes ``model.zip``, ``config.json`` (everything needed to rebuild the env and the policy,
   see :func:`smcspo_gym.rl.policies.load_trained`; with ``protocol``, also its
   ``training_episodes``), ``budget.json`` (the session's steps, wall and CPU time and machine,
   :mod:`smcspo_gym.rl.budget`) and ``evaluation.json``
   (:func:`smcspo_gym.rl.evaluate.evaluate_run`): RMS tracking error and RMS torque of the
   policy, SMCSPO alone, and pure RL of the same algorithm (``pure_rl``: a run pointed to, or
   one trained in the same call), on the robot's own reference and five held-out references;
4. plots ``training_curve.png`` when matplotlib is installed (:mod:`smcspo_gym.rl.plots`).

Every file goes through :mod:`smcspo_gym.io` (atomic, one mode); the names are in
:mod:`smcspo_gym.rl.run_dir`. Everything that can be checked (the config, the env options, the
model) is checked before the run folder is made, and a run folder this call made is removed
again if it is still empty when the call fails.

``resume=True`` continues from the last checkpoint with the step count carried on (and, for SAC
and TD3, the replay buffer, read as plain arrays without unpickling:
:func:`~smcspo_gym.rl.checkpoints.load_replay_buffer`; a pickled buffer of an earlier version
is refused). Ctrl-C saves a checkpoint before returning, so the run can be resumed.

Steps: ``timesteps`` counts the agent's steps. A residual agent's step is ``hold_steps``
control steps of the env (600 Hz on PUMA560-v0), a pure-RL agent's step is one control step.
PPO collects ``n_steps * n_envs`` steps before each update, so it trains a whole number of
those: fewer ``timesteps`` than that train one full rollout, with a warning. SAC and TD3 take no
gradient step before ``learning_starts`` agent steps (2000 by default): a run of that many
``timesteps`` or fewer in total trains nothing, and says so in a warning
(:func:`~smcspo_gym.rl.plan.learning_starts_warning`).

Randomisation of training episodes: :mod:`smcspo_gym.rl.envs`. The evaluation references are
described in :mod:`smcspo_gym.rl.evaluate`. Training episodes that average under a tenth of a
whole episode end with a warning (:func:`~smcspo_gym.rl.plan.short_episodes_warning`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import os
import time
import warnings
from typing import Any

import numpy as np

from smcspo_gym.io import write_json
from smcspo_gym.rl.algos import ALGOS, algo_class, sb3_kwargs, zero_initial_action
from smcspo_gym.rl.budget import BUDGET_NAME, record_session
from smcspo_gym.rl.callbacks import progress_callback
from smcspo_gym.rl.checkpoints import (
    grow_replay_buffer,
    latest_checkpoint,
    load_replay_buffer,
    save_checkpoint,
    save_model,
)
from smcspo_gym.rl.config import (
    TrainConfig,
    default_hyperparameters,
    residual_settings,
    run_config,
    saved_config,
)
from smcspo_gym.rl.envs import RandomPayload, make_training_env, training_trajectory, vec_env
from smcspo_gym.rl.evaluate import (
    evaluate_run,
    evaluation_references,
    policy_metrics,
    robot_reference,
    start_pose,
)
from smcspo_gym.rl.plan import (
    TrainPlan,
    default_buffer_size,
    learning_starts_warning,
    ppo_rollout_warning,
    resolve_run,
    short_episodes_warning,
    tensorboard_folder,
)
from smcspo_gym.rl.plots import plot_training_curve
from smcspo_gym.rl.policies import (
    load_model,
    load_trained,
    read_config,
    resolve_model_path,
    wrap_env,
)
from smcspo_gym.rl.run_dir import (
    CHECKPOINT_DIR,
    CONFIG_NAME,
    CURVE_NAME,
    EPISODES_NAME,
    EVALUATION_NAME,
    MODEL_NAME,
    PURE_RL_DIR,
    read_csv,
    truncate_rows,
)

# What moved out of this module in the splits stays reachable here (smcspo_gym.training is an
# alias of this module).
__all__ = [
    "ALGOS",
    "CHECKPOINT_DIR",
    "CONFIG_NAME",
    "CURVE_NAME",
    "EPISODES_NAME",
    "EVALUATION_NAME",
    "MODEL_NAME",
    "PURE_RL_DIR",
    "RandomPayload",
    "TrainConfig",
    "TrainPlan",
    "algo_class",
    "build_model",
    "default_buffer_size",
    "default_hyperparameters",
    "evaluate_run",
    "evaluation_references",
    "latest_checkpoint",
    "learning_starts_warning",
    "load_model",
    "load_trained",
    "make_training_env",
    "plot_training_curve",
    "policy_metrics",
    "ppo_rollout_warning",
    "read_config",
    "read_csv",
    "residual_settings",
    "resolve_model_path",
    "resolve_run",
    "robot_reference",
    "run_config",
    "save_checkpoint",
    "save_model",
    "saved_config",
    "sb3_kwargs",
    "short_episodes_warning",
    "start_pose",
    "tensorboard_folder",
    "train",
    "training_trajectory",
    "vec_env",
    "wrap_env",
    "write_json",
    "zero_initial_action",
]


def train(config: TrainConfig) -> dict[str, Any]:
    """Train, save and evaluate one run; see the module docstring.

    Returns:
        ``{"status": "done" | "interrupted", "timesteps": ..., "wall_s": ..., "out": ...,
        "evaluation": ... (when done)}``.

    Raises:
        ValueError: For a bad config or env option, an ``out`` that exists and is not a
            folder, ``resume`` without a checkpoint, or a fresh run into a directory holding
            checkpoints.
        ImportError: If stable-baselines3 is not installed.
    """
    if os.path.exists(config.out) and not os.path.isdir(config.out):
        # Before any work (the smcspo-ff calibration, the envs), as smcspo-eval refuses it.
        raise ValueError(f"--out {config.out} exists and is not a folder")
    made = not os.path.exists(config.out)
    try:
        return _train(resolve_run(config))
    except BaseException:
        if made:
            with contextlib.suppress(OSError):
                os.rmdir(config.out)  # only if still empty: nothing written is lost
        raise


def _train(plan: TrainPlan) -> dict[str, Any]:
    """Envs, then the model, then training, then the evaluation, each from ``plan``."""
    import torch

    torch.set_num_threads(1)
    config = plan.config
    env = vec_env(config, plan.start_pose)
    t0, cpu0 = time.perf_counter(), time.process_time()
    try:
        model = build_model(plan, env)
        for message in (
            ppo_rollout_warning(config, plan.hyperparameters, int(model.num_timesteps)),
            learning_starts_warning(config, plan.hyperparameters),
        ):
            if message is not None:
                warnings.warn(message, UserWarning, stacklevel=2)
        saved = run_config(config, dict(plan.hyperparameters))
        if plan.episodes is not None:  # the protocol's training episodes, as resolved
            saved["training_episodes"] = dict(plan.episodes)
        write_json(os.path.join(config.out, CONFIG_NAME), saved)
        first = int(model.num_timesteps)
        status = _learn(plan, model)
    finally:
        env.close()
    wall = time.perf_counter() - t0
    budget = record_session(
        config.out, first, int(model.num_timesteps), wall, time.process_time() - cpu0, status
    )
    rows = read_csv(os.path.join(config.out, EPISODES_NAME))
    lengths = [int(float(r["length"])) for r in rows if int(r["timesteps"]) > first]
    message = short_episodes_warning(config, lengths, plan.episode_steps)
    if message is not None:
        warnings.warn(message, UserWarning, stacklevel=2)
    result: dict[str, Any] = {
        "status": status,
        "timesteps": int(model.num_timesteps),
        "wall_s": wall,
        "out": config.out,
    }
    if status == "interrupted":
        return result
    save_model(model, os.path.join(config.out, MODEL_NAME))
    save_checkpoint(model, config.out)  # so that --resume with more timesteps starts from here
    result["evaluation"] = evaluation = evaluate_plan(plan, model)
    # wall_s: of this call (a resumed run counts only its own session)
    evaluation["training"] = {
        "timesteps": result["timesteps"],
        "wall_s": wall,
        "resumed": config.resume,
    }
    result["budget"] = budget
    write_json(os.path.join(config.out, EVALUATION_NAME), evaluation)
    plot_training_curve(config.out)
    return result


def build_model(plan: TrainPlan, env: Any) -> Any:
    """The SB3 model of ``plan`` on ``env``: from its checkpoint, or new.

    A resumed model forgets the logged rows after its checkpoint and gets its replay buffer
    back (plain arrays, grown to the run's size); a new one starts with a zero residual
    (:func:`~smcspo_gym.rl.algos.zero_initial_action`) and stale logs removed.
    """
    config = plan.config
    cls = algo_class(config.algo)
    if plan.checkpoint is not None:
        model_path, buffer_path, steps = plan.checkpoint
        model = load_model(
            cls,
            model_path,
            config={"hyperparameters": dict(plan.hyperparameters)},
            spaces=(env.observation_space, env.action_space),
            env=env,
            device="cpu",
            tensorboard_log=plan.tensorboard,
        )
        for name in (CURVE_NAME, EPISODES_NAME):  # forget what came after the checkpoint
            truncate_rows(os.path.join(config.out, name), steps)
        if buffer_path is not None:
            load_replay_buffer(model, buffer_path)  # plain arrays: no unpickling
            # a first session's buffer was sized to its own timesteps
            grow_replay_buffer(model, default_buffer_size(config))
        env.seed(config.seed + model.num_timesteps)
        if config.verbose:
            print(f"resuming from {model_path} at {model.num_timesteps} steps", flush=True)
        return model
    n_actions = int(np.prod(env.action_space.shape))
    model = cls(
        "MlpPolicy",
        env,
        seed=config.seed,
        device="cpu",
        verbose=0,
        tensorboard_log=plan.tensorboard,
        **sb3_kwargs(config.algo, plan.hyperparameters, n_actions),
    )
    if config.residual:
        zero_initial_action(model)
    for stale in (CURVE_NAME, EPISODES_NAME, BUDGET_NAME):
        if os.path.exists(os.path.join(config.out, stale)):
            os.remove(os.path.join(config.out, stale))
    return model


def _learn(plan: TrainPlan, model: Any) -> str:
    """Train ``model`` to ``plan``'s timesteps: ``"done"``, or ``"interrupted"`` (Ctrl-C, saved)."""
    config = plan.config
    remaining = config.timesteps - model.num_timesteps
    progress_bar = config.progress_bar and all(
        importlib.util.find_spec(m) for m in ("tqdm", "rich")
    )
    if config.progress_bar and not progress_bar and config.verbose:
        print('no progress bar: it needs tqdm and rich (pip install ".[rl]")', flush=True)
    try:
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=progress_callback(plan),
                reset_num_timesteps=False,
                progress_bar=progress_bar,
                tb_log_name=config.algo,
            )
    except KeyboardInterrupt:
        path = save_checkpoint(model, config.out)
        if config.verbose:
            print(f"\ninterrupted: saved {path}; continue with --resume", flush=True)
        return "interrupted"
    return "done"


def evaluate_plan(plan: TrainPlan, model: Any) -> dict[str, Any]:
    """``evaluation.json`` of a trained ``model`` (:func:`~smcspo_gym.rl.evaluate.evaluate_run`)."""
    config = plan.config
    return evaluate_run(
        config.env_id,
        config.env_kwargs,
        config.seed,
        list(plan.references),
        model,
        None if plan.residual is None else dict(plan.residual),
        _pure_rl_model(plan),
    )


def _pure_rl_model(plan: TrainPlan) -> Any | None:
    """The pure-RL comparison model of a residual run, as ``config.pure_rl`` says."""
    config = plan.config
    if not config.residual or config.pure_rl is None:
        return None
    run: Any = plan.pure_rl_run
    if config.pure_rl == "train":
        out = run = os.path.join(config.out, PURE_RL_DIR)
        done = os.path.exists(os.path.join(out, MODEL_NAME))
        if not (config.resume and done):  # a resumed run reuses a finished comparison
            resume = config.resume and latest_checkpoint(out) is not None
            sub = dataclasses.replace(config, residual=False, out=out, pure_rl=None, resume=resume)
            if config.verbose:
                print(f"training the pure-RL comparison in {out}", flush=True)
            if train(sub)["status"] != "done":
                raise KeyboardInterrupt
    env, model = load_trained(run, config.env_id, config.env_kwargs)
    env.close()
    return model
