"""Classical entries of the protocol that no agent name gives: ``smcspo-ff`` at a scaled ``λd``.

A residual trained on a base at twice the paper's ``λd`` (``smcspo-train --base-lambda-scale
2``) is only beyond the classical front if it beats that base alone; the base alone is this
module's factory, entered as ``smcspo-score run smcspo_gym.benchmark.classical:smcspo_ff_x2``
(the entry ``smcspo-ff-x2``). It is built as the residual's base is
(:func:`smcspo_gym.rl.bases.build_base`): SMCSPO with the Coulomb feedforward, its levels
identified in one calibration episode on a fresh env of the condition's options, its
``λd = 2 x`` the paper's design rule (eq. (41)) on every joint. Position-only.
"""

from __future__ import annotations

from typing import Any

__all__ = ["smcspo_ff_x2"]


def smcspo_ff_x2(env: Any) -> Any:
    """``smcspo-ff`` with twice the paper's ``λd`` on ``env`` (a ``MODULE:FACTORY`` agent)."""
    from smcspo_gym.rl.bases import build_base

    return build_base("smcspo-ff", env, lambda_scale=2.0)


smcspo_ff_x2.information = "position-only"  # type: ignore[attr-defined]
