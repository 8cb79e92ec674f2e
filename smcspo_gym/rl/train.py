"""Stable-Baselines3 training of residual (on top of SMCSPO) and pure-RL policies.

One call of :func:`train` (the ``smcspo-train`` command):

1. builds ``n_envs`` training envs whose reference and payload are drawn afresh at every episode
   (:func:`training_trajectory`, :class:`RandomPayload`), wrapped in
   :class:`~smcspo_gym.envs.wrappers.ResidualAction` unless ``residual=False`` (pure RL);
2. trains SAC, TD3 or PPO with a progress bar, TensorBoard logs when tensorboard is installed,
   a checkpoint every ``checkpoint_freq`` steps (model and, off-policy, replay buffer), and a
   learning curve: every ``eval_freq`` steps the deterministic policy's RMS tracking error on the
   paper's reference is appended to ``curve.csv``;
3. writes ``model.zip``, ``config.json`` (everything needed to rebuild the env and the policy,
   see :func:`smcspo_gym.rl.policies.load_trained`) and ``evaluation.json``
   (:func:`smcspo_gym.rl.evaluate.evaluate_run`): RMS tracking error and RMS torque of the
   policy, SMCSPO alone, and pure RL of the same algorithm (``pure_rl``: a run pointed to, or
   one trained in the same call), on the paper's reference and five held-out references;
4. plots ``training_curve.png`` when matplotlib is installed.

``resume=True`` continues from the last checkpoint with the step count carried on (and, for SAC
and TD3, the replay buffer). Ctrl-C saves a checkpoint before returning, so the run can be
resumed.

Steps: ``timesteps`` counts the agent's steps. A residual agent's step is ``hold_steps``
control steps of the env (600 Hz on PUMA560-v0), a pure-RL agent's step is one control step.

Randomisation of training episodes (documented defaults, see :class:`TrainConfig`):
per episode, the eq. (57) shape ``q_j = q0_j + A_j (1 - cos(2 pi t / T))`` with ``A_j`` drawn per
joint from ``amplitude_range = (0.15, 0.37)`` rad (0.37 keeps PUMA joint 3, whose limit is
0.785 rad, inside its range) and one period ``T`` from ``period_range = (2.5, 6.0)`` s; a wrist
payload drawn from ``payload_range = (0, 2)`` kg. The evaluation references are described in
:mod:`smcspo_gym.rl.evaluate`.
"""

from __future__ import annotations

import csv
import dataclasses
import glob
import importlib.util
import json
import math
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym.envs import trajectories
from smcspo_gym.rl.evaluate import (
    CURVE_NAME,
    EPISODES_NAME,
    EVALUATION_NAME,
    evaluate_run,
    evaluation_references,
    plot_training_curve,
    policy_metrics,
    read_csv,
    start_pose,
)
from smcspo_gym.rl.policies import (
    ALGOS,
    CONFIG_NAME,
    MODEL_NAME,
    algo_class,
    load_model,
    load_trained,
    read_config,
    resolve_model_path,
    wrap_env,
)

CHECKPOINT_DIR = "checkpoints"
PURE_RL_DIR = "pure-rl"


@dataclass
class TrainConfig:
    """Everything a training run depends on. The defaults are the documented default config.

    Attributes:
        env_id: Registered env id.
        algo: ``"sac"``, ``"td3"`` or ``"ppo"``.
        timesteps: Agent steps to train for (see the module docstring).
        seed: Seed of the model and the training envs.
        out: Run directory.
        residual: Residual policy on SMCSPO (True) or pure RL (False).
        n_envs: Training envs (in one process: the machine budget is one core).
        env_kwargs: Env options for training and evaluation (``--set``).
        train_env_kwargs: Env options for training only, under ``env_kwargs``: the reward scale.
        scale: Residual torque per unit action, N*m, per joint (comparable to the Corke Coulomb
            levels 24.7/-27.2, 13.6/-7.7, 7.1/-5.6 N*m).
        hold_steps: Control steps each residual action is held for (10: 60 Hz on PUMA).
        amplitude_range: Training reference amplitude range, rad.
        period_range: Training reference period range, s.
        payload_range: Training payload range, kg.
        hyperparameters: SB3 keyword arguments, over :func:`default_hyperparameters`.
        checkpoint_freq: Agent steps between checkpoints.
        eval_freq: Agent steps between learning-curve points (0: none).
        pure_rl: Pure-RL comparison of a residual run: ``None`` (none), ``"train"`` (train one in
            ``out/pure-rl`` in the same call, same algorithm and timesteps), or the path of a
            pure-RL run to evaluate.
        resume: Continue from the last checkpoint in ``out``.
        progress_bar: Show SB3's progress bar.
        verbose: Print progress lines.
    """

    env_id: str = "PUMA560-v0"
    algo: str = "sac"
    timesteps: int = 30_000
    seed: int = 0
    out: str = "runs/sac-residual"
    residual: bool = True
    n_envs: int = 1
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    train_env_kwargs: dict[str, Any] = field(default_factory=lambda: {"reward_error_scale": 0.03})
    scale: tuple[float, ...] = (30.0, 15.0, 8.0)
    hold_steps: int = 10
    amplitude_range: tuple[float, float] = (0.15, 0.37)
    period_range: tuple[float, float] = (2.5, 6.0)
    payload_range: tuple[float, float] = (0.0, 2.0)
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    checkpoint_freq: int = 10_000
    eval_freq: int = 5_000
    pure_rl: str | None = None
    resume: bool = False
    progress_bar: bool = True
    verbose: bool = True

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {self.algo!r}")
        for name in ("timesteps", "n_envs", "hold_steps", "checkpoint_freq"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)}")
        if self.eval_freq < 0:
            raise ValueError(f"eval_freq must be >= 0, got {self.eval_freq}")
        for name in ("amplitude_range", "period_range", "payload_range"):
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high) and 0 <= low <= high):
                raise ValueError(f"{name} must be (low, high) with 0 <= low <= high")
        if self.period_range[0] <= 0:
            raise ValueError("period_range must be positive")


