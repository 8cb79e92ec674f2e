"""The output: the Markdown tables, observers.csv and observers.json (through smcspo_gym.io)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from smcspo_gym.evaluation.observers.conditions import IDEAL_COUNT, REVERSAL_SECONDS, TUNING_RULES
from smcspo_gym.evaluation.observers.suite import ObserverSuite


def _fmt(value: float | None, scale: float = 1.0, digits: int = 3) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{scale * value:.{digits}g}"


def _joined(values: Sequence[float | None], scale: float = 1.0, digits: int = 3) -> str:
    return " / ".join(_fmt(v, scale, digits) for v in values)


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def markdown_observer_tables(suite: ObserverSuite) -> str:
    """The passive tables (one per condition, both tuning rules) and the active tables."""
    blocks = [_passive_table(suite, cond) for cond in suite.conditions]
    blocks += [_active_table(suite, c) for c in suite.conditions if c["active"] is not None]
    return "\n\n".join(blocks) + "\n"


def _passive_table(suite: ObserverSuite, cond: dict[str, Any]) -> str:
    """One condition's passive table: every observer under both tuning rules."""
    n = len(cond["joint_names"])
    count = (
        "one count"
        if cond["encoder_resolution"] is not None
        else f"{IDEAL_COUNT * 1e6:g} urad (ideal positions)"
    )
    head = (
        f"### Observers, passive: {cond['label']} ({cond['env_id']})\n\n"
        f"One SMCSPO run, seed {suite.seeds[0]}, replayed into each observer; window "
        f"{suite.window_start:g} s to the end; per joint j1 / ... / j{n}. Psi~ = Psi^ - Psi "
        f"(Psi over the period just ended). BW: -3 dB bandwidth of Psi^/Psi (rad/s); noise: "
        f"RMS Psi^ (rad/s^2) for white encoder noise of {count}; reversal / start-up peak: "
        f"max |Psi~| (rad/s^2) in the {REVERSAL_SECONDS:g} s after each reference velocity "
        "reversal / after the start.\n"
    )
    cols = [
        "observer",
        "tuning",
        "w (rad/s)",
        "BW (rad/s)",
        "noise",
        "RMS Psi~ / RMS Psi",
        "RMS qd~ (mrad/s)",
        "reversal peak",
        "start-up peak",
    ]
    lines = [head, _row(cols), _row(["---"] * 2 + ["---:"] * (len(cols) - 2))]
    names = list(cond["passive"]["poles"])
    gap = cond.get("spo_vs_eso_max_psi_gap")
    if gap is not None:
        lines[0] += (
            "Largest |Psi^_spo - Psi^_eso| over the whole run (start-up and reversals "
            f"included): {_joined(gap)} rad/s^2.\n"
        )
    for name in names:
        for tuning in TUNING_RULES:
            e = cond["passive"].get(tuning, {}).get(name)
            if e is None:
                lines.append(_row([name, tuning, "not defined", *["-"] * (len(cols) - 3)]))
                continue
            lines.append(
                _row(
                    [
                        name,
                        tuning,
                        _joined(e["omega"]),
                        _joined(e["bandwidth_3db"]),
                        _joined(e["noise_gain"]),
                        _joined(e["psi_rel_rms"]),
                        _joined(e["qd_rms"], 1e3),
                        _joined(e["reversal_peak"]),
                        _joined(e["startup_peak"]),
                    ]
                )
            )
    return "\n".join(lines)


def _active_table(suite: ObserverSuite, cond: dict[str, Any]) -> str:
    """One condition's active table: each law on each observer in closed loop."""
    n = len(cond["joint_names"])
    head = (
        f"### Observers, active: {cond['label']} ({cond['env_id']})\n\n"
        f"The law on the observer in closed loop, position-only, tuning 'poles'; seeds "
        f"{suite.seeds}; window {suite.window_start:g} s to the end; per joint j1 / ... / "
        f"j{n}. e = q - q_d (true q); du = torque change per step (control activity).\n"
    )
    cols = ["agent", "RMS e (mrad)", "max e (mrad)", "RMS du (N*m)", "RMS qd~ (mrad/s)"]
    lines = [head, _row([*cols, "failures"]), _row(["---"] + ["---:"] * len(cols))]
    for label, e in cond["active"].items():
        qd = e["velocity_error_rms"]
        lines.append(
            _row(
                [
                    label,
                    _joined(e["rms_error"], 1e3),
                    _joined(e["max_error"], 1e3),
                    _joined(e["rms_torque_step"]),
                    "-" if qd is None else _joined(qd, 1e3),
                    ", ".join(e["failures"]) or "0",
                ]
            )
        )
    return "\n".join(lines)


