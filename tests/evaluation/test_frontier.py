"""The classical frontier (issue 21): the Pareto front by hand, and the suite on short episodes."""

from __future__ import annotations

import csv
import json
import math

import pytest

import smcspo_gym  # noqa: F401 - registers the envs
from smcspo_gym.cli.evaluate import main
from smcspo_gym.evaluation import frontier as F

# (activity, error): A (1, 5), B (2, 3), C (2, 4) is beaten by B, D (3, 3) ties B's error at a
# higher activity (beaten), E (4, 1), F (0.5, 9), G (5, 2) beaten by E, H (inf, 0) not finite.
POINTS = [(1, 5), (2, 3), (2, 4), (3, 3), (4, 1), (0.5, 9), (5, 2), (math.inf, 0)]


def test_pareto_front_by_hand() -> None:
    assert F.pareto_front(POINTS) == [5, 0, 1, 4]  # F, A, B, E by increasing activity
    assert F.pareto_front([(1, 1), (1, 1)]) == [0]  # of identical points the first
    assert F.pareto_front([]) == []


def test_frontier_error_is_the_best_error_at_that_activity_or_less() -> None:
    assert F.frontier_error(POINTS, 0.4) == math.inf  # nothing that calm
    assert F.frontier_error(POINTS, 0.5) == 9
    assert F.frontier_error(POINTS, 1.9) == 5
    assert F.frontier_error(POINTS, 3.5) == 3
    assert F.frontier_error(POINTS, 100.0) == 1


def test_the_agents_are_every_law_on_every_observer_tuning_and_lambda() -> None:
    agents = F.classical_agents()
    names = {(a.name, a.tuning, a.lambda_scale) for a in agents}
    for scale in F.LAMBDA_SCALES:
        assert ("smcspo", None, scale) in names and ("smcspo-so", None, scale) in names
        assert ("smc", None, scale) in names and ("ctm", None, scale) in names
        for law in ("smc", "ctm"):
            for ob in ("so", "spo", "eso", "dob", "tde", "hgo", "levant", "kalman"):
                for tuning in ("poles", "bandwidth"):
                    label = "adrc" if (law, ob) == ("ctm", "eso") else f"{law}:{ob}"
                    expected = not (ob == "levant" and tuning == "bandwidth")
                    assert ((label, tuning, scale) in names) == expected, (label, tuning, scale)
    assert ("smcspo-ff", None, 1.0) in names
    # 3 factors x (2 SMCSPO + 2 x (1 tachometer + 8 x 2 - 1)) + smcspo-ff
    assert len(agents) == len(names) == 3 * (2 + 2 * 16) + 1


SHORT = F.FrontierCondition(
    "PUMA short",
    "PUMA560-v0",
    {"coulomb_friction": True, "episode_seconds": 0.2},
    window_start=0.05,
)


def test_a_short_suite_marks_the_front_and_draws_extras_beside_it(tmp_path) -> None:
    agents = [
        F.FrontierAgent("smcspo", "spo", None, 1.0),
        F.FrontierAgent("ctm", "tde", "poles", 1.0),
        F.FrontierAgent("ctm", "tde", "poles", 0.5),
        F.FrontierAgent("smc", None, None, 1.0),
        F.FrontierAgent("smcspo-ff", "spo", None, 1.0),
    ]
    result = F.run_frontier([SHORT], agents, extra=["ctm:tde"], seeds=[0])
    rows = {r["agent"]: r for r in result.rows}
    assert list(rows) == [
        "smcspo x1",
        "ctm:tde poles x1",
        "ctm:tde poles x0.5",
        "smc x1",
        "smcspo-ff",
        "ctm:tde",
    ]
    # the extra agent, built as smcspo-eval builds "ctm:tde", is the classical point exactly
    extra, same = rows["ctm:tde"], rows["ctm:tde poles x1"]
    assert not extra["classical"] and not extra["on_front"]
    assert extra["error_norm_rms"] == same["error_norm_rms"]
    assert extra["torque_step_norm_rms"] == same["torque_step_norm_rms"]
    classical = [r for r in result.rows if r["classical"]]
    points = [(r["torque_step_norm_rms"], r["error_norm_rms"]) for r in classical]
    front = {classical[i]["agent"] for i in F.pareto_front(points)}
    assert front == {r["agent"] for r in classical if r["on_front"]} and front
    for r in result.rows:
        assert r["frontier_error"] == F.frontier_error(points, r["torque_step_norm_rms"])
        assert r["error_norm_rms"] > 0 and r["torque_step_norm_rms"] > 0
    # tde tracks tighter than SMCSPO and moves the torque more, on this plant too
    assert same["error_norm_rms"] < rows["smcspo x1"]["error_norm_rms"]
    assert same["torque_step_norm_rms"] > rows["smcspo x1"]["torque_step_norm_rms"]
    assert result.cpu_seconds > 0
    files = F.write_frontier(result, tmp_path)
    assert {p.name for p in files} == {
        "frontier.json",
        "frontier.csv",
        "frontier.md",
        "frontier.png",
    }
    doc = json.loads((tmp_path / "frontier.json").read_text())
    assert len(doc["rows"]) == 6 and doc["cpu_seconds"] >= 0
    table = list(csv.DictReader((tmp_path / "frontier.csv").open()))
    assert [r["agent"] for r in table] == list(rows)
    assert "beyond the frontier" in (tmp_path / "frontier.md").read_text()


