"""smcspo-train --protocol track-v1: training seeds apart from evaluation seeds, the episodes
drawn from the protocol's cells, and a tiny run on each arm scored by smcspo-score --quick."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from smcspo_gym.benchmark import PROTOCOLS, QUICK, TRACK_V1  # noqa: E402
from smcspo_gym.benchmark.entry import read_entry  # noqa: E402
from smcspo_gym.benchmark.references import draw_reference  # noqa: E402
from smcspo_gym.benchmark.runner import check_entry  # noqa: E402
from smcspo_gym.benchmark.track_v1 import TRAINING_SEEDS  # noqa: E402
from smcspo_gym.benchmark.training import ProtocolEpisodes, training_draw  # noqa: E402
from smcspo_gym.cli.score import main as score_main  # noqa: E402
from smcspo_gym.cli.train import main as train_main  # noqa: E402

ARMS = ("SCARA-v0", "PUMA560-v0", "Panda-v0")
#: A tiny run: 32 agent steps, evaluation episodes of 0.5 s, no learning curve.
TINY = ["--timesteps", "32", "--eval-freq", "0", "--set", "episode_seconds=0.5", "--quiet"]


def test_training_seeds_never_meet_any_protocols_evaluation_seeds() -> None:
    for proto in (*PROTOCOLS.values(), QUICK):
        assert proto.seeds, proto.version
        assert not set(proto.seeds) & set(TRAINING_SEEDS[:1000]), proto.version
        assert all(s not in TRAINING_SEEDS for s in proto.seeds), proto.version
    rng = np.random.default_rng(0)
    draws = [training_draw(TRACK_V1, rng) for _ in range(500)]
    seeds = {seed for _, _, seed in draws}
    assert all(seed in TRAINING_SEEDS for seed in seeds)
    assert seeds.isdisjoint(TRACK_V1.seeds)
    # every condition and family is drawn
    assert {c for c, _, _ in draws} == {c.name for c in TRACK_V1.conditions}
    assert {f for _, f, _ in draws} == {r.name for r in TRACK_V1.references}


def test_a_training_episode_is_the_drawn_cell_of_the_protocol() -> None:
    env = ProtocolEpisodes(TRACK_V1, "PUMA560-v0", {"episode_seconds": 6.0})
    try:
        seen = set()
        for k in range(12):
            _, info = env.reset(seed=100 if k == 0 else None)
            condition, family, seed = info["protocol_draw"]
            seen.add(condition)
            base = env.unwrapped
            options = TRACK_V1.env_options("PUMA560-v0", condition)
            assert base.payload_kg == pytest.approx(options.get("payload_kg", 0.0))
            for name in ("measurement_delay", "actuator_time_constant", "encoder_noise"):
                if name in options:
                    assert getattr(base.options, name) == options[name], (condition, name)
            assert base.options.episode_seconds == 6.0
            start = np.asarray(base.spec_robot.reference()(0.0)[0], float)
            expected = draw_reference(
                TRACK_V1, "PUMA560-v0", family, seed, start, base.sim.lower, base.sim.upper
            )
            if expected is None:
                expected = base.spec_robot.reference()
            for t in (0.3, 2.1, 4.7):
                np.testing.assert_array_equal(base.trajectory(t)[0], expected(t)[0])
        assert len(seen) >= 3  # conditions change between episodes
    finally:
        env.close()


def test_protocol_draws_repeat_with_the_seed() -> None:
    def draws(seed: int) -> list:
        env = ProtocolEpisodes(TRACK_V1, "SCARA-v0", {})
        try:
            return [env.reset(seed=seed if k == 0 else None)[1]["protocol_draw"] for k in range(5)]
        finally:
            env.close()

    assert draws(3) == draws(3)
    assert draws(3) != draws(4)


@pytest.mark.parametrize("env_id", ARMS)
def test_a_tiny_protocol_run_on_each_arm_scores_with_smcspo_score_quick(
    env_id: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code = train_main(["--protocol", "track-v1", "--env", env_id, "--out", str(out), *TINY])
    assert code == 0
    assert "trains nothing" in capsys.readouterr().err  # 32 steps: the base alone, said
    config = json.loads((out / "config.json").read_text())
    assert config["protocol"] == "track-v1"
    assert config["training_episodes"]["arm"] == env_id
    assert config["training_episodes"]["evaluation_seeds"] == list(TRACK_V1.seeds)
    entry = tmp_path / "entry"
    assert (
        score_main(
            ["run", f"residual:{out}", "--quick", "--workers", "0", "--out", str(entry), "--quiet"]
        )
        == 0
    )
    manifest, rows = read_entry(entry)  # both validated against the schemas
    assert manifest["arms"] == [env_id]
    assert manifest["complete"] and len(rows) == manifest["episodes_planned"] == 8
    assert {r["arm"] for r in rows} == {env_id}
    training = manifest["training"]
    assert training["protocol"] == "track-v1"
    budget = training["budget"]
    assert budget["timesteps_trained"] == 32
    assert budget["cpu_seconds"] > 0 and budget["wall_seconds"] > 0
    assert budget["machine"]["cores"] >= 1
    assert check_entry(entry, sample=1, seed=0) == []  # it reproduces, on its own arm


def test_a_protocol_run_resumes_with_its_protocol_and_adds_a_budget_session(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    first = ["--protocol", "track-v1", "--env", "SCARA-v0", "--out", str(out)]
    assert train_main([*first, "--checkpoint-freq", "16", *TINY]) == 0
    assert train_main(["--out", str(out), "--resume", "--timesteps", "48", "--quiet"]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["protocol"] == "track-v1" and config["timesteps"] == 48
    budget = json.loads((out / "budget.json").read_text())
    assert [(s["start_timesteps"], s["end_timesteps"]) for s in budget["sessions"]] == [
        (0, 32),
        (32, 48),
    ]
    assert budget["timesteps"] == 48
    assert budget["cpu_s"] == pytest.approx(sum(s["cpu_s"] for s in budget["sessions"]), abs=2e-3)


def test_an_unknown_protocol_is_refused_before_anything_is_written(tmp_path: Path) -> None:
    from smcspo_gym.rl.config import TrainConfig
    from smcspo_gym.rl.train import train

    with pytest.raises(ValueError, match="unknown training protocol 'track-v9'"):
        train(TrainConfig(protocol="track-v9", out=str(tmp_path / "run"), verbose=False))
    assert not (tmp_path / "run").exists()


def test_a_base_at_twice_lambda_d_has_twice_the_papers_bandwidth() -> None:
    import gymnasium as gym

    from agents import SMCSPO
    from smcspo_gym.rl.bases import build_base

    env = gym.make("smcspo_gym:PUMA560-v0")
    try:
        paper = np.asarray(SMCSPO.from_env(env).lambda_d, float)
        for name, own in (
            ("smcspo", {}),
            ("smcspo-ff", {"levels": [[1, -1]] * 3}),
            ("smc:eso", {}),
        ):
            base = build_base(name, env, lambda_scale=2.0, **own)
            np.testing.assert_allclose(np.asarray(base.lambda_d, float), 2.0 * paper)
        with pytest.raises(ValueError, match="lambda_d scale"):
            build_base("tests.byo_agents:sb3_adrc", env, lambda_scale=2.0)
    finally:
        env.close()


def test_bad_protocol_options_are_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "run")
    assert train_main(["--protocol", "track-v9", "--out", out]) == 2
    assert "invalid choice: 'track-v9'" in capsys.readouterr().err
    assert train_main(["--base-lambda-scale", "0", "--out", out]) == 2
    assert "expected a number > 0, got '0'" in capsys.readouterr().err
    assert train_main(["--base-lambda-scale", "2", "--no-residual", "--out", out]) == 2
    assert "pure RL has no base" in capsys.readouterr().err
    args = ["--base-lambda-scale", "2", "--base", "tests.byo_agents:sb3_adrc", "--out", out]
    assert train_main(args) == 2
    assert "not on 'tests.byo_agents:sb3_adrc'" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
