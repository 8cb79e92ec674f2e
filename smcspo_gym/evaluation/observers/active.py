"""Active scoring: SMC (eq. (53)) and CTM (eq. (54)) on each observer in closed loop."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym

from agents import CTM, SMC, observers
from smcspo_gym.episodes import Trace, run_episode, summarise
from smcspo_gym.evaluation.observers.conditions import LAWS, law_label, observer_kwargs


def active_scores(
    label: str,
    env_id: str,
    options: Mapping[str, Any],
    seeds: Sequence[int],
    window_start: float,
    names: Sequence[str] = observers.NAMES,
    reference: Sequence[Trace] | None = None,
) -> dict[str, dict[str, Any]]:
    """SMC and CTM on every observer, closed loop, position-only: ``{agent name: metrics}``.

    ``reference``: SMCSPO's traces on the same condition (the first row), if given.
    """
    env = gym.make(env_id, **dict(options))
    try:
        rows: dict[str, dict[str, Any]] = {}
        if reference is not None:
            rows["smcspo"] = _active_entry("smcspo", "spo", summarise(reference, window_start))
        for law in LAWS:
            cls = SMC if law == "smc" else CTM
            for name in names:
                agent = cls.from_env(
                    env, observer=name, observer_kwargs=observer_kwargs(name, env) or None
                )
                traces = [run_episode(env, agent, s) for s in seeds]
                rows[law_label(law, name)] = _active_entry(
                    law, name, summarise(traces, window_start)
                )
        return rows
    finally:
        env.close()


def _active_entry(law: str, observer: str, s: Any) -> dict[str, Any]:
    return {
        "law": law,
        "observer": observer,
        "rms_error": s.rms_error.tolist(),
        "max_error": s.max_error.tolist(),
        "rms_torque_step": s.rms_torque_step.tolist(),
        "velocity_error_rms": None
        if s.velocity_error_rms is None
        else s.velocity_error_rms.tolist(),
        "error_norm_rms": s.error_norm_rms,
        "failures": list(s.failures),
    }
