"""``solve(q, b)`` of the nominal models, the per-``q`` cache, and a user's model without it."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import SMC, SMCSPO, observers
from agents.inertia import CACHE_SIZE, InertiaSolver, solver_for
from smcspo_gym.envs.nominal import FunctionInertia

ENV_IDS = ["SCARA-v0", "PUMA560-v0", "Panda-v0"]


def _models(env_id: str) -> dict:
    env = gym.make(env_id)
    try:
        return dict(env.unwrapped.nominal_models)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_solve_equals_numpys_solve_for_every_nominal_model(env_id: str) -> None:
    rng = np.random.default_rng(1)
    models = _models(env_id)
    assert models  # SCARA: paper; PUMA: paper, paper+motor; Panda: rigid, diagonal
    for name, model in models.items():
        for _ in range(20):
            q = rng.uniform(-2.0, 2.0, model.n_joints)
            b = rng.standard_normal(model.n_joints)
            expected = np.linalg.solve(model.inertia(q), b)
            got = model.solve(q, b.tolist())
            assert isinstance(got, list) and all(type(x) is float for x in got)
            np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14, err_msg=name)


class _CountingInertia:
    """A user's model with ``inertia(q)`` only (no ``inertia_rows``, no ``solve``)."""

    n_joints = 3

    def __init__(self, sign: float = 1.0) -> None:
        self.calls = 0
        self.sign = sign

    def inertia(self, q: np.ndarray) -> np.ndarray:
        self.calls += 1
        c = np.cos(q[1])
        return self.sign * np.array(
            [[2.0 + c, 0.3 * c, 0.1], [0.3 * c, 1.5, 0.2], [0.1, 0.2, 1.0 + 0.1 * c]]
        )


def test_the_solver_computes_i_of_q_once_per_q_and_keeps_the_last_few() -> None:
    model = _CountingInertia()
    solver = solver_for(model)
    assert isinstance(solver, InertiaSolver) and solver.model is model
    q = np.array([0.1, 0.2, 0.3])
    solver.solve(q, [1.0, 2.0, 3.0])
    solver.product(q, [1.0, 0.0, 0.0])
    solver.solve(q.tolist(), [0.0, 1.0, 0.0])  # a list of the same values: the same key
    assert model.calls == 1
    for k in range(CACHE_SIZE):
        solver.rows([0.0, float(k), 0.0])
    assert model.calls == 1 + CACHE_SIZE
    solver.rows(q)  # evicted, the oldest
    assert model.calls == 2 + CACHE_SIZE


def test_a_smcspo_gym_model_shares_one_solver_and_pickles_without_it() -> None:
    model = _models("PUMA560-v0")["paper"]
    assert solver_for(model) is solver_for(model) is model.solver()
    model.solve([0.1, 0.2, 0.3], [1.0, 1.0, 1.0])
    copy = pickle.loads(pickle.dumps(model))
    assert copy == model and "_solver" not in copy.__dict__
    assert copy.solve([0.1, 0.2, 0.3], [1.0, 1.0, 1.0]) == model.solve(
        [0.1, 0.2, 0.3], [1.0, 1.0, 1.0]
    )


def test_a_custom_model_with_only_inertia_runs_every_law_as_its_function_wrapper_does() -> None:
    env = gym.make("PUMA560-v0", episode_seconds=0.1)
    try:
        dt = env.unwrapped.dt
        paper = env.unwrapped.nominal_model
        plain = _CountingInertia()
        wrapped = FunctionInertia(plain.inertia, 3, robot=paper.robot)
        for make in (
            lambda m: SMCSPO(m, dt, lambda_d=20.0, robust_gain=50.0),
            lambda m: SMC(m, dt, lambda_d=20.0, robust_gain=50.0, observer="eso"),
        ):
            actions = []
            for model in (plain, wrapped):
                agent = make(model)
                obs, _ = env.reset(seed=0)
                run = []
                for k in range(40):
                    action, _ = agent.predict(obs, episode_start=np.array([k == 0]))
                    run.append(action)
                    obs, *_ = env.step(action)
                actions.append(np.array(run))
            np.testing.assert_array_equal(actions[0], actions[1])
            assert np.all(np.isfinite(actions[0])) and np.any(actions[0] != 0.0)
    finally:
        env.close()


def test_an_observer_fed_torques_solves_a_custom_model_and_names_a_bad_one() -> None:
    ob = observers.make("eso", _CountingInertia(), 0.01, 5.0)
    ob.reset(np.zeros(3))
    est = ob.update(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    assert np.all(np.isfinite(est.qd_hat))
    bad = observers.make("eso", _CountingInertia(sign=-1.0), 0.01, 5.0)
    bad.reset(np.zeros(3))
    with pytest.raises(ValueError, match="_CountingInertia.*not symmetric positive definite"):
        bad.update(np.zeros(3), np.array([1.0, 0.0, 0.0]))
