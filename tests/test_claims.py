"""The paper's qualitative claims, asserted on results computed by smcspo-eval.

- Sec. 9: without Coulomb friction (the paper's Assumption 1), SMCSPO's RMS tracking-error norm
  is at least 8 times smaller than SMC's and CTM's on the PUMA (the paper says an order of
  magnitude; a prototype measured about 10.6), and SMC and CTM agree within 20 %.
- Secs. 6-7: the crossovers of eqs. (45)/(46) and (48)/(50) at about 0.4 and 0.1 lambda_d.
- Sec. 8: eqs. (45) and (48), fed with the recorded perturbation, predict x2~ and s on SCARA.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path
from typing import Any

import pytest

from smcspo_gym import evaluation
from smcspo_gym.cli.evaluate import main
from smcspo_gym.evaluation import claims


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
