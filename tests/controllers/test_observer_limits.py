"""Observer gains a sampled observer cannot represent are refused (issue 19, item 10).

A pole at ``-lambda_d`` beyond the Nyquist frequency ``pi/dt`` has no meaning for an observer
sampled at ``dt``, and there the exact discretisation (one matrix exponential of entries up to
``(lambda_d dt)^3``) loses its accuracy: at 600 Hz the ESO's velocity on a ramp is off by
1.6e-6 at ``lambda_d dt = pi``, 3e-4 at 10, and NaN at 1e6 (``lambda_d = 1e9``); the Kalman
filter's ``qd_hat`` was -0.92 for a true 0.06 at ``lambda_d = 1e6``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from agents import observers
from smcspo_gym.envs.nominal import PumaSlenderRod

DT = 1.0 / 600.0
OPTIONS = {"so": {}, "spo": {}, "kalman": {"resolution": 1e-9}}


def _make(name: str, lambda_d: float) -> observers.Observer:
    return observers.make(name, PumaSlenderRod(), DT, lambda_d, **OPTIONS.get(name, {}))


@pytest.mark.parametrize("name", observers.NAMES)
@pytest.mark.parametrize("lambda_d", [1e9, 1e6, 1.0001 * math.pi / DT])
def test_a_pole_beyond_the_nyquist_frequency_is_refused(name: str, lambda_d: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no overflow on the way to the error
        with pytest.raises(ValueError, match=r"lambda_d \* dt = .* exceeds pi.*Nyquist"):
            _make(name, lambda_d)


@pytest.mark.parametrize("name", ["eso", "dob", "hgo", "kalman"])
def test_up_to_the_nyquist_frequency_the_exact_discretisation_tracks_a_ramp(name: str) -> None:
    ob = _make(name, 0.9999 * math.pi / DT)
    if name == "hgo":
        ob.qd_max = np.full(3, 1e9)  # no saturation: the linear observer itself
    rate = np.array([0.06, -0.03, 0.01])
    q0 = np.array([0.1, 0.2, -0.3])
    ob.reset(q0)
    model = PumaSlenderRod()
    for k in range(1, 600):
        q = q0 + rate * k * DT
        # the torque that gives the nominal acceleration 0: v = I^-1 u = 0
        est = ob.update(q, model.inertia(q) @ np.zeros(3))
    np.testing.assert_allclose(est.qd_hat, rate, rtol=1e-4)
    assert np.all(np.isfinite(est.perturbation_hat))


def test_smcspo_refuses_its_own_observer_beyond_the_nyquist_frequency() -> None:
    from agents import SMCSPO

    with pytest.raises(ValueError, match=r"spo observer: lambda_d \* dt .* exceeds pi"):
        SMCSPO(PumaSlenderRod(), DT, lambda_d=1e9, robust_gain=500.0)
    SMCSPO(PumaSlenderRod(), DT, lambda_d=0.99 * math.pi / DT, robust_gain=500.0)
