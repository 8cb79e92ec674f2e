"""The env layer: one Gymnasium env class for every arm, and what it is built from.

- :mod:`~smcspo_gym.envs.tracking`: :class:`ArmTrackingEnv`;
- :mod:`~smcspo_gym.envs.options`: the env's options, and ``--set key=value`` parsing;
- :mod:`~smcspo_gym.envs.robots`: :class:`RobotSpec`, all that differs per arm;
- :mod:`~smcspo_gym.envs.nominal`, :mod:`~smcspo_gym.envs.sensors`,
  :mod:`~smcspo_gym.envs.trajectories`: the controllers' model, the encoders and tachometer,
  and the references;
- :mod:`~smcspo_gym.envs.wrappers`: :class:`ResidualAction`;
- :mod:`~smcspo_gym.envs.episode`: the registered ids' one ``TimeLimit``.
"""
