"""Perturbation observers behind one protocol, and the paper's SO and SPO.

The protocol::

    from agents import observers
    observers.NAMES                                          # the observers below
    ob = observers.make(name, nominal_model, dt, lambda_d)   # lambda_d: rad/s, one or per joint
    ob.reset(q0)                                             # measured position, first sample
    est = ob.update(q_meas, u)   # this sample; u: the torque held over the period just ended
    est.q_hat, est.qd_hat, est.perturbation_hat              # arrays, one value per joint

None reads velocity: each gets only ``q_meas`` and ``u``. Each is tuned from ``lambda_d``
(``tuning="poles"``: every error pole at ``-lambda_d``, or the documented equivalent for the
nonlinear ones; ``tuning="bandwidth"``: the -3 dB bandwidth of ``Psi^/Psi`` equal to the ESO's
at ``lambda_d``). Their transfer functions, bandwidths and noise gains are in
:mod:`agents.observers.analysis`.

===========  ============================================================================
``so``       the sliding observer, eq. (15) (:class:`SlidingObserver`); no ``Psi^``
``spo``      the sliding perturbation observer, eqs. (21)-(22) (the paper's)
``eso``      Gao's linear extended state observer, ``beta = (3w, 3w^2, w^3)``
``dob``      Ohnishi's disturbance observer, binomial Q of relative degree 2
``tde``      Youcef-Toumi & Ito's time-delay estimation, low-passed at ``lambda_d``
``hgo``      Khalil & Praly's extended high-gain observer, saturated against peaking
``levant``   Levant's second-order robust exact differentiator
``kalman``   steady-state Kalman filter, random-walk perturbation, encoder noise
===========  ============================================================================
"""

from __future__ import annotations

import inspect
from typing import Any

from agents.observers.base import ArrayLike, Estimate, LinearObserver, Observer
from agents.observers.linear import (
    TUNINGS,
    DisturbanceObserver,
    ExtendedStateObserver,
    SlidingProtocolObserver,
    SOProtocolObserver,
    SPOProtocolObserver,
    TimeDelayEstimator,
    TuningWarning,
)
from agents.observers.nonlinear import HighGainObserver, LevantDifferentiator

# isort: split
# The Kalman filter registers after the nonlinear ones, keeping the order of NAMES.
from agents.observers.kalman import KalmanObserver
from agents.observers.registry import (
    LINEAR_NAMES,
    NAMES,
    RegistryNames,
    observer_class,
    register_observer,
    unregister_observer,
)
from agents.observers.sliding import (
    DISCRETISATIONS,
    SlidingObserver,
    SlidingPerturbationObserver,
    expm,
)

# The built-in observers register themselves at the end of their modules, in the order above
# (linear, nonlinear, kalman): a new observer is one module with its class and one
# register_observer call, here or anywhere.

#: The options :func:`make` passes to the class itself, not to ``**kwargs``.
_PROTOCOL_ARGS = frozenset({"self", "nominal_model", "dt", "lambda_d", "tuning"})


def make(
    name: str,
    nominal_model: Any,
    dt: float,
    lambda_d: ArrayLike,
    tuning: str = "poles",
    **kwargs: Any,
) -> Observer:
    """Build the observer ``name``, tuned from ``lambda_d``.

    Args:
        name: One of :data:`NAMES`.
        nominal_model: What the observer may know of the plant: ``n_joints`` and ``inertia(q)``.
        dt: Sampling period, s.
        lambda_d: Pole location (or equivalent bandwidth), rad/s: one, or one per joint.
        tuning: ``"poles"`` (default) or ``"bandwidth"``.
        **kwargs: The observer's own options (see its class), e.g. ``robust_gain`` for the
            SO/SPO, ``resolution`` for the Kalman filter, ``psi_max`` for the HGO.

    Returns:
        The observer; call ``reset(q0)`` before ``update``.

    Raises:
        TypeError: For a name that is not a string, a nominal model without ``n_joints`` and
            ``inertia``, or an option the observer does not take.
        ValueError: For an unknown name or tuning, or a bad ``dt`` or ``lambda_d``.
    """
    cls = observer_class(name)
    if tuning not in TUNINGS:
        raise ValueError(f"tuning must be one of {TUNINGS}, got {tuning!r}")
    allowed = set(inspect.signature(cls.__init__).parameters) - _PROTOCOL_ARGS
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise TypeError(
            f"observer {name!r} takes no option {', '.join(map(repr, unknown))}; its options: "
            f"{sorted(allowed) or 'none'}"
        )
    return cls(nominal_model, dt, lambda_d, tuning, **kwargs)


__all__ = [
    "DISCRETISATIONS",
    "LINEAR_NAMES",
    "NAMES",
    "TUNINGS",
    "DisturbanceObserver",
    "Estimate",
    "ExtendedStateObserver",
    "HighGainObserver",
    "KalmanObserver",
    "LevantDifferentiator",
    "LinearObserver",
    "Observer",
    "SlidingObserver",
    "SlidingPerturbationObserver",
    "RegistryNames",
    "SOProtocolObserver",
    "SPOProtocolObserver",
    "SlidingProtocolObserver",
    "TimeDelayEstimator",
    "TuningWarning",
    "expm",
    "make",
    "observer_class",
    "register_observer",
    "unregister_observer",
]
