"""smcspo-train: residual RL on top of the suite's controllers (the ``[rl]`` extra).

The modules, each importing only those before it in this list:

- :mod:`~smcspo_gym.rl.run_dir`: the run folder's file names; reading ``config.json`` and CSVs;
- :mod:`~smcspo_gym.rl.policies`: loading trained models (without unpickling), the residual
  wrapper a saved config asks for;
- :mod:`~smcspo_gym.rl.config`: :class:`~smcspo_gym.rl.config.TrainConfig`, the robot's
  defaults, the SB3 hyperparameters, ``config.json``;
- :mod:`~smcspo_gym.rl.plots`: ``training_curve.png``;
- :mod:`~smcspo_gym.rl.evaluate`: the evaluation references and ``evaluation.json``, on the
  one episode loop and metrics of :mod:`smcspo_gym.episodes`;
- :mod:`~smcspo_gym.rl.checkpoints`: model and replay-buffer checkpoints;
- :mod:`~smcspo_gym.rl.callbacks`: checkpoints, the episode log and the learning curve during
  training;
- :mod:`~smcspo_gym.rl.train`: :func:`~smcspo_gym.rl.train.train`, the whole run.

Importing this package does not import Stable-Baselines3 or torch; its modules do, where they
need them.
"""
