"""An evaluation's output: results.json, results.csv and Markdown tables.

:func:`write_results` writes ``results.json`` and ``results.csv`` with the package's one atomic
writer, :mod:`smcspo_gym.io`, so a failed or interrupted run never leaves a half-written file
behind. :func:`markdown_tables` and :func:`markdown_claims` are
what ``smcspo-eval`` prints.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from smcspo_gym import __version__
from smcspo_gym.episodes import METRICS, metric
from smcspo_gym.evaluation.records import Evaluation
from smcspo_gym.io import json_text, write_text


# ---------------------------------------------------------------------------------- output
def json_safe(value: Any) -> Any:
    """JSON-safe: arrays to lists, non-finite floats to ``None``."""
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def to_json(ev: Evaluation, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The results.json document (SI units: rad, N*m)."""
    envs: dict[str, Any] = {}
    for table in ev.tables:
        env_id = table.condition.env_id
        entry = envs.setdefault(env_id, {**ev.env_info[env_id], "agents": {}})
        names = entry["joint_names"]
        for run in table.runs:
            s = ev.summary(run)
            entry["agents"][run.key] = {
                "agent": run.agent.label,
                "nominal": run.nominal,
                "sensing": ev.runner.sensing(run),
                **s.norms(),  # error_norm_rms, torque_norm_rms, torque_step_norm_rms
                "ratio_vs_smcspo": ev.ratio(run, table),
                # why the ratio is null (an episode ended early); absent when there is one
                **({"ratio_note": note} if (note := ev.ratio_note(run, table)) else {}),
                "episodes": [
                    {"seed": tr.seed, "steps": len(tr.time), "failure": tr.failure}
                    for tr in ev.traces(run)
                ],
                "joints": s.joints(names),  # every per-joint metric of episodes.METRICS
            }
            levels = getattr(ev.runner, "feedforward_levels", {}).get(run)
            if levels is not None:  # smcspo-ff (identified) and smcspo-ff-oracle (the plant's)
                entry["agents"][run.key]["coulomb_levels"] = {
                    name: {"Tc+": levels[j][0], "Tc-": levels[j][1]} for j, name in enumerate(names)
                }
    doc = {
        "package": "smcspo-gym",
        "version": __version__,
        "units": {m.name: m.unit for m in METRICS},
        "metrics": {m.name: m.describe() for m in METRICS},  # the table, smcspo_gym.episodes
        "seeds": ev.seeds,
        "agents": ev.agents,
        "window": {"start_s": ev.window_start, "end": "episode end"},
        "envs": envs,
        "claims": [
            {
                "id": c.id,
                "section": c.section,
                "statement": c.statement,
                "condition": c.condition,
                "paper": c.paper,
                "measured": c.measured,
                "reproduced": c.reproduced,
                "values": c.values,
            }
            for c in ev.claims
        ],
        # agents that raised mid-episode (left out of "envs"); absent when every one finished
        **({"errors": list(ev.errors)} if getattr(ev, "errors", None) else {}),
        **(extra or {}),
    }
    return json_safe(doc)


CSV_FIELDS = (
    "env",
    "nominal",
    "agent",
    "sensing",
    "joint",
    "rms_error_rad",
    "max_error_rad",
    "mean_error_rad",
    "rms_torque_Nm",
    "error_norm_rms_rad",
    "ratio_vs_smcspo",
    "episodes",
    "failures",
    "rms_torque_step_Nm",
    "torque_step_norm_rms_Nm",
    "torque_norm_rms_Nm",
)


def _csv_ratio(ratio: float | None, failures: tuple[str, ...]) -> str:
    """The CSV's ratio cell: the number, ``failed`` for a run that ended early, or empty."""
    if failures:
        return "failed"
    return "" if ratio is None else f"{ratio:.4f}"


