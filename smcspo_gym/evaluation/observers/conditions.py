"""The benchmark's conditions and constants, and how a law on an observer is named and built."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from agents import observers

#: The benchmark's conditions: (label, env id, env options).
CONDITIONS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("SCARA", "SCARA-v0", {}),
    ("PUMA Corke Coulomb", "PUMA560-v0", {"coulomb_friction": True}),
    ("PUMA no Coulomb", "PUMA560-v0", {"coulomb_friction": False}),
    ("Panda", "Panda-v0", {}),
)
#: The encoder-sensitivity condition (passive scoring only).
SENSITIVITY: tuple[str, str, dict[str, Any]] = (
    "PUMA Corke Coulomb, 1000 counts",
    "PUMA560-v0",
    {"coulomb_friction": True, "encoder_counts": 1000},
)
TUNING_RULES = ("poles", "bandwidth")
LAWS = ("smc", "ctm")
#: The window after each reference velocity reversal (and after the start), s.
REVERSAL_SECONDS = 0.5
#: Coherence above which the measured |Psi~/Psi| is drawn.
COHERENCE_MIN = 0.9
#: Noise of one "count" on an env with ideal positions (SCARA), rad: the noise gain is given per
#: microradian there.
IDEAL_COUNT = 1e-6


def law_label(law: str, observer: str) -> str:
    """A law on an observer as an agent name: ``smc:eso``, ``ctm:dob``; ``adrc`` is ``ctm:eso``."""
    return "adrc" if (law, observer) == ("ctm", "eso") else f"{law}:{observer}"


def observer_kwargs(name: str, env: gym.Env) -> dict[str, Any]:
    """The options an observer takes from the env: the encoder's resolution, if it has one.

    It goes to the observer's ``resolution_option`` (the Kalman filter's ``resolution``).
    """
    option = observers.observer_class(name).resolution_option
    if option is None:
        return {}
    resolution = getattr(getattr(env.unwrapped, "encoder", None), "resolution", None)
    return {} if resolution is None else {option: np.asarray(resolution, float).copy()}
