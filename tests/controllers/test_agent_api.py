"""The agents' API (issue 19, item 12): predict before reset, tuning, from_env with an observer."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import CTM, SMC, SMCSPO, observers
from smcspo_gym.envs.nominal import PumaSlenderRod


def _torques(agent, env, steps: int, reset_first: bool) -> np.ndarray:
    obs, _ = env.reset(seed=3)
    if reset_first:
        agent.reset()
    out = []
    for _ in range(steps):
        action, _ = agent.predict(obs)
        out.append(action)
        obs, *_ = env.step(action)
    return np.array(out)


@pytest.mark.parametrize("make", [SMCSPO.from_env, lambda env: SMC.from_env(env, observer="eso")])
def test_predict_before_reset_starts_the_episode_as_reset_does_bit_for_bit(make) -> None:
    env = gym.make("PUMA560-v0", episode_seconds=0.2)
    try:
        fresh = _torques(make(env), env, 100, reset_first=False)
        after_reset = _torques(make(env), env, 100, reset_first=True)
    finally:
        env.close()
    assert np.array_equal(fresh, after_reset)
    with pytest.raises(RuntimeError, match=r"call reset\(q0\) before update"):
        observers.make("eso", PumaSlenderRod(), 1 / 600, 50.0).update(np.zeros(3), np.zeros(3))


@pytest.mark.parametrize("name", ["so", "spo", "hgo"])
def test_bandwidth_tuning_that_changes_nothing_says_so(name: str) -> None:
    model = PumaSlenderRod()
    with pytest.warns(observers.TuningWarning, match=rf"changes nothing for the '{name}'"):
        wide = observers.make(name, model, 1 / 600, 50.0, tuning="bandwidth")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        poles = observers.make(name, model, 1 / 600, 50.0)
    assert np.array_equal(wide.omega, poles.omega)
    for quiet in ("eso", "dob", "kalman"):  # where the rule means something: no warning
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            kwargs = {"resolution": 1e-3} if quiet == "kalman" else {}
            observers.make(quiet, model, 1 / 600, 50.0, tuning="bandwidth", **kwargs)


@pytest.mark.parametrize("cls", [SMC, CTM])
def test_from_env_builds_a_named_observer_with_its_tuning(cls) -> None:
    env = gym.make("PUMA560-v0")
    try:
        agent = cls.from_env(env, observer="dob", tuning="bandwidth")
        by_hand = cls.from_env(env, observer="dob", observer_kwargs={"tuning": "bandwidth"})
        poles = cls.from_env(env, observer="dob")
        assert np.array_equal(agent.observer.omega, by_hand.observer.omega)
        assert not np.array_equal(agent.observer.omega, poles.observer.omega)  # 0.792 lambda_d
        with pytest.raises(TypeError, match="tuning is for an observer given by name"):
            cls.from_env(env, tuning="bandwidth", **({} if cls is CTM else {}))
    finally:
        env.close()
