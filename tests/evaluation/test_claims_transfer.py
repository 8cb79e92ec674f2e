"""The claims' observer transfer functions are the observers' own (issue 25 item 16)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.observers.analysis import transfer_function
from smcspo_gym.evaluation import claims


@pytest.mark.parametrize("lam", [1.0, 7.3, 42.0, 61.3, 250.0])
def test_the_so_transfer_function_of_the_claims_is_the_observers_own(lam):
    num, den = claims.tf_so_velocity_error(lam)
    ref_num, ref_den = transfer_function("so", lam, "x2_tilde")
    np.testing.assert_array_equal(num, ref_num)
    np.testing.assert_array_equal(den, ref_den)


@pytest.mark.parametrize("lam", [1.0, 7.3, 42.0, 61.3, 250.0])
def test_the_spo_transfer_function_of_the_claims_is_eq_45_of_the_observers(lam):
    num, den = claims.tf_spo_velocity_error(lam)
    ref_num, ref_den = transfer_function("spo", lam, "x2_tilde")
    np.testing.assert_array_equal(num, ref_num)
    np.testing.assert_allclose(den, ref_den, rtol=1e-15, atol=0)


def test_the_eq47_names_are_still_the_claims_module_s():
    from smcspo_gym.evaluation import eq47

    assert claims.eq47_sweep is eq47.eq47_sweep and claims.Eq47Point is eq47.Eq47Point
    assert claims.EQ47_PRODUCT == 1.0 / 15.0
