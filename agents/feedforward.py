"""SMCSPO plus a Coulomb friction feedforward on the sign of the reference velocity.

:class:`FeedforwardSMCSPO` is :class:`~agents.controllers.SMCSPO` (eqs. (21)-(37)) with a torque
added per joint ``j``: ``u_ff_j = Tc+_j`` while ``qd_ref_j > 0``, ``Tc-_j`` while
``qd_ref_j < 0``, and ``0`` at ``qd_ref_j = 0``, from levels ``(Tc+ >= 0, Tc- <= 0)`` per joint
(link side, N*m; the layout of a smcspo-gym env's ``coulomb``: the plant loses ``Tc+`` while
``qd > 0`` and ``Tc-`` while ``qd < 0``). The levels may be asymmetric. The torque applied is
``u = I(q) (alpha3 u_bar) + u_ff``, with ``alpha3 u_bar`` the acceleration of eq. (37).

What the observer is told. The SPO integrates the nominal model ``x1'' = I^-1 u + Psi`` (eq. (2)
with ``B = I^-1``), and the applied ``u`` includes the feedforward. But the feedforward is also
a model of part of the perturbation: it predicts the friction torque ``-F`` as ``-u_ff``. So
the observer's nominal model is ``x1'' = I^-1 (u - u_ff) + Psi'``, and what is left to estimate,
``Psi' = Psi + I^-1 u_ff``, holds the friction not predicted, ``-I^-1 (F - u_ff)``, plus gravity
and model error: smooth when ``u_ff = F``. The observer's input ``I^-1 (u - u_ff)`` is
``alpha3 u_bar``, the same as SMCSPO alone. The other choice, ``I^-1 u`` as input (the
feedforward as a torque the observer is not told to expect back), counts the friction twice:
``Psi^`` still holds all of it, the law cancels it through ``-Psi^``, and the feedforward adds it
again, a disturbance ``I^-1 u_ff`` that the observer takes for a commanded acceleration and so
never corrects. Measured on PUMA560-v0 with the Corke levels, paper reference, error window from
1 s: SMCSPO 7.27 mrad, the true levels told to the observer as prediction 1.06 mrad, as input
11.53 mrad. With zero levels this agent is SMCSPO, bit for bit.

The levels are given. ``smcspo_gym.evaluation.calibration.identify_coulomb`` identifies a set
from one calibration episode, from what a controller sees; the plant's true levels
(``env.unwrapped.coulomb``) make the oracle, an upper reference only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.controllers import SMCSPO, NominalModel


def check_levels(levels: Any, n: int) -> np.ndarray:
    """Coulomb levels as an ``(n, 2)`` float array, ``(Tc+ >= 0, Tc- <= 0)`` per joint.

    Raises:
        ValueError: For a wrong shape, a non-finite level, ``Tc+ < 0`` or ``Tc- > 0``.
    """
    try:
        arr = np.array(levels, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"Coulomb levels must be numbers, (Tc+, Tc-) per joint: {exc}") from exc
    if arr.shape != (n, 2):
        raise ValueError(
            f"Coulomb levels must have shape ({n}, 2), (Tc+, Tc-) per joint, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Coulomb levels must be finite, got {arr.tolist()}")
    if np.any(arr[:, 0] < 0) or np.any(arr[:, 1] > 0):
        raise ValueError(
            f"Coulomb levels must be (Tc+ >= 0, Tc- <= 0) per joint, N*m, got {arr.tolist()}"
        )
    return arr


class FeedforwardSMCSPO(SMCSPO):
    """SMCSPO plus the Coulomb feedforward ``Tc(sign qd_ref)`` (see the module docstring).

    Args:
        nominal_model: ``I(q)`` that the controller may know.
        dt: Control period, s.
        levels: ``(Tc+ >= 0, Tc- <= 0)`` per joint, link side, N*m, shape ``(n, 2)``.
        **kwargs: :class:`~agents.controllers.SMCSPO`'s (``lambda_d``, ``robust_gain``, ...).

    Raises:
        ValueError: For levels of the wrong shape or sign.
    """

    def __init__(
        self,
        nominal_model: NominalModel,
        dt: float,
        levels: Sequence[Sequence[float]] | np.ndarray,
        **kwargs: Any,
    ) -> None:
        super().__init__(nominal_model, dt, **kwargs)
        self.levels = check_levels(levels, self.n)
        self._levels = list(zip(self.levels[:, 0].tolist(), self.levels[:, 1].tolist()))

    def feedforward(self, qd_ref: Sequence[float]) -> np.ndarray:
        """The feedforward torque per joint for the reference velocities ``qd_ref``, N*m."""
        return np.array(
            [hi if v > 0.0 else lo if v < 0.0 else 0.0 for v, (hi, lo) in zip(qd_ref, self._levels)]
        )

    def _torque_of(self, q: np.ndarray, v: list[float], values: list[float]) -> np.ndarray:
        # SMCSPO's torque I(q) (alpha3 u_bar). Its observer integrates alpha3 u_bar (self._v),
        # i.e. I^-1 (u - u_ff): the feedforward is predicted friction (module docstring).
        n = self.n
        torque = super()._torque_of(q, v, values).tolist()
        return np.array(
            [
                u + (hi if r > 0.0 else lo if r < 0.0 else 0.0)
                for u, r, (hi, lo) in zip(torque, values[2 * n : 3 * n], self._levels)
            ]
        )