CSV_FIELDS = (
    "condition",
    "env",
    "scoring",
    "agent",
    "observer",
    "tuning",
    "joint",
    "omega_rad_s",
    "bandwidth_3db_rad_s",
    "noise_gain_rad_s2",
    "psi_rel_rms",
    "qd_rms_rad_s",
    "reversal_peak_rad_s2",
    "startup_peak_rad_s2",
    "rms_error_rad",
    "max_error_rad",
    "rms_torque_step_Nm",
    "failures",
)


def _num(value: float | None) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.6e}"


def csv_rows(suite: ObserverSuite) -> list[dict[str, Any]]:
    """observers.csv: one row per condition, scoring, observer (or agent), tuning and joint."""
    rows = []
    for cond in suite.conditions:
        base = {"condition": cond["label"], "env": cond["env_id"]}
        for tuning, entries in cond["passive"].items():
            for name, e in entries.items():
                if e is None:
                    continue
                for j, joint in enumerate(cond["joint_names"]):
                    rows.append(
                        {
                            **base,
                            "scoring": "passive",
                            "agent": "",
                            "observer": name,
                            "tuning": tuning,
                            "joint": joint,
                            "omega_rad_s": _num(e["omega"][j]),
                            "bandwidth_3db_rad_s": _num(e["bandwidth_3db"][j]),
                            "noise_gain_rad_s2": _num(e["noise_gain"][j]),
                            "psi_rel_rms": _num(e["psi_rel_rms"][j]),
                            "qd_rms_rad_s": _num(e["qd_rms"][j]),
                            "reversal_peak_rad_s2": _num(e["reversal_peak"][j]),
                            "startup_peak_rad_s2": _num(e["startup_peak"][j]),
                        }
                    )
        for label, e in (cond["active"] or {}).items():
            for j, joint in enumerate(cond["joint_names"]):
                rows.append(
                    {
                        **base,
                        "scoring": "active",
                        "agent": label,
                        "observer": e["observer"],
                        "tuning": "poles",
                        "joint": joint,
                        "rms_error_rad": _num(e["rms_error"][j]),
                        "max_error_rad": _num(e["max_error"][j]),
                        "rms_torque_step_Nm": _num(e["rms_torque_step"][j]),
                        "failures": len(e["failures"]),
                    }
                )
    return rows


def to_json(suite: ObserverSuite, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The observers.json document (SI units: rad, rad/s, rad/s^2, N*m)."""
    from smcspo_gym import __version__
    from smcspo_gym.evaluation.report import json_safe

    doc = {
        "package": "smcspo-gym",
        "version": __version__,
        "suite": "observers",
        "alignment": "the estimate after update k (q_meas(t_k), u_(k-1)) is compared with Psi "
        "averaged over [t_(k-1), t_k] and with qd(t_k)",
        "units": {
            "omega": "rad/s",
            "bandwidth_3db": "rad/s",
            "noise_gain": "rad/s^2 per noise_count (rad) of white encoder noise",
            "psi_rel_rms": "1",
            "qd_rms": "rad/s",
            "reversal_peak": "rad/s^2",
            "startup_peak": "rad/s^2",
            "rms_error": "rad",
            "max_error": "rad",
            "rms_torque_step": "N*m",
        },
        "seeds": suite.seeds,
        "window_start": suite.window_start,
        "reversal_seconds": REVERSAL_SECONDS,
        "conditions": suite.conditions,
        **dict(extra or {}),
    }
    return json_safe(doc)


def write_observer_results(
    suite: ObserverSuite, out_dir: str | Path, extra: Mapping[str, Any] | None = None
) -> list[Path]:
    """Write observers.csv, then observers.json (last: its presence means a whole run)."""
    from smcspo_gym.io import json_text, write_csv, write_text

    out = Path(out_dir)
    doc = json_text(to_json(suite, extra), path=out / "observers.json")
    write_csv(out / "observers.csv", csv_rows(suite), CSV_FIELDS)
    write_text(out / "observers.json", doc)
    return [out / "observers.json", out / "observers.csv"]
