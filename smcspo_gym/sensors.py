"""Deprecated: the old path of :mod:`smcspo_gym.envs.sensors`, kept for one release."""

from smcspo_gym._deprecated import alias

alias(__name__, "smcspo_gym.envs.sensors")
