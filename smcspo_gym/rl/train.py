"""Stable-Baselines3 training of residual and pure-RL policies.

A residual is added to a base controller (:mod:`smcspo_gym.rl.bases`; default ``smcspo-ff``,
SMCSPO plus its identified Coulomb feedforward). One call of :func:`train` (``smcspo-train``):

0. for ``smcspo-ff``, calibrates the base once on the robot's default reference and records its
   levels in the config (``base_kwargs``);
1. builds ``n_envs`` training envs whose reference and payload are drawn afresh at every episode
   (:func:`training_trajectory`, :class:`RandomPayload`), wrapped in
   :class:`~smcspo_gym.envs.wrappers.ResidualAction` unless ``residual=False`` (pure RL);
2. trains SAC, TD3 or PPO with a progress bar, TensorBoard logs when tensorboard is installed,
   a checkpoint every ``checkpoint_freq`` steps (model and, off-policy, replay buffer), and a
   learning curve: every ``eval_freq`` steps the deterministic policy's RMS tracking error on the
   robot's own reference is appended to ``curve.csv`` (:mod:`smcspo_gym.rl.callbacks`);
3. writes ``model.zip``, ``config.json`` (everything needed to rebuild the env and the policy,
   see :func:`smcspo_gym.rl.policies.load_trained`) and ``evaluation.json``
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
(:func:`learning_starts_warning`).

Randomisation of training episodes (defaults in :mod:`smcspo_gym.rl.config`, per robot):
per episode, the eq. (57) shape ``q_j = q0_j + A_j (1 - cos(2 pi t / T))`` with ``A_j`` drawn per
joint from ``amplitude_range`` (PUMA: ``(0.15, 0.37)`` rad) and one period ``T`` from
``period_range`` (``(2.5, 6.0)`` s); a wrist payload drawn from ``payload_range = (0, 2)`` kg.
The evaluation references are described in :mod:`smcspo_gym.rl.evaluate`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import math
import os
import time
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym.envs import trajectories
from smcspo_gym.io import write_json
from smcspo_gym.rl.callbacks import progress_callback
from smcspo_gym.rl.checkpoints import (
    grow_replay_buffer,
    latest_checkpoint,
    legacy_replay_buffer,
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
from smcspo_gym.rl.evaluate import (
    evaluate_run,
    evaluation_references,
    policy_metrics,
    robot_reference,
    start_pose,
)
from smcspo_gym.rl.plots import plot_training_curve
from smcspo_gym.rl.policies import (
    ALGOS,
    algo_class,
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
    TENSORBOARD_DIR,
    read_csv,
    truncate_rows,
)

# What moved out of this module in the split stays reachable here (smcspo_gym.training is an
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
    "algo_class",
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
    "read_config",
    "read_csv",
    "residual_settings",
    "resolve_model_path",
    "robot_reference",
    "run_config",
    "save_checkpoint",
    "save_model",
    "saved_config",
    "start_pose",
    "train",
    "training_trajectory",
    "wrap_env",
    "write_json",
    "zero_initial_action",
]


def _sb3_kwargs(algo: str, hyper: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """Split the flat hyperparameters into SB3's constructor arguments."""
    kwargs = dict(hyper)
    policy_kwargs: dict[str, Any] = {"net_arch": list(kwargs.pop("net_arch"))}
    if "log_std_init" in kwargs:
        policy_kwargs["log_std_init"] = kwargs.pop("log_std_init")
    sigma = kwargs.pop("action_noise_sigma", None)
    if sigma is not None:
        from stable_baselines3.common.noise import NormalActionNoise

        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), sigma * np.ones(n_actions))
    return kwargs | {"policy_kwargs": policy_kwargs}


# ---------------------------------------------------------------------------- references, payload
def training_trajectory(config: TrainConfig, start: np.ndarray) -> trajectories.RandomHarmonic:
    """The randomised eq. (57)-shaped training reference (redrawn at every env reset)."""
    assert config.amplitude_range is not None and config.period_range is not None
    return trajectories.RandomHarmonic(
        base=tuple(start), amplitude_range=config.amplitude_range, period_range=config.period_range
    )


