"""smcspo-eval: the paper's comparison, its claims, tables, results files and figures.

:func:`evaluate` (in :mod:`~smcspo_gym.evaluation.run`) is the entry point; the submodules are
:mod:`~smcspo_gym.evaluation.records` (the record types), :mod:`~smcspo_gym.evaluation.claims`,
:mod:`~smcspo_gym.evaluation.report` and :mod:`~smcspo_gym.evaluation.figures` (needs
matplotlib, the ``[eval]`` extra).
"""

from smcspo_gym.evaluation.run import DEFAULT_WINDOW_START, evaluate, parse_agent, run_episode

__all__ = ["DEFAULT_WINDOW_START", "evaluate", "parse_agent", "run_episode"]
