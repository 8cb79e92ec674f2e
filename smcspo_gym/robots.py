"""Deprecated: the old path of :mod:`smcspo_gym.envs.robots`, kept for one release."""

from smcspo_gym._deprecated import alias

alias(__name__, "smcspo_gym.envs.robots")