def default_hyperparameters(algo: str, n_envs: int = 1) -> dict[str, Any]:
    """The default SB3 keyword arguments of ``algo`` for this task.

    Modest networks (two layers of 64), a short horizon (``gamma = 0.96``, about 25 agent
    steps, 0.4 s at 60 Hz: the stick/slip transient after a velocity reversal lasts about 0.5 s)
    and, for SAC, a low initial entropy coefficient so the first episodes' exploration does not
    swamp the tracking signal.
    """
    common: dict[str, Any] = {"learning_rate": 5e-4, "gamma": 0.96, "net_arch": [64, 64]}
    off_policy: dict[str, Any] = common | {
        "buffer_size": 200_000,
        "learning_starts": 2_000,
        "batch_size": 128,
        "tau": 0.01,
        "train_freq": 1,
        "gradient_steps": 1,
    }
    if algo == "sac":
        return off_policy | {"ent_coef": "auto_0.1"}
    if algo == "td3":
        return off_policy | {"action_noise_sigma": 0.1}
    return common | {
        "learning_rate": 3e-4,
        "n_steps": max(64, 2048 // n_envs),
        "batch_size": 128,
        "n_epochs": 10,
        "gae_lambda": 0.95,
        "log_std_init": -1.0,
    }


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
def residual_settings(config: TrainConfig) -> dict[str, Any] | None:
    """The ``residual`` entry of ``config.json`` (None for pure RL)."""
    if not config.residual:
        return None
    from smcspo_gym.envs.wrappers import ESTIMATE_SCALES

    return {
        "scale": list(config.scale),
        "hold_steps": config.hold_steps,
        "estimate_scales": list(ESTIMATE_SCALES),
        "base": "SMCSPO",
        "base_kwargs": {},
    }


def make_training_env(config: TrainConfig, start: np.ndarray) -> gym.Env:
    """One training env: randomised reference and payload, wrapped as the run needs."""
    from stable_baselines3.common.monitor import Monitor

    kwargs = config.env_kwargs | config.train_env_kwargs
    kwargs["trajectory"] = training_trajectory(config, start)
    env = RandomPayload(gym.make(config.env_id, **kwargs), *config.payload_range)
    return Monitor(wrap_env(env, residual_settings(config)))


# ---------------------------------------------------------------------------- files
def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)


