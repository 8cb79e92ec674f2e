"""smcspo-train: a short run writes, loads and evaluates a model; resume; Ctrl-C; replay buffer."""

from __future__ import annotations

import json
import os
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import smcspo_gym  # noqa: E402, F401 - registers the envs
from smcspo_gym.cli.train import main  # noqa: E402
from smcspo_gym.rl import evaluate as rl_evaluation
from smcspo_gym.rl import train as training  # noqa: E402
from smcspo_gym.rl.policies import load_trained  # noqa: E402
from smcspo_gym.rl.train import TrainConfig, latest_checkpoint, train  # noqa: E402

pytestmark = pytest.mark.rl

SHORT = {"episode_seconds": 0.25}  # 150 control steps per episode


def _buffer(path: str):
    """The replay buffer of a checkpoint, read as ``--resume`` reads it (no unpickling)."""
    from types import SimpleNamespace

    from smcspo_gym.rl.checkpoints import load_replay_buffer

    box21 = gym.spaces.Box(-np.inf, np.inf, (21,), np.float64)
    box3 = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    model = SimpleNamespace(observation_space=box21, action_space=box3, device="cpu")
    load_replay_buffer(model, path)
    return model.replay_buffer


def _config(out: str, **kwargs: object) -> TrainConfig:
    base = dict(
        out=out,
        timesteps=600,
        hold_steps=2,
        env_kwargs=dict(SHORT),
        checkpoint_freq=250,
        eval_freq=0,
        progress_bar=False,
        verbose=False,
        hyperparameters={"learning_starts": 100, "batch_size": 32, "buffer_size": 5_000},
    )
    return TrainConfig(**(base | kwargs))  # type: ignore[arg-type]


def test_short_smcspo_train_run_writes_loads_and_evaluates(tmp_path, capsys) -> None:
    out = str(tmp_path / "run")
    code = main(
        [
            "--env",
            "PUMA560-v0",
            "--algo",
            "sac",
            "--timesteps",
            "2500",
            "--seed",
            "0",
            "--out",
            out,
            "--hold-steps",
            "2",
            "--set",
            "episode_seconds=0.25",
            "--checkpoint-freq",
            "1000",
            "--eval-freq",
            "1250",
            "--quiet",
        ]
    )
    assert code == 0
    for name in ("model.zip", "config.json", "evaluation.json", "curve.csv", "episodes.csv"):
        assert os.path.isfile(os.path.join(out, name)), name
    with open(os.path.join(out, "config.json")) as f:
        config = json.load(f)
    assert config["algo"] == "sac" and config["env_id"] == "PUMA560-v0"
    assert config["env_kwargs"] == {"episode_seconds": 0.25}
    assert config["residual"]["hold_steps"] == 2
    assert config["residual"]["scale"] == [30.0, 15.0, 8.0]
    with open(os.path.join(out, "evaluation.json")) as f:
        evaluation = json.load(f)
    assert [r["name"] for r in evaluation["references"]] == [
        "paper",
        *(f"held-out-{i}" for i in range(1, 6)),
    ]
    for set_name in ("paper", "held_out"):
        summary = evaluation["sets"][set_name]
        for agent in ("smcspo", "residual"):
            assert summary[agent]["rms_error"] > 0 and summary[agent]["rms_torque"] > 0
            assert summary[agent]["rms_torque_step"] > 0  # the control activity, every set
            assert len(summary[agent]["rms_torque_step_per_joint"]) == 3
        assert summary["pure_rl"] is None  # not asked for
        assert set(summary["residual_vs_smcspo"]) == {"error_reduction", "torque_increase"}
    assert evaluation["training"]["timesteps"] == 2500

    env, model = load_trained(out, "PUMA560-v0", dict(SHORT))
    assert model.num_timesteps == 2500
    obs, _ = env.reset(seed=0)
    done, steps = False, 0
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        steps += len(info["step_infos"])
        done = terminated or truncated
    env.close()
    assert steps == 150 and not terminated