def test_held_out_references_pool_as_the_rl_evaluation_does() -> None:
    pytest.importorskip("stable_baselines3")
    from smcspo_gym.cli.evaluate import frontier_conditions
    from smcspo_gym.rl import evaluate as rl

    options = {"episode_seconds": 0.2}
    (condition,) = frontier_conditions("held-out", options, 1.0)
    assert len(condition.references) == 5 and condition.samples == "after"
    result = F.run_frontier([condition], [F.FrontierAgent("smcspo", "spo", None, 1.0)], seeds=[0])
    (row,) = result.rows
    start = rl.start_pose("PUMA560-v0", options)
    refs = rl.evaluation_references(
        rl.robot_reference("PUMA560-v0", 3), 3, *F_ranges(), (0.0, 2.0)
    )[1:]
    per_ref = [rl.policy_metrics("PUMA560-v0", options, r, start, 0) for r in refs]
    pooled = rl._pooled(per_ref)
    assert row["error_norm_rms"] == pytest.approx(pooled["rms_error"], rel=1e-12)
    assert row["torque_step_norm_rms"] == pytest.approx(pooled["rms_torque_step"], rel=1e-12)


def F_ranges() -> tuple[tuple[float, float], tuple[float, float]]:
    from smcspo_gym.rl.config import robot_defaults

    d = robot_defaults("PUMA560-v0")
    return d["amplitude_range"], d["period_range"]


