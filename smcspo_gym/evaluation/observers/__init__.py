"""The observer benchmark (issue 13): ``smcspo-eval --suite observers``.

Every observer of :data:`agents.observers.NAMES` is scored against the true lumped perturbation
``Psi`` of eq. (13) that the env reports (``info["perturbation"]``), position-only, on
SCARA-v0, on PUMA560-v0 with and without the Corke Coulomb friction, and on Panda-v0
(:data:`CONDITIONS`).

**Passive scoring** (:func:`passive_scores`). One SMCSPO closed-loop episode is recorded by
:func:`smcspo_gym.episodes.run_episode` (the one episode loop) with the measured positions taken
alongside (:class:`Stream`); then each observer is driven offline by the same ``(q_meas, u)``
stream, under both tuning rules (``"poles"``, ``"bandwidth"``). The time alignment: the
observation at ``t_k`` carries ``q_meas(t_k)``; ``u_k = info["torque"]`` is held over
``[t_k, t_k+1]``; ``Psi_k = info["perturbation"]`` is the true ``Psi`` averaged over that same
interval. The observer is reset at ``q_meas(t_0)`` and its update ``k`` (``k >= 1``) takes
``(q_meas(t_k), u_(k-1))``, so its estimate after update ``k`` is the estimate at ``t_k`` and has
seen the interval ``[t_(k-1), t_k]``: it is compared with ``Psi_(k-1)`` (the interval just ended,
the most recent ``Psi`` any causal observer can know; the one the analytic transfer functions
predict when fed ``Psi`` through a zero-order hold, see ``tests/test_observer_protocol.py``) and
``qd_hat`` with the true ``qd(t_k)``. Per joint, over the metrics window (``t_k >=`` window
start, default 1 s as the paper's comparison):

- ``psi_rel_rms``: ``RMS(Psi^ - Psi) / RMS(Psi)`` (1 for the SO, which has no ``Psi^``);
- ``qd_rms``: ``RMS(qd^ - qd)``, rad/s;
- ``reversal_peak``: the largest ``|Psi^ - Psi|`` in the :data:`REVERSAL_SECONDS` after each sign
  change of the reference velocity ``qd_ref`` in the window (the Coulomb jumps), rad/s^2;
- ``startup_peak``: the largest ``|Psi^ - Psi|`` in the first :data:`REVERSAL_SECONDS` (the
  start-up offset, before the window).

The same is repeated on PUMA560-v0 with a 1000-count encoder (:data:`SENSITIVITY`). Beside each
observer the table gives its -3 dB bandwidth of ``Psi^/Psi`` and its noise gain (the RMS of
``Psi^`` for white encoder noise of one count, :func:`agents.observers.analysis.noise_gain`),
so that the reader sees what each tuning rule equalises. The Kalman filter is given the env's
encoder resolution (``env.unwrapped.encoder.resolution``; ``None`` on SCARA's ideal positions,
which leaves its gain unchanged: only the noise ratio sets it).

**Active scoring** (:func:`active_scores`). SMC (eq. (53)) and CTM (eq. (54)) on each observer
in closed loop (``SMC.from_env(env, observer=name)``, a position-only env, ``tuning="poles"``),
one episode per seed: RMS tracking error, RMS torque change per step (control activity,
Section 9) and failures. CTM on the ESO is named ``adrc`` (linear ADRC). SMCSPO, the recorded
run, is the reference row.

**The measured magnitude** of ``|Psi~/Psi|`` for the figure beside the analytic one comes two
ways. Mainly (:func:`sine_response`), each observer is driven by the exact samples of
``q'' = Psi = A sin(w t)`` with ``u = 0`` at the env's ``dt`` and ``lambda_d``, and the
steady-state ``Psi^`` is projected on ``e^{j w t_k}``: this measures the discrete observer as
implemented (amplitude small enough for the SPO to stay in its boundary layer). Where the closed
-loop ``Psi`` has the power for it, the H1 estimate from the passive run
(:func:`measured_magnitude`: Welch's cross spectrum of ``Psi`` and ``Psi~`` over the auto
spectrum of ``Psi``, in the window) is drawn too, at the frequencies where their coherence
exceeds :data:`COHERENCE_MIN`; the SMCSPO runs' ``Psi`` lies mostly below ``lambda_d / 5``, so
these points are few.

Output (:func:`write_observer_results`): ``observers.json`` and ``observers.csv`` in the output
folder, through :mod:`smcspo_gym.io` (a file pair of their own: their rows are observers, not
agents, so they do not share results.json's schema), and the figures of
:mod:`smcspo_gym.evaluation.observer_figures`.

The package's modules, one job each: :mod:`~smcspo_gym.evaluation.observers.conditions` (the
conditions, the constants, the laws' names), :mod:`~smcspo_gym.evaluation.observers.recording`
(the recorded stream), :mod:`~smcspo_gym.evaluation.observers.passive`,
:mod:`~smcspo_gym.evaluation.observers.active`, :mod:`~smcspo_gym.evaluation.observers.spectra`
(the measured magnitude), :mod:`~smcspo_gym.evaluation.observers.suite` (the whole run) and
:mod:`~smcspo_gym.evaluation.observers.output` (tables, CSV, JSON). Every name is importable
from ``smcspo_gym.evaluation.observers`` as before the split.
"""

from __future__ import annotations

from smcspo_gym.evaluation.observers.active import active_scores
from smcspo_gym.evaluation.observers.conditions import (
    COHERENCE_MIN,
    CONDITIONS,
    IDEAL_COUNT,
    LAWS,
    REVERSAL_SECONDS,
    SENSITIVITY,
    TUNING_RULES,
    law_label,
    observer_kwargs,
)
from smcspo_gym.evaluation.observers.output import (
    CSV_FIELDS,
    csv_rows,
    markdown_observer_tables,
    to_json,
    write_observer_results,
)
from smcspo_gym.evaluation.observers.passive import (
    aligned_truth,
    drive,
    make_observer,
    passive_scores,
    properties,
    reversal_times,
    score,
)
from smcspo_gym.evaluation.observers.recording import Stream, record
from smcspo_gym.evaluation.observers.spectra import measured_magnitude, sine_response
from smcspo_gym.evaluation.observers.suite import ObserverSuite, run_suite

__all__ = [
    "COHERENCE_MIN",
    "CONDITIONS",
    "CSV_FIELDS",
    "IDEAL_COUNT",
    "LAWS",
    "ObserverSuite",
    "REVERSAL_SECONDS",
    "SENSITIVITY",
    "Stream",
    "TUNING_RULES",
    "active_scores",
    "aligned_truth",
    "csv_rows",
    "drive",
    "law_label",
    "make_observer",
    "markdown_observer_tables",
    "measured_magnitude",
    "observer_kwargs",
    "passive_scores",
    "properties",
    "record",
    "reversal_times",
    "run_suite",
    "score",
    "sine_response",
    "to_json",
    "write_observer_results",
]