def test_resume_continues_the_step_count(tmp_path) -> None:
    out = str(tmp_path / "run")
    first = train(_config(out, timesteps=600))
    assert first["timesteps"] == 600
    found = latest_checkpoint(out)  # every 250 steps, and one at the end
    assert found is not None and found[2] == 600 and found[1] is not None
    # From the command line: the run's saved settings (hold 2, short episodes, ...) are used.
    assert main(["--out", out, "--resume", "--timesteps", "900", "--quiet"]) == 0
    with open(os.path.join(out, "evaluation.json")) as f:
        # 600 from the checkpoint + 300 more, not 900 more
        assert json.load(f)["training"]["timesteps"] == 900
    env, model = load_trained(out, "PUMA560-v0", dict(SHORT))
    env.close()
    assert model.num_timesteps == 900
    # The replay buffer came back with the checkpoint: the last one holds all 900 transitions.
    assert latest_checkpoint(out)[1].endswith("replay_buffer_900_steps.npz")
    buffer = _buffer(os.path.join(out, "checkpoints", "replay_buffer_900_steps.npz"))
    assert buffer.size() == 900
    # Older checkpoints keep their model only.
    assert sorted(os.listdir(os.path.join(out, "checkpoints"))) == [
        "model_750_steps.zip",
        "model_900_steps.zip",
        "replay_buffer_900_steps.npz",
    ]