def to_csv(ev: Evaluation) -> str:
    """results.csv: one row per env, nominal model, agent and joint (SI units)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for table in ev.tables:
        names = ev.env_info[table.condition.env_id]["joint_names"]
        for run in table.runs:
            s = ev.summary(run)
            ratio = ev.ratio(run, table)
            norms = {metric(k).column: f"{v:.6e}" for k, v in s.norms().items()}
            for name, values in s.joints(names).items():
                writer.writerow(
                    {
                        "env": table.condition.env_id,
                        "nominal": run.nominal or "",
                        "agent": run.agent.label,
                        "sensing": ev.runner.sensing(run),
                        "joint": name,
                        **{metric(k).column: f"{v:.6e}" for k, v in values.items()},
                        **norms,
                        "ratio_vs_smcspo": _csv_ratio(ratio, s.failures),
                        "episodes": len(ev.traces(run)),
                        "failures": len(s.failures),
                    }
                )
    return buf.getvalue()


def write_results(
    ev: Evaluation, out_dir: str | Path, extra: Mapping[str, Any] | None = None
) -> list[Path]:
    """Write results.csv, then results.json, into ``out_dir``, each atomically.

    results.json is written last, so its presence means the whole run completed.
    """
    out = Path(out_dir)
    doc = json_text(to_json(ev, extra), path=out / "results.json")
    table = to_csv(ev)
    write_text(out / "results.csv", table)
    write_text(out / "results.json", doc)
    return [out / "results.json", out / "results.csv"]


# ---------------------------------------------------------------------------------- markdown
def _row(cells: Iterable[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def markdown_tables(ev: Evaluation) -> str:
    """One Markdown table per env and nominal model: errors in mrad, torques in N*m."""
    blocks = []
    for table in ev.tables:
        env_id = table.condition.env_id
        info = ev.env_info[env_id]
        names = [f"j{j + 1}" for j in range(len(info["joint_names"]))]
        opts = ", ".join(f"{k}={v}" for k, v in table.condition.options)
        head = (
            f"### {env_id}, nominal model '{table.nominal}'\n\n"
            f"{opts}; seeds {ev.seeds}; window {ev.window_start:g}-"
            f"{info['episode_seconds']:g} s; control {info['control_hz']:g} Hz. "
            "e = q - q_d (true q), u = torque; error ratio = RMS of ||e|| over SMCSPO's.\n"
        )
        cols = [
            "agent",
            "sensing",
            *(f"RMS e {n} (mrad)" for n in names),
            *(f"max e {n} (mrad)" for n in names),
            *(f"RMS u {n} (N*m)" for n in names),
            "error ratio vs SMCSPO",
        ]
        lines = [head, _row(cols), _row(["---"] * 2 + ["---:"] * (len(cols) - 2))]
        for run in table.runs:
            s = ev.summary(run)
            ratio = ev.ratio(run, table)
            # An episode cut short has no ratio: "failed" in its place, the reason beside it.
            shown = "-" if ratio is None else f"{ratio:.2f}"
            if s.failures:
                shown = f"failed: {s.failures[0]}"
            lines.append(
                _row(
                    [
                        run.agent.label,
                        ev.runner.sensing(run),
                        *(f"{1e3 * v:.3f}" for v in s.rms_error),
                        *(f"{1e3 * v:.3f}" for v in s.max_error),
                        *(f"{v:.2f}" for v in s.rms_torque),
                        shown,
                    ]
                )
            )
        ref = ev.reference(table)
        if ref is not None and ev.summary(ref).failures:
            lines.append(
                f"\nno ratio: {ref.key} ended early ({ev.summary(ref).failures[0]}), so no run "
                "is measured against it."
            )
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


def markdown_claims(ev: Evaluation) -> str:
    """The "paper vs measured" table."""
    lines = [
        "### Paper vs measured\n",
        _row(["claim", "where", "condition", "paper", "measured", "reproduced"]),
        _row(["---"] * 6),
    ]
    for c in ev.claims:
        verdict = {True: "yes", False: "**no**", None: "not measured"}[c.reproduced]
        lines.append(_row([c.statement, c.section, c.condition, c.paper, c.measured, verdict]))
    return "\n".join(lines) + "\n"
