"""The classical frontier (issue 21): ``smcspo-eval --suite frontier``.

Tracking error alone is half the story: a controller that tracks better by chattering is no
better on a real motor. This suite puts every classical controller on the plane of the two
numbers a control engineer weighs, per condition:

- the tracking error, ``Summary.error_norm_rms`` (rad): ``sqrt(mean_k sum_j e_kj^2)``;
- the control activity, ``Summary.torque_step_norm_rms`` (N*m): the RMS of the norm of the torque
  change per control step, ``sqrt(mean_k sum_j (u_kj - u_(k-1)j)^2)``, the first step's change
  counted as 0 (the one definition, :mod:`smcspo_gym.episodes`).

The agents (:func:`classical_agents`): every law of :mod:`agents.controllers` on every observer it
accepts, under both tuning rules where the observer has them, at ``lambda_d`` times each factor of
:data:`LAMBDA_SCALES` (the law's and its observer's poles move together; the robust gain stays
the paper's):

- SMCSPO (eqs. (21)-(37)) on its own observers, the SPO (``smcspo``) and the SO
  (``smcspo-so``); they are designed from ``lambda_d`` by eqs. (39)-(47), no tuning rule;
- SMC (eq. (53)) and CTM (eq. (54)) on the tachometer (``smc``, ``ctm``) and on every observer of
  :data:`agents.observers.NAMES` (``smc:eso``, ``ctm:tde``, ``adrc``, ...: the agent specs of
  ``smcspo-eval``, position-only), under ``"poles"`` and ``"bandwidth"`` (Levant's has no
  bandwidth rule: skipped);
- ``smcspo-ff`` (SMCSPO plus the identified Coulomb feedforward, at the paper's ``lambda_d``),
  the base the residual policies learn on.

Any other agent spec of ``smcspo-eval`` (``--agents``, e.g. ``residual:PATH``) is run on the same
conditions and drawn on the same figure, but not counted in the front.

The Pareto front (:func:`pareto_front`) of a condition is the set of classical points no other
classical point beats on both axes (lower or equal error and activity, one strictly). Below it,
:func:`frontier_error` is the staircase ``min {error_i : activity_i <= a}``: the best error the
classical controllers reach at an activity of at most ``a``. A point lies beyond the frontier when
its error is below ``frontier_error`` at its own activity.

The conditions (:data:`CONDITIONS`): PUMA560-v0 with the Corke Coulomb friction and SCARA-v0,
each on its own (the paper's) reference, one episode per seed, the metrics window from 1 s with
the error sampled before each torque, as ``smcspo-eval``. A condition may also hold several
references (:class:`FrontierCondition` ``references``: env options per reference, e.g. the RL
evaluation's held-out references); their episodes are pooled, as the RL evaluation pools its
held-out set.

Output (:func:`write_frontier`): ``frontier.json``, ``frontier.csv``, ``frontier.md`` and
``frontier.png`` (:func:`plot_frontier`), through :mod:`smcspo_gym.io`.

The package, by job (as :mod:`smcspo_gym.evaluation.observers`):

- :mod:`~smcspo_gym.evaluation.frontier.catalogue`: the conditions and the agents
  (:data:`CONDITIONS`, :class:`FrontierAgent`, :func:`classical_agents`) and the result record;
- :mod:`~smcspo_gym.evaluation.frontier.pareto`: the Pareto maths (:func:`pareto_front`,
  :func:`frontier_error`, :func:`mark_front`);
- :mod:`~smcspo_gym.evaluation.frontier.runner`: the episodes (:func:`run_frontier`), here or on
  the workers of :class:`smcspo_gym.evaluation.pool.Pool`, each finished agent's row kept as it
  arrives (``frontier-rows.jsonl``) so that an interrupted run resumes (``--resume``);
- :mod:`~smcspo_gym.evaluation.frontier.output`: the files and the figure.
"""

from smcspo_gym.evaluation.frontier.catalogue import (
    CONDITIONS,
    LAMBDA_SCALES,
    OBSERVER_LAWS,
    FrontierAgent,
    FrontierCondition,
    FrontierResult,
    classical_agents,
)
from smcspo_gym.evaluation.frontier.output import (
    CSV_FIELDS,
    markdown_frontier,
    plot_frontier,
    to_csv,
    to_json,
    write_frontier,
)
from smcspo_gym.evaluation.frontier.pareto import frontier_error, mark_front, pareto_front
from smcspo_gym.evaluation.frontier.runner import ROWS_FILE, run_frontier

__all__ = [
    "CONDITIONS",
    "CSV_FIELDS",
    "LAMBDA_SCALES",
    "OBSERVER_LAWS",
    "ROWS_FILE",
    "FrontierAgent",
    "FrontierCondition",
    "FrontierResult",
    "classical_agents",
    "frontier_error",
    "mark_front",
    "markdown_frontier",
    "pareto_front",
    "plot_frontier",
    "run_frontier",
    "to_csv",
    "to_json",
    "write_frontier",
]
