"""smcspo-gym: the SMCSPO paper's robot arms (Moura, Elmali and Olgac 1997) as Gymnasium envs.

Importing the package registers ``SCARA-v0`` (Section 8), ``PUMA560-v0`` (Section 9) and
``Panda-v0`` (the Franka Emika Panda, ``docs/panda.md``); :func:`register_arm` registers any
other arm (``RobotSpec.from_urdf``, ``docs/arms.md``). It also serves the module paths that
moved in 0.2 (``smcspo_gym.env``, ...) from one table, :data:`smcspo_gym._deprecated.MOVED`,
with a ``DeprecationWarning``.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Any

import gymnasium as gym

from smcspo_gym import _deprecated

try:
    __version__ = version("smcspo-gym")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

#: The paper's envs: the default set of smcspo-eval, smcspo-sweep and smcspo-bench.
ENV_IDS: tuple[str, ...] = ("SCARA-v0", "PUMA560-v0")
#: Every env id this package registers: the paper's and ``Panda-v0`` (the Franka Emika Panda
#: with Gaz et al. 2019's identified dynamics, ``docs/panda.md``).
ALL_ENV_IDS: tuple[str, ...] = (*ENV_IDS, "Panda-v0")
#: The RobotSpec name behind each id of :data:`ALL_ENV_IDS`.
ENV_ROBOT_NAMES: dict[str, str] = {
    "SCARA-v0": "SCARA",
    "PUMA560-v0": "PUMA560",
    "Panda-v0": "Panda",
}


def make_tracking_env(robot: str, **kwargs: Any) -> gym.Env:
    """Entry point of the registered ids: a bare ArmTrackingEnv.

    The episode's ``TimeLimit`` is added by ``gym.make`` as the spec's last wrapper,
    :class:`~smcspo_gym.envs.episode.EpisodeTimeLimit`, which reconciles ``gym.make``'s
    ``max_episode_steps`` with the env's ``episode_seconds``.
    """
    from smcspo_gym.envs.tracking import ArmTrackingEnv

    return ArmTrackingEnv(robot, **kwargs)


def register() -> None:
    """Register the ids with Gymnasium (idempotent).

    The specs carry no ``max_episode_steps`` of their own: the episode length is the env's
    (``episode_seconds``, default 8 s) unless ``gym.make(..., max_episode_steps=N)`` gives one;
    ``env.spec.max_episode_steps`` of a made env reports the length in force.
    """
    from smcspo_gym.envs.episode import wrapper_spec

    for env_id, robot in ENV_ROBOT_NAMES.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="smcspo_gym:make_tracking_env",
                kwargs={"robot": robot},
                disable_env_checker=False,
                additional_wrappers=(wrapper_spec(),),
            )


def register_arm(env_id: str, spec: Any, *, replace: bool = False, **options: Any) -> None:
    """Register ``env_id`` for the arm ``spec`` so that ``gym.make(env_id)`` builds it.

    The registration carries the spec itself in the env spec's kwargs (with the entry point
    :func:`make_tracking_env`), so a vector env's workers rebuild the arm from the pickled env
    spec, also in a fresh process (``AsyncVectorEnv`` with ``spawn`` or ``forkserver``, via
    ``gym.make_vec`` or ``gym.make(env.spec)``). A worker that calls ``gym.make(env_id)`` by
    name in a fresh process needs the id registered there too: register at import of a module
    of yours and make it as ``gym.make("your_module:MyArm-v0")``. Registering an id again
    replaces it, with Gymnasium's warning ("Overriding environment ... already in registry")
    unless ``replace=True``; a built-in id (:data:`ALL_ENV_IDS`) is replaced only with
    ``replace=True``.

    Args:
        env_id: The Gymnasium id, e.g. ``"MyArm-v0"``.
        spec: A :class:`~smcspo_gym.envs.robots.RobotSpec` (``RobotSpec.from_urdf(...)``).
        replace: Replace a registered id without a warning, a built-in one included.
        **options: Env options that become this id's defaults (``gym.make`` may override them).

    Raises:
        TypeError: If ``spec`` is not a RobotSpec.
        ValueError: For an option that is not valid for the arm, a spec that does not pickle
            (a vector env could not rebuild it), or a built-in id without ``replace=True``.
    """
    import pickle
    import warnings

    from smcspo_gym.envs.episode import wrapper_spec
    from smcspo_gym.envs.options import EnvOptions
    from smcspo_gym.envs.robots import RobotSpec

    if not isinstance(spec, RobotSpec):
        raise TypeError(f"spec must be a RobotSpec (RobotSpec.from_urdf(...)), got {spec!r}")
    if not isinstance(env_id, str) or not env_id:
        raise ValueError(f"env_id must be a non-empty string, got {env_id!r}")
    EnvOptions.create(spec, **options)  # a bad option fails here, naming it
    try:
        pickle.dumps(spec)
    except Exception as err:  # noqa: BLE001 - any pickling failure is the user's spec
        raise ValueError(
            f"the spec of {env_id!r} does not pickle ({err}); vector envs could not rebuild it: "
            "use module-level functions, not lambdas, for its reference and nominal models"
        ) from None
    if env_id in ALL_ENV_IDS and not replace:
        raise ValueError(
            f"{env_id} is a built-in id of smcspo-gym: register your arm under an id of its own "
            "(e.g. 'MyArm-v0'), or pass replace=True to replace the built-in one"
        )
    if env_id in gym.registry and not replace:
        warnings.warn(
            f"Overriding environment {env_id} already in registry.", UserWarning, stacklevel=2
        )
    gym.registry.pop(env_id, None)
    gym.register(
        id=env_id,
        entry_point="smcspo_gym:make_tracking_env",
        kwargs={"robot": spec, **options},
        disable_env_checker=False,
        additional_wrappers=(wrapper_spec(),),
    )


register()
_deprecated.install()

__all__ = [
    "ALL_ENV_IDS",
    "ENV_IDS",
    "ENV_ROBOT_NAMES",
    "__version__",
    "make_tracking_env",
    "register",
    "register_arm",
]
