"""The paper's qualitative claims, asserted on results computed by smcspo-eval.

- Sec. 9: without Coulomb friction (the paper's Assumption 1), SMCSPO's RMS tracking-error norm
  is at least 8 times smaller than SMC's and CTM's on the PUMA (the paper says an order of
  magnitude; a prototype measured about 10.6), and SMC and CTM agree within 20 %.
- Secs. 6-7: the crossovers of eqs. (45)/(46) and (48)/(50) at about 0.4 and 0.1 lambda_d.
- Sec. 8: eqs. (45) and (48), fed with the recorded perturbation, predict x2~ and s on SCARA.
- Every claim's verdict, on synthetic records driven to either side of its threshold, so that
  a changed threshold or comparison in claims.py fails a test.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from smcspo_gym import evaluation
from smcspo_gym.cli.evaluate import main
from smcspo_gym.evaluation import claims
from smcspo_gym.evaluation.records import (
    AgentSpec,
    Condition,
    Evaluation,
    Run,
    Summary,
    Table,
    Trace,
)


def run_eval(args: list[str], out: Path) -> dict[str, Any]:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main([*args, "--quiet", "--no-figures", "--no-claims", "--out", str(out)])
    assert code == 0
    return json.loads((out / "results.json").read_text())


@pytest.mark.slow
def test_order_of_magnitude_without_coulomb_friction(tmp_path: Path) -> None:
    doc = run_eval(
        [
            "--env",
            "PUMA560-v0",
            "--agents",
            "smcspo",
            "smc",
            "ctm",
            "--nominal",
            "paper",
            "--set",
            "coulomb_friction=false",
        ],
        tmp_path,
    )
    entry = doc["envs"]["PUMA560-v0"]
    assert entry["episode_seconds"] == 8.0 and entry["options"]["coulomb_friction"] is False
    agents = entry["agents"]
    assert agents["smc"]["ratio_vs_smcspo"] >= 8.0
    assert agents["ctm"]["ratio_vs_smcspo"] >= 8.0
    smc, ctm = agents["smc"]["error_norm_rms"], agents["ctm"]["error_norm_rms"]
    assert abs(smc - ctm) <= 0.2 * min(smc, ctm)


def test_analytic_crossovers() -> None:
    by_id = {c.id: c for c in claims.analytic_claims()}
    spo = by_id["spo_vs_so/analytic"]
    # |45| = |46| where x^2 (9 + 3x^2 + x^4) = (1 + x^2)^3, i.e. x = omega/lambda_d = 1/sqrt(6).
    assert spo.values["crossover_omega_over_lambda"] == pytest.approx(1 / math.sqrt(6), rel=1e-6)
    assert spo.reproduced
    smc = by_id["smcspo_vs_smc/analytic"]
    # |48| = |50| where 97 x^2 + 2 x^4 = 1.
    x2 = (-97 + math.sqrt(97**2 + 8)) / 4
    assert smc.values["crossover_omega_over_lambda"] == pytest.approx(math.sqrt(x2), rel=1e-6)


def test_section8_predictions_on_scara() -> None:
    ev = evaluation.evaluate(
        ["SCARA-v0"],
        ["smcspo"],
        options={"episode_seconds": 1.0},
        window_start=0.5,
        claims=False,
    )
    run = ev.find("SCARA-v0", "smcspo")
    assert run is not None
    mismatch = claims.prediction_mismatch(ev.traces(run)[0], 0.5)
    assert mismatch["x2"].max() < 0.02
    assert mismatch["s"].max() < 0.02


# ------------------------------------------------------------- verdicts on synthetic records
# Each claim's verdict is driven to either side of its threshold by records made here, so that a
# changed threshold or comparison fails a test. The thresholds are written out as the paper's
# figures or our documented ones: 10x, 20 %, |mean|/RMS 0.3, 0.4 +- 0.05 and 0.1 +- 0.02
# lambda_d, 10 +- 2.5 dB, 5 % mismatch, 0.5 s.
PUMA = Condition.of("PUMA560-v0")
SCARA = Condition.of("SCARA-v0")
DT = 0.125  # a binary fraction: sample times and lags are exact
#: The largest gap of |48| over |50|, dB, from the transfer functions (about 11.8 dB).
GAP_DB = float(
    np.max(
        20
        * np.log10(
            claims.magnitude(claims.tf_smcspo_sliding(1.0), np.logspace(-1, 2, 600))
            / claims.magnitude(claims.tf_smc_sliding(1.0), np.logspace(-1, 2, 600))
        )
    )
)


def _summary(n: int = 3, **values: Any) -> Summary:
    fields: dict[str, Any] = {
        "rms_error": np.ones(n),
        "max_error": np.ones(n),
        "mean_error": np.zeros(n),
        "rms_torque": np.ones(n),
        "rms_torque_step": np.ones(n),
        "error_norm_rms": 1.0,
        "velocity_error_rms": np.ones(n),
        "samples": 100,
        "failures": (),
    }
    fields.update(
        {k: np.asarray(v, float) if isinstance(v, list) else v for k, v in values.items()}
    )
    return Summary(**fields)


def _trace(n: int = 3, steps: int = 64, dt: float = DT, **arrays: np.ndarray) -> Trace:
    t = np.arange(steps) * dt
    rng = np.random.default_rng(1)
    fields: dict[str, Any] = {
        "time": t,
        "q": np.zeros((steps, n)),
        "qd": np.zeros((steps, n)),
        "q_ref": np.zeros((steps, n)),
        "qd_ref": np.ones((steps, n)),
        "torque": np.zeros((steps, n)),
        "perturbation": rng.normal(size=(steps, n)),
        "qd_hat": rng.normal(size=(steps, n)),
        "s_hat": np.zeros((steps, n)),
        "lambda_d": np.full(n, 2.0),
        "seed": 0,
    }
    fields.update(arrays)
    return Trace(**fields)


def _joints(run: Run) -> int:
    return 2 if run.condition.env_id == "SCARA-v0" else 3


class _ByRun(dict):  # type: ignore[type-arg]
    """Records by run; a run not set gets a default record, so every claim can be computed."""

    def __init__(self, default: Callable[[Run], Any]) -> None:
        super().__init__()
        self.default = default

    def __missing__(self, run: Run) -> Any:
        return self.default(run)


class _Records:
    """A runner stand-in: the summaries and traces an :class:`Evaluation` reads."""

    def __init__(self) -> None:
        self.summaries = _ByRun(lambda run: _summary(_joints(run)))
        self.traces = _ByRun(lambda run: [_trace(_joints(run))])

    def sensing(self, run: Run) -> str:
        return "encoder"


def _evaluation(records: _Records, window_start: float = 0.0) -> Evaluation:
    return Evaluation(
        tables=[Table(PUMA, "paper", []), Table(SCARA, "paper", [])],
        claims=[],
        runner=records,
        env_info={},
        seeds=[0],
        window_start=window_start,
        agents=[],
    )


def _run(agent: str, condition: Condition = PUMA) -> Run:
    return Run(condition, AgentSpec(agent), "paper")


def _verdict(records: _Records, claim_id: str, window_start: float = 0.0) -> bool | None:
    by_id = {c.id: c for c in claims.paper_claims(_evaluation(records, window_start))}
    return by_id[claim_id].reproduced


COULOMB = claims.COULOMB_LEVELS


def _levels() -> dict[str, Condition]:
    return {name: PUMA.with_options(coulomb_friction=v) for name, (v, _) in COULOMB.items()}


@pytest.mark.parametrize(
    ("smc", "ctm", "reproduced"),
    [(10.0, 10.0, True), (10.0, 25.0, True), (9.99, 25.0, False), (25.0, 9.99, False)],
)
def test_order_of_magnitude_verdict_is_at_least_ten_times_on_both(
    smc: float, ctm: float, reproduced: bool
) -> None:
    for name, cond in _levels().items():
        records = _Records()
        records.summaries[_run("smcspo", cond)] = _summary(error_norm_rms=0.5)
        records.summaries[_run("smc", cond)] = _summary(error_norm_rms=0.5 * smc)
        records.summaries[_run("ctm", cond)] = _summary(error_norm_rms=0.5 * ctm)
        claim = {c.id: c for c in claims.paper_claims(_evaluation(records))}[
            f"order_of_magnitude/{name}/paper"
        ]
        assert claim.reproduced is reproduced
        assert claim.values["ratio_vs_smc"] == pytest.approx(smc)
        assert claim.values["ratio_vs_ctm"] == pytest.approx(ctm)


@pytest.mark.parametrize(("difference", "reproduced"), [(0.199, True), (0.201, False)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("level", list(COULOMB))
def test_smc_equals_ctm_verdict_is_the_worst_level_within_20_percent(
    difference: float, reproduced: bool, sign: float, level: str
) -> None:
    """``|SMC - CTM| / CTM <= 0.2`` at every Coulomb level, SMC above or below CTM."""
    records = _Records()
    for name, cond in _levels().items():
        records.summaries[_run("ctm", cond)] = _summary(error_norm_rms=2.0)
        # SMC off by the difference at one level, by a harmless 1 % the other way elsewhere
        gap = sign * difference if name == level else -sign * 0.01
        records.summaries[_run("smc", cond)] = _summary(error_norm_rms=2.0 * (1 + gap))
    assert _verdict(records, "smc_equals_ctm") is reproduced


@pytest.mark.parametrize(
    ("fraction", "offset", "no_offset"),
    [(0.3, True, False), (0.299, False, True), (0.301, True, False)],
)
def test_dc_offset_verdicts_split_at_a_mean_of_0_3_rms(
    fraction: float, offset: bool, no_offset: bool
) -> None:
    """``|mean| / RMS >= 0.3`` on every joint is an offset; below it on every joint, none."""
    assert claims.DC_OFFSET_FRACTION == 0.3
    records = _Records()
    for agent in ("smcspo", "smc", "ctm"):
        # the other joints far from the threshold, on the verdict's side of it
        far = 0.9 if offset else 0.05
        mean = [-fraction * 2.0, far * 2.0, far * 2.0]
        records.summaries[_run(agent)] = _summary(mean_error=mean, rms_error=[2.0, 2.0, 2.0])
    assert _verdict(records, "dc_offset/smc_ctm") is offset
    assert _verdict(records, "dc_offset/smcspo") is no_offset


def test_an_smcspo_error_at_the_threshold_on_one_joint_counts_as_an_offset() -> None:
    records = _Records()
    records.summaries[_run("smcspo")] = _summary(mean_error=[0.6, 0.1, 0.1], rms_error=[2.0] * 3)
    assert _verdict(records, "dc_offset/smcspo") is False
    records.summaries[_run("smcspo")] = _summary(mean_error=[0.598, 0.1, 0.1], rms_error=[2.0] * 3)
    assert _verdict(records, "dc_offset/smcspo") is True


def test_dc_offset_needs_every_joint_of_both_smc_and_ctm() -> None:
    records = _Records()
    for agent in ("smc", "ctm", "smcspo"):
        records.summaries[_run(agent)] = _summary(mean_error=[0.9, 0.9, 0.9])
    records.summaries[_run("ctm")] = _summary(mean_error=[0.9, 0.29, 0.9])
    assert _verdict(records, "dc_offset/smc_ctm") is False
    records.summaries[_run("smcspo")] = _summary(mean_error=[0.1, 0.31, 0.1])
    assert _verdict(records, "dc_offset/smcspo") is False


@pytest.mark.parametrize("env", [SCARA, PUMA])
@pytest.mark.parametrize(("ratio", "reproduced"), [(0.999, True), (1.0, False)])
def test_spo_vs_so_verdict_is_a_ratio_below_one_on_every_joint(
    env: Condition, ratio: float, reproduced: bool
) -> None:
    n = 2 if env is SCARA else 3
    records = _Records()
    records.summaries[_run("smcspo-so", env)] = _summary(n, velocity_error_rms=[2.0] * n)
    better = [1.0] * n
    better[-1] = 2.0 * ratio
    records.summaries[_run("smcspo", env)] = _summary(n, velocity_error_rms=better)
    assert _verdict(records, f"spo_vs_so/{env.env_id}") is reproduced


def _scara_trace_with_mismatch(x2: float, s: float) -> Trace:
    """A SCARA SMCSPO episode whose x2~ and s are eqs. (45)/(48)'s prediction times 1 + delta.

    With the actual ``a = (1 + d) p``, the relative mismatch ``RMS(a - p) / RMS(a)`` is
    ``d / (1 + d)``; ``d`` is chosen for the wanted mismatch.
    """
    base = _trace(2, steps=400)
    lam = base.lambda_d
    assert lam is not None
    predicted = {
        name: np.column_stack(
            [claims.filter_response(tf(lam[j]), base.perturbation[:, j], DT) for j in range(2)]
        )
        for name, tf in (("x2", claims.tf_spo_velocity_error), ("s", claims.tf_smcspo_sliding))
    }

    def scale(m: float) -> float:
        return 1.0 + m / (1.0 - m)

    zeros = np.zeros_like(base.q)
    return _trace(
        2,
        steps=400,
        perturbation=base.perturbation,
        qd=zeros,
        qd_ref=zeros,
        q_ref=zeros,
        qd_hat=predicted["x2"] * scale(x2),
        q=predicted["s"] * scale(s) / lam,
    )


@pytest.mark.parametrize(("mismatch", "reproduced"), [(0.049, True), (0.051, False)])
def test_eq45_and_eq48_prediction_verdicts_are_a_mismatch_below_5_percent(
    mismatch: float, reproduced: bool
) -> None:
    records = _Records()
    run = _run("smcspo", SCARA)
    records.traces[run] = [_scara_trace_with_mismatch(mismatch, 0.01)]
    assert claims.prediction_mismatch(records.traces[run][0], 0.0)["x2"] == pytest.approx(
        [mismatch, mismatch], rel=1e-6
    )
    assert _verdict(records, "eq45_prediction") is reproduced
    assert _verdict(records, "eq48_prediction") is True
    records.traces[run] = [_scara_trace_with_mismatch(0.01, mismatch)]
    assert _verdict(records, "eq45_prediction") is True
    assert _verdict(records, "eq48_prediction") is reproduced


@pytest.mark.parametrize(
    ("smcspo_step", "reproduced"), [([0.5, 0.5, 0.999], True), ([0.5, 0.5, 1.0], False)]
)
@pytest.mark.parametrize("other", ["smc", "ctm"])
def test_control_activity_verdict_is_less_torque_change_on_every_joint_than_both(
    smcspo_step: list[float], reproduced: bool, other: str
) -> None:
    records = _Records()
    records.summaries[_run("smcspo")] = _summary(rms_torque_step=smcspo_step)
    untouched = "ctm" if other == "smc" else "smc"
    records.summaries[_run(untouched)] = _summary(rms_torque_step=[2.0, 2.0, 2.0])
    records.summaries[_run(other)] = _summary(rms_torque_step=[1.0, 1.0, 1.0])
    assert _verdict(records, "control_activity") is reproduced


@pytest.mark.parametrize(("lag_steps", "reproduced"), [(32, True), (33, False)])
def test_peaks_at_reversals_verdict_is_a_peak_within_half_a_second(
    lag_steps: int, reproduced: bool
) -> None:
    """Velocity reversals at t = 1 s; the peak error 0.5 s or 0.516 s after (dt = 1/64 s)."""
    steps, dt = 160, 1 / 64
    qd_ref = np.where(np.arange(steps)[:, None] < 64, 1.0, -1.0) * np.ones((1, 3))
    error = np.full((steps, 3), 0.01)
    error[64 + lag_steps, :] = 0.5
    records = _Records()
    records.traces[_run("smcspo")] = [_trace(steps=steps, dt=dt, qd_ref=qd_ref, q=error)]
    claim = {c.id: c for c in claims.paper_claims(_evaluation(records))}["peaks_at_reversals"]
    assert claim.values["peak_after_reversal_s"] == [lag_steps * dt] * 3
    assert claim.reproduced is reproduced


def test_peaks_at_reversals_is_unmeasured_without_a_reversal_before_the_peak() -> None:
    records = _Records()
    records.traces[_run("smcspo")] = [_trace()]  # qd_ref never changes sign
    assert _verdict(records, "peaks_at_reversals") is None


@pytest.mark.parametrize(
    ("spo_cross", "smc_cross", "gap_shift_db", "spo_ok", "smc_ok"),
    [
        (0.351, 0.1, 0.0, True, True),
        (0.349, 0.1, 0.0, False, True),
        # above the true crossover (1/sqrt(6) = 0.408) |45|/|46| exceeds 1 below the reported
        # one: the verdict's other half fails, so the upper tolerance cannot be reached here
        (0.449, 0.1, 0.0, False, True),
        (0.4, 0.081, 0.0, True, True),
        (0.4, 0.079, 0.0, True, False),
        (0.4, 0.119, 0.0, True, True),
        (0.4, 0.121, 0.0, True, False),
        (0.4, 0.1, 12.45 - GAP_DB, True, True),
        (0.4, 0.1, 12.55 - GAP_DB, True, False),
        (0.4, 0.1, 7.55 - GAP_DB, True, True),
        (0.4, 0.1, 7.45 - GAP_DB, True, False),
    ],
)
def test_analytic_verdicts_at_their_tolerances(
    monkeypatch: pytest.MonkeyPatch,
    spo_cross: float,
    smc_cross: float,
    gap_shift_db: float,
    spo_ok: bool,
    smc_ok: bool,
) -> None:
    """0.4 +- 0.05 lambda_d (Fig. 3), 0.1 +- 0.02 lambda_d and a 10 +- 2.5 dB gap (Fig. 4)."""
    real_sliding = claims.tf_smcspo_sliding

    def crossover(tf_a: Any, *_: Any) -> float:
        return spo_cross if tf_a is claims.tf_spo_velocity_error else smc_cross

    def shifted_sliding(lam: float) -> tuple[np.ndarray, np.ndarray]:
        num, den = real_sliding(lam)
        return num * 10 ** (gap_shift_db / 20), den

    monkeypatch.setattr(claims, "crossover", crossover)
    monkeypatch.setattr(claims, "tf_smcspo_sliding", shifted_sliding)
    by_id = {c.id: c for c in claims.analytic_claims()}
    assert by_id["spo_vs_so/analytic"].reproduced is spo_ok
    smc = by_id["smcspo_vs_smc/analytic"]
    assert smc.values["max_gap_db"] == pytest.approx(GAP_DB + gap_shift_db, abs=1e-9)
    assert smc.reproduced is smc_ok


# ------------------------------------------------------------------------------ eq. (47)
# The limit is the first chattering (RMS torque step > 3x the sweep's smallest) or instability
# (failed, diverged or an RMS error above 0.1 rad, above the best point); the claim holds when
# the limit lies within a factor 2 of 1/15 for both delays.
def _points(delay: str, rows: list[tuple[float, float, float, str]]) -> list[Any]:
    return [
        claims.Eq47Point("PUMA560-v0", delay, 2e-3, x / 2e-3, x, err, step, status)
        for x, err, step, status in rows
    ]


def _eq47(points: list[Any]) -> Any:
    ev = _evaluation(_Records())
    ev.sweeps["eq47"] = points
    (claim,) = [c for c in claims.paper_claims(ev) if c.id.startswith("eq47")]
    assert "(47)" in claim.section
    return claim


def _chatter_from(limit: float) -> list[tuple[float, float, float, str]]:
    """Errors falling with the product; the torque step jumps 10x from ``limit`` on."""
    products = [1 / 30, 1 / 15, limit, 1.0]
    return [(x, 1e-3 / x, 10.0 if x >= limit else 1.0, "ok") for x in sorted(products)]


@pytest.mark.parametrize(
    ("limit", "reproduced"),
    [(2 / 15, True), (2 / 15 * 1.001, False), (1 / 30 * 1.001, True), (0.5, False)],
)
def test_eq47_verdict_is_a_limit_within_a_factor_two_of_one_fifteenth(
    limit: float, reproduced: bool
) -> None:
    points = _points("lag", _chatter_from(limit)) + _points("delay", _chatter_from(2 / 15))
    claim = _eq47(points)
    assert claim.values["curves"]["lag"]["limit"] == pytest.approx(limit)
    assert claim.values["curves"]["lag"]["chattering"] == pytest.approx(limit)
    assert claim.reproduced is reproduced


@pytest.mark.parametrize(("factor", "chatters"), [(3.0, False), (3.001, True)])
def test_eq47_chattering_is_a_torque_step_above_three_times_the_smallest(
    factor: float, chatters: bool
) -> None:
    rows = [(1 / 30, 0.01, 1.0, "ok"), (1 / 15, 0.005, 1.5, "ok"), (2 / 15, 0.001, factor, "ok")]
    curve = claims.eq47_curve(_points("lag", rows))
    assert curve["best"] == pytest.approx(2 / 15)
    assert curve["chattering"] == (pytest.approx(2 / 15) if chatters else None)
    assert curve["instability"] is None


@pytest.mark.parametrize(
    ("status", "error", "unstable"),
    [
        ("failed", math.nan, True),
        ("diverged", math.nan, True),
        ("ok", 0.1, False),
        ("ok", 0.1001, True),  # the arm lost the reference
    ],
)
def test_eq47_instability_is_a_failure_or_a_lost_reference_above_the_best_point(
    status: str, error: float, unstable: bool
) -> None:
    rows = [
        (1 / 30, math.nan, math.nan, "failed"),  # too low a gain: below the best, not counted
        (1 / 15, 0.001, 1.0, "ok"),
        (2 / 15, error, 1.0, status),
    ]
    curve = claims.eq47_curve(_points("lag", rows))
    assert curve["best"] == pytest.approx(1 / 15)
    assert curve["instability"] == (pytest.approx(2 / 15) if unstable else None)
    assert curve["limit"] == curve["instability"]


def test_eq47_is_not_reproduced_when_nothing_breaks_and_unmeasured_without_a_stable_point() -> None:
    calm = [(x, 1e-3 / x, 1.0, "ok") for x in (1 / 30, 1 / 15, 2 / 15, 1.0)]
    claim = _eq47(_points("lag", calm) + _points("delay", _chatter_from(1 / 15)))
    assert claim.values["curves"]["lag"]["limit"] is None
    assert claim.reproduced is False
    broken = [(x, math.nan, math.nan, "diverged") for x in (1 / 15, 2 / 15)]
    assert _eq47(_points("lag", broken) + _points("delay", calm)).reproduced is None


def test_the_eq47_figure_draws_every_curve() -> None:
    from smcspo_gym.evaluation import figures

    points = _points("lag", _chatter_from(0.3)) + _points("delay", [(0.1, math.nan, 0, "failed")])
    fig = figures.eq47_figure(points)
    (ax_e, ax_u) = fig.axes
    assert len([line for line in ax_e.get_lines() if line.get_label().startswith("PUMA")]) == 2
    assert "lambda_d * tau_hw" in ax_u.get_xlabel()
