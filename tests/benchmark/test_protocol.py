"""track-v1 as data: its cells, and reference families inside 80 % of the limits."""

from __future__ import annotations

import numpy as np
import pytest

from smcspo_gym.benchmark import QUICK, TRACK_V1, protocol
from smcspo_gym.benchmark.references import LIMIT_SHARE, draw_reference, envelope

LIMITS = {  # joint limits as the envs read them (PyBullet), and the paper references' start
    "SCARA-v0": ([-3.0, -2.6], [3.0, 2.6], [0.0, 0.17453292519943295]),
    "PUMA560-v0": ([-2.79, -0.785, -3.93], [2.79, 3.93, 0.785], [0.0, 0.0, 0.0]),
}


def test_the_protocol_holds_the_cells_seeds_and_conditions_of_the_issue():
    assert [a.env_id for a in TRACK_V1.arms] == ["SCARA-v0", "PUMA560-v0", "Panda-v0"]
    assert [r.name for r in TRACK_V1.references] == ["paper", "fourier", "point-to-point"]
    assert [c.name for c in TRACK_V1.conditions] == [
        "nominal",
        "delay",
        "lag",
        "noise",
        "payload",
        "combined",
    ]
    assert len(TRACK_V1.seeds) >= 5 and len(TRACK_V1.cells()) == 54
    assert all(c.reason for c in TRACK_V1.conditions)
    assert protocol("track-v1") is TRACK_V1 and protocol("track-v1", quick=True) is QUICK
    assert QUICK.quick and QUICK.version != TRACK_V1.version
    with pytest.raises(ValueError, match="unknown protocol"):
        protocol("track-v0")


def test_a_condition_sets_env_options_and_a_share_of_the_rated_payload():
    opts = TRACK_V1.env_options("PUMA560-v0", "combined")
    assert opts["measurement_delay"] == 2 and opts["actuator_time_constant"] == 0.002
    assert opts["payload_kg"] == pytest.approx(0.5 * TRACK_V1.arm("PUMA560-v0").rated_payload_kg)
    assert TRACK_V1.env_options("SCARA-v0", "noise")["encoder_counts"] == 262144
    assert TRACK_V1.env_options("SCARA-v0", "nominal") == {"episode_seconds": 6.0}


@pytest.mark.parametrize("env_id", sorted(LIMITS))
@pytest.mark.parametrize("family", ["fourier", "point-to-point"])
def test_drawn_references_stay_inside_80_percent_of_the_limits(env_id, family):
    lower, upper, start = (np.array(x) for x in LIMITS[env_id])
    arm = TRACK_V1.arm(env_id)
    half = envelope(arm, start, lower, upper)
    times = np.linspace(0.0, TRACK_V1.episode_seconds, 3001)
    for seed in TRACK_V1.seeds:
        ref = draw_reference(TRACK_V1, env_id, family, seed, start, lower, upper)
        q, qd, qdd = (np.array(x) for x in zip(*(ref(t) for t in times)))
        tol = 1e-9
        assert np.all(np.abs(q - start) <= LIMIT_SHARE * half + tol)
        assert np.all(np.abs(qd) <= LIMIT_SHARE * np.array(arm.velocity) + tol)
        assert np.all(np.abs(qdd) <= LIMIT_SHARE * np.array(arm.acceleration) + tol)
        assert np.max(np.abs(q - start)) > 0.05  # it moves


def test_a_draw_depends_on_the_seed_only_and_paper_is_the_envs_own():
    lower, upper, start = (np.array(x) for x in LIMITS["SCARA-v0"])
    a = draw_reference(TRACK_V1, "SCARA-v0", "fourier", 3, start, lower, upper)
    b = draw_reference(TRACK_V1, "SCARA-v0", "fourier", 3, start, lower, upper)
    c = draw_reference(TRACK_V1, "SCARA-v0", "fourier", 4, start, lower, upper)
    assert np.array_equal(a(1.3)[0], b(1.3)[0]) and not np.array_equal(a(1.3)[0], c(1.3)[0])
    assert draw_reference(TRACK_V1, "SCARA-v0", "paper", 0, start, lower, upper) is None
