"""The paper's controllers and observers, independent of any simulator.

- :class:`SMCSPO`: sliding mode control with sliding perturbation observer, eqs. (21)-(37).
- :class:`SMC`: conventional sliding mode control, eq. (53), with measured velocity, or on any
  observer of :mod:`agents.observers` (``observer="eso"``).
- :class:`CTM`: the computed torque method, eq. (54), likewise (on the ESO: linear ADRC).
- :class:`FiniteDifferencePD`: the naive PD on finite-differenced positions (``pd-fd``).
- :class:`FeedforwardSMCSPO`: SMCSPO plus a Coulomb feedforward on the sign of ``qd_ref``.
- :class:`SlidingObserver` (eq. (15)) and :class:`SlidingPerturbationObserver` (eqs. (21)-(22)).
- :mod:`agents.observers`: eight perturbation observers behind one protocol
  (``observers.make(name, nominal_model, dt, lambda_d)``), and their analysis.
- :func:`design` (eqs. (39), (43)) and :func:`lambda_from_delay` (eq. (47)).
"""

from agents import observers
from agents.baselines import FiniteDifferencePD
from agents.controllers import CTM, SMC, SMCSPO, Estimate, NominalModel
from agents.design import PAPER_GAINS, Gains, design, lambda_from_delay
from agents.feedforward import FeedforwardSMCSPO
from agents.observers import SlidingObserver, SlidingPerturbationObserver

__all__ = [
    "CTM",
    "PAPER_GAINS",
    "SMC",
    "SMCSPO",
    "Estimate",
    "FeedforwardSMCSPO",
    "FiniteDifferencePD",
    "Gains",
    "NominalModel",
    "SlidingObserver",
    "SlidingPerturbationObserver",
    "design",
    "lambda_from_delay",
    "observers",
]
