"""smcspo-train: residual RL on top of the suite's controllers (the ``[rl]`` extra).

Importing this package does not import Stable-Baselines3 or torch; its modules do, where they
need them.
"""