def test_the_cli_refuses_references_without_the_frontier_suite(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--references", "held-out", "--out", "/nonexistent/never"])
    assert exc.value.code == 2
    assert "--references is for --suite frontier" in capsys.readouterr().err


def test_the_cli_refuses_a_bad_extra_agent_before_any_episode(tmp_path, capsys) -> None:
    code = main(["--suite", "frontier", "--agents", "nonsense", "--out", str(tmp_path / "f")])
    assert code == 2
    assert "unknown agent" in capsys.readouterr().err
    assert not (tmp_path / "f").exists()


@pytest.mark.slow
def test_the_whole_suite_from_the_command_line_on_short_episodes(tmp_path) -> None:
    out = tmp_path / "frontier"
    code = main(
        [
            "--suite",
            "frontier",
            "--set",
            "episode_seconds=0.3",
            "--window-start",
            "0.1",
            "--out",
            str(out),
            "--quiet",
            "--agents",
            "smcspo",
        ]
    )
    assert code == 0
    doc = json.loads((out / "frontier.json").read_text())
    labels = [c["label"] for c in doc["conditions"]]
    assert labels == ["PUMA560-v0, Corke Coulomb", "SCARA-v0"]
    assert len(doc["rows"]) == 2 * (len(F.classical_agents()) + 1)
    assert (out / "frontier.png").stat().st_size > 0


def test_the_cli_refuses_an_unknown_classical_label(tmp_path, capsys) -> None:
    code = main(["--suite", "frontier", "--classical", "ctm:tde x9", "--out", str(tmp_path / "f")])
    assert code == 2
    assert "unknown classical agent 'ctm:tde x9'" in capsys.readouterr().err


@pytest.mark.slow
def test_workers_give_the_same_rows_in_the_same_order() -> None:
    agents = [
        F.FrontierAgent("smcspo", "spo", None, 1.0),
        F.FrontierAgent("ctm", "tde", "poles", 1.0),
        F.FrontierAgent("smc", None, None, 2.0),
    ]
    one = F.run_frontier([SHORT], agents, seeds=[0])
    two = F.run_frontier([SHORT], agents, seeds=[0], workers=2)
    assert one.rows == two.rows
    assert two.cpu_seconds > 0
    with pytest.raises(ValueError, match="workers"):
        F.run_frontier([SHORT], agents, workers=0)


# ------------------------------------------------------------------- trained extras (issue 21)
class _ZeroResidual:
    """An SB3-style predictor whose residual is always zero (3 joints: PUMA560-v0)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        import numpy as np

        return np.zeros(3), state


def _stub_run(tmp_path, env_id: str):
    """A run folder as smcspo-train writes it, for ``env_id``, with a stub model file."""
    model = tmp_path / "model.zip"
    model.write_bytes(b"stub")
    config = {"env_id": env_id, "algo": "sac", "residual": {"base": "smcspo"}}
    (tmp_path / "config.json").write_text(json.dumps(config))
    return model


def test_a_trained_extra_runs_only_on_the_env_it_was_trained_on(tmp_path, monkeypatch) -> None:
    import gymnasium as gym

    from smcspo_gym.envs.wrappers import ResidualAction
    from smcspo_gym.rl import policies

    model = _stub_run(tmp_path, "PUMA560-v0")

    def fake_load(path, env_id, env_kwargs=None):
        # as the real loader: a PUMA560-v0 policy has no action space on another env
        if env_id != "PUMA560-v0":
            raise ValueError(f"{path} was trained on PUMA560-v0 with an action_space of shape")
        env = ResidualAction(gym.make(env_id, **(env_kwargs or {})), scale=1.0, hold_steps=10)
        return env, _ZeroResidual()

    monkeypatch.setattr(policies, "load_trained", fake_load)
    scara = F.FrontierCondition(
        "SCARA short", "SCARA-v0", {"episode_seconds": 0.2}, window_start=0.05
    )
    agents = [F.FrontierAgent("smcspo", "spo", None, 1.0)]
    result = F.run_frontier([SHORT, scara], agents, extra=[f"residual:{model}"], seeds=[0])
    panels = {
        label: [r["agent"] for r in result.panel(label)] for label in ("PUMA short", "SCARA short")
    }
    assert panels == {
        "PUMA short": ["smcspo x1", f"residual:{model}"],
        "SCARA short": ["smcspo x1"],
    }
    # a zero residual on SMCSPO is SMCSPO: the point is the base's, measured alike
    base, residual = result.panel("PUMA short")
    assert residual["error_norm_rms"] == pytest.approx(base["error_norm_rms"], rel=1e-12)
    assert residual["torque_step_norm_rms"] == pytest.approx(
        base["torque_step_norm_rms"], rel=1e-12
    )


def test_a_trained_extra_for_none_of_the_conditions_fails_before_any_episode(
    tmp_path, capsys
) -> None:
    model = _stub_run(tmp_path, "PUMA560-v0")
    scara = F.FrontierCondition("SCARA short", "SCARA-v0", {"episode_seconds": 0.2})
    with pytest.raises(
        ValueError, match="trained on PUMA560-v0; the frontier's conditions run SCARA-v0"
    ):
        F.run_frontier([scara], [], extra=[f"residual:{model}"])
    # from the command line (the default conditions run PUMA560-v0 and SCARA-v0): one line,
    # exit 2, nothing written
    (tmp_path / "panda").mkdir()
    panda = _stub_run(tmp_path / "panda", "Panda-v0")
    out = tmp_path / "f"
    code = main(["--suite", "frontier", "--agents", f"residual:{panda}", "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert "trained on Panda-v0; the frontier's conditions run PUMA560-v0, SCARA-v0" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()