def test_resume_without_checkpoint_is_a_one_line_error(tmp_path, capsys) -> None:
    code = main(["--out", str(tmp_path / "none"), "--resume", "--quiet"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("smcspo-train: error:") and "\n" not in err


@pytest.mark.parametrize(
    "argv",
    [
        ["--set", "nope=1"],
        ["--algo", "dqn"],
        ["--timesteps", "-5"],
        ["--env", "Nope-v0"],
        ["--scale", "1,2"],
    ],
)
def test_bad_input_is_a_one_line_error(tmp_path, capsys, argv) -> None:
    code = main(
        [*argv, "--out", str(tmp_path / "bad"), "--quiet", "--timesteps", "10"]
        if "--timesteps" not in argv
        else [*argv, "--out", str(tmp_path / "bad")]
    )
    assert code != 0
    err = capsys.readouterr().err.strip()
    assert err.startswith("smcspo-train: error:") and "\n" not in err


def test_ctrl_c_saves_a_checkpoint_that_resume_continues(tmp_path, monkeypatch) -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    class Interrupt(BaseCallback):
        def _on_step(self) -> bool:
            if self.model.num_timesteps >= 300:
                raise KeyboardInterrupt
            return True

    out = str(tmp_path / "run")
    monkeypatch.setattr(training, "progress_callback", lambda plan: Interrupt())
    result = train(_config(out, timesteps=600))
    assert result["status"] == "interrupted" and result["timesteps"] == 300
    assert latest_checkpoint(out)[2] == 300
    assert not os.path.exists(os.path.join(out, "model.zip"))
    monkeypatch.undo()
    assert train(_config(out, timesteps=400, resume=True))["timesteps"] == 400


def test_replay_buffer_stores_the_residual_action(tmp_path) -> None:
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from smcspo_gym.envs.wrappers import ResidualAction

    config = _config(str(tmp_path / "run"))
    start = rl_evaluation.start_pose(config.env_id, config.env_kwargs)
    vec = training.vec_env(config, start)
    residuals: list[np.ndarray] = []

    class Record(BaseCallback):
        def _on_step(self) -> bool:
            residuals.append(self.locals["infos"][0]["residual"])
            return True

    model = SAC("MlpPolicy", vec, learning_starts=50, batch_size=16, seed=0, device="cpu")
    model.learn(120, callback=Record())
    wrapper = vec.envs[0].env
    assert isinstance(wrapper, ResidualAction)
    stored = model.replay_buffer.actions[:120, 0]
    assert np.all(np.abs(stored) <= 1.0)
    # What is stored is the policy's action in [-1, 1], the residual divided by its scale;
    # the total torque (tens of N*m) is not.
    np.testing.assert_allclose(stored * wrapper.scale, np.array(residuals), rtol=1e-6, atol=1e-9)
    vec.close()


def test_untrained_residual_policy_is_its_base_exactly(tmp_path) -> None:
    from stable_baselines3 import SAC

    config = _config(str(tmp_path / "run"))
    start = rl_evaluation.start_pose(config.env_id, config.env_kwargs)
    model = SAC("MlpPolicy", training.vec_env(config, start), seed=0, device="cpu")
    training.zero_initial_action(model)
    obs = np.random.default_rng(0).normal(size=(5, 21))
    action, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(action, 0.0)


def test_load_trained_errors(tmp_path) -> None:
    with pytest.raises(FileNotFoundError):
        load_trained(tmp_path / "missing.zip", "PUMA560-v0", {})
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(FileNotFoundError, match="config.json"):
        load_trained(bad, "PUMA560-v0", {})
    (bad / "config.json").write_text('{"algo": "sac", "residual": null}')
    with pytest.raises(ValueError, match="cannot read the model") as info:
        load_trained(bad / "model.zip", "PUMA560-v0", {})
    assert "\n" not in str(info.value)
    (bad / "config.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a valid run config"):
        load_trained(bad, "PUMA560-v0", {})


def test_load_trained_rejects_an_env_of_another_shape(tmp_path) -> None:
    out = str(tmp_path / "run")
    train(_config(out, timesteps=150))
    with pytest.raises(ValueError, match="shape"):
        load_trained(out, "SCARA-v0", {"episode_seconds": 0.1})


def test_pure_rl_run_and_comparison(tmp_path) -> None:
    pure = str(tmp_path / "pure")
    result = train(_config(pure, timesteps=300, residual=False))
    env, model = load_trained(pure, "PUMA560-v0", dict(SHORT))
    assert env.observation_space.shape == (12,) and env.action_space.shape == (3,)
    env.close()
    assert result["evaluation"]["sets"]["paper"]["pure_rl"] is not None
    residual = train(_config(str(tmp_path / "res"), timesteps=300, pure_rl=pure))
    sets = residual["evaluation"]["sets"]
    assert sets["held_out"]["pure_rl"] is not None and sets["held_out"]["residual"] is not None


@pytest.mark.parametrize(
    ("algo", "hyper"),
    [
        ("td3", {"learning_starts": 100, "batch_size": 32}),
        ("ppo", {"n_steps": 64, "batch_size": 32}),
    ],
)
def test_td3_and_ppo_train_save_and_load(tmp_path, algo: str, hyper: dict) -> None:
    out = str(tmp_path / algo)
    result = train(_config(out, algo=algo, timesteps=256, hyperparameters=hyper))
    assert result["status"] == "done" and result["timesteps"] == 256
    env, model = load_trained(out, "PUMA560-v0", dict(SHORT))
    assert type(model).__name__ == algo.upper()
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action.astype(np.float32))
    env.close()


def test_sigint_to_smcspo_train_saves_and_exits_130(tmp_path) -> None:
    """SIGINT inside ``model.learn`` of a long run: a checkpoint, then exit 130 at once.

    The start-up (imports, the smcspo-ff calibration) is not what is tested and took 53 s on a
    loaded machine, so it has its own generous limit; the exit after the signal has 60 s, some
    50 times what it takes (about 1 s: the checkpoint of the few transitions stored, then an
    exit that skips the interpreter's teardown). The replay buffer checkpoint holds only the
    transitions stored, not the 100 000-step allocation (36 MB).
    """
    import signal
    import subprocess
    import time

    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "smcspo_gym.cli.train",
            "--out",
            str(out),
            "--timesteps",
            "100000",
            "--hold-steps",
            "2",
            "--set",
            "episode_seconds=0.25",
            "--eval-freq",
            "0",
            "--quiet",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 600  # the start-up, on a loaded machine
        while not (out / "episodes.csv").exists():  # written from inside model.learn
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            assert time.monotonic() < deadline, "smcspo-train did not start training"
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        sent = time.monotonic()
        assert proc.wait(timeout=60) == 130
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    found = latest_checkpoint(str(out))
    assert found is not None and found[2] > 0 and found[1] is not None
    buffer = _buffer(found[1])
    # (a SIGINT between SB3's step count and its buffer's add leaves one transition out)
    assert buffer.buffer_size == 100_000 and buffer.size() in (found[2] - 1, found[2])
    # the transitions stored, a few kB each hundred, not the whole allocation
    assert os.path.getsize(found[1]) < 2_000 + 500 * found[2], os.path.getsize(found[1])
    print(f"exit {took:.1f} s after SIGINT, {found[2]} steps saved")


def test_training_episodes_draw_reference_and_payload_from_the_documented_ranges() -> None:
    config = TrainConfig()
    start = rl_evaluation.start_pose(config.env_id, {})
    env = training.RandomPayload(
        gym.make("PUMA560-v0", trajectory=training.training_trajectory(config, start)),
        *config.payload_range,
    )
    draws = []
    for seed in (0, None, None, 0):
        _, info = env.reset(seed=seed)
        traj = env.unwrapped.trajectory._current
        amplitude, omega = traj._amplitude.copy(), float(traj._omega[0])
        assert env.unwrapped.sim.payload_kg == info["payload_kg"]
        draws.append((info["payload_kg"], amplitude, 2 * np.pi / omega))
    env.close()
    for payload, amplitude, period in draws:
        assert 0.0 <= payload <= 2.0
        assert np.all((0.15 <= amplitude) & (amplitude <= 0.37))
        assert 2.5 <= period <= 6.0
    assert len({d[0] for d in draws[:3]}) == 3  # a new payload every episode
    assert draws[0][0] == draws[3][0]  # reproducible under a seed
    np.testing.assert_array_equal(draws[0][1], draws[3][1])


def test_load_trained_without_sb3_hints_at_the_rl_extra(tmp_path, monkeypatch) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "model.zip").write_bytes(b"")
    (run / "config.json").write_text('{"algo": "sac", "residual": null}')
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    with pytest.raises(ImportError, match=r'pip install "\.\[rl\]"'):
        load_trained(run, "PUMA560-v0", {})


