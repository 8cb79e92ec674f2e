"""The paper's design procedure: every SMCSPO gain from the pole location and the robust gain.

Section 6 places all four poles of the double-sliding dynamics, eq. (41), at ``-lambda_d``:
eq. (43) gives ``k1/eps_o = 3 lambda_d``, ``k2/k1 = lambda_d``, ``alpha3 = sqrt(lambda_d / 3)``
and ``c = K/eps_c = lambda_d``. The robust gain ``k2`` is an upper bound ``Gamma`` of the
perturbation ``|Psi|``, eq. (9); eq. (39) then sets ``K = k1^2 / eps_o``. Eq. (47) places
``lambda_d`` from the dominant hardware delay.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agents.validation import per_joint

ArrayLike = float | Sequence[float] | np.ndarray


@dataclass(frozen=True)
class Gains:
    """All SMCSPO parameters for each joint (arrays of shape (n,)), SI units.

    Attributes:
        lambda_d: Desired pole location, rad/s.
        k1: Observer gain on ``sat(x1~)`` in the position equation, rad/s.
        k2: Observer (robust) gain on ``sat(x1~)`` in the velocity equation, rad/s^2, eq. (9).
        eps_o: Observer boundary layer, rad, eq. (27).
        alpha3: Perturbation-observer gain, sqrt(rad/s).
        K: Controller robust gain, rad/s^2, eq. (39): ``K = k1^2 / eps_o``.
        eps_c: Controller boundary layer, rad/s, eq. (35): ``eps_c = K / lambda_d``.
        c: Sliding-surface slope, rad/s, eq. (31).
    """

    lambda_d: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    eps_o: np.ndarray
    alpha3: np.ndarray
    K: np.ndarray
    eps_c: np.ndarray
    c: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.k2)


def per_joint_gain(name: str, value: ArrayLike, n: int | None = None) -> np.ndarray:
    """A gain as a float array: one positive finite number, or one per joint.

    Args:
        name: The gain's name, for the error messages.
        value: A number, or a sequence of numbers.
        n: The number of joints; with it, the result has ``n`` entries (one number is
            broadcast), and any other count is refused.

    Raises:
        TypeError: For a string, a bool or anything that is not numbers
            (:class:`~agents.validation.PerJointTypeError`).
        ValueError: For the wrong count, or a value that is not positive and finite.
    """
    values = per_joint(name, value, None, "positive")
    if n is None:
        return np.array(values)
    if len(values) not in (1, n):
        raise ValueError(
            f"{name} must be a number or {n} numbers (one per joint), got {len(values)} "
            f"values: {value!r}"
        )
    return np.broadcast_to(np.array(values), (n,)).copy()


def design(lambda_d: ArrayLike, robust_gain: ArrayLike) -> Gains:
    """Gains of eqs. (39) and (43) from the pole location and the robust gain.

    Args:
        lambda_d: Desired pole location ``lambda_d > 0``, rad/s (one, or one per joint).
        robust_gain: Upper bound ``Gamma > 0`` of ``|Psi|``, rad/s^2, used as ``k2`` (one, or
            one per joint).

    Returns:
        The gains, broadcast to a common number of joints.

    Raises:
        TypeError: If a value is not numbers (a string, say).
        ValueError: If a value is not positive and finite, or the two have different counts.
    """
    lam = per_joint_gain("lambda_d", lambda_d)
    k2 = per_joint_gain("robust_gain", robust_gain)
    if lam.size != k2.size and 1 not in (lam.size, k2.size):
        raise ValueError(
            f"lambda_d has {lam.size} values and robust_gain {k2.size}: give one number or one "
            "per joint for each"
        )
    lam, k2 = np.broadcast_arrays(lam, k2)
    k1 = k2 / lam  # k2/k1 = lambda_d
    eps_o = k1 / (3.0 * lam)  # k1/eps_o = 3 lambda_d
    alpha3 = np.sqrt(lam / 3.0)
    big_k = k1 * k1 / eps_o  # eq. (39) at equality
    eps_c = big_k / lam  # K/eps_c = lambda_d
    return Gains(
        lambda_d=lam.copy(),
        k1=k1,
        k2=k2.copy(),
        eps_o=eps_o,
        alpha3=alpha3,
        K=big_k,
        eps_c=eps_c,
        c=lam.copy(),
    )


def lambda_from_delay(tau_hw: float) -> float:
    """Eq. (47): ``lambda_d = 1 / (15 tau_hw)`` for the dominant hardware delay ``tau_hw`` (s)."""
    tau = float(tau_hw)
    if not math.isfinite(tau) or tau <= 0:
        raise ValueError(f"tau_hw must be a positive delay in seconds, got {tau_hw!r}")
    return 1.0 / (15.0 * tau)


#: The paper's gain choices per robot.
#:
#: - PUMA 560, Section 9: ``lambda_d = 50`` rad/s (chosen below eq. (47)'s 40 rad/s at 600 Hz, as
#:   the paper does) and robust gains 500, 1000, 2000 rad/s^2 from its Fig. 10 bounds.
#: - SCARA, Section 8: ``lambda_d`` from eq. (47) with the 1 ms sampling period (66.7 rad/s).
#:   The robust gain bounds the Section 8 perturbation (viscous friction and Coriolis terms
#:   through ``I^-1``). Along the paper's motion its peak is 15.7 rad/s^2 on joint 1 and
#:   49.0 rad/s^2 on joint 2 (measured on SCARA-v0 by
#:   ``tests/controllers/test_agents_paper.py``, which asserts the bound holds); the bounds 50
#:   and 150 rad/s^2 are about three times that.
PAPER_GAINS: dict[str, dict[str, object]] = {
    "PUMA560": {"lambda_d": 50.0, "robust_gain": (500.0, 1000.0, 2000.0)},
    "SCARA": {"lambda_d": lambda_from_delay(1e-3), "robust_gain": (50.0, 150.0)},
}


def model_gains(model: object) -> dict[str, object]:
    """The default gains for a nominal model: the paper's for its ``robot``, else its own.

    ``PAPER_GAINS[model.robot]`` for the paper's arms; otherwise the model's ``default_gains``
    (an arm built from a URDF carries the gains designed for it), else nothing.
    """
    robot = getattr(model, "robot", None)
    paper = PAPER_GAINS.get(robot, {}) if isinstance(robot, str) else {}
    if not paper:
        paper = dict(getattr(model, "default_gains", None) or {})
    return paper