def write_json(path: str, data: Any) -> None:
    """Write JSON atomically: to a temporary file in the same folder, then ``os.replace``."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".json", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(_jsonable(data), f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _save_model(model: Any, path: str) -> None:
    """``model.save`` atomically (SB3 writes a zip; a crash must not leave half of one)."""
    tmp = path + ".tmp.zip"
    model.save(tmp)
    os.replace(tmp, path)


def run_config(config: TrainConfig, hyper: dict[str, Any]) -> dict[str, Any]:
    """The ``config.json`` of a run: all that :func:`~smcspo_gym.rl.policies.load_trained` needs."""
    import stable_baselines3
    import torch

    from smcspo_gym import __version__

    data = dataclasses.asdict(config)
    data.pop("resume")
    data.pop("progress_bar")
    data.pop("verbose")
    return data | {
        "format": 1,
        "hyperparameters": hyper,
        "residual": residual_settings(config),
        "residual_policy": config.residual,
        "versions": {
            "smcspo_gym": __version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "python": sys.version.split()[0],
        },
    }


def saved_config(out: str, **overrides: Any) -> TrainConfig:
    """The :class:`TrainConfig` a run in ``out`` was started with (its ``config.json``).

    Args:
        out: The run directory.
        **overrides: Fields to replace, e.g. ``timesteps`` or ``resume``.

    Raises:
        ValueError: If ``out`` has no readable ``config.json``.
    """
    from smcspo_gym.rl.policies import read_config

    path = os.path.join(out, CONFIG_NAME)
    if not os.path.isfile(path):
        raise ValueError(f"no {CONFIG_NAME} in {out}: nothing to resume")
    data = read_config(path)
    names = {f.name for f in dataclasses.fields(TrainConfig)}
    kwargs = {k: v for k, v in data.items() if k in names}
    kwargs["residual"] = bool(data.get("residual_policy", data["residual"] is not None))
    for name in ("scale", "amplitude_range", "period_range", "payload_range"):
        if name in kwargs:
            kwargs[name] = tuple(kwargs[name])
    try:
        return TrainConfig(**(kwargs | {"out": out} | overrides))
    except TypeError as exc:
        raise ValueError(f"{path} is not a valid run config: {exc}") from None


def _append_csv(path: str, row: dict[str, Any]) -> None:
    new = not os.path.exists(path)
    with open(path, "a", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)


def latest_checkpoint(out: str) -> tuple[str, str | None, int] | None:
    """``(model path, replay buffer path or None, timesteps)`` of the last checkpoint, or None."""
    best: tuple[str, str | None, int] | None = None
    for path in glob.glob(os.path.join(out, CHECKPOINT_DIR, "model_*_steps.zip")):
        match = re.search(r"model_(\d+)_steps\.zip$", path)
        if match is None:
            continue
        steps = int(match.group(1))
        if best is None or steps > best[2]:
            buffer = os.path.join(out, CHECKPOINT_DIR, f"replay_buffer_{steps}_steps.pkl")
            best = (path, buffer if os.path.exists(buffer) else None, steps)
    return best


def save_checkpoint(model: Any, out: str, keep: int = 2) -> str:
    """Save the model (and replay buffer, off-policy) under ``out/checkpoints``.

    The last ``keep`` models are kept, and the replay buffer of the newest only (a SAC buffer
    of the default size takes about 70 MB).

    Returns:
        The model's checkpoint path.
    """
    folder = os.path.join(out, CHECKPOINT_DIR)
    os.makedirs(folder, exist_ok=True)
    steps = int(model.num_timesteps)
    if getattr(model, "replay_buffer", None) is not None:
        buffer = os.path.join(folder, f"replay_buffer_{steps}_steps.pkl")
        tmp = buffer[: -len(".pkl")] + ".tmp.pkl"
        model.save_replay_buffer(tmp)
        os.replace(tmp, buffer)
    path = os.path.join(folder, f"model_{steps}_steps.zip")
    _save_model(model, path)  # last: a checkpoint counts once its model exists
    found = sorted(
        (int(m.group(1)), p)
        for p in glob.glob(os.path.join(folder, "model_*_steps.zip"))
        if (m := re.search(r"model_(\d+)_steps\.zip$", p))
    )
    for i, (old_steps, old) in enumerate(found):
        if i < len(found) - keep:
            os.remove(old)
        buffer = os.path.join(folder, f"replay_buffer_{old_steps}_steps.pkl")
        if old_steps != steps and os.path.exists(buffer):
            os.remove(buffer)
    return path


# ---------------------------------------------------------------------------- callbacks
def _callbacks(config: TrainConfig, start: np.ndarray) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        """Checkpoints, the episode log and the learning curve."""

        def __init__(self) -> None:
            super().__init__()
            # wall_s in curve.csv counts on from the last row of an earlier (resumed) session
            rows = read_csv(os.path.join(config.out, CURVE_NAME))
            self.t0 = time.perf_counter() - (float(rows[-1]["wall_s"]) if rows else 0.0)
            self.paper = evaluation_references(config, len(start), count=0)[0]
            self.next_ckpt = 0
            self.next_eval = 0

        def _on_training_start(self) -> None:
            n = self.model.num_timesteps
            self.next_ckpt = (n // config.checkpoint_freq + 1) * config.checkpoint_freq
            self.next_eval = (
                (n // config.eval_freq + 1) * config.eval_freq if config.eval_freq else 0
            )
            if config.eval_freq and not os.path.exists(os.path.join(config.out, CURVE_NAME)):
                self._evaluate()

        def _evaluate(self) -> None:
            policy = policy_metrics(
                config, self.paper, start, "policy", self.model, residual_settings(config)
            )
            _append_csv(
                os.path.join(config.out, CURVE_NAME),
                {
                    "timesteps": self.model.num_timesteps,
                    "wall_s": round(time.perf_counter() - self.t0, 2),
                    "rms_error": policy["rms_error"],
                    "rms_torque": policy["rms_torque"],
                    "completed": policy["completed"],
                },
            )
            if config.verbose:
                print(
                    f"[{self.model.num_timesteps} steps] paper reference: RMS error "
                    f"{policy['rms_error']:.3e} rad, RMS torque {policy['rms_torque']:.2f} N*m",
                    flush=True,
                )

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    _append_csv(
                        os.path.join(config.out, EPISODES_NAME),
                        {
                            "timesteps": self.model.num_timesteps,
                            "return": info["episode"]["r"],
                            "length": info["episode"]["l"],
                        },
                    )
            return True

        def _on_rollout_end(self) -> None:
            # Here, not in _on_step: SB3 stores a step's transition after _on_step, so a
            # checkpoint taken there would miss the last transition of its replay buffer.
            n = self.model.num_timesteps
            if n >= self.next_ckpt:
                save_checkpoint(self.model, config.out)
                self.next_ckpt = (n // config.checkpoint_freq + 1) * config.checkpoint_freq
            if config.eval_freq and n >= self.next_eval:
                self._evaluate()
                self.next_eval = (n // config.eval_freq + 1) * config.eval_freq

    return Progress()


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


def _vec_env(config: TrainConfig, start: np.ndarray) -> Any:
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: make_training_env(config, start)] * config.n_envs)


def train(config: TrainConfig) -> dict[str, Any]:
    """Train, save and evaluate one run; see the module docstring.

    Returns:
        ``{"status": "done" | "interrupted", "timesteps": ..., "wall_s": ..., "out": ...,
        "evaluation": ... (when done)}``.

    Raises:
        ValueError: For a bad config, ``resume`` without a checkpoint, or a fresh run into a
            directory holding checkpoints.
        ImportError: If stable-baselines3 is not installed.
    """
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
    os.makedirs(config.out, exist_ok=True)
    start = start_pose(config.env_id, config.env_kwargs)
    hyper = default_hyperparameters(config.algo, config.n_envs) | config.hyperparameters
    env = _vec_env(config, start)
    tensorboard = (
        os.path.join(config.out, "tensorboard") if importlib.util.find_spec("tensorboard") else None
    )
    t0 = time.perf_counter()
    if config.resume:
        found = latest_checkpoint(config.out)
        if found is None:
            raise ValueError(
                f"--resume: no checkpoint in {os.path.join(config.out, CHECKPOINT_DIR)}"
            )
        model_path, buffer_path, steps = found
        for name in (CURVE_NAME, EPISODES_NAME):  # forget what came after the checkpoint
            _truncate_csv(os.path.join(config.out, name), steps)
        model = load_model(cls, model_path, env=env, device="cpu", tensorboard_log=tensorboard)
        if buffer_path is not None:
            model.load_replay_buffer(buffer_path)
        env.seed(config.seed + model.num_timesteps)
        if config.verbose:
            print(f"resuming from {model_path} at {model.num_timesteps} steps", flush=True)
    else:
        for stale in (CURVE_NAME, EPISODES_NAME):
            if os.path.exists(os.path.join(config.out, stale)):
                os.remove(os.path.join(config.out, stale))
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
    write_json(os.path.join(config.out, CONFIG_NAME), run_config(config, hyper))
    remaining = config.timesteps - model.num_timesteps
    progress_bar = config.progress_bar and all(
        importlib.util.find_spec(m) for m in ("tqdm", "rich")
    )
    if config.progress_bar and not progress_bar and config.verbose:
        print('no progress bar: it needs tqdm and rich (pip install ".[rl]")', flush=True)
    status = "done"
    try:
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=_callbacks(config, start),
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
    result: dict[str, Any] = {
        "status": status,
        "timesteps": int(model.num_timesteps),
        "wall_s": wall,
        "out": config.out,
    }
    if status == "interrupted":
        return result
    _save_model(model, os.path.join(config.out, MODEL_NAME))
    save_checkpoint(model, config.out)  # so that --resume with more timesteps starts from here
    pure = _pure_rl_model(config)
    result["evaluation"] = evaluation = evaluate_run(config, model, residual_settings(config), pure)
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


def _truncate_csv(path: str, timesteps: int) -> None:
    rows = [r for r in read_csv(path) if int(r["timesteps"]) <= timesteps]
    if not rows:
        if os.path.exists(path):
            os.remove(path)
        return
    tmp = path + ".tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)