def test_a_fresh_run_refuses_a_directory_with_checkpoints(tmp_path, capsys) -> None:
    out = str(tmp_path / "run")
    train(_config(out, timesteps=100))
    assert main(["--out", out, "--quiet", "--timesteps", "100"]) == 2
    assert "--resume" in capsys.readouterr().err


# ---------------------------------------------------------------------------- robot defaults
def test_scara_trains_end_to_end_with_its_own_defaults(tmp_path) -> None:
    import math

    from agents import SMCSPO
    from smcspo_gym.episodes import run_episode, summarise
    from smcspo_gym.rl.config import AMPLITUDE_RANGE

    out = str(tmp_path / "scara")
    argv = ["--env", "SCARA-v0", "--timesteps", "300", "--out", out, "--quiet"]
    argv += ["--hold-steps", "2", "--set", "episode_seconds=0.25", "--eval-freq", "150"]
    assert main(argv) == 0
    with open(os.path.join(out, "config.json")) as f:
        config = json.load(f)
    assert config["residual"]["scale"] == [10.0, 10.0]  # the SCARA's residual_scale
    with open(os.path.join(out, "evaluation.json")) as f:
        evaluation = json.load(f)
    paper = evaluation["references"][0]
    assert paper["shape"] == "robot default"
    assert paper["amplitude"] == [math.pi / 18] * 2 and paper["period"] == 4.0
    # held-out amplitudes: the PUMA's (0.15, 0.37) rad scaled by pi/18 / 0.34
    k = (math.pi / 18) / 0.34
    low, high = AMPLITUDE_RANGE[0] * k, AMPLITUDE_RANGE[1] * k
    assert config["amplitude_range"] == [low, high]
    for ref in evaluation["references"][1:]:
        assert all(low <= a <= high for a in ref["amplitude"])
    assert evaluation["sets"]["held_out"]["smcspo"]["completed"]
    # SMCSPO's "paper" figure is SCARA's own eq. (52) episode, not eq. (57) with A = 0.34
    env = gym.make("SCARA-v0", episode_seconds=0.25)
    trace = run_episode(env, SMCSPO.from_env(env), 0)
    env.close()
    own = summarise([trace], 0.0, samples="after").error_norm_rms
    assert evaluation["sets"]["paper"]["smcspo"]["rms_error"] == own
    env, model = load_trained(out, "SCARA-v0", {"episode_seconds": 0.25})
    assert env.action_space.shape == (2,)
    env.close()