class RandomPayload(gym.Wrapper):
    """Draw the payload (kg) afresh before every reset, uniformly from ``(low, high)``.

    The payload goes to the env as its ``payload_kg`` reset option; the simulator rebuilds its
    world, payload included, at every reset. Draws come from the wrapper's own generator, seeded
    by ``reset(seed=...)``.

    Args:
        env: A smcspo-gym env.
        low: Lowest payload, kg.
        high: Highest payload, kg.
    """

    def __init__(self, env: gym.Env, low: float, high: float) -> None:
        super().__init__(env)
        self.low, self.high = float(low), float(high)
        self._rng = np.random.default_rng()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Draw a payload, then reset the env; ``info["payload_kg"]`` says which."""
        if seed is not None:
            self._rng = np.random.default_rng([seed, 1])
        mass = float(self._rng.uniform(self.low, self.high))
        obs, info = self.env.reset(seed=seed, options={**(options or {}), "payload_kg": mass})
        return obs, info | {"payload_kg": mass}


# ---------------------------------------------------------------------------- envs
def make_training_env(config: TrainConfig, start: np.ndarray) -> gym.Env:
    """One training env: randomised reference and payload, wrapped as the run needs."""
    from stable_baselines3.common.monitor import Monitor

    kwargs = config.env_kwargs | config.train_env_kwargs
    kwargs["trajectory"] = training_trajectory(config, start)
    env = RandomPayload(gym.make(config.env_id, **kwargs), *config.payload_range)
    return Monitor(wrap_env(env, residual_settings(config)))


def training_episode_steps(config: TrainConfig) -> int:
    """The agent steps of one whole training episode.

    A residual agent's step holds ``hold_steps`` control steps; a pure-RL agent's is one.
    """
    env = gym.make(config.env_id, **(config.env_kwargs | config.train_env_kwargs))
    try:
        steps = int(env.unwrapped.max_episode_steps)
    finally:
        env.close()
    return math.ceil(steps / config.hold_steps) if config.residual else steps


def _vec_env(config: TrainConfig, start: np.ndarray) -> Any:
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: make_training_env(config, start)] * config.n_envs)


# ---------------------------------------------------------------------------- training
def zero_initial_action(model: Any) -> None:
    """Zero the policy's output layer, so the untrained deterministic residual is exactly 0.

    A residual policy then starts as SMCSPO alone rather than as SMCSPO plus a random offset
    (the "residual that makes the base worse at initialisation" pitfall); gradients still reach
    the layer through its inputs. SAC: ``actor.mu``; TD3: the last linear layer of ``actor.mu``
    (and of the target actor); PPO: ``policy.action_net``.
    """
    import torch

    layers = []
    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO
        layers.append(policy.action_net)
    else:
        for actor in (policy.actor, getattr(policy, "actor_target", None)):
            if actor is None:
                continue
            mu = actor.mu
            linear = [m for m in mu.modules() if isinstance(m, torch.nn.Linear)]
            layers.append(linear[-1])
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()


def default_buffer_size(config: TrainConfig) -> int:
    """The default replay buffer of a run of ``config.timesteps`` (0 for PPO, which has none)."""
    hyper = default_hyperparameters(config.algo, config.n_envs, config.timesteps)
    return int(hyper.get("buffer_size", 0))


def ppo_rollout_warning(config: TrainConfig, hyper: dict[str, Any], done: int = 0) -> str | None:
    """The warning for a PPO run shorter than (or not a multiple of) one rollout, or None.

    PPO collects ``n_steps * n_envs`` agent steps between updates and SB3 stops only after a
    whole rollout, so it trains ``ceil(remaining / rollout)`` rollouts.
    """
    if config.algo != "ppo":
        return None
    rollout = int(hyper["n_steps"]) * config.n_envs
    remaining = config.timesteps - done
    if remaining <= 0 or remaining % rollout == 0:
        return None
    trained = math.ceil(remaining / rollout) * rollout
    return (
        f"PPO collects n_steps x n_envs = {rollout} agent steps per update, so "
        f"{remaining} timesteps train {trained} steps; pass --timesteps as a multiple of "
        f"{rollout}, or a smaller n_steps"
    )


def learning_starts_warning(config: TrainConfig, hyper: dict[str, Any]) -> str | None:
    """The warning for a SAC or TD3 run that ends before its first gradient step, or None.

    SB3's off-policy algorithms collect ``learning_starts`` agent steps before they train
    (they train once ``num_timesteps > learning_starts``; the default here is 2000), so a run
    of ``timesteps <= learning_starts`` in total, a resumed one included, takes no gradient
    step: its policy is the initial one, which for a residual is zero (the base alone).
    """
    starts = hyper.get("learning_starts")
    if starts is None or config.timesteps > int(starts):
        return None
    what = "the base alone (a zero residual)" if config.residual else "its random initial policy"
    return (
        f"{config.algo.upper()} takes its first gradient step after learning_starts = "
        f"{int(starts)} agent steps, so --timesteps {config.timesteps} trains nothing: the "
        f"policy saved and evaluated is {what}; pass --timesteps above {int(starts)}"
    )


def short_episodes_warning(
    config: TrainConfig, lengths: list[int], episode_steps: int
) -> str | None:
    """The warning for training episodes that end early on average, or None.

    Training episodes that average under a tenth of a whole episode (``episode_steps`` agent
    steps) show the policy little of the task: the exploration itself ends them, as a residual
    scale too large for a light joint does (issue 25: the Panda's earlier default, two agent
    steps per episode).

    Args:
        config: The run.
        lengths: The agent steps of each training episode of this session.
        episode_steps: The agent steps of a whole training episode.
    """
    if not lengths or sum(lengths) / len(lengths) >= episode_steps / 10:
        return None
    mean = sum(lengths) / len(lengths)
    scale = ", ".join(f"{s:g}" for s in config.scale or ())
    what = f"the residual scale ({scale} N*m per unit action)" if config.residual else "the policy"
    return (
        f"training episodes averaged {mean:.0f} agent steps of the {episode_steps} of a whole "
        f"episode ({len(lengths)} episodes): they end early (see each episode's length in "
        f"{EPISODES_NAME}), so the policy sees little of the task; {what} may drive a joint past "
        "its velocity limit: pass a smaller --scale"
    )


def tensorboard_folder(config: TrainConfig) -> str | None:
    """Where SB3 writes its TensorBoard logs: ``config.tensorboard``, else ``out/tensorboard``.

    Without ``config.tensorboard`` the logs are written only when the tensorboard package is
    installed (it is in the ``[rl]`` extra).

    Raises:
        ImportError: If ``config.tensorboard`` is set and tensorboard is not installed.
    """
    installed = importlib.util.find_spec("tensorboard") is not None
    if config.tensorboard is not None:
        if not installed:
            raise ImportError(
                "--tensorboard needs the tensorboard package: pip install tensorboard (it is in "
                "smcspo-gym's [rl] extra)"
            )
        return config.tensorboard
    return os.path.join(config.out, TENSORBOARD_DIR) if installed else None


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
        return _train(config)
    except BaseException:
        if made:
            with contextlib.suppress(OSError):
                os.rmdir(config.out)  # only if still empty: nothing written is lost
        raise


def _train(config: TrainConfig) -> dict[str, Any]:
    cls = algo_class(config.algo)
    if config.residual and config.pure_rl not in (None, "train"):
        # Check the comparison model now, not after the whole training run.
        read_config(resolve_model_path(config.pure_rl)[1])
    import torch

    torch.set_num_threads(1)
    if not config.resume and latest_checkpoint(config.out) is not None:
        raise ValueError(
            f"{config.out} holds checkpoints of an earlier run: continue it with --resume, or "
            "choose another --out"
        )
    found = latest_checkpoint(config.out) if config.resume else None
    if config.resume and found is None:
        raise ValueError(f"--resume: no checkpoint in {os.path.join(config.out, CHECKPOINT_DIR)}")
    old = legacy_replay_buffer(config.out, found[2]) if found and found[1] is None else None
    if old is not None:
        raise ValueError(
            f"--resume: the replay buffer {old} is a pickle written by an earlier smcspo-gym, and "
            "loading a pickle can run any code in it, so it is not loaded; delete it to resume "
            "with an empty replay buffer"
        )
    start = start_pose(config.env_id, config.env_kwargs)  # checks the env options
    if config.residual and not config.base_kwargs:  # smcspo-ff: calibrate once, record it
        from smcspo_gym.rl.bases import base_kwargs

        config.base_kwargs = base_kwargs(config.base, config.env_id, config.env_kwargs)
    hyper = default_hyperparameters(config.algo, config.n_envs, config.timesteps)
    hyper |= config.hyperparameters
    env = _vec_env(config, start)
    tensorboard = tensorboard_folder(config)
    t0 = time.perf_counter()
    try:
        if found is not None:
            model_path, buffer_path, steps = found
            model = load_model(
                cls,
                model_path,
                config={"hyperparameters": hyper},
                spaces=(env.observation_space, env.action_space),
                env=env,
                device="cpu",
                tensorboard_log=tensorboard,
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
        else:
            n_actions = int(np.prod(env.action_space.shape))
            model = cls(
                "MlpPolicy",
                env,
                seed=config.seed,
                device="cpu",
                verbose=0,
                tensorboard_log=tensorboard,
                **_sb3_kwargs(config.algo, hyper, n_actions),
            )
            if config.residual:
                zero_initial_action(model)
            for stale in (CURVE_NAME, EPISODES_NAME):
                if os.path.exists(os.path.join(config.out, stale)):
                    os.remove(os.path.join(config.out, stale))
        for message in (
            ppo_rollout_warning(config, hyper, int(model.num_timesteps)),
            learning_starts_warning(config, hyper),
        ):
            if message is not None:
                warnings.warn(message, UserWarning, stacklevel=2)
        write_json(os.path.join(config.out, CONFIG_NAME), run_config(config, hyper))
        remaining = config.timesteps - model.num_timesteps
        progress_bar = config.progress_bar and all(
            importlib.util.find_spec(m) for m in ("tqdm", "rich")
        )
        if config.progress_bar and not progress_bar and config.verbose:
            print('no progress bar: it needs tqdm and rich (pip install ".[rl]")', flush=True)
        status = "done"
        first = int(model.num_timesteps)
        try:
            if remaining > 0:
                model.learn(
                    total_timesteps=remaining,
                    callback=progress_callback(config, start),
                    reset_num_timesteps=False,
                    progress_bar=progress_bar,
                    tb_log_name=config.algo,
                )
        except KeyboardInterrupt:
            path = save_checkpoint(model, config.out)
            status = "interrupted"
            if config.verbose:
                print(f"\ninterrupted: saved {path}; continue with --resume", flush=True)
    finally:
        env.close()
    wall = time.perf_counter() - t0
    rows = read_csv(os.path.join(config.out, EPISODES_NAME))
    lengths = [int(float(r["length"])) for r in rows if int(r["timesteps"]) > first]
    message = short_episodes_warning(config, lengths, training_episode_steps(config))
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
    pure = _pure_rl_model(config)
    references = evaluation_references(
        robot_reference(config.env_id, len(start)),
        len(start),
        config.amplitude_range,  # type: ignore[arg-type]
        config.period_range,  # type: ignore[arg-type]
        config.payload_range,
    )
    result["evaluation"] = evaluation = evaluate_run(
        config.env_id,
        config.env_kwargs,
        config.seed,
        references,
        model,
        residual_settings(config),
        pure,
    )
    # wall_s: of this call (a resumed run counts only its own session)
    evaluation["training"] = {
        "timesteps": result["timesteps"],
        "wall_s": wall,
        "resumed": config.resume,
    }
    write_json(os.path.join(config.out, EVALUATION_NAME), evaluation)
    plot_training_curve(config.out)
    return result


def _pure_rl_model(config: TrainConfig) -> Any | None:
    """The pure-RL comparison model of a residual run, as ``config.pure_rl`` says."""
    if not config.residual or config.pure_rl is None:
        return None
    if config.pure_rl == "train":
        out = os.path.join(config.out, PURE_RL_DIR)
        path = out
        done = os.path.exists(os.path.join(out, MODEL_NAME))
        if not (config.resume and done):  # a resumed run reuses a finished comparison
            resume = config.resume and latest_checkpoint(out) is not None
            sub = dataclasses.replace(config, residual=False, out=out, pure_rl=None, resume=resume)
            if config.verbose:
                print(f"training the pure-RL comparison in {out}", flush=True)
            if train(sub)["status"] != "done":
                raise KeyboardInterrupt
    else:
        path = config.pure_rl
    env, model = load_trained(path, config.env_id, config.env_kwargs)
    env.close()
    return model
