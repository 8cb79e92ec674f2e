"""The benchmark: the versioned protocol ``track-v1``, its score, entries and leaderboard.

- :mod:`~smcspo_gym.benchmark.track_v1`: the protocol as data (arms, reference families,
  conditions, seeds, episode length, window, failure rules, budget);
- :mod:`~smcspo_gym.benchmark.references`: the reference families drawn from a seed;
- :mod:`~smcspo_gym.benchmark.episode`: one episode's row (metrics, failure);
- :mod:`~smcspo_gym.benchmark.entry`: the entry folder and its JSON Schemas; the information rule;
- :mod:`~smcspo_gym.benchmark.runner`: ``smcspo-score run`` (resumable) and ``check``;
- :mod:`~smcspo_gym.benchmark.score`: the normalized score, IQM, stratified bootstrap,
  probability of improvement, Pareto front;
- :mod:`~smcspo_gym.benchmark.table`: ``smcspo-score table``, the leaderboard (and its learned
  section, :mod:`~smcspo_gym.benchmark.learned`);
- :mod:`~smcspo_gym.benchmark.training`: ``smcspo-train --protocol``'s training episodes
  (registered with the RL layer on import).

This package sits above the sweeps (it runs on their backends) and the bench (the machine
record), below the command lines.
"""

from smcspo_gym.benchmark import training as _training  # noqa: F401 - registers track-v1
from smcspo_gym.benchmark.track_v1 import PROTOCOLS, QUICK, TRACK_V1, Protocol, protocol

__all__ = ["PROTOCOLS", "QUICK", "TRACK_V1", "Protocol", "protocol"]