def test_puma_defaults_keep_the_documented_ranges_exactly() -> None:
    config = TrainConfig()
    assert config.scale == (30.0, 15.0, 8.0)
    assert config.amplitude_range == (0.15, 0.37) and config.period_range == (2.5, 6.0)
    assert TrainConfig(scale=(5.0,)).scale == (5.0,)  # --scale stays an override


@pytest.mark.parametrize(
    "argv",
    [
        ["--env", "Nope-v0"],
        ["--env", "SCARA-v0", "--scale", "1,2,3"],
        ["--set", "control_hz=-5"],
        ["--pure-rl", "no-such-run"],
        ["--resume"],
    ],
)
def test_a_failed_run_leaves_no_out_folder(tmp_path, capsys, argv) -> None:
    out = tmp_path / "run"
    assert main([*argv, "--out", str(out), "--timesteps", "10", "--quiet"]) == 2
    assert capsys.readouterr().err.startswith("smcspo-train: error:")
    assert not out.exists()


def test_a_failed_run_keeps_a_folder_the_user_made(tmp_path) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    assert main(["--set", "control_hz=-5", "--out", str(out), "--quiet"]) == 2
    assert out.is_dir()


# ---------------------------------------------------------------------------- output and help
def test_every_file_of_a_run_gets_the_one_mode(tmp_path) -> None:
    from smcspo_gym.io import file_mode

    out = str(tmp_path / "run")
    train(_config(out, timesteps=300, eval_freq=150))
    modes = {}
    for folder, _, files in os.walk(out):
        for name in files:
            path = os.path.join(folder, name)
            modes[os.path.relpath(path, out)] = os.stat(path).st_mode & 0o777
    expected = {"config.json", "evaluation.json", "model.zip", "curve.csv", "episodes.csv"}
    assert expected <= set(modes)
    assert {m for m in modes.values()} == {file_mode()}, modes


def test_every_flag_has_help_text() -> None:
    from smcspo_gym.cli.train import build_parser

    parser = build_parser()
    missing = [a.dest for a in parser._actions if not a.help]
    assert missing == []
    text = parser.format_help()
    assert "pickle" in text  # the untrusted-model-file notice


def test_the_replay_buffer_checkpoint_is_sized_to_the_run(tmp_path) -> None:
    from smcspo_gym.rl.config import BUFFER_SIZE, default_hyperparameters

    assert default_hyperparameters("sac", timesteps=300)["buffer_size"] == 300
    assert default_hyperparameters("td3", timesteps=10**7)["buffer_size"] == BUFFER_SIZE
    out = str(tmp_path / "run")
    config = _config(out, timesteps=300, hyperparameters={})  # the default buffer
    train(config)
    path = latest_checkpoint(out)[1]
    buffer = _buffer(path)
    assert buffer.buffer_size == 300 and buffer.size() == 300
    # 300 transitions of 21 + 21 float32 observations and 3 actions: tens of kB, not the 72 MB
    # a 200 000-transition buffer took
    assert os.path.getsize(path) < 500_000


def test_ppo_shorter_than_one_rollout_warns_with_the_steps_it_trains(tmp_path) -> None:
    from smcspo_gym.rl.config import default_hyperparameters
    from smcspo_gym.rl.train import ppo_rollout_warning

    config = TrainConfig(algo="ppo", timesteps=300)
    message = ppo_rollout_warning(config, default_hyperparameters("ppo"))
    assert message is not None and "300 timesteps train 2048 steps" in message
    assert ppo_rollout_warning(TrainConfig(algo="ppo", timesteps=4096), {"n_steps": 2048}) is None
    assert ppo_rollout_warning(TrainConfig(algo="sac", timesteps=300), {}) is None
    out = str(tmp_path / "ppo")
    with pytest.warns(UserWarning, match="100 timesteps train 128 steps"):
        result = train(
            _config(
                out, algo="ppo", timesteps=100, hyperparameters={"n_steps": 64, "batch_size": 64}
            )
        )
    assert result["timesteps"] == 128


