"""The default gains of an arm from a URDF: the paper's design procedure, on data.

The pole ``lambda_d`` by eq. (47) with the control period as the dominant delay
(``control_hz / 15``), and per nominal model a robust gain of ``robust_gain_factor`` times the
peak ``|Psi|`` of eq. (2) along the default reference tracked exactly (:func:`peak_perturbation`
over :func:`reference_torques`), at least :data:`MIN_ROBUST_GAIN`: the bound ``Gamma`` of
eq. (9). The gains travel with each model as its ``default_gains``
(:func:`agents.design.model_gains` reads them).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from smcspo_gym.envs import nominal
from smcspo_gym.sim import drive as drive_model
from smcspo_gym.sim import urdf as urdf_model

#: The least default robust gain, rad/s^2 (for a perturbation that vanishes along the reference).
MIN_ROBUST_GAIN = 1.0


def reference_torques(
    tree: urdf_model.RigidTree,
    reference: Any,
    drive: drive_model.Drive,
    gravity: bool,
    seconds: float,
    samples: int = 101,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(q, qdd, tau)`` at ``samples`` instants of a reference tracked exactly over ``seconds``.

    At perfect tracking the plant moves as the reference, so its torque is the inverse dynamics
    ``tau = M qdd + h + B qd + A qdd + f`` (:meth:`RigidTree.inverse_dynamics`,
    :func:`~smcspo_gym.sim.drive.inverse_torque`).
    """
    g = (0.0, 0.0, -9.81 if gravity else 0.0)
    out = []
    for t in np.linspace(0.0, seconds, samples):
        q, qd, qdd = (np.asarray(x, dtype=float) for x in reference(float(t)))
        tau = tree.inverse_dynamics(q, qd, qdd, g) + np.array(
            drive_model.inverse_torque(drive, qd.tolist(), qdd.tolist())
        )
        out.append((q, qdd, tau))
    return out


def peak_perturbation(
    model: Any, samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
) -> np.ndarray:
    """The peak ``|Psi|`` per joint along a reference tracked exactly, rad/s^2.

    Eq. (2) at each sample ``(q, qdd, tau)`` of :func:`reference_torques`:
    ``Psi = qdd - I_nom(q)^-1 tau`` for the nominal model ``I_nom``, everything the model leaves
    out (gravity, Coriolis, the drive, the inertia error).
    """
    peak = np.zeros(len(samples[0][0]))
    for q, qdd, tau in samples:
        psi = qdd - np.linalg.solve(np.asarray(model.inertia(q), dtype=float), tau)
        peak = np.maximum(peak, np.abs(psi))
    return peak


def with_gains(model: Any, gains: dict[str, Any]) -> Any:
    """``model`` with ``default_gains`` set, if it is one of our dataclasses (else unchanged)."""
    if isinstance(model, nominal.AddedInertia):
        return dataclasses.replace(model, base=with_gains(model.base, gains))
    if dataclasses.is_dataclass(model) and "default_gains" in {
        x.name for x in dataclasses.fields(model)
    }:
        return dataclasses.replace(model, default_gains=gains)  # type: ignore[type-var]
    return model


def design_gains(
    candidates: Sequence[tuple[str, Any]],
    *,
    lambda_d: float,
    robust_gain: tuple[float, ...] | None,
    factor: float,
    samples: Callable[[], list[tuple[np.ndarray, np.ndarray, np.ndarray]]],
) -> list[tuple[str, Any]]:
    """Each ``(name, model)`` with its ``default_gains``: ``lambda_d`` and a robust gain.

    The robust gain is ``robust_gain`` for every model when it is given; otherwise, per model,
    ``factor`` times :func:`peak_perturbation` along ``samples()`` (called once, only then),
    at least :data:`MIN_ROBUST_GAIN`.
    """
    taken = None if robust_gain is not None else samples()
    out = []
    for key, model in candidates:
        if taken is not None:
            peak = peak_perturbation(model, taken)
            gain = tuple(np.maximum(factor * peak, MIN_ROBUST_GAIN).tolist())
        else:
            gain = robust_gain
        out.append((key, with_gains(model, {"lambda_d": lambda_d, "robust_gain": gain})))
    return out


def default_lambda(control_hz: float, value: Any) -> float:
    """``lambda_d``: ``value``, or eq. (47) with the control period as the delay."""
    lambda_d = control_hz / 15.0 if value is None else float(value)
    if not (math.isfinite(lambda_d) and lambda_d > 0.0):
        raise ValueError(f"lambda_d must be positive, got {value!r}")
    return lambda_d
