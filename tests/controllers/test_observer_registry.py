"""The observer registry: a new observer is one class plus one ``register_observer`` call."""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import SMC, observers
from agents.observers import analysis
from agents.observers.base import Observer


class _AlphaBetaObserver(Observer):
    """A toy: an alpha-beta tracker of ``q`` with no perturbation estimate (``Psi^ = 0``)."""

    estimates_perturbation = False
    bound_option = "limit"  # a law's robust gain arrives here
    response = None
    bandwidth_rule = None
    tunings = ("poles",)

    def __init__(self, nominal_model, dt, lambda_d, tuning="poles", limit=None) -> None:
        super().__init__(nominal_model, dt, lambda_d)
        self.limit = limit
        self._q = np.zeros(self.n)
        self._qd = np.zeros(self.n)

    def _reset(self, y: np.ndarray) -> None:
        self._q, self._qd = y.copy(), np.zeros(self.n)

    def _advance(self, y0: np.ndarray, y1: np.ndarray, v: np.ndarray) -> None:
        h = self.dt
        predicted = self._q + h * self._qd + 0.5 * h * h * v
        residual = y1 - predicted
        self._q = predicted + 0.5 * residual
        self._qd = self._qd + h * v + (0.5 / h) * residual

    @property
    def q_hat(self) -> np.ndarray:
        return self._q.copy()

    @property
    def qd_hat(self) -> np.ndarray:
        return self._qd.copy()

    @property
    def perturbation_hat(self) -> np.ndarray:
        return np.zeros(self.n)


@pytest.fixture
def toy() -> Iterator[str]:
    observers.register_observer("alphabeta", _AlphaBetaObserver)
    try:
        yield "alphabeta"
    finally:
        observers.unregister_observer("alphabeta")


def test_a_registered_observer_shows_up_in_names_everywhere(toy: str) -> None:
    from agents.observers import NAMES  # bound before or after: the same live view

    assert toy in observers.NAMES and toy in NAMES
    assert observers.NAMES[-1] == toy
    assert toy not in observers.LINEAR_NAMES and toy not in analysis.RATIONAL
    assert observers.observer_class(toy) is _AlphaBetaObserver


def test_an_unregistered_observer_leaves_names() -> None:
    before = tuple(observers.NAMES)
    observers.register_observer("alphabeta", _AlphaBetaObserver)
    observers.unregister_observer("alphabeta")
    assert tuple(observers.NAMES) == before
    with pytest.raises(ValueError, match="unknown observer 'alphabeta'"):
        observers.make("alphabeta", None, 0.01, 1.0)


def test_a_registered_observer_runs_under_smc_with_the_laws_robust_gain(toy: str) -> None:
    env = gym.make("PUMA560-v0", episode_seconds=0.2)
    try:
        agent = SMC.from_env(env, observer=toy)
        assert isinstance(agent.observer, _AlphaBetaObserver)
        np.testing.assert_array_equal(agent.observer.limit, agent.gains["K"])
        obs, _ = env.reset(seed=0)
        steps = 0
        for steps in range(1, 121):
            action, _ = agent.predict(obs, episode_start=np.array([steps == 1]))
            obs, _, terminated, truncated, info = env.step(action)
            assert not terminated, info.get("failure")
            if truncated:
                break
        assert steps == 120  # the whole 0.2 s episode ran at 600 Hz
        error = np.abs(info["q"] - info["q_ref"])
        assert np.all(error < 0.05), error  # it tracks: the toy's estimates close the loop
    finally:
        env.close()


def test_the_frontier_runs_a_registered_observer_only_under_the_tunings_it_declares(
    toy: str,
) -> None:
    from smcspo_gym.evaluation.frontier import classical_agents

    rows = {(a.name, a.tuning) for a in classical_agents(lambda_scales=(1.0,))}
    assert ("smc:alphabeta", "poles") in rows and ("ctm:alphabeta", "poles") in rows
    assert ("smc:alphabeta", "bandwidth") not in rows  # it declares tunings = ("poles",)
    assert ("ctm:alphabeta", "bandwidth") not in rows
    assert ("smc:eso", "bandwidth") in rows


def test_register_observer_refuses_a_taken_name_and_a_bad_one() -> None:
    with pytest.raises(ValueError, match="registered already"):
        observers.register_observer("eso", _AlphaBetaObserver)
    with pytest.raises(ValueError, match="lower-case identifier"):
        observers.register_observer("Bad Name", _AlphaBetaObserver)
    with pytest.raises(TypeError, match="reset\\(\\) and update\\(\\)"):
        observers.register_observer("thing", int)
    assert observers.observer_class("eso") is observers.ExtendedStateObserver


@pytest.mark.parametrize("name", observers.NAMES)
def test_each_observer_declares_what_the_laws_and_the_analysis_need(name: str) -> None:
    cls = observers.observer_class(name)
    assert cls.name == name
    assert set(cls.tunings) <= set(observers.TUNINGS) and "poles" in cls.tunings
    assert (cls.bandwidth_rule is None) == ("bandwidth" not in cls.tunings)
    assert cls.response in ("rational", "discrete", None)
    assert (name in analysis.RATIONAL) == (cls.response == "rational")
    if cls.response == "rational":
        den, hat, x2 = cls.error_polynomials(2.0)
        assert den[0] == 1.0 and len(den) > max(len(hat), len(x2))  # strictly proper