def test_the_old_module_paths_keep_their_public_names() -> None:
    import importlib
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        old_train = importlib.import_module("smcspo_gym.training")
        old_eval = importlib.import_module("smcspo_gym.rl_evaluation")
    for name in (
        "TrainConfig",
        "train",
        "saved_config",
        "run_config",
        "latest_checkpoint",
        "save_checkpoint",
        "default_hyperparameters",
        "residual_settings",
        "RandomPayload",
        "training_trajectory",
        "make_training_env",
        "zero_initial_action",
        "write_json",
        "CHECKPOINT_DIR",
        "PURE_RL_DIR",
        "load_trained",
    ):
        assert hasattr(old_train, name), name
    for name in (
        "EVAL_SEED",
        "EVALUATION_NAME",
        "CURVE_NAME",
        "EPISODES_NAME",
        "Reference",
        "start_pose",
        "evaluation_references",
        "policy_metrics",
        "evaluate_run",
        "summary_table",
        "plot_training_curve",
        "plot_training_curves",
        "read_csv",
    ):
        assert hasattr(old_eval, name), name


def test_resume_with_more_timesteps_grows_the_run_sized_buffer_keeping_its_transitions(
    tmp_path,
) -> None:
    out = str(tmp_path / "run")
    train(_config(out, timesteps=300, hyperparameters={"learning_starts": 100}))
    first = _buffer(latest_checkpoint(out)[1])
    assert first.buffer_size == 300 and first.full
    assert main(["--out", out, "--resume", "--timesteps", "500", "--quiet"]) == 0
    grown = _buffer(latest_checkpoint(out)[1])
    assert grown.buffer_size == 500 and grown.size() == 500
    # the first session's 300 transitions, oldest first, then the new 200
    np.testing.assert_array_equal(grown.actions[:300], first.actions)
    np.testing.assert_array_equal(grown.observations[:300], first.observations)
    assert not np.array_equal(grown.actions[300:], np.zeros_like(grown.actions[300:]))


def test_a_wrapped_replay_buffer_grows_oldest_first() -> None:
    from types import SimpleNamespace

    from stable_baselines3.common.buffers import ReplayBuffer

    from smcspo_gym.rl.checkpoints import grow_replay_buffer

    box = gym.spaces.Box(-10.0, 10.0, (1,), np.float32)
    buffer = ReplayBuffer(4, box, box, device="cpu")
    for i in range(6):  # 4 slots: transitions 2..5 remain, the next write goes to slot 2
        a = np.array([[float(i)]], dtype=np.float32)
        buffer.add(a, a, a, np.array([0.0]), np.array([False]), [{}])
    assert buffer.full and buffer.pos == 2
    model = SimpleNamespace(replay_buffer=buffer, buffer_size=4)
    assert grow_replay_buffer(model, 8)
    grown = model.replay_buffer
    assert grown.buffer_size == 8 and model.buffer_size == 8
    assert grown.pos == 4 and not grown.full and grown.size() == 4
    np.testing.assert_array_equal(grown.actions[:4, 0, 0], [2.0, 3.0, 4.0, 5.0])
    np.testing.assert_array_equal(grown.next_observations[:4, 0, 0], [2.0, 3.0, 4.0, 5.0])
    assert not grow_replay_buffer(model, 8)  # already that large


