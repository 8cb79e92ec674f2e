"""smcspo-train: residual RL on top of the suite's controllers (the ``[rl]`` extra).

A run flows one way: its configuration is resolved once into a frozen
:class:`~smcspo_gym.rl.plan.TrainPlan`; the training envs, then the model, then the training,
then the evaluation each read that object. The modules, each importing only those before it in
this list:

- :mod:`~smcspo_gym.rl.run_dir`: the run folder's file names; reading ``config.json`` and CSVs;
  :class:`~smcspo_gym.rl.run_dir.SavedRun`, a saved model and its config read once;
- :mod:`~smcspo_gym.rl.bases`: the base controllers a residual is added to;
- :mod:`~smcspo_gym.rl.algos`: the SB3 algorithm classes and their constructor arguments;
- :mod:`~smcspo_gym.rl.wrapping`: the residual wrapper a saved config asks for, its spaces;
- :mod:`~smcspo_gym.rl.model_files`: reading SB3 model files without unpickling them;
- :mod:`~smcspo_gym.rl.policies`: :func:`~smcspo_gym.rl.policies.load_trained` and the
  ``residual:PATH`` / ``rl:PATH`` loaders it registers;
- :mod:`~smcspo_gym.rl.config`: :class:`~smcspo_gym.rl.config.TrainConfig`, the robot's
  defaults, the SB3 hyperparameters, ``config.json``;
- :mod:`~smcspo_gym.rl.plots`: ``training_curve.png``;
- :mod:`~smcspo_gym.rl.evaluate`: the evaluation references and ``evaluation.json``, on the
  one episode loop and metrics of :mod:`smcspo_gym.episodes`;
- :mod:`~smcspo_gym.rl.checkpoints`: model and replay-buffer checkpoints;
- :mod:`~smcspo_gym.rl.envs`: the training envs (randomised references and payloads);
- :mod:`~smcspo_gym.rl.plan`: :func:`~smcspo_gym.rl.plan.resolve_run`, the configuration
  resolved once, and the warnings it gives;
- :mod:`~smcspo_gym.rl.callbacks`: checkpoints, the episode log and the learning curve during
  training;
- :mod:`~smcspo_gym.rl.train`: :func:`~smcspo_gym.rl.train.train`, the whole run.

Importing this package does not import Stable-Baselines3 or torch; its modules do, where they
need them.
"""