def test_a_replay_buffer_checkpoint_round_trips_as_plain_arrays(tmp_path) -> None:
    from types import SimpleNamespace

    from stable_baselines3.common.buffers import ReplayBuffer

    from smcspo_gym.rl.checkpoints import load_replay_buffer, save_replay_buffer

    obs = gym.spaces.Box(-10.0, 10.0, (2,), np.float32)
    act = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    buffer = ReplayBuffer(5, obs, act, device="cpu")
    rng = np.random.default_rng(0)
    for i in range(7):  # full, wrapped: the next write goes to slot 2
        o, o2 = rng.normal(size=(1, 2)), rng.normal(size=(1, 2))
        buffer.add(o, o2, rng.normal(size=(1, 1)), np.array([i]), np.array([i % 3 == 0]), [{}])
    path = str(tmp_path / "buffer.npz")
    save_replay_buffer(SimpleNamespace(replay_buffer=buffer), path)
    with np.load(path, allow_pickle=False) as stored:  # arrays only: nothing to unpickle
        assert all(stored[name].dtype != object for name in stored.files)
    model = SimpleNamespace(observation_space=obs, action_space=act, device="cpu")
    load_replay_buffer(model, path)
    back = model.replay_buffer
    assert (back.pos, back.full, back.buffer_size) == (2, True, 5)
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        np.testing.assert_array_equal(getattr(back, name), getattr(buffer, name))
    wrong = SimpleNamespace(observation_space=act, action_space=act, device="cpu")
    with pytest.raises(ValueError, match="does not fit the model: observations"):
        load_replay_buffer(wrong, path)


class _Planted:
    """A pickle that writes a file when it is loaded: what a planted buffer could do."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_resume_never_unpickles_a_replay_buffer(tmp_path, capsys) -> None:
    import pickle

    out = tmp_path / "run"
    train(_config(str(out), timesteps=300))
    checkpoints = out / "checkpoints"
    for written in checkpoints.glob("replay_buffer_300_steps.*"):
        written.unlink()
    # A pickled buffer where an earlier version wrote one: refused, never loaded.
    marker = tmp_path / "code-ran"
    (checkpoints / "replay_buffer_300_steps.pkl").write_bytes(pickle.dumps(_Planted(str(marker))))
    try:
        code = main(["--out", str(out), "--resume", "--timesteps", "400", "--quiet"])
    finally:
        assert not marker.exists(), "resume unpickled the planted buffer: its code ran"
    assert code == 2
    err = capsys.readouterr().err
    assert "is a pickle" in err and "not loaded" in err
    # An .npz holding a pickled object array: numpy refuses it without running it.
    np.savez(
        checkpoints / "replay_buffer_300_steps.npz",
        observations=np.array([_Planted(str(marker))], dtype=object),
    )
    assert main(["--out", str(out), "--resume", "--timesteps", "400", "--quiet"]) == 2
    assert "cannot read the replay buffer" in capsys.readouterr().err
    assert not marker.exists()
    # What --help says.
    from smcspo_gym.cli.train import build_parser

    help_text = " ".join(build_parser().format_help().split())
    assert (
        "without unpickling" in help_text
        and "pickled buffer of an earlier version is refused" in help_text
    )


def test_tensorboard_flag_writes_sb3s_own_event_files_to_the_folder_given(tmp_path) -> None:
    pytest.importorskip("tensorboard")
    out, logs = tmp_path / "run", tmp_path / "tb"
    argv = ["--env", "SCARA-v0", "--timesteps", "200", "--out", str(out), "--quiet"]
    argv += ["--hold-steps", "2", "--set", "episode_seconds=0.1", "--eval-freq", "0"]
    assert main([*argv, "--tensorboard", str(logs)]) == 0
    events = list(logs.rglob("events.out.tfevents.*"))
    assert events and all(e.stat().st_size > 0 for e in events)
    assert not (out / "tensorboard").exists()
    with open(out / "config.json") as f:
        assert "tensorboard" not in json.load(f)  # where logs go is not a training setting


def test_tensorboard_folder_needs_the_package(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "tensorboard" else real(name)
    )
    with pytest.raises(ImportError, match="pip install tensorboard"):
        training.tensorboard_folder(TrainConfig(tensorboard="logs"))
    assert training.tensorboard_folder(TrainConfig(out="run")) is None


@pytest.mark.parametrize(
    ("base", "obs_size", "velocity"),
    [("smc", 5 * 2, True), ("adrc", 4 * 2, False), ("tests.byo_agents:sb3_adrc", 4 * 2, False)],
)
def test_a_residual_learns_on_top_of_any_base(tmp_path, base: str, obs_size: int, velocity: bool):
    out = tmp_path / base.replace(":", "-")
    argv = ["--env", "SCARA-v0", "--timesteps", "120", "--out", str(out), "--quiet"]
    argv += ["--hold-steps", "2", "--set", "episode_seconds=0.1", "--eval-freq", "0"]
    assert main([*argv, "--base", base]) == 0
    with open(out / "config.json") as f:
        config = json.load(f)
    assert config["residual"]["base"] == base
    assert config["env_kwargs"].get("velocity_sensor", False) is velocity
    env, policy = load_trained(str(out / "model.zip"), "SCARA-v0")
    try:
        wrapper = env
        while not hasattr(wrapper, "base"):
            wrapper = wrapper.env
        expected = {"smc": "SMC", "adrc": "CTM"}.get(base)
        assert expected is None or type(wrapper.base).__name__ == expected
        assert wrapper.env_obs_size == obs_size
        obs, _ = env.reset(seed=0)
        action, _ = policy.predict(obs, deterministic=True)
        assert env.step(action)[0].shape == obs.shape
    finally:
        env.close()


def test_an_unknown_base_is_refused_naming_it(tmp_path) -> None:
    out = tmp_path / "bad"
    assert main(["--base", "pid", "--out", str(out), "--timesteps", "10", "--quiet"]) == 2
    assert not out.exists()
    with pytest.raises(ValueError, match="unknown observer 'nope' in base 'smc:nope'"):
        TrainConfig(base="smc:nope")
    assert TrainConfig(base="SMCSPO").base == "smcspo"  # the name in configs before 0.2


def test_a_residual_on_smcspo_ff_records_its_calibration_and_is_rebuilt_from_it(tmp_path) -> None:
    out = tmp_path / "ff"
    argv = ["--env", "SCARA-v0", "--timesteps", "120", "--out", str(out), "--quiet"]
    argv += ["--hold-steps", "2", "--set", "episode_seconds=0.1", "--set", "coulomb_friction=2.0"]
    assert main([*argv, "--eval-freq", "0", "--base", "smcspo-ff"]) == 0
    with open(out / "config.json") as f:
        config = json.load(f)
    levels = np.array(config["residual"]["base_kwargs"]["levels"])
    assert levels.shape == (2, 2) and np.all(levels[:, 0] > 1.0) and np.all(levels[:, 1] < -1.0)
    env, _ = load_trained(str(out / "model.zip"), "SCARA-v0", {"coulomb_friction": 2.0})
    try:
        wrapper = env
        while not hasattr(wrapper, "base"):
            wrapper = wrapper.env
        np.testing.assert_array_equal(wrapper.base.levels, levels)  # not calibrated again
    finally:
        env.close()


# ---------------------------------------------------------------------------- issue 19
def test_out_that_is_a_file_is_refused_before_any_work(tmp_path, capsys, monkeypatch) -> None:
    from smcspo_gym.rl import bases

    def no_calibration(*args: object, **kwargs: object) -> None:
        raise AssertionError("the calibration ran before --out was checked")

    monkeypatch.setattr(bases, "base_kwargs", no_calibration)
    path = tmp_path / "afile"
    path.write_text("mine")
    for extra in ([], ["--resume"]):
        assert main(["--out", str(path), "--quiet", "--timesteps", "10", *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("smcspo-train: error: --out") and "\n" not in err
        assert "not a folder" in err
    assert path.read_text() == "mine"


def test_a_run_no_longer_than_learning_starts_warns_that_it_trains_nothing(tmp_path) -> None:
    from smcspo_gym.cli.train import build_parser
    from smcspo_gym.rl.config import default_hyperparameters

    starts = default_hyperparameters("sac")["learning_starts"]
    assert "learning_starts" in build_parser().format_help() and str(starts) in (
        build_parser().format_help()
    )
    hyper = {"learning_starts": 300, "batch_size": 32, "buffer_size": 5_000}
    with pytest.warns(UserWarning, match=r"learning_starts = 300.*--timesteps 300 trains nothing"):
        train(_config(str(tmp_path / "short"), timesteps=300, hyperparameters=hyper))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # 301 steps take one gradient step
        train(_config(str(tmp_path / "long"), timesteps=301, hyperparameters=hyper))
